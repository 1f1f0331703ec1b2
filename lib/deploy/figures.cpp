#include "deploy/figures.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/device.h"
#include "core/error.h"
#include "core/math.h"
#include "core/random.h"
#include "data/dataset.h"
#include "data/pipeline.h"
#include "data/transforms.h"
#include "data/visualize.h"
#include "deploy/evaluation.h"
#include "geometry/camera_tensors.h"
#include "train/trainer.h"

namespace mvpose::deploy {
namespace {

const cv::Scalar kTruth(0, 220, 0);
const cv::Scalar kPrediction(40, 40, 255);
const cv::Scalar kText(255, 255, 255);

void label(cv::Mat& image, const std::string& text) {
  cv::putText(image, text, {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, cv::LINE_AA);
}

// Crops of small models (64 px) are drawn enlarged by a whole factor to at least this many
// pixels, so that skeletons and labels stay readable.
constexpr int kSmallestTile = 160;

int enlargement(const cv::Mat& crop) {
  return std::max(1, (kSmallestTile + crop.cols - 1) / crop.cols);
}

cv::Mat enlarged(const cv::Mat& image, int factor) {
  if (factor == 1) return image.clone();
  cv::Mat out;
  cv::resize(image, out, cv::Size(image.cols * factor, image.rows * factor), 0, 0,
             cv::INTER_LINEAR);
  return out;
}

// points: [J, 2] crop pixels, drawn on the crop enlarged by `factor` (pixel centres kept, as
// cv::resize samples: u' = (u + 0.5) factor - 0.5).
void draw(cv::Mat& tile, const torch::Tensor& points, const data::JointSet& joints,
          const cv::Scalar& colour, int factor) {
  data::draw_skeleton(tile, (points + 0.5) * factor - 0.5, &joints, colour, colour);
}

// world: [3, J] -> [J, 2] pixels of `camera` (no distortion: crop cameras have none).
torch::Tensor projected(const geometry::Camera& camera, const Eigen::Matrix3Xd& world) {
  return geometry::to_tensor(camera.project(world, false)).t().to(torch::kFloat).contiguous();
}

Eigen::Matrix3Xd joints_of(const torch::Tensor& joints_3d) {  // [J, 3]
  return geometry::to_eigen(joints_3d).transpose();
}

std::vector<size_t> random_indices(size_t size, size_t count, uint64_t seed) {
  std::vector<size_t> all(size);
  for (size_t i = 0; i < size; ++i) all[i] = i;
  core::shuffle(all, seed);
  all.resize(std::min(size, count));
  return all;
}

struct FigureInputs {
  LoadedModel model;
  std::unique_ptr<data::Dataset> dataset;
};

FigureInputs figure_inputs(const FigureRequest& request) {
  core::set_threads(request.threads);
  FigureInputs inputs{load_model(request.model), nullptr};
  const core::Config config = evaluation_config(inputs.model, request.config, request.overrides);
  inputs.dataset = data::make_dataset(train::validation_dataset_options(config));
  return inputs;
}

}  // namespace

cv::Mat prediction_grid(const std::vector<data::Sample>& samples,
                        const std::vector<torch::Tensor>& predictions, const data::JointSet& joints,
                        const data::PipelineOptions& pipeline) {
  std::vector<cv::Mat> rows;
  for (size_t s = 0; s < samples.size(); ++s) {
    const data::Sample& sample = samples[s];
    std::vector<cv::Mat> tiles;
    for (int64_t v = 0; v < sample.images.size(0); ++v) {
      const cv::Mat crop = data::to_bgr_image(sample.images[v], pipeline.mean, pipeline.std);
      const int factor = enlargement(crop);
      const cv::Mat input = enlarged(crop, factor);
      cv::Mat truth = input.clone(), prediction = input.clone(), plain = input.clone();
      draw(truth, sample.joints_2d[v], joints, kTruth, factor);
      draw(prediction, predictions[s][v], joints, kPrediction, factor);
      label(plain, sample.id.cameras.at(static_cast<size_t>(v)));
      label(truth, "truth");
      label(prediction, "prediction");
      tiles.insert(tiles.end(), {plain, truth, prediction});
    }
    cv::Mat row;
    cv::hconcat(tiles, row);
    rows.push_back(row);
  }
  cv::Mat grid;
  cv::vconcat(rows, grid);
  return grid;
}

std::vector<geometry::Camera> rolled_cameras(const geometry::Camera& camera,
                                             const std::vector<double>& roll_degrees) {
  std::vector<geometry::Camera> cameras;
  for (double degrees : roll_degrees)
    cameras.push_back(camera.rotated_about_optical_axis(degrees * core::kPi / 180.0));
  return cameras;
}

std::vector<geometry::Camera> orbiting_cameras(const geometry::Camera& camera,
                                               const Eigen::Vector3d& pivot,
                                               const Eigen::Vector3d& up,
                                               const std::vector<double>& orbit_degrees) {
  std::vector<geometry::Camera> cameras;
  for (double degrees : orbit_degrees) {
    // The camera moves rigidly with the rotation Q about the axis: its centre goes to
    // pivot + Q (c - pivot) and its orientation to R Qᵀ, so the subject stays where it was in
    // the image while the camera looks at it from the new side.
    const Eigen::Matrix3d q =
        Eigen::AngleAxisd(degrees * core::kPi / 180.0, up.normalized()).matrix();
    geometry::Camera moved = camera;
    const Eigen::Vector3d centre = pivot + q * (camera.centre() - pivot);
    moved.R = camera.R * q.transpose();
    moved.t = -moved.R * centre;
    cameras.push_back(moved);
  }
  return cameras;
}

cv::Mat novel_views(LoadedModel& model, const data::Sample& sample, const data::JointSet& joints,
                    int64_t view) {
  if (model.model->options().fusion.kind != models::FusionKind::kCanonical)
    throw Error(model.path +
                ": novel views need canonical fusion (model.fusion=canonical); "
                "only its p_3D is camera-independent");
  if (view < 0 || view >= sample.images.size(0))
    throw Error("--view " + std::to_string(view) + ": the sample has " +
                std::to_string(sample.images.size(0)) + " views");
  model.model->eval();
  torch::NoGradGuard no_grad;
  const data::Batch batch = data::collate({sample});
  const models::ModelOutput out = model.model->forward(batch.images, batch.proj, batch.valid);
  const geometry::Camera& camera = sample.cameras[static_cast<size_t>(view)];
  const Eigen::Matrix3Xd truth = joints_of(sample.joints_3d);
  // Up in the world: against the cameras' image y axes (they point down in the image).
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& c : sample.cameras) up -= c.R.row(1).transpose();
  const Eigen::Vector3d pivot = truth.rowwise().mean();

