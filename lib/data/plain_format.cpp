#include "data/plain_format.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "core/io.h"
#include "core/npy.h"
#include "core/yaml_file.h"
#include "data/joints.h"

namespace mvpose::data {

void write_plain_labels(const std::string& root, const PlainLabels& labels) {
  const int64_t frames = static_cast<int64_t>(labels.subject_idx.size());
  const int64_t cameras = static_cast<int64_t>(labels.camera_names.size());
  const int64_t joints = joint_set(labels.joint_set).size();
  if (static_cast<int64_t>(labels.action_idx.size()) != frames ||
      static_cast<int64_t>(labels.frame_idx.size()) != frames ||
      static_cast<int64_t>(labels.joints_3d.size()) != frames * joints * 3 ||
      static_cast<int64_t>(labels.bboxes.size()) != frames * cameras * 4 ||
      !(labels.joints_visible.empty() ||
        static_cast<int64_t>(labels.joints_visible.size()) == frames * cameras * joints))
    throw Error("write_plain_labels: arrays disagree with " + std::to_string(frames) + " frames");
  const std::string dir = root + "/labels";
  core::make_directories(dir + "/cameras");

  YAML::Emitter meta;
  meta << YAML::BeginMap << YAML::Key << "joint_set" << YAML::Value << labels.joint_set << YAML::Key
       << "world_unit" << YAML::Value << "mm";
  auto list = [&](const char* key, const std::vector<std::string>& values) {
    meta << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& v : values) meta << YAML::DoubleQuoted << v;
    meta << YAML::EndSeq;
  };
  list("subject_names", labels.subject_names);
  list("camera_names", labels.camera_names);
  list("action_names", labels.action_names);
  meta << YAML::EndMap;
  core::write_string_atomic(dir + "/meta.yaml", std::string(meta.c_str()) + "\n");

  for (int64_t f = 0; f < frames; ++f) {
    const int32_t s = labels.subject_idx[f], a = labels.action_idx[f];
    if (s < 0 || s >= static_cast<int32_t>(labels.subject_names.size()) || a < 0 ||
        a >= static_cast<int32_t>(labels.action_names.size()))
      throw Error("write_plain_labels: row " + std::to_string(f) +
                  " has a subject or action index outside the name lists");
    const std::string& subject = labels.subject_names[s];
    if (!labels.rigs.count(subject) &&
        !labels.sequence_rigs.count({subject, labels.action_names[a]}))
      throw Error("write_plain_labels: no cameras for " + subject + "/" + labels.action_names[a]);
  }
  for (const auto& [subject, rig] : labels.rigs)
    geometry::write_rig_yaml(rig, subject_rig_path(root, subject));
  for (const auto& [sequence, rig] : labels.sequence_rigs)
    geometry::write_rig_yaml(rig, sequence_rig_path(root, sequence.first, sequence.second));
  core::write_npy(dir + "/subject_idx.npy", core::make_npy(labels.subject_idx, {frames}));
  core::write_npy(dir + "/action_idx.npy", core::make_npy(labels.action_idx, {frames}));
  core::write_npy(dir + "/frame_idx.npy", core::make_npy(labels.frame_idx, {frames}));
  core::write_npy(dir + "/joints_3d.npy", core::make_npy(labels.joints_3d, {frames, joints, 3}));
  core::write_npy(dir + "/bboxes.npy", core::make_npy(labels.bboxes, {frames, cameras, 4}));
  if (!labels.joints_visible.empty())
    core::write_npy(dir + "/joints_visible.npy",
                    core::make_npy(labels.joints_visible, {frames, cameras, joints}));
}

std::string subject_rig_path(const std::string& root, const std::string& subject) {
  return root + "/labels/cameras/" + subject + ".yaml";
}

std::string sequence_rig_path(const std::string& root, const std::string& subject,
                              const std::string& action) {
  return root + "/labels/cameras/" + subject + "/" + action + ".yaml";
}

void check_image_pattern(const std::string& pattern, const std::string& key) {
  // One conversion: '%', an optional 0 flag, optional width digits, 'd'. Anything else would hand
  // the file name to printf as a format it cannot check.
  size_t conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    size_t j = i + 1;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) ++j;
    if (j >= pattern.size() || pattern[j] != 'd' || j - i > 4)
      throw Error(key + ": '" + pattern +
                  "' must hold one integer conversion such as %06d and no other '%'");
    ++conversions;
    i = j;
  }
  if (conversions != 1 || pattern.find('/') != std::string::npos)
    throw Error(key + ": '" + pattern +
                "' must be a file name with exactly one integer conversion such as %06d");
}

