#pragma once

// What the benchmarks share: wall-clock medians and the cameras they measure models with.

#include <torch/types.h>

#include <cstdint>
#include <functional>

#include "core/clock.h"

namespace mvpose::bench {

using core::now_seconds;

/// Median wall time of `repeats` calls of `run` after `warmup` untimed ones; with `cuda`, every
/// timed call ends when the device's work does.
double median_seconds(const std::function<void()>& run, int64_t warmup, int64_t repeats, bool cuda);

/// Waits for the device's queued work (nothing on CPU).
void synchronise(bool cuda);

/// [B, V, 3, 4]: V cameras on a ring of radius 4 m looking at the origin, f = 1.2 x size, in
/// crop pixels of size x size crops.
torch::Tensor ring_cameras(int64_t batch, int64_t views, int64_t size,
                           const torch::TensorOptions& options);

}  // namespace mvpose::bench
