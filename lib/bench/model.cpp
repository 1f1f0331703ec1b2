#include "bench/model.h"

#include <torch/torch.h>

#include <functional>
#include <vector>

#include "bench/measure.h"
#include "core/error.h"

namespace mvpose::bench {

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
  // The model's own size, then the folded network's speed (folding adds biases and keeps the
  // unused BatchNorm tensors).
  if (bench.fold_batchnorm) model->fold_batchnorm();
  if (bench.channels_last) model->use_channels_last();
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
  const bool cuda = device.is_cuda();
  const Inputs frame = inputs(1);
  result.frame_seconds = median_seconds(
      [&] { model->forward(frame.images, frame.proj, frame.valid); }, 1, bench.repeats, cuda);
  result.encoder_seconds =
      median_seconds([&] { model->encoder->forward(frame.images[0]); }, 1, bench.repeats, cuda);
  const Inputs many = inputs(bench.batch);
  result.batch_seconds = median_seconds([&] { model->forward(many.images, many.proj, many.valid); },
                                        1, bench.repeats, cuda);
  return result;
}

}  // namespace mvpose::bench