std::string plain_image_path(const std::string& root, const std::string& subject,
                             const std::string& action, const std::string& camera, int frame,
                             bool undistorted, const ImageNaming& naming) {
  // The pattern is checked when meta.yaml is read: one %[0][width]d, filled in here.
  const std::string& pattern = naming.pattern;
  const size_t at = pattern.find('%');
  const size_t end = pattern.find('d', at);
  const std::string spec = pattern.substr(at + 1, end - at - 1);
  std::string number = std::to_string(frame + naming.first_index);
  const size_t width = spec.empty() ? 0 : static_cast<size_t>(std::stoi(spec));
  if (number.size() < width)
    number.insert(0, width - number.size(), !spec.empty() && spec[0] == '0' ? '0' : ' ');
  const std::string file = pattern.substr(0, at) + number + pattern.substr(end + 1);
  return root + "/processed/" + subject + "/" + action + "/" +
         (undistorted ? "imageSequence-undistorted" : "imageSequence") + "/" + camera + "/" + file;
}

namespace {

namespace fs = std::filesystem;

// The S9 trials whose 3D labels are broken, which learnable-triangulation's evaluation leaves out,
// in its labels' names: what data.drop_damaged drops when meta.yaml names no damaged_trials.
const std::vector<std::string> kLearnableTriangulationDamaged = {
    "S9/Greeting-2", "S9/SittingDown-2", "S9/Waiting-1"};

std::vector<std::string> string_list(const YAML::Node& meta, const std::string& key,
                                     const std::string& path) {
  const YAML::Node node = meta[key];
  if (!node || !node.IsSequence() || node.size() == 0)
    throw Error(path + ": '" + key + "' must be a non-empty list");
  std::vector<std::string> values;
  for (const auto& item : node) values.push_back(item.as<std::string>());
  return values;
}

// What a label file's values are: indices, boxes and flags must be stored as integers (floats
// would be truncated into them without a word), joints as numbers of any kind.
enum class LabelValues { kIntegers, kNumbers };

core::NpyArray read_labels(const std::string& dir, const std::string& name,
                           const std::vector<int64_t>& expected_shape, LabelValues values) {
  const std::string path = dir + "/" + name;
  if (!fs::exists(path)) throw Error(path + ": missing (data/README.md lists the label files)");
  core::NpyArray array = core::read_npy(path);
  if (values == LabelValues::kIntegers && (array.dtype == "<f4" || array.dtype == "<f8"))
    throw Error(path + ": dtype '" + array.dtype +
                "', expected integers (int16 or int32, data/README.md)");
  bool ok = array.shape.size() == expected_shape.size();
  for (size_t i = 0; ok && i < expected_shape.size(); ++i)
    ok = expected_shape[i] < 0 || array.shape[i] == expected_shape[i];
  if (!ok) {
    std::string got, want;
    for (auto s : array.shape) got += (got.empty() ? "" : ", ") + std::to_string(s);
    for (auto s : expected_shape)
      want += (want.empty() ? "" : ", ") + (s < 0 ? "?" : std::to_string(s));
    throw Error(path + ": shape [" + got + "], expected [" + want + "]");
  }
  return array;
}

int find_name(const std::vector<std::string>& names, const std::string& name,
              const std::string& what, const std::string& meta_path) {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it != names.end()) return static_cast<int>(it - names.begin());
  std::string known;
  for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
  throw Error(meta_path + ": no " + what + " '" + name + "' (known: " + known + ")");
}

void check_index(const std::vector<int32_t>& idx, size_t count, const std::string& path) {
  for (size_t f = 0; f < idx.size(); ++f)
    if (idx[f] < 0 || static_cast<size_t>(idx[f]) >= count)
      throw Error(path + ": row " + std::to_string(f) + " has index " + std::to_string(idx[f]) +
                  ", outside [0, " + std::to_string(count) + ")");
}

}  // namespace

