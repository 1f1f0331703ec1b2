#pragma once

// BatchNorm's running statistics estimated again, after training, as plain averages over many
// training batches ("precise BatchNorm": Wu & Johnson 2021, "Rethinking 'Batch' in BatchNorm",
// §3). During training each layer keeps an exponential average with momentum 0.1, so what the
// evaluation normalises with is, in effect, the mean of the last ten or so batches' statistics:
// a noisy estimate, and one that mixes in statistics of weights a few steps old. The estimate
// is a property of the run's last few batches, so it shifts every evaluation sample alike, and
// it differs between seeds more than the weights need it to. Averaged over a few hundred batches
// with the final weights, the running statistics are those of the network being evaluated.

#include <torch/types.h>

#include <cstdint>

#include "data/loader.h"
#include "models/multiview_pose.h"

namespace mvpose::train {

struct BatchNormEstimate {
  /// Batches averaged, and BatchNorm layers whose statistics were replaced.
  int64_t batches = 0;
  int64_t layers = 0;
};

/// Replaces the running mean and variance of every BatchNorm layer of `model` by their averages
/// over the first `batches` batches of epoch `epoch` of `loader` (all of the epoch when it has
/// fewer), the network otherwise as it is: no gradients, weights unchanged, each layer's
/// momentum restored afterwards, the module's training mode as it was. With a BatchNorm group
/// set (models/replica_batchnorm.h) each batch's statistics are the group's. Throws
/// mvpose::Error when `batches` < 1, the epoch holds no batch, or an estimate is not finite; the
/// model's statistics are then as they were.
BatchNormEstimate reestimate_batchnorm(models::MultiViewPose& model, data::Loader& loader,
                                       int epoch, int64_t batches, torch::Device device);

}  // namespace mvpose::train
