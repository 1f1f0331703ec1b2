#pragma once

// The paper's qualitative figures from a trained model.
//   Figure 4 (prediction_grid): per sample, each view's input crop, the ground truth and the
//     prediction drawn on it.
//   Figure 5 (novel_views): canonical fusion only. The fused code p_3D of one multi-view sample
//     is decoded for cameras it was never computed for: a view rolled about its optical axis
//     (0, 10, 20, 30 degrees) and moved out of plane around the subject (0 to 180 degrees about
//     the vertical through the subject), with the ground truth projected for comparison.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "data/joints.h"
#include "data/sample.h"
#include "deploy/model_file.h"

namespace mvpose::deploy {

struct FigureRequest {
  /// Checkpoint or export.
  std::string model;
  /// Config of the data.* / val.* sections (empty: the run's own); samples come from val.*.
  std::string config;
  std::vector<std::string> overrides;
  /// Samples drawn (prediction grid), chosen at random with `seed`; or the one sample `index`
  /// (novel views; -1: chosen at random).
  int64_t samples = 4;
  int64_t index = -1;
  uint64_t seed = 0;
  /// novel views: the view to roll and to move around the subject.
  int64_t view = 0;
  std::string out = "figure.png";
  int64_t threads = 0;
};

// Rows of [input | ground truth | prediction] per view, one row per sample.
// predictions: [V, J, 2] crop pixels per sample.
cv::Mat prediction_grid(const std::vector<data::Sample>& samples,
                        const std::vector<torch::Tensor>& predictions, const data::JointSet& joints,
                        const data::PipelineOptions& pipeline);

/// The cameras of Figure 5 for view `camera` of a sample: rolled by `roll_degrees`, then the
/// orbits: the camera turned by each of `orbit_degrees` about the axis through `pivot` along
/// `up` (world), keeping its intrinsics.
std::vector<geometry::Camera> rolled_cameras(const geometry::Camera& camera,
                                             const std::vector<double>& roll_degrees);
std::vector<geometry::Camera> orbiting_cameras(const geometry::Camera& camera,
                                               const Eigen::Vector3d& pivot,
                                               const Eigen::Vector3d& up,
                                               const std::vector<double>& orbit_degrees);

/// Figure 5 for one sample: row 1 the rolled views (the crop warped accordingly, decoded
/// skeleton in red, ground truth in green), row 2 the orbiting views (no image exists: a grey
/// canvas). Throws mvpose::Error unless the model is canonical fusion.
cv::Mat novel_views(LoadedModel& model, const data::Sample& sample, const data::JointSet& joints,
                    int64_t view);

/// `mvpose viz predictions` and `mvpose viz novel-views`: pick samples, draw, write `out`.
void write_prediction_grid(const FigureRequest& request);
void write_novel_views(const FigureRequest& request);

}  // namespace mvpose::deploy
