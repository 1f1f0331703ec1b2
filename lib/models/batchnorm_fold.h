#pragma once

// BatchNorm folded into the convolution before it, for inference: in eval mode BatchNorm is the
// affine map y = s (x - mean) + beta per channel, s = gamma / sqrt(var + eps), so a convolution
// followed by it equals one convolution with weight W s and bias (b - mean) s + beta, s taken
// along the output channels. The folded network computes the same outputs (to rounding) with one
// pass over each activation fewer. Its BatchNorm modules stay registered (a state dict keeps its
// names) but are no longer called, so a folded network is for inference only.

#include <torch/nn/modules/batchnorm.h>
#include <torch/types.h>

#include <cstdint>

namespace mvpose::models {

struct FoldedWeights {
  torch::Tensor weight, bias;
};

/// The convolution weight (and bias; undefined: none) with the eval-mode `bn` after it folded
/// in. `output_dim` is where the output channels are: 0 for a Conv2d weight [out, in, kh, kw],
/// 1 for a ConvTranspose2d weight [in, out, kh, kw].
FoldedWeights fold_batchnorm(const torch::Tensor& weight, const torch::Tensor& bias,
                             const torch::nn::BatchNorm2dImpl& bn, int64_t output_dim);

/// Throws mvpose::Error when a network whose BatchNorm is folded (`folded`) is switched to
/// training; `what` names it ("model", "encoder").
void refuse_training_when_folded(bool folded, bool training, const char* what);

/// Copies `folded` into a convolution of the same shape that has a bias.
template <typename Convolution>
Convolution with_weights(Convolution convolution, const FoldedWeights& folded) {
  torch::NoGradGuard no_grad;
  convolution->to(folded.weight.device(), folded.weight.scalar_type());
  convolution->weight.copy_(folded.weight);
  convolution->bias.copy_(folded.bias);
  return convolution;
}

}  // namespace mvpose::models
