#pragma once

// The encoder: a ResNet (He et al. 2016) whose module tree and parameter/buffer names are
// torchvision's resnet18/34/50/101/152 exactly (conv1, bn1, layer1..layer4, each a Sequential of
// BasicBlock or Bottleneck with conv1/bn1/conv2/bn2[/conv3/bn3] and downsample.0/.1), so that a
// state dict exported from torchvision loads one to one. The classifier (avgpool, fc) is left out:
// the paper's encoder ends at layer4, output stride 32 (256x256 crops -> 2048 x 8 x 8 for the
// bottleneck depths, 512 x 8 x 8 for 18/34).

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "models/replica_batchnorm.h"

namespace mvpose::models {

struct ResNetOptions {
  /// 18, 34 (BasicBlock) or 50, 101, 152 (Bottleneck).
  int64_t depth = 152;
  /// Channels of the stem and of the first stage (torchvision: 64; stage k has width << k).
  /// Narrower encoders keep torchvision's names and layout, for fast CPU runs and tests; only
  /// width 64 can load torchvision weights.
  int64_t width = 64;
  /// State dict written by scripts/export_torchvision_weights.py; empty: random initialisation.
  std::string weights;
  /// Keep every BatchNorm in eval mode (running statistics frozen, batch statistics unused) even
  /// when the model trains: small multi-view batches give noisy batch statistics.
  bool frozen_bn = false;

  template <typename Binder>
  void bind(Binder& b) {
    b("depth", depth, "ResNet depth: 18|34|50|101|152 (paper: 152)");
    b("width", width, "stem and first-stage channels (torchvision: 64)");
    b("weights", weights,
      "state dict from scripts/export_torchvision_weights.py; empty: random init");
    b("frozen_bn", frozen_bn, "keep the encoder's BatchNorm in eval mode");
  }
  /// Throws mvpose::Error for an unknown depth or a width that is not a positive multiple of 8.
  void check() const;
};

/// torchvision's residual blocks: a BasicBlock (ResNet-18/34: two 3x3 convolutions) or a
/// Bottleneck (ResNet-50/101/152, "v1.5": 1x1, a 3x3 that carries the stride, 1x1 to 4 planes),
/// each convolution followed by BatchNorm, and a shortcut that is a strided 1x1 convolution with
/// BatchNorm where the shape changes. Modules are named as torchvision's (conv1, bn1, ...,
/// downsample.0 and .1), so its weights load.
class ResidualBlockImpl : public torch::nn::Module, public ReplicaBatchNorm {
 public:
  ResidualBlockImpl(int64_t in_channels, int64_t planes, int64_t stride, bool bottleneck);
  /// Output channels per plane: 4 for a bottleneck, 1 for a basic block.
  static int64_t expansion(bool bottleneck) { return bottleneck ? 4 : 1; }
  // x: [N, in_channels, H, W] -> [N, expansion * planes, H / stride, W / stride]
  torch::Tensor forward(const torch::Tensor& x);
  /// Multiply-accumulates for one image of h x w pixels at the block input; sets *out_h, *out_w.
  int64_t macs(int64_t h, int64_t w, int64_t* out_h, int64_t* out_w) const;
  /// Folds every BatchNorm into its convolution (batchnorm_fold.h); inference only after it.
  void fold_batchnorm();

  /// conv1, conv2 (and conv3 in a bottleneck) and the BatchNorm after each.
  std::vector<torch::nn::Conv2d> convs;
  std::vector<torch::nn::BatchNorm2d> bns;
  torch::nn::Sequential downsample{nullptr};
  /// The shortcut's convolution with its BatchNorm folded in, once folded.
  torch::nn::Conv2d downsample_folded{nullptr};

 private:
  bool folded_ = false;
};
TORCH_MODULE(ResidualBlock);

class ResNetImpl : public torch::nn::Module, public ReplicaBatchNorm {
 public:
  /// Builds the network, initialised as torchvision does, then loads `options.weights` if set.
  explicit ResNetImpl(const ResNetOptions& options = {});
  // images: [N, 3, H, W] (ImageNet-normalised) -> [N, out_channels(), H / 32, W / 32]
  torch::Tensor forward(const torch::Tensor& images);
  /// 512 for depths 18/34, 2048 for 50/101/152.
  int64_t out_channels() const { return out_channels_; }
  /// Multiply-accumulates of convolutions for one h x w image (counted from the module shapes).
  int64_t macs(int64_t h, int64_t w) const;
  /// Keeps BatchNorm in eval mode when options.frozen_bn is set; refuses to train a folded one.
  void train(bool on = true) override;
  /// Folds every BatchNorm into the convolution before it, for inference (batchnorm_fold.h);
  /// switches to eval mode. Calling it again does nothing.
  void fold_batchnorm();
  /// Runs the convolutions on channels-last (NHWC) activations and weights, which oneDNN's CPU
  /// convolutions compute faster; the same outputs to rounding, input and output stay NCHW.
  /// Parameters replaced afterwards (fold_batchnorm) stay NCHW until it is called again.
  void use_channels_last();
  const ResNetOptions& options() const { return options_; }

  torch::nn::Conv2d conv1{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr}, layer4{nullptr};

 private:
  ResNetOptions options_;
  int64_t out_channels_ = 0;
  bool folded_ = false;
  bool channels_last_ = false;
};
TORCH_MODULE(ResNet);

}  // namespace mvpose::models
