#include "models/batchnorm_fold.h"

#include <torch/torch.h>

#include <string>
#include <vector>

#include "core/error.h"

namespace mvpose::models {

FoldedWeights fold_batchnorm(const torch::Tensor& weight, const torch::Tensor& bias,
                             const torch::nn::BatchNorm2dImpl& bn, int64_t output_dim) {
  torch::NoGradGuard no_grad;
  const auto scale = bn.weight / (bn.running_var + bn.options.eps()).sqrt();
  std::vector<int64_t> shape(static_cast<size_t>(weight.dim()), 1);
  shape[static_cast<size_t>(output_dim)] = -1;
  const auto shifted = bias.defined() ? bias - bn.running_mean : -bn.running_mean;
  return {weight * scale.view(shape), shifted * scale + bn.bias};
}

void refuse_training_when_folded(bool folded, bool training, const char* what) {
  if (folded && training)
    throw Error(std::string("this ") + what +
                "'s BatchNorm is folded into its convolutions: it is for inference only (load "
                "the model again to train it)");
}

}  // namespace mvpose::models
