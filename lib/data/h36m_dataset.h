#pragma once

// Human3.6M in mvpose's plain label format (data/README.md; scripts/h36m/convert_labels.py makes
// it from learnable-triangulation's labels) with the processed/ image tree of that tool. The
// format's optional per-sequence rig files (labels/cameras/<subject>/<action>-<trial>.yaml, as
// `mvpose synth` writes with rig.per_sequence) override the subject's rig for that sequence.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "data/dataset.h"
#include "geometry/camera.h"

namespace mvpose::data {

class H36mDataset : public Dataset {
 public:
  /// Reads <root>/labels; throws mvpose::Error naming the file for missing or inconsistent labels
  /// and for subjects, actions or cameras the labels lack.
  explicit H36mDataset(const DatasetOptions& options);

  size_t size() const override { return rows_.size(); }
  RawSample get(size_t index) const override;
  const JointSet& joints() const override { return *joint_set_; }
  int views() const override { return static_cast<int>(camera_columns_.size()); }

  /// The label row (index into the .npy arrays) of sample `index`.
  size_t row(size_t index) const { return rows_.at(index); }

 private:
  // Reads the rig of sequence (subject, action): its own rig file when present, else its
  // subject's; returns its index in rigs_.
  size_t load_rig(int subject, int action, const std::vector<std::string>& selected_cameras);
  /// Throws naming bboxes.npy, the row and the camera when a selected view of frame row `f` has a
  /// box that is inverted or lies outside its image (all zeros marks a missing view).
  void check_boxes(size_t f) const;

  DatasetOptions options_;
  std::string labels_dir_;
  const JointSet* joint_set_ = nullptr;
  std::vector<std::string> subject_names_, camera_names_, action_names_;
  std::vector<geometry::Rig> rigs_;
  std::map<int, size_t> subject_rig_;                   // subject index -> rigs_ index
  std::map<std::pair<int, int>, size_t> sequence_rig_;  // (subject, action) -> rigs_ index
  std::vector<int> camera_columns_;  // selected cameras, as columns of bboxes.npy
  std::vector<int32_t> subject_idx_, action_idx_, frame_idx_;
  std::vector<float> joints_3d_;  // [F, J, 3]
  std::vector<int32_t> bboxes_;   // [F, C, 4]
  std::vector<uint8_t> joints_visible_;  // [F, C, J]; empty without labels/joints_visible.npy
  std::vector<size_t> rows_;      // selected rows
};

}  // namespace mvpose::data
