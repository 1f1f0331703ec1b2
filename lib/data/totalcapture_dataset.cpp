#include "data/totalcapture_dataset.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <regex>
#include <sstream>

#include "core/error.h"
#include "core/io.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

constexpr double kMillimetresPerMetre = 1000.0;
constexpr double kMillimetresPerInch = 25.4;
const std::vector<std::string> kDefaultCameras = {"1", "3", "5", "7"};

// The person's box in `camera` (the raw data has none): the projected skeleton grown by `margin`
// of its size on each side. Empty when the camera does not see the person: a joint on or behind
// its plane (project gives NaN there), or a box wholly outside the image, which would be a black
// crop.
Box skeleton_box(const geometry::Camera& camera, const Eigen::Matrix3Xd& joints, double margin) {
  const Eigen::Matrix2Xd pixels = camera.project(joints, true);
  if (!pixels.allFinite()) return {};
  const Eigen::Vector2d lo = pixels.rowwise().minCoeff(), hi = pixels.rowwise().maxCoeff();
  const Eigen::Vector2d grow = margin * (hi - lo);
  const Box box{lo.y() - grow.y(), lo.x() - grow.x(), hi.y() + grow.y(), hi.x() + grow.x()};
  if (box.bottom <= 0 || box.right <= 0 || box.top >= camera.height || box.left >= camera.width)
    return {};
  return box;
}

// A count or size read as a number: a whole number in [lo, hi], or an error saying `what` (a
// double outside int's range cast to int is undefined behaviour, not an error).
int whole_number(double value, int lo, int hi, const std::string& what) {
  if (!(value >= lo && value <= hi) || value != std::floor(value))
    throw Error(fmt::format("{} must be a whole number in [{}, {}], got {}", what, lo, hi, value));
  return static_cast<int>(value);
}

// A text file read line by line, for errors that name "file:line".
class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), in_(path) {
    if (!in_) throw Error(path + ": cannot open file");
  }
  /// The next non-empty line split into numbers; exactly `count` of them unless count < 0.
  std::vector<double> numbers(int count, const std::string& what) {
    std::string line;
    do {
      if (!std::getline(in_, line))
        throw Error(path_ + ":" + std::to_string(line_ + 1) + ": file ends where " + what +
                    " was expected");
      ++line_;
    } while (line.find_first_not_of(" \t\r") == std::string::npos);
    std::vector<double> values;
    const char* p = line.c_str();
    while (true) {
      while (*p == ' ' || *p == '\t' || *p == '\r' || *p == ',') ++p;
      if (!*p) break;
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p)
        throw Error(where() + ": '" + std::string(p).substr(0, 20) + "' is not a number in " +
                    what);
      values.push_back(v);
      p = end;
    }
    if (count >= 0 && static_cast<int>(values.size()) != count)
      throw Error(where() + ": " + what + " needs " + std::to_string(count) + " numbers, found " +
                  std::to_string(values.size()));
    return values;
  }
  bool next_line(std::string* line) {
    if (!std::getline(in_, *line)) return false;
    ++line_;
    return true;
  }
  std::string where() const { return path_ + ":" + std::to_string(line_); }

 private:
  std::string path_;
  std::ifstream in_;
  int line_ = 0;
};

// <root>/frames/<subject, lower case>/<sequence>/cam<camera>: one camera's extracted frames.
std::string camera_frames_dir(const std::string& root, std::string subject,
                              const std::string& sequence, const std::string& camera) {
  for (auto& c : subject) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return root + "/frames/" + subject + "/" + sequence + "/cam" + camera;
}

}  // namespace

