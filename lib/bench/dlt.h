#pragma once

// The paper's Figure 3 (evaluation of DLT-SII), reproduced on a synthetic Human3.6M-like rig:
//   (a) E[σ_min(A*)] of the conditioned noisy design matrix against 2D noise (Theorem 1: linear),
//   (b) 3D error of DLT-SII with T = 1, 2, 3 against the SVD solution, over 2D noise,
//   (c) time of DLT-SII and SVD-based DLT against batch size, forward and forward+backward, on
//       CPU and, when available, CUDA.
// Each panel is written as a CSV under an output folder; scripts/plot_dlt.py draws them.

#include <cstdint>
#include <string>
#include <vector>

#include "geometry/dlt_sii_kernel.h"

namespace mvpose::bench {

struct DltBenchmarkOptions {
  /// Folder the CSVs are written to (created if missing).
  std::string out = "experiments/dlt";
  /// Timing devices: cpu (CPU only), cuda (CPU and CUDA; an error without CUDA), auto (CUDA too
  /// when available).
  std::string device = "auto";
  /// Timed runs per configuration; the median is reported.
  int64_t repeats = 7;
  /// Untimed runs before the timed ones.
  int64_t warmup = 2;
  /// Largest batch of the timing sweep, which runs over 1, 10, 100, ... up to it.
  int64_t max_batch = 100000;
  /// Points per noise level in panels (a) and (b).
  int64_t points = 1000;
  /// Largest standard deviation of the 2D noise in pixels (panels a and b).
  double max_noise = 70;
  /// Step of the noise sweep in pixels.
  double noise_step = 5;
  /// Seed of the synthetic points and noise.
  uint64_t seed = 0;

  /// Throws mvpose::Error if a field is out of range.
  void check() const;
};

/// One noise level of panels (a) and (b).
struct DltNoiseRow {
  double noise_px = 0;         ///< standard deviation of the Gaussian noise per coordinate
  double mpjpe_2d_px = 0;      ///< measured mean Euclidean 2D error (the paper's x-axis)
  double sigma_min_mean = 0;   ///< mean smallest singular value of the conditioned A*
  double sigma_min_std = 0;    ///< its standard deviation over points
  double svd_mm = 0;           ///< mean 3D error of SVD-based DLT (float64)
  std::vector<double> sii_mm;  ///< mean 3D error of DLT-SII (float32) for T = 1, 2, 3
};

/// One batch size of panel (c): median seconds per call. `sii` is what dlt_sii runs on the
/// device (the fused operator on CPU, the composite one elsewhere). Every point's cameras are the
/// one rig's, expanded as MultiViewPose passes a frame's cameras to its joints.
struct DltTimingRow {
  std::string device;
  int64_t batch = 0;
  double svd_forward = 0;
  double sii_forward = 0;
  double svd_forward_backward = 0;
  double sii_forward_backward = 0;
  double svd_only_forward = 0;  ///< at::linalg_svd alone on the prebuilt [N, 8, 4] matrix
  double sii_composite_forward = 0;
  double sii_composite_forward_backward = 0;
  /// The fused operator with the rig copied to every point (no two points known to share one).
  double sii_own_cameras_forward_backward = 0;
  /// The CPU's rates (operations per second, all threads: multiply-adds, and divisions and square
  /// roots), measured just before this batch's fused timings: a virtual machine's speed can drift
  /// by a third within a minute, so the floor and the times it is compared with are measured
  /// together. 0 on other devices.
  double cpu_operations_per_second = 0;
  double cpu_slow_operations_per_second = 0;
  /// The fused kernel's operations (counted from its code) at those rates, its multiply-adds and
  /// its divisions and square roots each at their own (they run on separate units, so the floor
  /// is the longer of the two): no implementation of this arithmetic on this build runs faster.
  /// 0 on other devices.
  double floor_forward = 0;
  double floor_forward_backward = 0;
};

struct DltBenchmarkResult {
  std::vector<DltNoiseRow> noise;
  std::vector<DltTimingRow> timing;
  /// The instruction set the fused kernel ran, and its operations per point (4 views, T = 2) of
  /// a shared rig and, in the own_cameras run, each point's own.
  std::string kernel_isa;
  geometry::kernel::DltFlops flops;
  geometry::kernel::DltFlops own_cameras_flops;
  /// Least-squares line σ_min = intercept + slope · noise over panel (a), and its R².
  double fit_slope = 0;
  double fit_intercept = 0;
  double fit_r2 = 0;
  /// The files written.
  std::vector<std::string> files;
};

/// Runs the three panels, writes singular_values.csv, accuracy.csv and timing.csv under
/// options.out (atomically) and returns what it wrote. Uses LibTorch's current thread count.
DltBenchmarkResult run_dlt_benchmark(const DltBenchmarkOptions& options);

/// A short plain-text table of the result.
std::string format_dlt_benchmark(const DltBenchmarkResult& result);

}  // namespace mvpose::bench
