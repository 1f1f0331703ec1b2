#pragma once

// `mvpose predict` over a recording: one video or image folder per camera of a rig, the model
// loaded once, the person found and followed without any detector.
//
// Each frame's crops come from one of three places:
//   - given boxes (a CSV of frame,camera,top,left,bottom,right in original pixels);
//   - tracking: the previous frame's 3D joints reprojected into every view, boxed as the training
//     data's boxes are (the joints' extent plus a margin), so the person is at the model's scale;
//   - detection, when there is no track or it is lost: crops of where each view's image differs
//     from its background (foreground.h), or else a pass on the whole images that finds the
//     root joint (the pelvis) and a pass on crops of a body-sized cube around it; then passes
//     cropped around the pose found, as tracking crops, refine it until it holds.
// A track is lost when the mean reprojection error of the 3D joints, as a fraction of the crop,
// or the mean confidence says the crops no longer hold the person; the frame is then detected
// again from the whole images.
//
// Outputs, written when the whole sequence is done (each file atomically, nothing on failure):
// joints_3d.csv, detections_2d.csv, boxes.csv (the --boxes format: edit and rerun), sequence.json,
// and on request an overlay video per camera and the motion as BVH and TRC.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/enum_names.h"
#include "data/joints.h"
#include "data/pipeline.h"
#include "data/sample.h"
#include "deploy/frame_sources.h"
#include "deploy/predict.h"
#include "geometry/camera.h"

namespace mvpose::deploy {

struct TrackingOptions {
  /// Margin around the reprojected joints, a fraction of their larger extent on each side (as the
  /// synthetic data's boxes: data.bbox_margin).
  double box_margin = 0.15;
  /// The track is lost when the mean reprojection error exceeds this fraction of the crop side
  /// (0.04: 10 pixels of a 256-pixel crop).
  double lost_reprojection = 0.04;
  /// ... or when the mean confidence of the detections falls below this (0: never).
  double min_confidence = 0.0;
  /// Side of the cube around the root joint that a detection crops to, in millimetres.
  double body_size_mm = 2000.0;
  /// A person's skeleton length (the sum of the bones' lengths) in millimetres: the crops of a
  /// detection's refinement and of a track hold a skeleton scaled, about its root, to between
  /// 0.85 and 1.2 times it. 0: no prior; -1 (the default): the typical adult's of the model's
  /// joints (data::typical_skeleton_length_mm), none where that is unknown. A model that fills
  /// every crop with a person draws a whole, consistent person in a crop of half a body, and
  /// crops around that pose stay half-sized: the prior breaks that loop.
  double skeleton_length_mm = -1.0;
  /// Passes a detection may add, each cropping around the pose of the one before at the
  /// training data's scale (as tracking does), until the pose holds (is not lost).
  int refine_passes = 3;
  /// Frames spread over the recording whose median is each camera's background, against which
  /// a detection finds the person (0: no background, detections start from the whole images).
  int background_frames = 25;
  /// The check the model's own consistency cannot make: a pose is lost when, in more than half
  /// of the views (at least two) where the image differs from its background, its crop holds
  /// less than this share of the foreground's box (0: no check). A model trained on crops
  /// centred on a person draws a consistent person in any crop, on the person or not.
  double foreground_overlap = 0.5;
  /// Throws mvpose::Error naming the option that is out of range.
  void check() const;
};

enum class FrameStatus { kBoxes, kTracked, kDetected, kLost, kSkipped };
constexpr core::EnumName<FrameStatus> kFrameStatusNames[] = {{FrameStatus::kBoxes, "boxes"},
                                                             {FrameStatus::kTracked, "tracked"},
                                                             {FrameStatus::kDetected, "detected"},
                                                             {FrameStatus::kLost, "lost"},
                                                             {FrameStatus::kSkipped, "skipped"}};
constexpr const auto& enum_names(FrameStatus) { return kFrameStatusNames; }

/// One frame of a sequence.
struct FrameResult {
  /// Index of the frame in the recording.
  int64_t frame = 0;
  FrameStatus status = FrameStatus::kSkipped;
  /// Why the frame was skipped or the track lost.
  std::string note;
  /// Model passes spent on the frame (tracking 1; detection 2 to 2 + refine_passes more).
  int passes = 0;
  /// The final pass (tensors undefined when skipped), without its crops' images
  /// (`prediction.sample.images` undefined; their cameras are kept).
  Prediction prediction;
  /// The boxes of the final pass per view (empty box: the person is not in that view).
  std::vector<data::Box> boxes;
  /// Per view, the mean reprojection error in original pixels (reprojection_errors).
  std::vector<double> reprojection_px;
  /// Their mean over the views that have one.
  double mean_reprojection_px = 0.0;
};

/// Finds and follows one person through the frames of a rig, with a predictor of crops.
class SequenceTracker {
 public:
  /// `skeleton`: the model's joints, their bones and root (the pelvis; a root of -1 means the
  /// centroid of the joints, and no bones no skeleton length); `millimetres_per_unit`: of the
  /// rig's world unit.
  SequenceTracker(CropPredictor predictor, data::PipelineOptions pipeline, TrackingOptions options,
                  data::JointSet skeleton, double millimetres_per_unit);

  /// Per view where the person may be (empty boxes: unknown), e.g. foreground boxes; asked for
  /// once per tracked or detected frame.
  using Hints = std::function<std::vector<data::Box>()>;
  /// Predicts the frame whose images and cameras `raw` holds (its boxes are ignored), tracking
  /// from the previous frame or detecting; a detection crops the hints first, and a pose whose
  /// crops leave the hints is lost (TrackingOptions::foreground_overlap).
  FrameResult track(const data::RawSample& raw, const Hints& hints = {});
  /// Predicts the frame with the boxes `raw` holds; the track follows it.
  FrameResult with_boxes(const data::RawSample& raw);
  /// Forgets the track: the next frame is detected.
  void reset() {
    last_pose_.reset();
    reference_length_ = 0.0;
  }