PlainDataset::PlainDataset(const DatasetOptions& options)
    : options_(options), labels_dir_(options.root + "/labels") {
  const std::string meta_path = labels_dir_ + "/meta.yaml";
  if (!fs::exists(meta_path))
    throw Error(meta_path + ": missing; is '" + options.root +
                "' a dataset root in the plain format (data/README.md)?");
  const YAML::Node meta = core::load_yaml_file(meta_path, "dataset labels");
  try {
    joint_set_ = &joint_set(meta["joint_set"] ? meta["joint_set"].as<std::string>() : "h36m17");
    if (meta["world_unit"] && meta["world_unit"].as<std::string>() != "mm")
      throw Error("world_unit must be mm");
    subject_names_ = string_list(meta, "subject_names", meta_path);
    camera_names_ = string_list(meta, "camera_names", meta_path);
    action_names_ = string_list(meta, "action_names", meta_path);
    if (const YAML::Node pattern = meta["image_file"]) {
      image_naming_.pattern = pattern.as<std::string>();
      check_image_pattern(image_naming_.pattern, "image_file");
    }
    if (const YAML::Node first = meta["image_first_index"])
      image_naming_.first_index = first.as<int>();
    // Other converters name sequences otherwise (mmpose's by video file), so a dataset may say
    // which of its sequences are damaged; an empty list says none are.
    std::vector<std::string> damaged = kLearnableTriangulationDamaged;
    if (const YAML::Node listed = meta["damaged_trials"]) {
      if (!listed.IsSequence())
        throw Error("'damaged_trials' must be a list of <subject>/<action> (may be empty)");
      damaged = listed.as<std::vector<std::string>>();
    }
    for (const auto& trial : damaged) {
      const auto slash = trial.find('/');
      if (slash == std::string::npos ||
          std::find(subject_names_.begin(), subject_names_.end(), trial.substr(0, slash)) ==
              subject_names_.end() ||
          std::find(action_names_.begin(), action_names_.end(), trial.substr(slash + 1)) ==
              action_names_.end()) {
        if (meta["damaged_trials"])
          throw Error("damaged_trials: '" + trial +
                      "' is not <subject>/<action> of subject_names and action_names");
        continue;  // the default list names sequences this dataset may not have
      }
      damaged_trials_.insert(trial);
    }
  } catch (const YAML::Exception& e) {
    throw Error(meta_path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const Error& e) {
    throw Error(meta_path + ": " + e.what());
  }

  constexpr auto kIntegers = LabelValues::kIntegers;
  const auto subject = read_labels(labels_dir_, "subject_idx.npy", {-1}, kIntegers);
  const int64_t frames = subject.shape[0];
  const int64_t joints = joint_set_->size();
  const int64_t cameras = static_cast<int64_t>(camera_names_.size());
  subject_idx_ = subject.as<int32_t>();
  action_idx_ = read_labels(labels_dir_, "action_idx.npy", {frames}, kIntegers).as<int32_t>();
  frame_idx_ = read_labels(labels_dir_, "frame_idx.npy", {frames}, kIntegers).as<int32_t>();
  joints_3d_ = read_labels(labels_dir_, "joints_3d.npy", {frames, joints, 3}, LabelValues::kNumbers)
                   .as<float>();
  bboxes_ = read_labels(labels_dir_, "bboxes.npy", {frames, cameras, 4}, kIntegers).as<int32_t>();
  if (fs::exists(labels_dir_ + "/joints_visible.npy")) {
    // Checked as read (an int32 256 would be 0 as a byte).
    const std::vector<int64_t> visible =
        read_labels(labels_dir_, "joints_visible.npy", {frames, cameras, joints}, kIntegers)
            .as<int64_t>();
    const auto bad =
        std::find_if(visible.begin(), visible.end(), [](int64_t v) { return v != 0 && v != 1; });
    if (bad != visible.end())
      throw Error(labels_dir_ + "/joints_visible.npy: row " +
                  std::to_string((bad - visible.begin()) / (cameras * joints)) + " holds " +
                  std::to_string(*bad) + "; values must be 0 (hidden) or 1 (visible)");
    joints_visible_.assign(visible.begin(), visible.end());
  }
  check_index(subject_idx_, subject_names_.size(), labels_dir_ + "/subject_idx.npy");
  check_index(action_idx_, action_names_.size(), labels_dir_ + "/action_idx.npy");

  std::vector<std::string> selected_cameras = options.cameras;
  if (selected_cameras.empty()) selected_cameras = camera_names_;
  for (const auto& name : selected_cameras)
    camera_columns_.push_back(find_name(camera_names_, name, "camera", meta_path));

  std::vector<bool> subject_used(subject_names_.size(), options.subjects.empty());
  for (const auto& name : options.subjects)
    subject_used[find_name(subject_names_, name, "subject", meta_path)] = true;
  for (const auto& name : options.actions) {
    const bool known =
        std::any_of(action_names_.begin(), action_names_.end(),
                    [&](const std::string& a) { return action_selected({name}, a); });
    if (!known) find_name(action_names_, name, "action", meta_path);  // throws, listing names
  }
  std::vector<bool> action_used(action_names_.size());
  for (size_t a = 0; a < action_names_.size(); ++a)
    action_used[a] = action_selected(options.actions, action_names_[a]);

  for (size_t f = 0; f < static_cast<size_t>(frames); ++f) {
    const int s = subject_idx_[f], a = action_idx_[f];
    if (!subject_used[s] || !action_used[a]) continue;
    if (frame_idx_[f] % options.stride != 0) continue;
    if (options.drop_damaged && damaged_trials_.count(subject_names_[s] + "/" + action_names_[a]))
      continue;
    rows_.push_back(f);
    if (!sequence_rig_.count({s, a}))
      sequence_rig_.emplace(std::pair{s, a}, load_rig(s, a, selected_cameras));
    check_boxes(f);
  }
}

void PlainDataset::check_boxes(size_t f) const {
  const geometry::Rig& rig = rigs_[sequence_rig_.at({subject_idx_[f], action_idx_[f]})];
  for (const int c : camera_columns_) {
    const int32_t* b = &bboxes_[(f * camera_names_.size() + c) * 4];
    if (b[0] == 0 && b[1] == 0 && b[2] == 0 && b[3] == 0) continue;  // a missing view
    const geometry::Camera& camera = rig.cameras[rig.index_of(camera_names_[c])];
    const std::string where = fmt::format(
        "{}/bboxes.npy: row {} ({} {} frame {}), camera '{}': box (top {}, left {}, bottom {}, "
        "right {})",
        labels_dir_, f, subject_names_[subject_idx_[f]], action_names_[action_idx_[f]],
        frame_idx_[f], camera_names_[c], b[0], b[1], b[2], b[3]);
    if (!(b[2] > b[0] && b[3] > b[1]))
      throw Error(where +
                  " is empty or inverted (bottom must exceed top and right left; mark a "
                  "missing view with all zeros)");
    if (b[2] <= 0 || b[3] <= 0 || b[0] >= camera.height || b[1] >= camera.width)
      throw Error(
          fmt::format("{} lies outside the {}x{} image", where, camera.width, camera.height));
  }
}

size_t PlainDataset::load_rig(int subject, int action,
                              const std::vector<std::string>& selected_cameras) {
  // A sequence's own rig file overrides its subject's; both are read once.
  const std::string& name = subject_names_[subject];
  const std::string sequence_path = sequence_rig_path(options_.root, name, action_names_[action]);
  const bool own = fs::exists(sequence_path);
  if (!own && subject_rig_.count(subject)) return subject_rig_.at(subject);
  const std::string path = own ? sequence_path : subject_rig_path(options_.root, name);
  if (!fs::exists(path))
    throw Error(path + ": missing camera file of subject " + name + " (and no " + sequence_path +
                ")");
  geometry::Rig rig = geometry::read_rig_yaml(path);
  try {
    for (const auto& camera : selected_cameras) rig.index_of(camera);
  } catch (const Error& e) {
    // Every sample needs the same views: a rig lists every selected camera, and a camera that
    // is not in use in a sequence keeps its entry with all-zero bboxes.
    throw Error(path + ": " + e.what() +
                " (every rig file must list every camera of meta.yaml's camera_names; mark a "
                "view missing with an all-zero bbox)");
  }
  rigs_.push_back(std::move(rig));
  if (!own) subject_rig_[subject] = rigs_.size() - 1;
  return rigs_.size() - 1;
}

RawSample PlainDataset::get(size_t index) const {
  const size_t f = rows_.at(index);
  const std::string& subject = subject_names_[subject_idx_[f]];
  const std::string& action = action_names_[action_idx_[f]];
  RawSample sample;
  const auto [action_name, trial] = split_action_trial(action);
  sample.id = {"h36m", subject, action_name, trial, frame_idx_[f], {}};

  const int joints = joint_set_->size();
  sample.joints_3d.resize(3, joints);
  for (int j = 0; j < joints; ++j)
    for (int k = 0; k < 3; ++k) sample.joints_3d(k, j) = joints_3d_[(f * joints + j) * 3 + k];
  if (!sample.joints_3d.allFinite())
    throw Error(labels_dir_ + "/joints_3d.npy: row " + std::to_string(f) + " (" +
                sample.id.to_string() + ") has non-finite joints");

  const geometry::Rig& rig = rigs_[sequence_rig_.at({subject_idx_[f], action_idx_[f]})];
  for (const int c : camera_columns_) {
    const std::string& camera_name = camera_names_[c];
    RawView view;
    view.camera = rig.cameras[rig.index_of(camera_name)];
    if (options_.undistorted_images) view.camera = view.camera.undistorted();
    const int32_t* b = &bboxes_[(f * camera_names_.size() + c) * 4];
    view.box = {double(b[0]), double(b[1]), double(b[2]), double(b[3])};
    view.valid = !view.box.empty();
    if (!joints_visible_.empty()) {
      const uint8_t* visible = &joints_visible_[(f * camera_names_.size() + c) * joints];
      view.joints_visible.assign(visible, visible + joints);
    }
    view.image_path = plain_image_path(options_.root, subject, action, camera_name, frame_idx_[f],
                                       options_.undistorted_images, image_naming_);
    sample.id.cameras.push_back(camera_name);
    sample.views.push_back(std::move(view));
  }
  return sample;
}

}  // namespace mvpose::data
