#include "train/batchnorm_statistics.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <optional>
#include <vector>

#include "core/error.h"
#include "eval/evaluator.h"

namespace mvpose::train {
namespace {

// A re-estimated layer with what it had before: its momentum, running statistics and count.
struct SavedLayer {
  torch::nn::BatchNorm2dImpl* bn;
  c10::optional<double> momentum;
  torch::Tensor mean, var, count;
};

}  // namespace

BatchNormEstimate reestimate_batchnorm(models::MultiViewPose& model, data::Loader& loader,
                                       int epoch, int64_t batches, torch::Device device) {
  if (batches < 1)
    throw Error(fmt::format("BatchNorm re-estimation: batches must be >= 1, got {}", batches));
  // In training mode, but for the layers the model keeps frozen (models::ResNetOptions::
  // frozen_bn): those normalise by their running statistics in training too, so they keep them.
  const bool was_training = model->is_training();
  model->train();
  std::vector<SavedLayer> saved;
  for (const auto& module : model->modules(/*include_self=*/false))
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(module.get()))
      if (bn->is_training() && bn->options.track_running_stats())
        saved.push_back({bn, bn->options.momentum(), bn->running_mean.clone(),
                         bn->running_var.clone(), bn->num_batches_tracked.clone()});
  // The mode and momenta as they were; on failure the statistics too, so that a failed
  // re-estimation leaves the model as it found it.
  const auto restore = [&](bool statistics) {
    model->train(was_training);
    torch::NoGradGuard no_grad;
    for (auto& layer : saved) {
      layer.bn->options.momentum(layer.momentum);
      if (!statistics) continue;
      layer.bn->running_mean.copy_(layer.mean);
      layer.bn->running_var.copy_(layer.var);
      layer.bn->num_batches_tracked.copy_(layer.count);
    }
  };
  BatchNormEstimate estimate;
  estimate.layers = static_cast<int64_t>(saved.size());
  if (saved.empty()) {
    restore(false);
    return estimate;
  }
  try {
    // Without a momentum BatchNorm keeps the cumulative average of the batches it has seen since
    // its statistics were reset: the plain mean of every batch's mean and (unbiased) variance.
    for (auto& layer : saved) {
      layer.bn->options.momentum(c10::nullopt);
      layer.bn->reset_running_stats();
    }
    torch::NoGradGuard no_grad;
    loader.start_epoch(epoch);
    data::Batch batch;
    while (estimate.batches < batches && loader.next(&batch)) {
      const data::Batch on_device = eval::batch_to(batch, device);
      model->forward(on_device.images, on_device.proj, on_device.valid);
      ++estimate.batches;
    }
    if (estimate.batches == 0)
      throw Error("BatchNorm re-estimation: the training split's epoch holds no batch");
    for (const auto& layer : saved)
      if (!torch::isfinite(layer.bn->running_mean).all().item<bool>() ||
          !torch::isfinite(layer.bn->running_var).all().item<bool>())
        throw Error(fmt::format(
            "BatchNorm re-estimation: a layer of {} channels has non-finite statistics after {} "
            "batches",
            layer.bn->options.num_features(), estimate.batches));
  } catch (...) {
    restore(true);
    throw;
  }
  restore(false);
  return estimate;
}

}  // namespace mvpose::train
