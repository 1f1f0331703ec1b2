#include "models/decoder.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/init.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "models/batchnorm_fold.h"
#include "models/macs.h"

namespace mvpose::models {
namespace {

torch::nn::ConvTranspose2d up2(int64_t in, int64_t out, int64_t kernel, bool bias = false) {
  // Output size (h - 1)·2 - 2·padding + kernel + output_padding = 2h for both kernels.
  return torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, out, kernel)
                                        .stride(2)
                                        .padding(1)
                                        .output_padding(kernel == 3 ? 1 : 0)
                                        .bias(bias));
}

// `deconv` (one of up2()'s) with `bn` folded in: the same transposed convolution with a bias.
torch::nn::ConvTranspose2d folded(const torch::nn::ConvTranspose2d& deconv,
                                  const torch::nn::BatchNorm2dImpl& bn) {
  const auto& o = deconv->options;
  return with_weights(up2(o.in_channels(), o.out_channels(), (*o.kernel_size())[0], true),
                      fold_batchnorm(deconv->weight, deconv->bias, bn, 1));
}

// up2()'s transposed convolution `deconv` applied to x as a sub-pixel convolution: output row
// 2m + a (a = 0, 1) sums input rows m + d (d = -1, 0, 1) through kernel row k = a + 1 - 2d, where
// 0 <= k < kernel (so with padding 1, and output padding 1 for kernel 3, the output is 2h). One
// 3x3 convolution computes the four parities (a, b) as channel groups; a pixel shuffle interleaves
// them. The convolution's weights are gathered from the transposed convolution's, so the
// gradients go back to them.
torch::Tensor as_subpixel_convolution(const torch::Tensor& x,
                                      const torch::nn::ConvTranspose2dImpl& deconv) {
  const auto& weight = deconv.weight;  // [in, out, k, k]
  const int64_t in = weight.size(0), out = weight.size(1), kernel = weight.size(2);
  // k for (a, d) in row-major order, as indices into the kernel padded with zeros to 5: 3 and 4
  // stand for "no tap" (3 is a real one for kernel 4: a = 0, d = -1). Gathered by slices, not
  // by an index tensor, which on CUDA would be copied to the device (a sync) at every call.
  constexpr int64_t kTaps[6] = {3, 1, 4, 4, 2, 0};
  const auto gather = [&](const torch::Tensor& t, int64_t dim) {
    std::vector<torch::Tensor> slices;
    for (int64_t k : kTaps) slices.push_back(t.select(dim, k));
    return torch::stack(slices, dim);
  };
  const auto padded = torch::constant_pad_nd(weight, {0, 5 - kernel, 0, 5 - kernel});
  // [in, out, (a, dy), (b, dx)] -> [(out, a, b), in, dy, dx]: pixel_shuffle's channel order.
  const auto subpixel = gather(gather(padded, 2), 3)
                            .view({in, out, 2, 3, 2, 3})
                            .permute({1, 2, 4, 0, 3, 5})
                            .reshape({4 * out, in, 3, 3});
  auto y = torch::pixel_shuffle(torch::conv2d(x, subpixel, {}, 1, 1), 2);
  if (deconv.bias.defined()) y = y + deconv.bias.view({1, -1, 1, 1});
  return y;
}

}  // namespace

void DecoderOptions::check() const {
  if (kernel != 3 && kernel != 4)
    throw Error("decoder.kernel: must be 3 or 4, got " + std::to_string(kernel));
  if (channels < 1) throw Error("decoder.channels: must be positive");
  if (joints < 1) throw Error("joints: must be positive, got " + std::to_string(joints));
  if (in_channels < 1) throw Error("decoder.in_channels: must be positive");
}

DecoderImpl::DecoderImpl(const DecoderOptions& options) : options_(options) {
  options_.check();
  const int64_t c = options_.channels;
  deconv1 = register_module("deconv1", up2(options_.in_channels, c, options_.kernel));
  bn1 = register_module("bn1", torch::nn::BatchNorm2d(c));
  deconv2 = register_module("deconv2", up2(c, c, options_.kernel));
  bn2 = register_module("bn2", torch::nn::BatchNorm2d(c));
  deconv3 = register_module("deconv3", up2(c, c, options_.kernel));
  bn3 = register_module("bn3", torch::nn::BatchNorm2d(c));
  final_layer = register_module("final_layer",
                                torch::nn::Conv2d(torch::nn::Conv2dOptions(c, options_.joints, 1)));
  if (options_.init == DecoderInit::kSmall) {
    // As the "simple baselines" decoder: heatmaps start nearly flat.
    for (auto* weight :
         {&deconv1->weight, &deconv2->weight, &deconv3->weight, &final_layer->weight})
      torch::nn::init::normal_(*weight, 0.0, 1e-3);
  }
  torch::nn::init::zeros_(final_layer->bias);
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& features) {
  namespace F = torch::nn::functional;
  auto x = features;
  const bool subpixel = options_.upsampling == DecoderUpsampling::kSubpixel;
  for (auto [deconv, bn] : {std::pair{deconv1, bn1}, {deconv2, bn2}, {deconv3, bn3}}) {
    const auto up = subpixel ? as_subpixel_convolution(x, *deconv) : deconv(x);
    x = F::relu(folded_ ? up : apply_batchnorm(*bn, up, batchnorm_group));
  }
  return final_layer(x);
}

void DecoderImpl::fold_batchnorm() {
  if (folded_) return;
  eval();
  deconv1 = replace_module("deconv1", folded(deconv1, *bn1));
  deconv2 = replace_module("deconv2", folded(deconv2, *bn2));
  deconv3 = replace_module("deconv3", folded(deconv3, *bn3));
  folded_ = true;
}

int64_t DecoderImpl::macs(int64_t h, int64_t w) const {
  int64_t total = 0;
  for (const auto* deconv : {&deconv1, &deconv2, &deconv3}) {
    int64_t oh = 0, ow = 0;
    total += conv_transpose2d_macs(*deconv, h, w, &oh, &ow);
    h = oh;
    w = ow;
  }
  int64_t oh = 0, ow = 0;
  return total + conv2d_macs(final_layer, h, w, &oh, &ow);
}

}  // namespace mvpose::models
