#pragma once

// `mvpose predict`: 3D joints of a person seen by a calibrated rig, from one image per camera and
// an exported model. Each image is cropped (around a given box, or whole), undistorted and
// re-pointed exactly as in training (data::Pipeline), the model predicts 2D joints per crop and
// triangulates them with DLT-SII; the 2D joints are also mapped back to the original images.

#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include "core/json.h"
#include "data/joints.h"
#include "data/pipeline.h"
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
  /// [V, J] the largest heatmap cell's probability of each detection.
  torch::Tensor confidence;
  /// The crops the model saw, with their cameras.
  data::Sample sample;
};

/// What a predictor makes of one sample's crops.
struct CropPrediction {
  torch::Tensor joints_2d;   ///< [V, J, 2] crop pixels
  torch::Tensor confidence;  ///< [V, J]
  torch::Tensor joints_3d;   ///< [J, 3] world units; NaN where fewer than two views are usable
};

/// A model, or anything standing in for one, seen from the crops of one sample.
using CropPredictor = std::function<CropPrediction(const data::Sample&)>;

/// Millimetres per world unit of `rig` (read from `path`): its `unit`, or 1 with a warning where
/// it states none. Throws mvpose::Error naming the file for a unit that is not mm, cm or m.
double millimetres_per_rig_unit(const geometry::Rig& rig, const std::string& path);

/// The predictor of `model` on `device`: moves the model there, folds its BatchNorm (the same
/// outputs, faster) and, on the CPU, lays the encoder out channels-last, once. The network sees
/// the world in millimetres, as in training: cameras whose world unit is `millimetres_per_unit`
/// mm go in scaled to millimetres (the last column of P times it) and the 3D joints come back in
/// their unit. (The FTL's pseudo-inverse transform and the unconditioned DLT depend on the unit.)
/// `mark` is called at the end of each part of the forward pass (models::PartMarker), for timings.
CropPredictor model_predictor(LoadedModel& model, torch::Device device, double millimetres_per_unit,
                              models::PartMarker mark = {});

/// Whether `box` (finite) holds any pixel of `camera`'s image.
bool overlaps_image(const data::Box& box, const geometry::Camera& camera);

/// A RawSample of the request's images and the cameras of `rig` (request.rig read) they name
/// (labels unknown: zero joints).
data::RawSample raw_sample_of(const PredictRequest& request, const geometry::Rig& rig,
                              int64_t joints);

/// Crops `raw` with `pipeline` (whose augmentation should be off), runs `predictor` on the crops
/// and maps the 2D joints back to the original images. Its labels are ignored.
Prediction predict(const CropPredictor& predictor, const data::Pipeline& pipeline,
                   const data::RawSample& raw);
/// Runs `model` on one raw sample (its labels are ignored) whose world unit is
/// `millimetres_per_unit` mm (model_predictor).
Prediction predict(LoadedModel& model, const data::RawSample& raw, torch::Device device,
                   double millimetres_per_unit);

/// [V] per view, the mean distance in original pixels between the detections and the 3D joints
/// reprojected by the view's camera (with its distortion), over the joints where both are
/// finite; NaN for a view with none.
std::vector<double> reprojection_errors(const Prediction& prediction, const data::RawSample& raw);

/// Writes "unit": the rig's unit, or null when `unit` is empty (the rig states none).
void write_unit(core::JsonWriter& json, const std::string& unit);

/// Writes "joints_3d": {name: [x, y, z]} and "views": [{"camera", "joints_2d": {name: [u, v]}
/// original pixels, "confidence": {name: c}}] into the open object of `json`.
void write_prediction_fields(core::JsonWriter& json, const Prediction& prediction);

/// {"unit": the rig's unit or null, "joints": [...names], then write_prediction_fields};
/// non-finite values are null, names escaped.
std::string prediction_json(const Prediction& prediction);

/// The known joint set (data/joints.h) whose names are `joints` in that order; null if none.
const data::JointSet* joint_set_named(const std::vector<std::string>& joints);

/// Loads the model, predicts, writes the JSON / PNG asked for; returns the prediction.
Prediction run_predict(const PredictRequest& request);

/// Parses "top,left,bottom,right"; throws mvpose::Error quoting `text`.
data::Box parse_box(const std::string& text);

}  // namespace mvpose::deploy
