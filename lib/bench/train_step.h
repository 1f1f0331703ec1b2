#pragma once

// Time of one training step of models::MultiViewPose (forward, loss, backward, optimiser) on
// random inputs, and where it goes, for `mvpose bench train`. Speed is reported, never asserted.

#include <torch/types.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "models/multiview_pose.h"

namespace mvpose::bench {

struct TrainStepBenchOptions {
  /// Views per frame.
  int64_t views = 4;
  /// Frames per step (the training batch).
  int64_t batch = 8;
  /// Timed steps per measurement, after `warmup` untimed ones; medians are reported.
  int64_t repeats = 7;
  int64_t warmup = 2;
  /// The loss: false, 2D-MPJPE (the first stage); true, 3D-MPJPE through the DLT (the second).
  bool dlt_stage = false;
  /// Adam's learning rate (the paper's first stage uses Adam too).
  double lr = 1e-3;
};

struct TrainStepBenchResult {
  /// Median seconds of a whole step, timed without stopping between its parts.
  double step_seconds = 0;
  /// Median seconds of each part (encoder, fusion, decoder, soft_argmax, dlt, loss, backward,
  /// optimiser), from steps timed part by part (on CUDA each part waits for the device).
  std::vector<std::pair<std::string, double>> parts;
  double parts_seconds() const;
};

/// Builds the model on `device` with random weights (seed 0) and times training steps on random
/// images, ring cameras and random targets.
TrainStepBenchResult benchmark_train_step(const models::ModelOptions& options,
                                          const torch::Device& device,
                                          const TrainStepBenchOptions& bench);

}  // namespace mvpose::bench
