#include "data/rig_import.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <set>
#include <sstream>

#include "core/error.h"

namespace mvpose::data {
namespace {

// OpenCV's 1, 2, 4 or 5 leading coefficients (k1; k1 k2; k1 k2 p1 p2; k1 k2 p1 p2 k3) in
// mvpose's five slots; longer vectors (the rational and thin-prism models) are refused.
std::array<double, 5> opencv_coefficients(const std::vector<double>& values,
                                          const std::string& where) {
  const size_t n = values.size();
  if (n != 0 && n != 1 && n != 2 && n != 4 && n != 5)
    throw Error(fmt::format(
        "{}: {} distortion coefficients; mvpose models OpenCV's k1, k2, p1, p2, k3 (0, 1, 2, 4 "
        "or 5 of them), not the rational or thin-prism terms",
        where, n));
  std::array<double, 5> coefficients{};
  for (size_t i = 0; i < n; ++i) coefficients[i] = values[i];
  return coefficients;
}

Eigen::Matrix3d rotation_from_rodrigues(const Eigen::Vector3d& vector) {
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << vector.x(), vector.y(), vector.z()), r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r.at<double>(i, j);
  return R;
}

void require_unique_names(const geometry::Rig& rig, const std::string& where) {
  std::set<std::string> names;
  for (const auto& camera : rig.cameras)
    if (!names.insert(camera.name).second)
      throw Error(where + ": two cameras are named '" + camera.name + "'");
  if (rig.cameras.empty()) throw Error(where + ": no cameras");
}

// ---- anipose (toml++) ----

std::string toml_where(const std::string& path, const toml::node& node) {
  return fmt::format("{}:{}", path, node.source().begin.line);
}

std::vector<double> toml_numbers(const toml::table& table, const std::string& key,
                                 const std::string& path, const std::string& where,
                                 size_t expected) {
  const toml::array* array = table[key].as_array();
  if (!array) throw Error(where + ": '" + key + "' must be an array");
  std::vector<double> values;
  for (const toml::node& item : *array) {
    const auto value = item.value<double>();
    if (!value) throw Error(toml_where(path, item) + ": '" + key + "' holds a non-number");
    values.push_back(*value);
  }
  if (expected && values.size() != expected)
    throw Error(fmt::format("{}: '{}' has {} numbers, expected {}", toml_where(path, *array), key,
                            values.size(), expected));
  return values;
}

}  // namespace

geometry::Rig import_anipose(const std::string& path, LengthUnit unit) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}: {}", path, e.source().begin.line, e.description()));
  }
  geometry::Rig rig;
  rig.unit = "mm";
  // aniposelib writes cam_0, cam_1, ... (and a [metadata] table); order them by their number.
  std::map<int, const toml::table*> tables;
  for (const auto& [key, node] : root) {
    const std::string name(key.str());
    if (name.rfind("cam_", 0) != 0) continue;
    const toml::table* table = node.as_table();
    int number = -1;
    try {
      size_t used = 0;
      number = std::stoi(name.substr(4), &used);
      if (used != name.size() - 4) number = -1;
    } catch (const std::exception&) {
    }
    if (!table || number < 0)
      throw Error(toml_where(path, node) + ": '" + name + "' is not a camera table [cam_N]");
    tables[number] = table;
  }
  for (const auto& [number, table] : tables) {
    const std::string where = toml_where(path, *table) + " [cam_" + std::to_string(number) + "]";
    if (const auto fisheye = (*table)["fisheye"].value<bool>(); fisheye && *fisheye)
      throw Error(where + ": a fisheye camera; mvpose models OpenCV's pinhole distortion only");
    geometry::Camera camera;
    camera.name = (*table)["name"].value<std::string>().value_or(std::to_string(number));
    const auto size = toml_numbers(*table, "size", path, where, 2);
    camera.width = static_cast<int>(size[0]);
    camera.height = static_cast<int>(size[1]);
    const toml::array* matrix = (*table)["matrix"].as_array();
    if (!matrix || matrix->size() != 3) throw Error(where + ": 'matrix' must be 3 rows of 3");
    for (int r = 0; r < 3; ++r) {
      const toml::array* row = (*matrix)[r].as_array();
      if (!row || row->size() != 3) throw Error(where + ": 'matrix' must be 3 rows of 3");
      for (int c = 0; c < 3; ++c) {
        const auto value = (*row)[c].value<double>();
        if (!value) throw Error(where + ": 'matrix' holds a non-number");
        camera.K(r, c) = *value;
      }
    }
    camera.distortion.coefficients =
        opencv_coefficients(toml_numbers(*table, "distortions", path, where, 0), where);
    const auto rotation = toml_numbers(*table, "rotation", path, where, 3);
    camera.R = rotation_from_rodrigues({rotation[0], rotation[1], rotation[2]});
    const auto translation = toml_numbers(*table, "translation", path, where, 3);
    camera.t =
        Eigen::Vector3d(translation[0], translation[1], translation[2]) * millimetres_per(unit);
    geometry::accept_file_camera(&camera, where);
    rig.cameras.push_back(camera);
  }
  require_unique_names(rig, path);
  return rig;
}

