#pragma once

// Soft-argmax: the expected position under each heatmap (the paper's Eq. 4, integration over the
// heatmap), in crop pixel coordinates of the input image. Pixel centres sit at integer
// coordinates (geometry/camera.h): heatmap cell j of h cells for an H-pixel input (stride
// s = H / h) covers input pixels [j s - 0.5, (j + 1) s - 0.5], so its centre is (j + 0.5) s - 0.5.

#include <torch/types.h>

#include <cstdint>
#include <string>

#include "core/enum_names.h"

namespace mvpose::models {

enum class HeatmapNormalisation {
  /// Spatial softmax of beta x heatmap.
  kSoftmax,
  /// ReLU of the heatmap divided by its sum (Eq. 4 on the rectified heatmap).
  kRelu,
};

constexpr core::EnumName<HeatmapNormalisation> kHeatmapNormalisationNames[] = {
    {HeatmapNormalisation::kSoftmax, "softmax"}, {HeatmapNormalisation::kRelu, "relu"}};
constexpr const auto& enum_names(HeatmapNormalisation) { return kHeatmapNormalisationNames; }

struct SoftArgmaxOptions {
  /// How a heatmap becomes a distribution over its cells.
  HeatmapNormalisation normalisation = HeatmapNormalisation::kSoftmax;
  /// Softmax multiplier β. 1 by default: with the algebraic-triangulation peer's 100, the
  /// distributions become nearly one-hot within the first tens of Adam steps, before the features
  /// tell images apart; soft-argmax's gradient then vanishes away from the peak and joints stay
  /// where they collapsed (tests/train/overfit_test.cpp; experiments/learning_curves/).
  double beta = 1.0;
};

struct SoftArgmaxResult {
  torch::Tensor joints;      ///< [N, K, 2] (x, y) crop pixels of the input image
  torch::Tensor confidence;  ///< [N, K] largest cell probability, in (0, 1]
};

// heatmaps: [N, K, h, w]; input_height/width: pixels of the image the heatmaps were made from
SoftArgmaxResult soft_argmax(const torch::Tensor& heatmaps, int64_t input_height,
                             int64_t input_width, const SoftArgmaxOptions& options = {});

}  // namespace mvpose::models
