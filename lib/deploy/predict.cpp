#include "deploy/predict.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

#include "core/device.h"
#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "data/joints.h"
#include "data/pipeline.h"
#include "data/rig_import.h"
#include "data/transforms.h"
#include "data/visualize.h"
#include "eval/evaluator.h"
#include "geometry/camera_tensors.h"

namespace mvpose::deploy {
namespace {

// crop: [J, 2] pixels of `crop_camera`'s image -> [J, 2] pixels of `original` (same centre),
// with its lens distortion.
torch::Tensor crop_to_image(const torch::Tensor& crop, const geometry::Camera& crop_camera,
                            const geometry::Camera& original) {
  const Eigen::Matrix2Xd pixels = geometry::to_eigen(crop).transpose();
  // A point one metre along each ray, seen from the original camera (the centres coincide).
  const Eigen::Matrix3Xd rays = crop_camera.rays_world(pixels);
  Eigen::Matrix3Xd points(3, pixels.cols());
  for (Eigen::Index j = 0; j < pixels.cols(); ++j)
    points.col(j) = crop_camera.centre() + 1000.0 * rays.col(j).normalized();
  return geometry::to_tensor(original.project(points)).t().to(torch::kFloat);
}

}  // namespace

data::Box parse_box(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error("--bbox '" + text + "': expected top,left,bottom,right in pixels");
    }
  }
  if (values.size() != 4) throw Error("--bbox '" + text + "': expected top,left,bottom,right");
  for (const double value : values)
    if (!std::isfinite(value)) throw Error("--bbox '" + text + "': values must be finite");
  data::Box box{values[0], values[1], values[2], values[3]};
  if (box.empty()) throw Error("--bbox '" + text + "': bottom must exceed top, right left");
  return box;
}

bool overlaps_image(const data::Box& box, const geometry::Camera& camera) {
  return box.bottom > 0 && box.right > 0 && box.top < camera.height && box.left < camera.width;
}

data::RawSample raw_sample_of(const PredictRequest& request, const geometry::Rig& rig,
                              int64_t joints) {
  std::vector<size_t> indices;
  if (request.cameras.empty()) {
    for (size_t i = 0; i < rig.cameras.size(); ++i) indices.push_back(i);
  } else {
    require_distinct(request.cameras, "--cameras");
    for (const auto& name : request.cameras) indices.push_back(rig.index_of(name));
  }
  if (request.images.size() != indices.size())
    throw Error(std::to_string(request.images.size()) + " image(s) for " +
                std::to_string(indices.size()) + " camera(s) of " + request.rig +
                " (give one image per camera, in order, or choose cameras with --cameras)");
  if (!request.boxes.empty() && request.boxes.size() != indices.size())
    throw Error(std::to_string(request.boxes.size()) + " --bbox for " +
                std::to_string(indices.size()) + " images (one per image, or none)");
  data::RawSample raw;
  raw.id.dataset = "predict";
  raw.joints_3d = Eigen::Matrix3Xd::Zero(3, joints);
  for (size_t v = 0; v < indices.size(); ++v) {
    data::RawView view;
    view.camera = rig.cameras[indices[v]];
    view.image_path = request.images[v];
    view.image = data::read_image(view.image_path);
    if (view.image.cols != view.camera.width || view.image.rows != view.camera.height)
      throw Error(view.image_path + ": " + std::to_string(view.image.cols) + "x" +
                  std::to_string(view.image.rows) + " pixels, but camera " + view.camera.name +
                  " of " + request.rig + " is " + std::to_string(view.camera.width) + "x" +
                  std::to_string(view.camera.height));
    view.box = request.boxes.empty()
                   ? data::Box{0.0, 0.0, static_cast<double>(view.camera.height - 1),
                               static_cast<double>(view.camera.width - 1)}
                   : request.boxes[v];
    const data::Box& box = view.box;
    if (!overlaps_image(box, view.camera))
      throw Error(fmt::format("--bbox {} ({},{},{},{}) lies outside {} ({}x{} pixels)", v + 1,
                              box.top, box.left, box.bottom, box.right, view.image_path,
                              view.camera.width, view.camera.height));
    raw.id.cameras.push_back(view.camera.name);
    raw.views.push_back(std::move(view));
  }
  return raw;
}

