#include "bench/measure.h"

#include <torch/cuda.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/math.h"

namespace mvpose::bench {

void synchronise(bool cuda) {
  if (cuda) torch::cuda::synchronize();
}

double median_seconds(const std::function<void()>& run, int64_t warmup, int64_t repeats,
                      bool cuda) {
  for (int64_t i = 0; i < warmup; ++i) run();
  synchronise(cuda);
  std::vector<double> seconds;
  for (int64_t i = 0; i < repeats; ++i) {
    const double start = now_seconds();
    run();
    synchronise(cuda);
    seconds.push_back(now_seconds() - start);
  }
  std::sort(seconds.begin(), seconds.end());
  return seconds[seconds.size() / 2];
}

// [B, V, 3, 4]: V cameras on a ring of radius 4 m looking at the origin, f = 1.2 x size.
torch::Tensor ring_cameras(int64_t batch, int64_t views, int64_t size,
                           const torch::TensorOptions& options) {
  const double f = 1.2 * size, c = size / 2.0 - 0.5, radius = 4000.0;
  auto k = torch::tensor({f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0}, torch::kFloat64).view({3, 3});
  std::vector<torch::Tensor> cameras;
  for (int64_t v = 0; v < views; ++v) {
    const double a = 2.0 * core::kPi * v / views;
    // Rows of cam_from_world: x to the right, y down (world z up), z towards the origin.
    auto r = torch::tensor(
                 {-std::sin(a), std::cos(a), 0.0, 0.0, 0.0, -1.0, -std::cos(a), -std::sin(a), 0.0},
                 torch::kFloat64)
                 .view({3, 3});
    auto t = torch::tensor({0.0, 0.0, radius}, torch::kFloat64).view({3, 1});
    cameras.push_back(torch::matmul(k, torch::cat({r, t}, 1)));
  }
  return torch::stack(cameras).unsqueeze(0).expand({batch, views, 3, 4}).to(options);
}

}  // namespace mvpose::bench
