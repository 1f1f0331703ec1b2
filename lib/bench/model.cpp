#include "bench/model.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <vector>

#include "core/error.h"
#include "core/math.h"

namespace mvpose::bench {
namespace {

// Median wall time of `repeats` calls after one warm-up. `run` returns a tensor that is copied to
// the host, so that asynchronous (CUDA) work is inside the timing.
double median_seconds(int64_t repeats, const std::function<torch::Tensor()>& run) {
  run().to(torch::kCPU);
  std::vector<double> times;
  for (int64_t i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    run().to(torch::kCPU);
    times.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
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

}  // namespace

ModelBenchResult benchmark_model(const models::ModelOptions& options, const torch::Device& device,
                                 const ModelBenchOptions& bench) {
  if (bench.views < 2 || bench.batch < 1 || bench.repeats < 1)
    throw Error("bench model: need views >= 2, batch >= 1 and repeats >= 1");
  models::MultiViewPose model(options);
  model->to(device);
  model->eval();
  torch::NoGradGuard no_grad;
  ModelBenchResult result;
  for (const auto& p : model->parameters()) result.parameters += p.numel();
  result.megabytes = result.parameters * 4.0 / (1024.0 * 1024.0);
  const int64_t size = options.input_size;
  result.macs_per_frame = model->macs(bench.views, size);

  const auto float_options = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  struct Inputs {
    torch::Tensor images, proj, valid;
  };
  auto inputs = [&](int64_t batch) {
    return Inputs{torch::randn({batch, bench.views, 3, size, size}, float_options),
                  ring_cameras(batch, bench.views, size, float_options),
                  torch::ones({batch, bench.views}, float_options.dtype(torch::kBool))};
  };
  const Inputs frame = inputs(1);
  result.frame_seconds = median_seconds(bench.repeats, [&] {
    return model->forward(frame.images, frame.proj, frame.valid).joints_3d;
  });
  result.encoder_seconds =
      median_seconds(bench.repeats, [&] { return model->encoder->forward(frame.images[0]); });
  const Inputs many = inputs(bench.batch);
  result.batch_seconds = median_seconds(
      bench.repeats, [&] { return model->forward(many.images, many.proj, many.valid).joints_3d; });
  return result;
}

}  // namespace mvpose::bench
