#pragma once

// `mvpose predict`: 3D joints of a person seen by a calibrated rig, from one image per camera and
// an exported model. Each image is cropped (around a given box, or whole), undistorted and
// re-pointed exactly as in training (data::Pipeline), the model predicts 2D joints per crop and
// triangulates them with DLT-SII; the 2D joints are also mapped back to the original images.

#include <torch/torch.h>

#include <string>
#include <vector>

#include "data/sample.h"
#include "deploy/model_file.h"
#include "geometry/camera.h"

namespace mvpose::deploy {

struct PredictRequest {
  /// An export (or a checkpoint).
  std::string model;
  /// Rig calibration YAML (README, "Rig calibration files").
  std::string rig;
  /// One image per camera, in the order of `cameras` (or of the rig when `cameras` is empty).
  std::vector<std::string> images;
  /// Names of the rig's cameras that took `images`; empty: every camera of the rig, in order.
  std::vector<std::string> cameras;
  /// The person's box per image, (top, left, bottom, right) original pixels; empty: whole images.
  std::vector<data::Box> boxes;
  /// JSON of the prediction to write (empty: printed only).
  std::string json_out;
  /// PNG of the crops with the predicted 2D joints (empty: none).
  std::string png_out;
  int64_t threads = 0;
  std::string device = "auto";
};

struct Prediction {
  std::vector<std::string> joints;
  std::vector<std::string> cameras;
  /// [J, 3] in the rig's world units.
  torch::Tensor joints_3d;
  /// The rig file's `unit` (empty when it states none).
  std::string unit;
  /// [V, J, 2] pixels of the crops, and of the original (distorted) images.
  torch::Tensor joints_2d_crop;
  torch::Tensor joints_2d_image;
  /// The crops the model saw, with their cameras.
  data::Sample sample;
};

/// A RawSample of the request's images and the cameras of `rig` (request.rig read) they name
/// (labels unknown: zero joints).
data::RawSample raw_sample_of(const PredictRequest& request, const geometry::Rig& rig,
                              int64_t joints);

/// Runs `model` on one raw sample (its labels are ignored).
Prediction predict(LoadedModel& model, const data::RawSample& raw, torch::Device device);

/// {"unit": the rig's unit or null, "joints": [...names], "joints_3d": {name: [x, y, z]},
///  "views": [{"camera", "joints_2d": {name: [u, v]} original pixels}]}; non-finite values are
///  null, names escaped.
std::string prediction_json(const Prediction& prediction);

/// Loads the model, predicts, writes the JSON / PNG asked for; returns the prediction.
Prediction run_predict(const PredictRequest& request);

/// Parses "top,left,bottom,right"; throws mvpose::Error quoting `text`.
data::Box parse_box(const std::string& text);

}  // namespace mvpose::deploy
