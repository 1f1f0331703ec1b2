#include "bench/train_step.h"

#include <torch/torch.h>

#include <algorithm>
#include <map>

#include "bench/measure.h"
#include "core/error.h"
#include "eval/metrics.h"

namespace mvpose::bench {
namespace {

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

}  // namespace

double TrainStepBenchResult::parts_seconds() const {
  double sum = 0;
  for (const auto& part : parts) sum += part.second;
  return sum;
}

TrainStepBenchResult benchmark_train_step(const models::ModelOptions& options,
                                          const torch::Device& device,
                                          const TrainStepBenchOptions& bench) {
  if (bench.views < 2 || bench.batch < 1 || bench.repeats < 1 || bench.warmup < 0)
    throw Error("bench train: need views >= 2, batch >= 1, repeats >= 1 and warm-up >= 0");
  torch::manual_seed(0);
  models::MultiViewPose model(options);
  model->to(device);
  model->train();
  torch::optim::Adam optimiser(model->parameters(), torch::optim::AdamOptions(bench.lr));
  const int64_t b = bench.batch, v = bench.views, size = options.input_size;
  const auto floats = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  const auto images = torch::randn({b, v, 3, size, size}, floats);
  const auto proj = ring_cameras(b, v, size, floats);
  const auto valid = torch::ones({b, v}, floats.dtype(torch::kBool));
  const auto targets_2d = torch::rand({b, v, options.joints, 2}, floats) * size;
  const auto targets_3d = torch::randn({b, options.joints, 3}, floats) * 300;
  const bool cuda = device.is_cuda();

  // One step; `mark` (may be empty) is told the end of each part.
  const auto step = [&](const models::PartMarker& mark) {
    const auto out = model->forward(images, proj, valid, mark);
    const auto loss = bench.dlt_stage ? eval::mpjpe_3d_loss(out.joints_3d, targets_3d)
                                      : eval::mpjpe_2d_loss(out.joints_2d, targets_2d, valid);
    if (mark) mark("loss");
    optimiser.zero_grad();
    loss.backward();
    if (mark) mark("backward");
    optimiser.step();
    if (mark) mark("optimiser");
  };

  TrainStepBenchResult result;
  result.step_seconds = median_seconds([&] { step({}); }, bench.warmup, bench.repeats, cuda);
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> times;
  for (int64_t repeat = 0; repeat < bench.repeats; ++repeat) {
    synchronise(cuda);
    double last = now_seconds();
    step([&](const char* part) {
      synchronise(cuda);
      const double now = now_seconds();
      if (!times.count(part)) order.push_back(part);
      times[part].push_back(now - last);
      last = now;
    });
  }
  for (const auto& part : order) result.parts.emplace_back(part, median(times[part]));
  return result;
}

}  // namespace mvpose::bench