double millimetres_per_rig_unit(const geometry::Rig& rig, const std::string& path) {
  if (rig.unit.empty()) {
    spdlog::warn("{} states no unit: taking its world unit to be millimetres", path);
    return 1.0;
  }
  return geometry::millimetres_per(
      core::parse_enum<geometry::LengthUnit>(rig.unit, path + ": unit"));
}

CropPredictor model_predictor(LoadedModel& model, torch::Device device, double millimetres_per_unit,
                              models::PartMarker mark) {
  if (!(millimetres_per_unit > 0.0 && std::isfinite(millimetres_per_unit)))
    throw Error("model_predictor: millimetres per unit must be positive, got " +
                std::to_string(millimetres_per_unit));
  model.model->to(device);
  model.model->fold_batchnorm();  // eval mode, BatchNorm folded: the same outputs, faster
  if (device.is_cpu()) model.model->use_channels_last();
  return [network = model.model, device, mark,
          millimetres_per_unit](const data::Sample& sample) mutable {
    const data::Batch batch = eval::batch_to(data::collate({sample}), device);
    torch::NoGradGuard no_grad;
    // P [x; 1] with x in the rig's unit is P' [x_mm; 1] up to scale, P' = [M | p4 · mm per unit].
    torch::Tensor proj = batch.proj;
    if (millimetres_per_unit != 1.0) {
      proj = proj.clone();
      proj.narrow(-1, 3, 1).mul_(millimetres_per_unit);
    }
    const models::ModelOutput out = network->forward(batch.images, proj, batch.valid, mark);
    return CropPrediction{out.joints_2d[0].cpu(), out.confidence[0].cpu(),
                          out.joints_3d[0].cpu() / millimetres_per_unit};
  };
}

Prediction predict(const CropPredictor& predictor, const data::Pipeline& pipeline,
                   const data::RawSample& raw) {
  Prediction prediction;
  prediction.sample = pipeline.process(raw, 0);
  const CropPrediction out = predictor(prediction.sample);
  prediction.cameras = raw.id.cameras;
  prediction.joints_3d = out.joints_3d;
  prediction.joints_2d_crop = out.joints_2d;
  prediction.confidence = out.confidence;
  const auto views = prediction.joints_2d_crop.size(0);
  prediction.joints_2d_image = torch::empty_like(prediction.joints_2d_crop);
  for (int64_t v = 0; v < views; ++v)
    prediction.joints_2d_image[v] = crop_to_image(
        prediction.joints_2d_crop[v], prediction.sample.cameras[v], raw.views[v].camera);
  return prediction;
}

Prediction predict(LoadedModel& model, const data::RawSample& raw, torch::Device device,
                   double millimetres_per_unit) {
  data::PipelineOptions pipeline = model.pipeline;
  pipeline.augment = false;
  Prediction prediction =
      predict(model_predictor(model, device, millimetres_per_unit), data::Pipeline(pipeline), raw);
  prediction.joints = model.joints;
  if (!torch::isfinite(prediction.joints_3d).all().item<bool>())
    spdlog::warn(
        "the triangulation failed for some joints (fewer than two usable views): "
        "they are null in the output");
  return prediction;
}

