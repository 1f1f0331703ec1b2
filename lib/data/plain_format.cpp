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
      static_cast<int64_t>(labels.bboxes.size()) != frames * cameras * 4)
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

  for (const auto& subject : labels.subject_names) {
    const auto it = labels.rigs.find(subject);
    if (it == labels.rigs.end()) throw Error("write_plain_labels: no cameras for " + subject);
    geometry::write_rig_yaml(it->second, dir + "/cameras/" + subject + ".yaml");
  }
  core::write_npy(dir + "/subject_idx.npy", core::make_npy(labels.subject_idx, {frames}));
  core::write_npy(dir + "/action_idx.npy", core::make_npy(labels.action_idx, {frames}));
  core::write_npy(dir + "/frame_idx.npy", core::make_npy(labels.frame_idx, {frames}));
  core::write_npy(dir + "/joints_3d.npy", core::make_npy(labels.joints_3d, {frames, joints, 3}));
  core::write_npy(dir + "/bboxes.npy", core::make_npy(labels.bboxes, {frames, cameras, 4}));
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