// ---- OpenCV FileStorage (EasyMocap's intri.yml / extri.yml) ----

namespace {

cv::FileStorage open_storage(const std::string& path) {
  try {
    cv::FileStorage storage(path, cv::FileStorage::READ);
    if (!storage.isOpened()) throw Error(path + ": cannot open");
    return storage;
  } catch (const cv::Exception& e) {
    throw Error(path + ": not an OpenCV FileStorage file: " + e.msg);
  }
}

std::vector<std::string> storage_names(const cv::FileStorage& storage, const std::string& path) {
  const cv::FileNode names = storage["names"];
  if (!names.isSeq() || names.size() == 0)
    throw Error(path + ": 'names' must be a non-empty list of camera names");
  std::vector<std::string> out;
  for (const auto& name : names) {
    if (name.isString()) {
      out.push_back(name.string());
    } else if (name.isInt()) {
      out.push_back(std::to_string(static_cast<int>(name)));
    } else {
      throw Error(path + ": 'names' holds a value that is not a name");
    }
  }
  return out;
}

// The opencv-matrix `node` (`key` of the file at `path`) in doubles. Anything else (a plain list,
// a number) is an error naming the file and key: OpenCV would assert, or read no values.
cv::Mat read_storage_matrix(const cv::FileNode& node, const std::string& key,
                            const std::string& path) {
  cv::Mat matrix;
  try {
    node >> matrix;
  } catch (const cv::Exception& e) {
    throw Error(path + ": '" + key + "' is not an opencv-matrix: " + e.msg);
  }
  if (matrix.empty()) throw Error(path + ": '" + key + "' is not an opencv-matrix");
  matrix.convertTo(matrix, CV_64F);
  return matrix;
}

// The matrix `key` of `storage`, which must have `rows` x `cols` values (either way round for a
// vector); empty when absent and not `required`.
cv::Mat storage_matrix(const cv::FileStorage& storage, const std::string& key, int rows, int cols,
                       const std::string& path, bool required) {
  const cv::FileNode node = storage[key];
  if (node.empty() || node.isNone()) {
    if (required) throw Error(path + ": no '" + key + "'");
    return {};
  }
  const cv::Mat matrix = read_storage_matrix(node, key, path);
  const bool vector = rows == 1 || cols == 1;
  if (!(matrix.rows == rows && matrix.cols == cols) &&
      !(vector && static_cast<int>(matrix.total()) == rows * cols))
    throw Error(fmt::format("{}: '{}' is {}x{}, expected {}x{}", path, key, matrix.rows,
                            matrix.cols, rows, cols));
  return matrix.reshape(1, rows);
}

}  // namespace

