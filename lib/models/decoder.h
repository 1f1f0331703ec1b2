#pragma once

// The shared decoder d (supplementary, "Architectures"): three stride-2 transposed convolutions
// with BatchNorm and ReLU (2048 -> 256 -> 256 -> 256; 8x8 -> 64x64 at 256 px), then a 1x1
// convolution to K heatmaps. (The main text says four transposed layers; the supplementary lists
// three, and three are what take 8x8 to the stated 64x64.)

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <string>

#include "core/enum_names.h"
#include "models/replica_batchnorm.h"

namespace mvpose::models {

/// How the decoder's weights start.
enum class DecoderInit {
  /// Normal(0, 1e-3) for the transposed and the final convolutions (the "simple baselines"
  /// decoder's choice, made for SGD from an ImageNet encoder).
  kSmall,
  /// LibTorch's own initialisation (Kaiming-uniform), the final convolution included. Under Adam
  /// a weight of 1e-3 changes by its own size at every step, so with kSmall the first updates
  /// are the largest relative changes the decoder ever sees.
  kStandard,
};

constexpr core::EnumName<DecoderInit> kDecoderInitNames[] = {{DecoderInit::kSmall, "small"},
                                                             {DecoderInit::kStandard, "standard"}};
constexpr const auto& enum_names(DecoderInit) { return kDecoderInitNames; }

/// How the stride-2 transposed convolutions are computed. Both give the same function of the
/// same weights (a transposed convolution's [in, out, k, k]), to float rounding.
enum class DecoderUpsampling {
  /// As one 3x3 convolution to four times the channels, one per output parity, then a pixel
  /// shuffle (sub-pixel convolution, Shi et al. 2016). More multiply-adds (9 taps where 4 reach
  /// an output) but dense ones: on CPU a training step's decoder, forward and backward, takes
  /// about half the time of LibTorch's transposed convolution.
  kSubpixel,
  /// LibTorch's transposed convolution.
  kTransposed,
};

constexpr core::EnumName<DecoderUpsampling> kDecoderUpsamplingNames[] = {
    {DecoderUpsampling::kSubpixel, "subpixel"}, {DecoderUpsampling::kTransposed, "transposed"}};
constexpr const auto& enum_names(DecoderUpsampling) { return kDecoderUpsamplingNames; }

struct DecoderOptions {
  /// Input channels (the encoder's: 2048, or 512 for ResNet-18/34).
  int64_t in_channels = 2048;
  /// Width of the transposed convolutions.
  int64_t channels = 256;
  /// Number of heatmaps K (joints).
  int64_t joints = 17;
  /// Kernel of the transposed convolutions, 3 or 4 (the paper does not say). 4 (padding 1, the
  /// "simple baselines" decoder) by default: each output cell is centred on its input cell. 3
  /// (padding 1, output padding 1) shifts the map by a quarter of an input cell per layer; with
  /// it ResNet-152 + decoder has the paper's Table 4 size (244 MB).
  int64_t kernel = 4;
  /// Initial weights.
  DecoderInit init = DecoderInit::kStandard;
  /// How the transposed convolutions are computed (the weights are the same either way).
  DecoderUpsampling upsampling = DecoderUpsampling::kSubpixel;

  /// Throws mvpose::Error naming the model.decoder.* key that is wrong.
  void check() const;
};

class DecoderImpl : public torch::nn::Module, public ReplicaBatchNorm {
 public:
  explicit DecoderImpl(const DecoderOptions& options = {});
  // features: [N, in_channels, h, w] -> heatmaps [N, joints, 8h, 8w]
  torch::Tensor forward(const torch::Tensor& features);
  /// Multiply-accumulates for one h x w feature map.
  int64_t macs(int64_t h, int64_t w) const;
  /// Folds each BatchNorm into its transposed convolution, for inference (batchnorm_fold.h);
  /// switches to eval mode. Calling it again does nothing.
  void fold_batchnorm();
  const DecoderOptions& options() const { return options_; }

  torch::nn::ConvTranspose2d deconv1{nullptr}, deconv2{nullptr}, deconv3{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, bn3{nullptr};
  torch::nn::Conv2d final_layer{nullptr};

 private:
  DecoderOptions options_;
  bool folded_ = false;
};
TORCH_MODULE(Decoder);

}  // namespace mvpose::models