  auto decoded = [&](const std::vector<geometry::Camera>& cameras) {
    const torch::Tensor proj =
        geometry::projection_tensor(cameras).to(batch.proj.dtype()).unsqueeze(0);
    return model.model->decode(out.p3d, proj)[0];  // [V', J, 2]
  };
  const std::vector<double> rolls = {0, 10, 20, 30};
  const std::vector<double> orbits = {0, 30, 60, 90, 120, 150, 180};
  const auto rolled = rolled_cameras(camera, rolls);
  const auto orbiting = orbiting_cameras(camera, pivot, up, orbits);
  const torch::Tensor rolled_2d = decoded(rolled), orbit_2d = decoded(orbiting);

  const data::PipelineOptions& pipeline = model.pipeline;
  const cv::Mat crop = data::to_bgr_image(sample.images[view], pipeline.mean, pipeline.std);
  const int factor = enlargement(crop);
  const cv::Size tile_size(crop.cols * factor, crop.rows * factor);
  std::vector<cv::Mat> top, bottom;
  for (size_t k = 0; k < rolled.size(); ++k) {
    cv::Mat tile = enlarged(data::warp_image(crop, camera, rolled[k]), factor);
    draw(tile, projected(rolled[k], truth), joints, kTruth, factor);
    draw(tile, rolled_2d[static_cast<int64_t>(k)], joints, kPrediction, factor);
    label(tile, "roll " + std::to_string(static_cast<int>(rolls[k])) + " deg");
    top.push_back(tile);
  }
  while (top.size() < orbiting.size()) top.push_back(cv::Mat::zeros(tile_size, crop.type()));
  for (size_t k = 0; k < orbiting.size(); ++k) {
    cv::Mat tile(tile_size, crop.type(), cv::Scalar(70, 70, 70));
    draw(tile, projected(orbiting[k], truth), joints, kTruth, factor);
    draw(tile, orbit_2d[static_cast<int64_t>(k)], joints, kPrediction, factor);
    label(tile, "orbit " + std::to_string(static_cast<int>(orbits[k])) + " deg");
    bottom.push_back(tile);
  }
  cv::Mat top_row, bottom_row, figure;
  cv::hconcat(top, top_row);
  cv::hconcat(bottom, bottom_row);
  cv::vconcat(top_row, bottom_row, figure);
  return figure;
}

void write_prediction_grid(const FigureRequest& request) {
  FigureInputs inputs = figure_inputs(request);
  if (request.samples < 1) throw Error("--samples must be >= 1");
  const data::Pipeline pipeline(inputs.model.pipeline);
  std::vector<data::Sample> samples;
  std::vector<torch::Tensor> predictions;
  torch::NoGradGuard no_grad;
  for (size_t index :
       random_indices(inputs.dataset->size(), static_cast<size_t>(request.samples), request.seed)) {
    samples.push_back(pipeline.process(inputs.dataset->get(index), 0));
    const data::Batch batch = data::collate({samples.back()});
    predictions.push_back(
        inputs.model.model->forward(batch.images, batch.proj, batch.valid).joints_2d[0]);
  }
  data::write_png(
      prediction_grid(samples, predictions, inputs.dataset->joints(), inputs.model.pipeline),
      request.out);
  spdlog::info("wrote {} ({} samples)", request.out, samples.size());
}

void write_novel_views(const FigureRequest& request) {
  FigureInputs inputs = figure_inputs(request);
  const size_t size = inputs.dataset->size();
  if (request.index >= static_cast<int64_t>(size))
    throw Error("--index " + std::to_string(request.index) + ": the split has " +
                std::to_string(size) + " samples");
  const size_t index = request.index >= 0 ? static_cast<size_t>(request.index)
                                          : random_indices(size, 1, request.seed)[0];
  const data::Sample sample =
      data::Pipeline(inputs.model.pipeline).process(inputs.dataset->get(index), 0);
  data::write_png(novel_views(inputs.model, sample, inputs.dataset->joints(), request.view),
                  request.out);
  spdlog::info("wrote {} (sample {}: {})", request.out, index, sample.id.to_string());
}

}  // namespace mvpose::deploy
