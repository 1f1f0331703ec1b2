#include "models/soft_argmax.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::models {

SoftArgmaxResult soft_argmax(const torch::Tensor& heatmaps, int64_t input_height,
                             int64_t input_width, const SoftArgmaxOptions& options) {
  if (heatmaps.dim() != 4)
    throw Error("soft_argmax: heatmaps must be [N, K, h, w], got " + c10::str(heatmaps.sizes()));
  const int64_t n = heatmaps.size(0), k = heatmaps.size(1), h = heatmaps.size(2),
                w = heatmaps.size(3);
  if (input_height % h != 0 || input_width % w != 0)
    throw Error("soft_argmax: input " + std::to_string(input_height) + "x" +
                std::to_string(input_width) + " is not a whole multiple of the heatmap " +
                std::to_string(h) + "x" + std::to_string(w));
  const auto flat = heatmaps.reshape({n, k, h * w});
  torch::Tensor p;
  if (options.normalisation == HeatmapNormalisation::kSoftmax) {
    p = torch::softmax(flat * options.beta, -1);
  } else {
    // A small floor keeps an all-negative heatmap defined: it becomes uniform (the crop centre,
    // with the lowest confidence) instead of 0/0.
    const auto rectified = torch::relu(flat) + 1e-12;
    p = rectified / rectified.sum(-1, true);
  }
  const double sy = static_cast<double>(input_height) / h;
  const double sx = static_cast<double>(input_width) / w;
  const auto opts = heatmaps.options();
  const auto xs = (torch::arange(w, opts) + 0.5) * sx - 0.5;  // cell centres, crop pixels
  const auto ys = (torch::arange(h, opts) + 0.5) * sy - 0.5;
  const auto grid = p.view({n, k, h, w});
  const auto x = (grid.sum(2) * xs).sum(-1);  // marginal over rows, then E[x]
  const auto y = (grid.sum(3) * ys).sum(-1);
  SoftArgmaxResult result;
  result.joints = torch::stack({x, y}, -1);
  result.confidence = std::get<0>(p.max(-1));
  return result;
}

}  // namespace mvpose::models