geometry::Rig import_opencv_intri_extri(const std::string& intri_path,
                                        const std::string& extri_path, LengthUnit unit,
                                        std::pair<int, int> image_size) {
  const cv::FileStorage intri = open_storage(intri_path);
  const cv::FileStorage extri = open_storage(extri_path);
  const auto names = storage_names(intri, intri_path);
  geometry::Rig rig;
  rig.unit = "mm";
  for (const auto& name : names) {
    const std::string where = intri_path + " and " + extri_path + ": camera '" + name + "'";
    geometry::Camera camera;
    camera.name = name;
    const cv::Mat K = storage_matrix(intri, "K_" + name, 3, 3, intri_path, true);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) camera.K(r, c) = K.at<double>(r, c);
    const cv::FileNode dist = intri["dist_" + name];
    std::vector<double> coefficients;
    if (!dist.empty() && !dist.isNone()) {
      const cv::Mat values = read_storage_matrix(dist, "dist_" + name, intri_path);
      coefficients.assign(values.begin<double>(), values.end<double>());
    }
    camera.distortion.coefficients = opencv_coefficients(coefficients, where);
    // H_ / W_ as whole numbers, written as integers or reals; else --image-size.
    const auto size_of = [](const cv::FileNode& node, int fallback) {
      if (node.isInt()) return static_cast<int>(node);
      if (node.isReal()) return static_cast<int>(std::lround(static_cast<double>(node)));
      return fallback;
    };
    camera.width = size_of(intri["W_" + name], image_size.first);
    camera.height = size_of(intri["H_" + name], image_size.second);
    if (camera.width <= 0 || camera.height <= 0)
      throw Error(where + ": no image size (H_" + name + ", W_" + name +
                  " in intri.yml); give it with --image-size WIDTHxHEIGHT");
    // Rot_<cam> (a matrix) where present, else R_<cam> (a Rodrigues vector): EasyMocap writes
    // both, and older files only R_.
    const cv::Mat rot = storage_matrix(extri, "Rot_" + name, 3, 3, extri_path, false);
    if (!rot.empty()) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) camera.R(r, c) = rot.at<double>(r, c);
    } else {
      const cv::Mat rvec = storage_matrix(extri, "R_" + name, 3, 1, extri_path, true);
      camera.R =
          rotation_from_rodrigues({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
    }
    const cv::Mat T = storage_matrix(extri, "T_" + name, 3, 1, extri_path, true);
    camera.t =
        Eigen::Vector3d(T.at<double>(0), T.at<double>(1), T.at<double>(2)) * millimetres_per(unit);
    geometry::accept_file_camera(&camera, where);
    rig.cameras.push_back(camera);
  }
  require_unique_names(rig, intri_path);
  return rig;
}

// ---- CMU Panoptic (nlohmann::json) ----

namespace {

Eigen::MatrixXd json_matrix(const nlohmann::json& node, int rows, int cols,
                            const std::string& where, const std::string& key) {
  const auto fail = [&] {
    throw Error(fmt::format("{}: '{}' must be {} rows of {} numbers", where, key, rows, cols));
  };
  if (!node.is_array() || static_cast<int>(node.size()) != rows) fail();
  Eigen::MatrixXd matrix(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const auto& row = node[r];
    // A column vector may be written [[x], [y], [z]] or [x, y, z].
    if (cols == 1 && row.is_number()) {
      matrix(r, 0) = row.get<double>();
      continue;
    }
    if (!row.is_array() || static_cast<int>(row.size()) != cols) fail();
    for (int c = 0; c < cols; ++c) {
      if (!row[c].is_number()) fail();
      matrix(r, c) = row[c].get<double>();
    }
  }
  return matrix;
}

}  // namespace

geometry::Rig import_panoptic(const std::string& path, const std::vector<std::string>& names,
                              const std::string& type) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open");
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": " + e.what());
  }
  if (!root.is_object() || !root.contains("cameras") || !root["cameras"].is_array())
    throw Error(path + ": no 'cameras' list (a Panoptic calibration_<sequence>.json)");
  std::map<std::string, geometry::Camera> by_name;
  std::vector<std::string> order;
  for (size_t i = 0; i < root["cameras"].size(); ++i) {
    const auto& entry = root["cameras"][i];
    const std::string where = fmt::format("{}: cameras[{}]", path, i);
    try {
      geometry::Camera camera;
      camera.name = entry.at("name").get<std::string>();
      const std::string camera_type = entry.value("type", std::string());
      if (names.empty() && !type.empty() && camera_type != type) continue;
      const auto resolution = entry.at("resolution").get<std::vector<int>>();
      if (resolution.size() != 2) throw Error(where + ": 'resolution' must be [width, height]");
      camera.width = resolution[0];
      camera.height = resolution[1];
      camera.K = json_matrix(entry.at("K"), 3, 3, where, "K");
      camera.R = json_matrix(entry.at("R"), 3, 3, where, "R");
      camera.t =
          json_matrix(entry.at("t"), 3, 1, where, "t") * millimetres_per(LengthUnit::kCentimetre);
      camera.distortion.coefficients = opencv_coefficients(
          entry.contains("distCoef") ? entry["distCoef"].get<std::vector<double>>()
                                     : std::vector<double>{},
          where);
      geometry::accept_file_camera(&camera, where + " ('" + camera.name + "')");
      if (!by_name.emplace(camera.name, camera).second)
        throw Error(where + ": a second camera named '" + camera.name + "'");
      order.push_back(camera.name);
    } catch (const nlohmann::json::exception& e) {
      throw Error(where + ": " + e.what());
    }
  }
  geometry::Rig rig;
  rig.unit = "mm";
  for (const auto& name : names.empty() ? order : names) {
    const auto found = by_name.find(name);
    if (found == by_name.end())
      throw Error(path + ": no camera named '" + name +
                  "' (names look like 00_03 for HD camera "
                  "3, 01_01 for VGA panel 1 node 1)");
    rig.cameras.push_back(found->second);
  }
  require_unique_names(rig, path);
  return rig;
}

