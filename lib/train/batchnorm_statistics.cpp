#include "train/batchnorm_statistics.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <optional>
#include <vector>

#include "core/error.h"
#include "eval/evaluator.h"

namespace mvpose::train {

BatchNormEstimate reestimate_batchnorm(models::MultiViewPose& model, data::Loader& loader,
                                       int epoch, int64_t batches, torch::Device device) {
  if (batches < 1)
    throw Error(fmt::format("BatchNorm re-estimation: batches must be >= 1, got {}", batches));
  // In training mode, but for the layers the model keeps frozen (models::ResNetOptions::
  // frozen_bn): those normalise by their running statistics in training too, so they keep them.
  const bool was_training = model->is_training();
  model->train();
  std::vector<torch::nn::BatchNorm2dImpl*> layers;
  for (const auto& module : model->modules(/*include_self=*/false))
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(module.get()))
      if (bn->is_training() && bn->options.track_running_stats()) layers.push_back(bn);
  BatchNormEstimate estimate;
  estimate.layers = static_cast<int64_t>(layers.size());
  if (layers.empty()) {
    model->train(was_training);
    return estimate;
  }

  // Without a momentum BatchNorm keeps the cumulative average of the batches it has seen since
  // its statistics were reset: the plain mean of every batch's mean and (unbiased) variance.
  std::vector<c10::optional<double>> momenta;
  for (auto* bn : layers) {
    momenta.push_back(bn->options.momentum());
    bn->options.momentum(c10::nullopt);
    bn->reset_running_stats();
  }
  {
    torch::NoGradGuard no_grad;
    loader.start_epoch(epoch);
    data::Batch batch;
    while (estimate.batches < batches && loader.next(&batch)) {
      const data::Batch on_device = eval::batch_to(batch, device);
      model->forward(on_device.images, on_device.proj, on_device.valid);
      ++estimate.batches;
    }
  }
  model->train(was_training);
  for (size_t i = 0; i < layers.size(); ++i) layers[i]->options.momentum(momenta[i]);
  if (estimate.batches == 0)
    throw Error("BatchNorm re-estimation: the training split's epoch holds no batch");
  for (auto* bn : layers)
    if (!torch::isfinite(bn->running_mean).all().item<bool>() ||
        !torch::isfinite(bn->running_var).all().item<bool>())
      throw Error(fmt::format(
          "BatchNorm re-estimation: a layer of {} channels has non-finite statistics after {} "
          "batches",
          bn->options.num_features(), estimate.batches));
  return estimate;
}

}  // namespace mvpose::train
