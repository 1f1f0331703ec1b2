#include "data/plain_format.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>

#include "core/error.h"
#include "core/io.h"
#include "core/npy.h"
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
  core::write_file_atomic(dir + "/meta.yaml",
                          [&](std::ostream& out) { out << meta.c_str() << "\n"; });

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

std::string plain_image_path(const std::string& root, const std::string& subject,
                             const std::string& action, const std::string& camera, int frame,
                             bool undistorted) {
  char file[32];
  std::snprintf(file, sizeof(file), "img_%06d.jpg", frame + 1);
  return root + "/processed/" + subject + "/" + action + "/" +
         (undistorted ? "imageSequence-undistorted" : "imageSequence") + "/" + camera + "/" + file;
}

}  // namespace mvpose::data