// ---- COLMAP text model ----

namespace {

// The data lines of a COLMAP text file (comments and blank lines dropped) with their numbers.
std::vector<std::pair<int, std::string>> colmap_lines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') {
      lines.emplace_back(number,
                         "");  // kept: images.txt pairs lines, and a point list may be empty
      continue;
    }
    lines.emplace_back(number, line);
  }
  return lines;
}

std::vector<double> numbers_of(std::istringstream& fields, const std::string& where) {
  std::vector<double> values;
  std::string token;
  while (fields >> token) {
    try {
      size_t used = 0;
      values.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      throw Error(where + ": '" + token + "' is not a number");
    }
  }
  return values;
}

struct ColmapCamera {
  int width = 0, height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::array<double, 5> coefficients{};
};

}  // namespace

geometry::Rig import_colmap(const std::string& cameras_txt, const std::string& images_txt,
                            double millimetres_per_unit) {
  if (!(millimetres_per_unit > 0) || !std::isfinite(millimetres_per_unit))
    throw Error("COLMAP import: the scale (millimetres per reconstruction unit) must be positive");
  std::map<long, ColmapCamera> cameras;
  for (const auto& [number, line] : colmap_lines(cameras_txt)) {
    if (line.empty()) continue;
    const std::string where = cameras_txt + ":" + std::to_string(number);
    std::istringstream fields(line);
    long id = 0;
    std::string model;
    ColmapCamera camera;
    if (!(fields >> id >> model >> camera.width >> camera.height))
      throw Error(where + ": expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    const auto p = numbers_of(fields, where);
    // Each model's parameters (COLMAP's src/colmap/sensor/models.h), in OpenCV's terms.
    const std::map<std::string, size_t> counts = {
        {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4}, {"RADIAL", 5}, {"OPENCV", 8}};
    const auto count = counts.find(model);
    if (count == counts.end())
      throw Error(where + ": camera model '" + model +
                  "' is not imported (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV)");
    if (p.size() != count->second)
      throw Error(
          fmt::format("{}: {} takes {} parameters, got {}", where, model, count->second, p.size()));
    const bool one_focal =
        model == "SIMPLE_PINHOLE" || model == "SIMPLE_RADIAL" || model == "RADIAL";
    const double fx = p[0], fy = one_focal ? p[0] : p[1];
    const double cx = one_focal ? p[1] : p[2], cy = one_focal ? p[2] : p[3];
    // COLMAP's pixel (0, 0) is the top-left corner of the image, OpenCV's (and mvpose's) the
    // centre of the top-left pixel.
    camera.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
    if (model == "SIMPLE_RADIAL") camera.coefficients[0] = p[3];
    if (model == "RADIAL") camera.coefficients = {p[3], p[4], 0, 0, 0};
    if (model == "OPENCV") camera.coefficients = {p[4], p[5], p[6], p[7], 0};
    if (!cameras.emplace(id, camera).second)
      throw Error(where + ": a second camera with id " + std::to_string(id));
  }

  geometry::Rig rig;
  rig.unit = "mm";
  const auto lines = colmap_lines(images_txt);
  // Images come in pairs of lines: the pose, then its 2D points (possibly an empty line).
  bool expect_points = false;
  for (const auto& [number, line] : lines) {
    if (expect_points) {
      expect_points = false;
      continue;
    }
    if (line.empty()) continue;
    const std::string where = images_txt + ":" + std::to_string(number);
    std::istringstream fields(line);
    long image_id = 0, camera_id = 0;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name;
    if (!(fields >> image_id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera_id >> name))
      throw Error(where + ": expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    expect_points = true;
    const auto intrinsics = cameras.find(camera_id);
    if (intrinsics == cameras.end())
      throw Error(where + ": camera id " + std::to_string(camera_id) + " is not in " + cameras_txt);
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!(std::abs(q.norm() - 1.0) < 1e-3))
      throw Error(fmt::format("{}: the quaternion has norm {:.6f}, not 1", where, q.norm()));
    geometry::Camera camera;
    const auto slash = name.find_last_of('/');
    camera.name = name.substr(slash == std::string::npos ? 0 : slash + 1);
    camera.name = camera.name.substr(0, camera.name.find_last_of('.'));
    camera.width = intrinsics->second.width;
    camera.height = intrinsics->second.height;
    camera.K = intrinsics->second.K;
    camera.distortion.coefficients = intrinsics->second.coefficients;
    camera.R = q.normalized().toRotationMatrix();
    camera.t = Eigen::Vector3d(tx, ty, tz) * millimetres_per_unit;
    geometry::accept_file_camera(&camera, where);
    rig.cameras.push_back(camera);
  }
  require_unique_names(rig, images_txt);
  return rig;
}

std::string describe_rig(const geometry::Rig& rig) {
  std::ostringstream out;
  const std::string unit = rig.unit.empty() ? "world units" : rig.unit;
  Eigen::Vector3d target = Eigen::Vector3d::Constant(std::nan(""));
  bool has_target = false;
  if (rig.cameras.size() >= 2) {
    try {
      target = geometry::rig_look_at_point(rig);
      has_target = true;
    } catch (const Error&) {
      // parallel optical axes: no look-at point to report
    }
  }
  out << fmt::format("{} cameras, world unit {}", rig.cameras.size(), unit);
  if (has_target)
    out << fmt::format("; look-at point ({:.1f}, {:.1f}, {:.1f})", target.x(), target.y(),
                       target.z());
  out << "\n";
  for (const auto& camera : rig.cameras) {
    const Eigen::Vector3d centre = camera.centre();
    out << fmt::format("  {}: {}x{}, f ({:.1f}, {:.1f}), centre ({:.1f}, {:.1f}, {:.1f})",
                       camera.name, camera.width, camera.height, camera.K(0, 0), camera.K(1, 1),
                       centre.x(), centre.y(), centre.z());
    if (has_target) {
      const Eigen::Vector2d pixel = camera.project(target);
      const bool inside = pixel.allFinite() && pixel.x() >= 0 && pixel.y() >= 0 &&
                          pixel.x() <= camera.width - 1 && pixel.y() <= camera.height - 1;
      out << fmt::format(", {:.1f} from the look-at point, which lands at ({:.1f}, {:.1f}){}",
                         (target - centre).norm(), pixel.x(), pixel.y(),
                         inside ? "" : " (outside the image)");
    }
    out << "\n";
  }
  if (rig.cameras.size() >= 2) {
    double nearest = INFINITY, farthest = 0;
    std::string nearest_pair, farthest_pair;
    for (size_t a = 0; a < rig.cameras.size(); ++a)
      for (size_t b = a + 1; b < rig.cameras.size(); ++b) {
        const double d = (rig.cameras[a].centre() - rig.cameras[b].centre()).norm();
        const std::string pair = rig.cameras[a].name + "-" + rig.cameras[b].name;
        if (d < nearest) nearest = d, nearest_pair = pair;
        if (d > farthest) farthest = d, farthest_pair = pair;
      }
    out << fmt::format("baselines: shortest {:.1f} ({}), longest {:.1f} ({})\n", nearest,
                       nearest_pair, farthest, farthest_pair);
  }
  return out.str();
}

}  // namespace mvpose::data
