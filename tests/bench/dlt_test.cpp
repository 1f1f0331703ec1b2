#include "bench/dlt.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/io.h"
#include "geometry/dlt_sii_kernel.h"
#include "geometry/triangulation.h"

namespace mvpose::bench {
namespace {

TEST(BenchDlt, CommandWritesThreePanelsAndSigmaMinIsLinearInNoise) {
  const auto out = std::filesystem::temp_directory_path() / "mvpose_bench_dlt_test";
  std::filesystem::remove_all(out);
  const std::string command = std::string(MVPOSE_CLI_PATH) + " --log-level warn bench dlt --out " +
                              out.string() + " --threads 1 --device cpu --max-batch 100" +
                              " --repeats 1 --warmup 0 --points 200 --noise-step 10 > " +
                              (out.string() + ".log") + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;

  const auto sigma =
      core::CsvTable::read((out / "singular_values.csv").string(),
                           {"noise_px", "mpjpe_2d_px", "sigma_min_mean", "sigma_min_std", "fit"});
  ASSERT_EQ(sigma.rows(), 8u);  // 0, 10, ..., 70 px
  // Theorem 1: E[σ_min(A*)] grows linearly with the noise; check it from the CSV with our own
  // least-squares line, and that it starts at (numerically) zero.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(sigma.rows());
  for (size_t i = 0; i < sigma.rows(); ++i) {
    const double x = sigma.number(i, "noise_px"), y = sigma.number(i, "sigma_min_mean");
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double intercept = (sy - slope * sx) / n;
  double residual = 0, total = 0;
  for (size_t i = 0; i < sigma.rows(); ++i) {
    const double x = sigma.number(i, "noise_px"), y = sigma.number(i, "sigma_min_mean");
    residual += std::pow(y - intercept - slope * x, 2);
    total += std::pow(y - sy / n, 2);
  }
  EXPECT_GT(slope, 0);
  EXPECT_GT(1 - residual / total, 0.99);
  EXPECT_LT(sigma.number(0, "sigma_min_mean"), 1e-6);

  const auto accuracy = core::CsvTable::read(
      (out / "accuracy.csv").string(),
      {"noise_px", "mpjpe_2d_px", "svd_mm", "sii_t1_mm", "sii_t2_mm", "sii_t3_mm"});
  ASSERT_EQ(accuracy.rows(), 8u);
  EXPECT_GT(accuracy.number(7, "svd_mm"), accuracy.number(1, "svd_mm"));

  const auto timing = core::CsvTable::read(
      (out / "timing.csv").string(),
      {"device", "batch", "svd_forward_s", "sii_forward_s", "forward_ratio",
       "svd_forward_backward_s", "sii_forward_backward_s", "forward_backward_ratio",
       "svd_only_forward_s", "sii_composite_forward_s", "sii_composite_forward_backward_s",
       "floor_forward_s", "floor_forward_backward_s", "cpu_operations_per_s",
       "cpu_slow_operations_per_s"});
  ASSERT_EQ(timing.rows(), 3u);  // cpu: 1, 10, 100
  EXPECT_EQ(timing.text(0, "device"), "cpu");
  EXPECT_EQ(timing.integer(2, "batch"), 100);
  for (size_t i = 0; i < timing.rows(); ++i) {
    EXPECT_GT(timing.number(i, "sii_forward_s"), 0);
    EXPECT_GT(timing.number(i, "sii_composite_forward_backward_s"), 0);
    // The floor is the counted operations at the measured rate: positive, proportional to the
    // batch, and below what any implementation takes.
    EXPECT_GT(timing.number(i, "floor_forward_backward_s"), timing.number(i, "floor_forward_s"));
    EXPECT_LT(timing.number(i, "floor_forward_backward_s"),
              timing.number(i, "sii_forward_backward_s"));
  }
  // Each row's floor is its batch's operations at the rates measured with it: the counted
  // multiply-adds and the divisions and square roots, each at its own rate, the longer of the two.
  const auto flops = geometry::kernel::dlt_sii_flops(4, geometry::DltOptions{}.iterations,
                                                     /*confidences=*/false,
                                                     /*camera_gradients=*/false,
                                                     /*shared_rig=*/true);
  for (size_t i = 0; i < timing.rows(); ++i) {
    const double fast = timing.number(i, "cpu_operations_per_s");
    const double slow = timing.number(i, "cpu_slow_operations_per_s");
    ASSERT_GT(fast, slow);
    ASSERT_GT(slow, 0);
    const double batch = static_cast<double>(timing.integer(i, "batch"));
    const double expected =
        batch * std::max((flops.forward - flops.forward_slow) / fast, flops.forward_slow / slow);
    EXPECT_NEAR(timing.number(i, "floor_forward_s"), expected, 1e-6 * expected) << "row " << i;
  }
}

TEST(BenchDlt, OptionsOutOfRangeAreErrors) {
  DltBenchmarkOptions options;
  options.repeats = 0;
  EXPECT_THROW(options.check(), Error);
  options = {};
  options.noise_step = 0;
  EXPECT_THROW(options.check(), Error);
  options = {};
  options.device = "tpu";
  options.out = (std::filesystem::temp_directory_path() / "mvpose_bench_dlt_bad").string();
  options.points = 2;
  options.max_noise = 5;
  options.max_batch = 1;
  EXPECT_THROW(run_dlt_benchmark(options), Error);
}

}  // namespace
}  // namespace mvpose::bench
