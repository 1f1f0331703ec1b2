#pragma once

// mvpose's plain dataset format (data/README.md): labels/meta.yaml, the per-subject (and
// optional per-sequence) rig files and the .npy arrays. write_plain_labels writes it (the
// synthetic generator, benchmarks and tests do), PlainDataset reads it.

#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "data/dataset.h"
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

/// How a sequence's image files are named: a printf pattern of one integer, the frame index plus
/// `first_index`. meta.yaml's optional `image_file` and `image_first_index` set it, for image
/// trees other tools extracted (the TotalCapture-Toolbox's 000000.jpg, 0-based).
struct ImageNaming {
  /// learnable-triangulation's: img_000001.jpg is frame 0.
  std::string pattern = "img_%06d.jpg";
  int first_index = 1;
};

/// Throws mvpose::Error (naming `key`) unless `pattern` holds exactly one integer conversion
/// (%d, %5d, %06d) and no other '%'.
void check_image_pattern(const std::string& pattern, const std::string& key);

/// <root>/processed/<subject>/<action>/imageSequence[-undistorted]/<camera>/<file>, the file
/// named by `naming` (img_%06d.jpg, file number = frame + 1, by default).
std::string plain_image_path(const std::string& root, const std::string& subject,
                             const std::string& action, const std::string& camera, int frame,
                             bool undistorted = false, const ImageNaming& naming = {});

/// Reads the plain format (data/README.md): Human3.6M as scripts/h36m/convert_labels.py makes it
/// from learnable-triangulation's labels (with that tool's processed/ image tree), and what
/// `mvpose synth` writes. A sequence's own rig file
/// (labels/cameras/<subject>/<action>-<trial>.yaml, as `mvpose synth` writes with rig.per_sequence)
/// overrides its subject's rig.
class PlainDataset : public Dataset {
 public:
  /// Reads <root>/labels; throws mvpose::Error naming the file for missing or inconsistent labels
  /// and for subjects, actions or cameras the labels lack.
  explicit PlainDataset(const DatasetOptions& options);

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
  ImageNaming image_naming_;
  std::set<std::string> damaged_trials_;  // "<subject>/<action>" left out by data.drop_damaged
  std::vector<geometry::Rig> rigs_;
  std::map<int, size_t> subject_rig_;                   // subject index -> rigs_ index
  std::map<std::pair<int, int>, size_t> sequence_rig_;  // (subject, action) -> rigs_ index
  std::vector<int> camera_columns_;  // selected cameras, as columns of bboxes.npy
  std::vector<int32_t> subject_idx_, action_idx_, frame_idx_;
  std::vector<float> joints_3d_;         // [F, J, 3]
  std::vector<int32_t> bboxes_;          // [F, C, 4]
  std::vector<uint8_t> joints_visible_;  // [F, C, J]; empty without labels/joints_visible.npy
  std::vector<size_t> rows_;             // selected rows
};

}  // namespace mvpose::data
