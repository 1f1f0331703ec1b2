#pragma once

// Writing mvpose's plain dataset format (data/README.md) from C++: labels/meta.yaml, the
// per-subject (and optional per-sequence) rig files and the .npy arrays. H36mDataset reads it;
// the synthetic generator, benchmarks and tests write it.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "geometry/camera.h"

namespace mvpose::data {

struct PlainLabels {
  /// Joint set of joints_3d.
  std::string joint_set = "h36m17";
  std::vector<std::string> subject_names, camera_names, action_names;
  /// Cameras per subject name, in camera_names order, t in mm.
  std::map<std::string, geometry::Rig> rigs;
  /// Optional cameras of single sequences, by (subject, action name "<action>-<trial>"); they
  /// override the subject's rig for that sequence. A subject needs no entry in `rigs` when every
  /// sequence of it has one here.
  std::map<std::pair<std::string, std::string>, geometry::Rig> sequence_rigs;
  std::vector<int32_t> subject_idx, action_idx, frame_idx;  ///< [F]
  std::vector<float> joints_3d;                             ///< [F, J, 3] world mm
  std::vector<int32_t> bboxes;  ///< [F, C, 4] top, left, bottom, right; all zero = missing view
  /// Optional [F, C, J]: 1 where the joint is seen in the view, 0 where it is hidden; empty: no
  /// labels/joints_visible.npy is written.
  std::vector<uint8_t> joints_visible;
};

/// Writes <root>/labels/ (every file atomically); throws mvpose::Error on inconsistent sizes and
/// for a frame whose sequence has neither a sequence rig nor a subject rig.
void write_plain_labels(const std::string& root, const PlainLabels& labels);

/// <root>/labels/cameras/<subject>.yaml: the cameras of every sequence of `subject` that has no
/// sequence rig file.
std::string subject_rig_path(const std::string& root, const std::string& subject);
/// <root>/labels/cameras/<subject>/<action>.yaml (action = "<action>-<trial>"): the cameras of
/// one sequence, overriding the subject's rig file.
std::string sequence_rig_path(const std::string& root, const std::string& subject,
                              const std::string& action);

/// <root>/processed/<subject>/<action>/imageSequence[-undistorted]/<camera>/img_%06d.jpg
/// (file number = frame + 1).
std::string plain_image_path(const std::string& root, const std::string& subject,
                             const std::string& action, const std::string& camera, int frame,
                             bool undistorted = false);

}  // namespace mvpose::data
