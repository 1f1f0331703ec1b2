// Rig calibration files: read_rig_yaml / write_rig_yaml (declared in camera.h).

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "core/yaml_file.h"
#include "core/yaml_keys.h"
#include "geometry/camera.h"
#include "geometry/length_unit.h"

namespace mvpose::geometry {
namespace {

// Every error names the file and the 1-based line of the offending node.
class RigParser {
 public:
  explicit RigParser(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const YAML::Node& node, const std::string& what) const {
    throw Error(path_ + ":" + std::to_string(node.Mark().line + 1) + ": " + what);
  }

  void refuse_repeated_keys(const YAML::Node& map, const std::string& context) const {
    const auto bad = core::first_bad_key(map);
    if (!bad) return;
    if (!bad->repeated) fail(bad->key, context + ": a key must be a name");
    fail(bad->key, context + ": key '" + bad->key.Scalar() + "' is given twice");
  }

  YAML::Node require(const YAML::Node& map, const std::string& key,
                     const std::string& context) const {
    const YAML::Node value = map[key];
    if (!value) fail(map, context + ": missing key '" + key + "'");
    return value;
  }

  double number(const YAML::Node& node, const std::string& what) const {
    if (!node.IsScalar()) fail(node, what + ": expected a number");
    const std::string& text = node.Scalar();
    try {
      size_t used = 0;
      const double value = std::stod(text, &used);
      if (used == text.size() && std::isfinite(value)) return value;
    } catch (const std::exception&) {
    }
    fail(node, what + ": not a finite number: '" + text + "'");
  }

  int positive_integer(const YAML::Node& node, const std::string& what) const {
    const double value = number(node, what);
    if (value != std::floor(value) || value < 1 || value > std::numeric_limits<int>::max())
      fail(node, what + ": expected a positive integer, got '" + node.Scalar() + "'");
    return static_cast<int>(value);
  }

  std::vector<double> vector(const YAML::Node& node, size_t size, const std::string& what) const {
    if (!node.IsSequence() || node.size() != size)
      fail(node, what + ": expected a list of " + std::to_string(size) + " numbers");
    std::vector<double> values;
    for (size_t i = 0; i < size; ++i)
      values.push_back(number(node[i], what + "[" + std::to_string(i) + "]"));
    return values;
  }

  Eigen::Matrix3d matrix3(const YAML::Node& node, const std::string& what) const {
    if (!node.IsSequence() || node.size() != 3)
      fail(node, what + ": expected a 3x3 matrix as three rows [[a, b, c], [d, e, f], [g, h, i]]");
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
      const auto row = vector(node[r], 3, what + " row " + std::to_string(r));
      for (int c = 0; c < 3; ++c) m(r, c) = row[c];
    }
    return m;
  }

  Camera camera(const YAML::Node& node, size_t index) const {
    std::string context = "camera " + std::to_string(index);
    if (!node.IsMap()) fail(node, context + ": expected a map with name, image_size, K, R, t");
    refuse_repeated_keys(node, context);
    Camera cam;
    const YAML::Node name = require(node, "name", context);
    if (!name.IsScalar()) fail(name, context + ": name must be a string");
    if (name.Scalar().empty()) fail(name, context + ": name is empty");
    cam.name = name.Scalar();
    context = "camera '" + cam.name + "'";
    const YAML::Node size = require(node, "image_size", context);
    if (!size.IsSequence() || size.size() != 2)
      fail(size, context + ": image_size must be [width, height]");
    cam.width = positive_integer(size[0], context + ": image_size width");
    cam.height = positive_integer(size[1], context + ": image_size height");
    cam.K = matrix3(require(node, "K", context), context + ": K");
    cam.R = matrix3(require(node, "R", context), context + ": R");
    const auto t = vector(require(node, "t", context), 3, context + ": t");
    cam.t = Eigen::Vector3d(t[0], t[1], t[2]);
    if (const YAML::Node dist = node["dist"]) {
      const auto c = vector(dist, 5, context + ": dist [k1, k2, p1, p2, k3]");
      std::copy(c.begin(), c.end(), cam.distortion.coefficients.begin());
    }
    if (const YAML::Node model = node["dist_model"]) {
      if (!model.IsScalar()) fail(model, context + ": dist_model must be opencv or h36m");
      try {
        cam.distortion.model = core::parse_enum<DistortionModel>(model.Scalar(), "dist_model");
      } catch (const Error& e) {
        fail(model, context + ": " + e.what());
      }
    }
    accept_file_camera(&cam, path_ + ":" + std::to_string(node.Mark().line + 1));
    return cam;
  }

  Rig rig(const YAML::Node& root) const {
    if (!root.IsMap()) fail(root, "expected a map with a 'cameras' list");
    refuse_repeated_keys(root, "rig");
    const YAML::Node cameras = require(root, "cameras", "rig");
    if (!cameras.IsSequence() || cameras.size() == 0)
      fail(cameras, "'cameras' must be a non-empty list");
    Rig rig;
    if (const YAML::Node unit = root["unit"]) {
      if (!unit.IsScalar() || unit.Scalar().empty())
        fail(unit, "'unit' must be the name of the world unit (mm, cm or m)");
      const auto units = core::enum_choices<LengthUnit>();
      if (std::find(units.begin(), units.end(), unit.Scalar()) == units.end())
        fail(unit, "unit '" + unit.Scalar() + "' is none of mm, cm, m");
      rig.unit = unit.Scalar();
    }
    std::set<std::string> names;
    for (size_t i = 0; i < cameras.size(); ++i) {
      rig.cameras.push_back(camera(cameras[i], i));
      if (!names.insert(rig.cameras.back().name).second)
        fail(cameras[i], "duplicate camera name '" + rig.cameras.back().name + "'");
    }
    return rig;
  }

 private:
  std::string path_;
};

template <typename Matrix>
void write_row(std::ostream& out, const Matrix& row) {
  out << "[";
  for (Eigen::Index i = 0; i < row.size(); ++i) out << (i ? ", " : "") << row(i);
  out << "]";
}

}  // namespace

Rig read_rig_yaml(const std::string& path) {
  return RigParser(path).rig(core::load_yaml_file(path, "rig file"));
}

void write_rig_yaml(const Rig& rig, const std::string& path) {
  for (const auto& camera : rig.cameras) camera.check();
  core::write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(std::numeric_limits<double>::max_digits10);
    // Names as YAML double-quoted scalars, which JSON strings are: control characters escaped
    // (a raw line break inside quotes would be folded to a space when read back).
    if (!rig.unit.empty()) out << "unit: " << core::json_quote(rig.unit) << "\n";
    out << "cameras:\n";
    for (const auto& camera : rig.cameras) {
      out << "  - name: " << core::json_quote(camera.name) << "\n";
      out << "    image_size: [" << camera.width << ", " << camera.height << "]\n";
      for (const auto& [key, m] : {std::pair{"K", &camera.K}, std::pair{"R", &camera.R}}) {
        out << "    " << key << ": [";
        for (int r = 0; r < 3; ++r) {
          if (r) out << ", ";
          write_row(out, m->row(r));
        }
        out << "]\n";
      }
      out << "    t: ";
      write_row(out, camera.t);
      out << "\n    dist: [";
      for (size_t i = 0; i < camera.distortion.coefficients.size(); ++i)
        out << (i ? ", " : "") << camera.distortion.coefficients[i];
      out << "]\n    dist_model: " << core::enum_name(camera.distortion.model) << "\n";
    }
  });
}

}  // namespace mvpose::geometry
