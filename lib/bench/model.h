#pragma once

// Size and speed of models::MultiViewPose (the paper's Table 4 quantities), for
// `mvpose bench model`. Timings are medians over repeated eval-mode forward passes; speed is
// reported, never asserted.

#include <torch/types.h>

#include <cstdint>

#include "models/multiview_pose.h"

namespace mvpose::bench {

struct ModelBenchOptions {
  /// Views per frame (the paper times 4-view frames).
  int64_t views = 4;
  /// Frames per batch for the throughput measurement.
  int64_t batch = 4;
  /// Timed forward passes per measurement (after one untimed warm-up); the median is reported.
  int64_t repeats = 3;
  /// Fold BatchNorm into the convolutions first, as export's users get it from predict and eval.
  bool fold_batchnorm = false;
  /// The encoder on channels-last activations (after folding), as predict and eval run on CPUs.
  bool channels_last = false;
};

struct ModelBenchResult {
  int64_t parameters = 0;      ///< learnable parameters
  double megabytes = 0;        ///< float32 parameters in MiB (2^20 bytes)
  int64_t macs_per_frame = 0;  ///< convolution multiply-accumulates for one frame of `views` crops
  double frame_seconds = 0;    ///< median latency of one frame (batch 1), outputs on the host
  double batch_seconds = 0;    ///< median latency of one batch of `batch` frames
  double encoder_seconds = 0;  ///< median encoder-only forward of `views` crops
  double flops_per_second() const { return 2.0 * macs_per_frame / frame_seconds; }
  double frames_per_second(int64_t batch) const { return batch / batch_seconds; }
};

/// Builds the model on `device` with random weights and measures it on random inputs with the
/// cameras of a 4-camera ring.
ModelBenchResult benchmark_model(const models::ModelOptions& options, const torch::Device& device,
                                 const ModelBenchOptions& bench);

}  // namespace mvpose::bench