FrameExtraction extract_totalcapture_frames(const std::string& videos_dir,
                                            const std::string& out_root, int stride) {
  if (stride < 1) throw Error("prepare totalcapture: --stride must be >= 1");
  if (!fs::is_directory(videos_dir)) throw Error(videos_dir + ": not a directory");
  const std::regex name(R"(TC_(S\d+)_([A-Za-z]+\d+)_cam(\d+)\.(mp4|avi|mov))", std::regex::icase);
  std::vector<fs::path> videos;
  for (const auto& entry : fs::recursive_directory_iterator(videos_dir))
    if (entry.is_regular_file() && std::regex_match(entry.path().filename().string(), name))
      videos.push_back(entry.path());
  std::sort(videos.begin(), videos.end());
  if (videos.empty())
    throw Error(videos_dir + ": no videos named TC_<subject>_<sequence>_cam<k>.mp4 found");
  FrameExtraction done;
  for (const auto& video : videos) {
    std::smatch m;
    const std::string file = video.filename().string();
    std::regex_match(file, m, name);
    const std::string dir =
        camera_frames_dir(out_root, m[1], m[2], std::to_string(std::stoi(m[3])));
    cv::VideoCapture capture(video.string());
    if (!capture.isOpened())
      throw Error(video.string() + ": OpenCV cannot open this video (is FFmpeg support built in?)");
    core::make_directories(dir);
    cv::Mat frame;
    int index = 0;
    size_t written = 0;
    for (; capture.read(frame); ++index) {
      if (index % stride != 0) continue;
      char out_name[32];
      std::snprintf(out_name, sizeof(out_name), "/%06d.jpg", index);
      std::vector<unsigned char> jpeg;
      cv::imencode(".jpg", frame, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
      core::write_file_atomic(dir + out_name, [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(jpeg.data()),
                  static_cast<std::streamsize>(jpeg.size()));
      });
      ++written;
    }
    if (index == 0) throw Error(video.string() + ": no frame could be decoded");
    spdlog::info("{}: {} frames -> {}", file, written, dir);
    ++done.videos;
    done.frames += written;
  }
  return done;
}

geometry::Rig read_totalcapture_calibration(const std::string& path) {
  LineReader reader(path);
  const auto header = reader.numbers(2, "the header 'num_cameras distortion_order'");
  const int count = whole_number(header[0], 1, 1 << 20, reader.where() + ": camera count");
  const int order = whole_number(header[1], 0, 3, reader.where() + ": distortion order");
  geometry::Rig rig;
  for (int c = 0; c < count; ++c) {
    const std::string cam = "camera " + std::to_string(c + 1);
    geometry::Camera camera;
    camera.name = std::to_string(c + 1);
    const auto bounds = reader.numbers(4, cam + " 'min_row max_row min_col max_col'");
    const std::string bounds_line = reader.where() + ": " + cam;
    camera.height = whole_number(bounds[1] - bounds[0] + 1, 1, 1 << 20,
                                 bounds_line + " image height (max_row - min_row + 1)");
    camera.width = whole_number(bounds[3] - bounds[2] + 1, 1, 1 << 20,
                                bounds_line + " image width (max_col - min_col + 1)");
    const auto intrinsics = reader.numbers(4, cam + " 'fx fy cx cy'");
    camera.K << intrinsics[0], 0, intrinsics[2], 0, intrinsics[1], intrinsics[3], 0, 0, 1;
    if (order > 0) {
      const auto radial = reader.numbers(order, cam + " radial distortion");
      // Radial terms only: k1, k2 then k3 in OpenCV's slots (k1, k2, p1, p2, k3).
      const int slots[3] = {0, 1, 4};
      for (int k = 0; k < order; ++k) camera.distortion.coefficients[slots[k]] = radial[k];
    }
    for (int r = 0; r < 3; ++r) {
      const auto row = reader.numbers(3, cam + " rotation row " + std::to_string(r + 1));
      camera.R.row(r) << row[0], row[1], row[2];
    }
    const auto t = reader.numbers(3, cam + " translation");
    camera.t << t[0], t[1], t[2];
    camera.t *= kMillimetresPerMetre;
    geometry::accept_file_camera(&camera, reader.where());
    rig.cameras.push_back(camera);
  }
  return rig;
}