 private:
  FrameResult pass(const data::RawSample& raw, FrameStatus status, int passes) const;
  // The reason the pass lost the person, or empty when it did not; `foreground`: the frame's
  // hints (empty: none).
  std::string lost_reason(const FrameResult& result,
                          const std::vector<data::Box>& foreground) const;
  FrameResult detect(const data::RawSample& raw, int passes_before,
                     const std::vector<data::Box>& foreground);
  // `found`, or the passes cropped around its pose that make it hold, then remembered; lost when
  // none does within options.refine_passes.
  FrameResult refined(const data::RawSample& raw, FrameResult found,
                      const std::vector<data::Box>& foreground);
  // Follows `result` from the next frame on; `start`: it starts the track (detected, or cropped
  // with given boxes), so its skeleton length becomes the track's.
  void remember(const FrameResult& result, bool start);
  // The sum of the skeleton's bone lengths in `pose` [3, J] (0 without bones).
  double skeleton_length(const Eigen::Matrix3Xd& pose) const;
  // `length` moved into the range the skeleton prior allows (unchanged without a prior).
  double plausible_length(double length) const;
  // `pose` scaled about its root to the skeleton length `length` (unchanged when either length
  // is 0).
  Eigen::Matrix3Xd scaled_to(const Eigen::Matrix3Xd& pose, double length) const;
  // The previous frame's pose scaled about its root to the track's skeleton length.
  Eigen::Matrix3Xd tracked_pose() const;
  Eigen::Vector3d root_of(const Eigen::Matrix3Xd& pose) const;

  CropPredictor predictor_;
  data::Pipeline pipeline_;  // augmentation off
  TrackingOptions options_;
  data::JointSet skeleton_;
  double millimetres_per_unit_;
  double typical_length_;                      // the prior's skeleton length, world units (0: none)
  std::optional<Eigen::Matrix3Xd> last_pose_;  // [3, J] world units, finite
  // A person's bones keep their length, but a model that always fills its crop with a person
  // draws a skeleton as large as the crop: left to follow the predicted joints, tracked crops
  // shrink or grow frame after frame. The skeleton length at the start of the track fixes the
  // crops' scale.
  double reference_length_ = 0.0;
};

/// Boxes per (frame, camera index): the CSV `frame,camera,top,left,bottom,right` (header line,
/// original pixels), camera indices into `cameras`. Errors name the file and line: unknown camera,
/// a repeated (frame, camera), a box with bottom <= top or right <= left, a value that is not
/// finite, a box outside its camera's image.
struct FrameBoxes {
  std::map<std::pair<int64_t, size_t>, data::Box> boxes;
  const data::Box* find(int64_t frame, size_t camera) const;
};
FrameBoxes read_boxes_csv(const std::string& path, const std::vector<geometry::Camera>& cameras);

struct SequenceRequest {
  /// An export (or a checkpoint).
  std::string model;
  /// Rig calibration YAML.
  std::string rig;
  /// One video per camera, or one image folder per camera (exactly one of the two).
  std::vector<std::string> videos;
  std::vector<std::string> folders;
  /// The rig's cameras the inputs are of, in the same order; empty: all, in rig order.
  std::vector<std::string> cameras;
  FrameRange range;
  /// Frames per second of image folders (videos state theirs); 0: unknown (no times).
  double fps = 0.0;
  /// Boxes CSV (empty: detect and track).
  std::string boxes_csv;
  /// Folder the outputs go to.
  std::string out_dir;
  bool overlay = false;
  bool bvh = false;
  bool trc = false;
  TrackingOptions tracking;
  int64_t threads = 0;
  std::string device = "auto";
  bool progress = true;
};

/// Seconds spent in each stage of sequence prediction, in the order first seen.
struct StageTimes {
  std::vector<std::pair<std::string, double>> seconds;
  void add(const std::string& stage, double s);
  /// The seconds of `stage` (0 when it was never timed).
  double of(const std::string& stage) const;
  double total() const;
};

struct SequenceResult {
  std::vector<std::string> joints;
  std::vector<std::string> cameras;
  /// The rig's world unit (empty: unstated).
  std::string unit;
  /// Frames per second of the recording (0: unknown), and the step between predicted frames.
  double fps = 0.0;
  int64_t step = 1;
  std::vector<FrameResult> frames;
  /// Seconds per stage: load (rig, sources and model), decode, crop (crops in, detections back
  /// out), network, dlt, write (overlays and outputs).
  StageTimes stages;
  /// Seconds in all, and of them loading (the "load" stage).
  double seconds = 0.0;
  double load_seconds() const;
};

/// Frames per second once the model is loaded: decode to written outputs.
double frames_per_second(const SequenceResult& result);

/// Loads the model once, predicts every frame of the range, writes the outputs; returns them.
SequenceResult run_sequence(const SequenceRequest& request);

/// sequence.json's text: {"unit", "fps", "step", "joints", "cameras", "frames": [{"frame",
/// "time_s", "status", "note", "passes", "reprojection_px", "views_reprojection_px", "boxes",
/// then write_prediction_fields}], "timing": {"frames", "seconds", "frames_per_second",
/// "stages": {stage: seconds}}}; non-finite values are null.
std::string sequence_json(const SequenceResult& result);

}  // namespace mvpose::deploy
