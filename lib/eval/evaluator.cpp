#include "eval/evaluator.h"

#include <fmt/format.h>

#include "core/logging.h"

namespace mvpose::eval {

BatchErrors batch_errors(const torch::Tensor& joints_3d, const torch::Tensor& joints_2d,
                         const data::Batch& batch, int64_t root) {
  const auto device = batch.joints_3d.device();
  const torch::Tensor predicted_3d = joints_3d.detach().to(device, torch::kFloat);
  const torch::Tensor predicted_2d = joints_2d.detach().to(device, torch::kFloat);
  BatchErrors errors;
  errors.mpjpe = mpjpe_3d_per_sample(predicted_3d, batch.joints_3d);
  errors.mpjpe_root_relative =
      mpjpe_3d_root_relative_per_sample(predicted_3d, batch.joints_3d, root);
  errors.mpjpe_2d = mpjpe_2d_per_view(predicted_2d, batch.joints_2d, batch.valid);
  errors.mpjpe_procrustes = mpjpe_procrustes_per_sample(predicted_3d, batch.joints_3d);
  errors.mpjpe_scaled = mpjpe_scaled_per_sample(predicted_3d, batch.joints_3d, root);
  errors.pck3d = pck3d_per_sample(predicted_3d, batch.joints_3d, root);
  errors.auc3d = auc3d_per_sample(predicted_3d, batch.joints_3d, root);
  errors.joint_errors_2d = (predicted_2d - batch.joints_2d).norm(2, -1);
  errors.joint_errors_3d = (predicted_3d - batch.joints_3d).norm(2, -1);
  const torch::Tensor& visibility = batch.joints_visible;
  if (visibility.defined() && visibility.ne(data::kJointVisibilityUnknown).any().item<bool>()) {
    errors.mpjpe_2d_visible = mpjpe_2d_per_view(predicted_2d, batch.joints_2d, batch.valid,
                                                visibility.eq(data::kJointVisible));
    errors.mpjpe_2d_hidden = mpjpe_2d_per_view(predicted_2d, batch.joints_2d, batch.valid,
                                               visibility.eq(data::kJointHidden));
  }
  return errors;
}

data::Batch batch_to(const data::Batch& batch, torch::Device device) {
  if (batch.images.device() == device) return batch;
  const bool non_blocking = device.is_cuda();
  data::Batch moved;
  moved.images = batch.images.to(device, non_blocking);
  moved.K = batch.K.to(device, non_blocking);
  moved.R = batch.R.to(device, non_blocking);
  moved.t = batch.t.to(device, non_blocking);
  moved.proj = batch.proj.to(device, non_blocking);
  moved.joints_2d = batch.joints_2d.to(device, non_blocking);
  moved.joints_3d = batch.joints_3d.to(device, non_blocking);
  moved.valid = batch.valid.to(device, non_blocking);
  moved.joints_visible = batch.joints_visible.to(device, non_blocking);
  moved.ids = batch.ids;
  return moved;
}

namespace {

// One batch's labels (its images dropped once run) and the model's predictions for it.
struct EvaluatedBatch {
  data::Batch labels;
  torch::Tensor joints_3d, joints_2d, confidence;
};

// Every process's predictions in every process: each holds zeros where another rank's batches
// are, so the sum over the group is the whole set.
void share_predictions(std::vector<EvaluatedBatch>* batches, const core::ReplicaGroup& group) {
  std::vector<torch::Tensor> parts;
  for (auto& b : *batches) {
    parts.push_back(b.joints_3d);
    parts.push_back(b.joints_2d);
    parts.push_back(b.confidence);
  }
  group.sum(parts);
  for (size_t i = 0; i < batches->size(); ++i) {
    (*batches)[i].joints_3d = parts[3 * i];
    (*batches)[i].joints_2d = parts[3 * i + 1];
    (*batches)[i].confidence = parts[3 * i + 2];
  }
}

}  // namespace

ResultsAccumulator Evaluator::run(models::MultiViewPose& model, data::Loader& loader,
                                  JointStatistics* statistics) const {
  const bool was_training = model->is_training();
  model->eval();
  torch::NoGradGuard no_grad;
  loader.start_epoch(0);
  size_t total = loader.batches_per_epoch();
  if (options_.max_batches > 0) total = std::min(total, static_cast<size_t>(options_.max_batches));
  const int rank = options_.replicas ? options_.replicas->rank() : 0;
  const int ranks = options_.replicas ? options_.replicas->size() : 1;
  std::unique_ptr<core::Progress> progress;
  if (options_.progress) progress = std::make_unique<core::Progress>("eval", total);
  std::vector<EvaluatedBatch> evaluated;
  data::Batch batch;
  for (size_t b = 0; b < total && loader.next(&batch); ++b) {
    EvaluatedBatch e;
    const int64_t n = batch.size(), views = batch.valid.size(1), joints = batch.joints_3d.size(1);
    if (static_cast<int>(b % static_cast<size_t>(ranks)) == rank) {
      const data::Batch on_device = batch_to(batch, options_.device);
      const models::ModelOutput out =
          model->forward(on_device.images, on_device.proj, on_device.valid);
      e.joints_3d = out.joints_3d.to(torch::kCPU, torch::kFloat);
      e.joints_2d = out.joints_2d.to(torch::kCPU, torch::kFloat);
      e.confidence = out.confidence.to(torch::kCPU, torch::kFloat);
      if (progress)
        progress->advance(
            1,
            fmt::format(
                "3D {:.1f} mm",
                mean_of_counted(mpjpe_3d_per_sample(e.joints_3d, batch.joints_3d)).item<double>()));
    } else {
      e.joints_3d = torch::zeros({n, joints, 3});
      e.joints_2d = torch::zeros({n, views, joints, 2});
      e.confidence = torch::zeros({n, views, joints});
    }
    e.labels = batch;
    e.labels.images = torch::Tensor();
    evaluated.push_back(std::move(e));
  }
  if (progress) progress->finish();
  if (ranks > 1) share_predictions(&evaluated, *options_.replicas);

  ResultsAccumulator results;
  std::vector<torch::Tensor> predicted, target, valid, confidence;
  for (const auto& e : evaluated) {
    const BatchErrors errors = batch_errors(e.joints_3d, e.joints_2d, e.labels, options_.root);
    results.add_batch(e.labels.ids, errors, e.labels.valid, e.labels.joints_visible,
                      options_.joint_names);
    if (statistics) {
      predicted.push_back(e.joints_2d);
      target.push_back(e.labels.joints_2d);
      valid.push_back(e.labels.valid);
      confidence.push_back(e.confidence);
    }
  }
  if (statistics && !predicted.empty())
    *statistics = joint_statistics(torch::cat(predicted), torch::cat(target), torch::cat(valid),
                                   torch::cat(confidence));
  model->train(was_training);
  return results;
}

}  // namespace mvpose::eval