std::vector<double> reprojection_errors(const Prediction& prediction, const data::RawSample& raw) {
  const Eigen::Matrix3Xd world = geometry::to_eigen(prediction.joints_3d).transpose();
  const auto joints = world.cols();
  const auto detections = prediction.joints_2d_image.to(torch::kDouble).contiguous();
  const auto d = detections.accessor<double, 3>();
  std::vector<double> errors;
  for (size_t v = 0; v < raw.views.size(); ++v) {
    const Eigen::Matrix2Xd reprojected = raw.views[v].camera.project(world, true);
    double sum = 0.0;
    int64_t used = 0;
    for (int64_t j = 0; j < joints; ++j) {
      const Eigen::Vector2d detection(d[v][j][0], d[v][j][1]);
      const double error = (reprojected.col(j) - detection).norm();
      if (!std::isfinite(error)) continue;
      sum += error;
      ++used;
    }
    errors.push_back(used > 0 ? sum / used : std::numeric_limits<double>::quiet_NaN());
  }
  return errors;
}

void write_prediction_fields(core::JsonWriter& json, const Prediction& prediction) {
  const auto p3 = prediction.joints_3d.to(torch::kDouble);
  json.key("joints_3d").begin_object();
  for (size_t j = 0; j < prediction.joints.size(); ++j) {
    json.key(prediction.joints[j]).begin_array();
    for (int64_t axis = 0; axis < 3; ++axis) json.value(p3[j][axis].item<double>());
    json.end_array();
  }
  json.end_object();
  const auto p2 = prediction.joints_2d_image.to(torch::kDouble);
  const auto confidence = prediction.confidence.to(torch::kDouble);
  json.key("views").begin_array();
  for (size_t v = 0; v < prediction.cameras.size(); ++v) {
    json.begin_object().key("camera").value(prediction.cameras[v]).key("joints_2d").begin_object();
    for (size_t j = 0; j < prediction.joints.size(); ++j)
      json.key(prediction.joints[j])
          .begin_array()
          .value(p2[v][j][0].item<double>())
          .value(p2[v][j][1].item<double>())
          .end_array();
    json.end_object().key("confidence").begin_object();
    for (size_t j = 0; j < prediction.joints.size(); ++j)
      json.key(prediction.joints[j]).value(confidence[v][j].item<double>());
    json.end_object().end_object();
  }
  json.end_array();
}

void write_unit(core::JsonWriter& json, const std::string& unit) {
  json.key("unit");
  if (unit.empty())
    json.null();
  else
    json.value(unit);
}

std::string prediction_json(const Prediction& prediction) {
  core::JsonWriter json;
  json.begin_object();
  write_unit(json, prediction.unit);
  json.key("joints").begin_array();
  for (const auto& joint : prediction.joints) json.value(joint);
  json.end_array();
  write_prediction_fields(json, prediction);
  json.end_object();
  return json.str() + "\n";
}

const data::JointSet* joint_set_named(const std::vector<std::string>& joints) {
  for (const auto* set : {&data::h36m17(), &data::totalcapture16()})
    if (set->joints == joints) return set;
  return nullptr;
}

Prediction run_predict(const PredictRequest& request) {
  core::set_threads(request.threads);
  const torch::Device device = core::resolve_device(request.device);
  LoadedModel model = load_model(request.model);
  const geometry::Rig rig = geometry::read_rig_yaml(request.rig);
  const double millimetres_per_unit = millimetres_per_rig_unit(rig, request.rig);
  const data::RawSample raw = raw_sample_of(request, rig, model.model->options().joints);
  Prediction prediction = predict(model, raw, device, millimetres_per_unit);
  prediction.unit = rig.unit;
  const std::string json = prediction_json(prediction);
  // The picture first: a PNG that cannot be written stops the command before the JSON is out.
  if (!request.png_out.empty()) {
    data::Sample drawn = prediction.sample;
    drawn.joints_2d = prediction.joints_2d_crop;
    data::write_sample_png(drawn, joint_set_named(prediction.joints), model.pipeline,
                           request.png_out);
  }
  if (!request.json_out.empty())
    core::write_string_atomic(request.json_out, json);
  else
    std::cout << json;
  return prediction;
}

}  // namespace mvpose::deploy