TotalCaptureSkeleton read_totalcapture_skeleton(const std::string& path) {
  LineReader reader(path);
  TotalCaptureSkeleton skeleton;
  std::string line;
  if (!reader.next_line(&line))
    throw Error(path + ": empty file, expected a header of joint names");
  std::istringstream header(line);
  for (std::string name; header >> name;) skeleton.joint_names.push_back(name);
  const int joints = static_cast<int>(skeleton.joint_names.size());
  if (joints == 0) throw Error(path + ":1: header has no joint names");
  while (reader.next_line(&line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> values;
    const char* p = line.c_str();
    while (true) {
      while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
      if (!*p) break;
      char* end = nullptr;
      values.push_back(std::strtod(p, &end));
      if (end == p)
        throw Error(reader.where() + ": '" + std::string(p).substr(0, 20) + "' is not a number");
      p = end;
    }
    if (static_cast<int>(values.size()) != 3 * joints)
      throw Error(reader.where() + ": expected " + std::to_string(3 * joints) + " numbers (" +
                  std::to_string(joints) + " joints x 3), found " + std::to_string(values.size()));
    Eigen::Matrix3Xd frame(3, joints);
    for (int j = 0; j < joints; ++j)
      for (int k = 0; k < 3; ++k) frame(k, j) = values[3 * j + k] * kMillimetresPerInch;
    skeleton.frames.push_back(frame);
  }
  return skeleton;
}

TotalCaptureDataset::TotalCaptureDataset(const DatasetOptions& options) : options_(options) {
  const std::string calibration_path = options.root + "/calibration.cal";
  const geometry::Rig rig = read_totalcapture_calibration(calibration_path);
  const auto& names = options.cameras.empty() ? kDefaultCameras : options.cameras;
  for (const auto& name : names) {
    try {
      cameras_.push_back(rig.cameras[rig.index_of(name)]);
    } catch (const Error& e) {
      throw Error(calibration_path + ": " + e.what());
    }
  }

  // Sequences: every <root>/<subject>/<sequence>/gt_skel_gbl_pos.txt, in sorted order.
  std::vector<std::pair<std::string, std::string>> found;
  if (!fs::is_directory(options.root)) throw Error(options.root + ": not a directory");
  for (const auto& s : fs::directory_iterator(options.root)) {
    if (!s.is_directory() || s.path().filename() == "frames") continue;
    for (const auto& q : fs::directory_iterator(s.path()))
      if (fs::exists(q.path() / "gt_skel_gbl_pos.txt"))
        found.emplace_back(s.path().filename().string(), q.path().filename().string());
  }
  std::sort(found.begin(), found.end());
  for (const auto& subject : options.subjects)
    if (std::none_of(found.begin(), found.end(), [&](const auto& f) { return f.first == subject; }))
      throw Error(options.root + ": no sequences of subject '" + subject + "' (expected <root>/" +
                  subject + "/<sequence>/gt_skel_gbl_pos.txt)");

  const auto subject_used = [&](const std::string& subject) {
    return options.subjects.empty() ||
           std::count(options.subjects.begin(), options.subjects.end(), subject) > 0;
  };
  // A sequence named that none of the chosen subjects has (a typo, a missing download) would
  // shrink the set without a word.
  for (const auto& action : options.actions)
    if (std::none_of(found.begin(), found.end(), [&](const auto& f) {
          return subject_used(f.first) && action_selected({action}, f.second);
        })) {
      std::string names;
      for (const auto& [subject, name] : found)
        if (subject_used(subject) && names.find(" " + name + ",") == std::string::npos)
          names += " " + name + ",";
      if (!names.empty()) names.pop_back();
      throw Error(options.root + ": no sequence '" + action +
                  "' of the subjects chosen (their sequences:" + names + ")");
    }

  for (const auto& [subject, name] : found) {
    if (!subject_used(subject) || !action_selected(options.actions, name)) continue;
    Sequence sequence{
        subject, name, options.root + "/" + subject + "/" + name + "/gt_skel_gbl_pos.txt", {}, {}};
    const TotalCaptureSkeleton skeleton = read_totalcapture_skeleton(sequence.gt_path);
    std::vector<int> columns;
    try {
      columns = map_joints(JointSet{"gt_skel_gbl_pos.txt header", skeleton.joint_names, {}, 0},
                           totalcapture16());
    } catch (const Error& e) {
      throw Error(sequence.gt_path + ":1: " + e.what());
    }
    for (const auto& frame : skeleton.frames) {
      Eigen::Matrix3Xd joints(3, columns.size());
      for (size_t j = 0; j < columns.size(); ++j) joints.col(j) = frame.col(columns[j]);
      sequence.joints.push_back(joints);
    }
    list_extracted_frames(sequence);
    add_items_seen_by_two_cameras(sequence);
    sequences_.push_back(std::move(sequence));
  }
  if (sequences_.empty())
    throw Error(options.root +
                ": no TotalCapture sequences match the selection (expected "
                "<root>/<subject>/<sequence>/gt_skel_gbl_pos.txt)");
}

void TotalCaptureDataset::list_extracted_frames(Sequence& sequence) const {
  for (const auto& camera : cameras_) {
    std::vector<bool> extracted;
    const fs::path dir =
        camera_frames_dir(options_.root, sequence.subject, sequence.name, camera.name);
    if (fs::is_directory(dir)) {
      // `prepare totalcapture --stride` extracts every stride-th frame only.
      extracted.assign(sequence.joints.size(), false);
      // <6 digits>.jpg, as extract_totalcapture_frames names them.
      std::error_code error;
      for (fs::directory_iterator entry(dir, error), end; !error && entry != end;
           entry.increment(error)) {
        const std::string name = entry->path().filename().string();
        if (name.size() != 10 || name.compare(6, 4, ".jpg") != 0 ||
            !std::all_of(name.begin(), name.begin() + 6,
                         [](unsigned char c) { return std::isdigit(c); }))
          continue;
        const size_t frame = std::stoul(name.substr(0, 6));
        if (frame < extracted.size()) extracted[frame] = true;
      }
      if (error) throw Error(dir.string() + ": cannot list its frames: " + error.message());
    }
    sequence.extracted.push_back(std::move(extracted));
  }
}

bool TotalCaptureDataset::view_valid(const Sequence& sequence, size_t c, int f,
                                     const Box& box) const {
  const auto& extracted = sequence.extracted[c];
  return !box.empty() && (extracted.empty() || extracted[static_cast<size_t>(f)]);
}

void TotalCaptureDataset::add_items_seen_by_two_cameras(const Sequence& sequence) {
  // Per camera: how many frames it does not see the person in, and the first of them; and the
  // frames seen whose image was not extracted.
  std::vector<int> unseen(cameras_.size(), 0), first_unseen(cameras_.size(), -1);
  std::vector<int> unextracted(cameras_.size(), 0), first_unextracted(cameras_.size(), -1);
  int dropped = 0, first_dropped = -1;
  for (int f = 0; f < static_cast<int>(sequence.joints.size()); f += options_.stride) {
    // Non-finite joints are reported by get(), which names the line.
    if (!sequence.joints[f].allFinite()) {
      items_.push_back({sequences_.size(), f});
      continue;
    }
    int seen = 0;
    for (size_t c = 0; c < cameras_.size(); ++c) {
      const auto box = skeleton_box(cameras_[c], sequence.joints[f], options_.bbox_margin);
      if (view_valid(sequence, c, f, box)) {
        ++seen;
      } else if (box.empty()) {
        if (unseen[c]++ == 0) first_unseen[c] = f;
      } else if (unextracted[c]++ == 0) {
        first_unextracted[c] = f;
      }
    }
    // Fewer than two views can be neither triangulated nor scored in 3D.
    if (seen >= 2) {
      items_.push_back({sequences_.size(), f});
    } else if (dropped++ == 0) {
      first_dropped = f;
    }
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (unseen[c])
      spdlog::warn(
          "{}: camera {} does not see the person in {} frames (first: frame {}): the "
          "skeleton projects outside its {}x{} image or behind it; those views are "
          "missing",
          sequence.gt_path, cameras_[c].name, unseen[c], first_unseen[c], cameras_[c].width,
          cameras_[c].height);
    if (unextracted[c])
      spdlog::warn(
          "{}: camera {} has no image of {} frames (first: frame {}) in {}: those views are "
          "missing (extracted with `prepare totalcapture --stride`? data.stride should be a "
          "multiple of it)",
          sequence.gt_path, cameras_[c].name, unextracted[c], first_unextracted[c],
          camera_frames_dir(options_.root, sequence.subject, sequence.name, cameras_[c].name));
  }
  if (dropped)
    spdlog::warn(
        "{}: {} frames (first: frame {}) are seen by fewer than two of the selected "
        "cameras and left out",
        sequence.gt_path, dropped, first_dropped);
}

RawSample TotalCaptureDataset::get(size_t index) const {
  const Item& item = items_.at(index);
  const Sequence& sequence = sequences_[item.sequence];
  RawSample sample;
  const auto [action, trial] = split_action_trial(sequence.name);
  sample.id = {"totalcapture", sequence.subject, action, trial, item.frame, {}};
  sample.joints_3d = sequence.joints[item.frame];
  if (!sample.joints_3d.allFinite())
    throw Error(sequence.gt_path + ":" + std::to_string(item.frame + 2) + ": non-finite joints");
  char file[32];
  std::snprintf(file, sizeof(file), "/%06d.jpg", item.frame);
  for (const auto& camera : cameras_) {
    RawView view;
    view.camera = camera;
    view.image_path =
        camera_frames_dir(options_.root, sequence.subject, sequence.name, camera.name) + file;
    view.box = skeleton_box(camera, sample.joints_3d, options_.bbox_margin);
    view.valid = view_valid(sequence, sample.views.size(), item.frame, view.box);
    sample.id.cameras.push_back(camera.name);
    sample.views.push_back(std::move(view));
  }
  return sample;
}

}  // namespace mvpose::data
