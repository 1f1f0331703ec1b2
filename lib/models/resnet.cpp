#include "models/resnet.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/pooling.h>
#include <torch/nn/init.h>
#include <torch/serialize.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <set>

#include "core/error.h"
#include "core/tensor_file.h"
#include "models/batchnorm_fold.h"
#include "models/macs.h"
#include "models/replica_batchnorm.h"
#include "models/state_dict.h"

namespace mvpose::models {
namespace {

namespace F = torch::nn::functional;

torch::nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, bool bias = false) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, kernel)
                               .stride(stride)
                               .padding((kernel - 1) / 2)
                               .bias(bias));
}

// `c` (one of conv()'s) with `bn` folded in: the same convolution with a bias.
torch::nn::Conv2d folded(const torch::nn::Conv2d& c, const torch::nn::BatchNorm2dImpl& bn) {
  const auto& o = c->options;
  return with_weights(conv(o.in_channels(), o.out_channels(), (*o.kernel_size())[0],
                           (*o.stride())[0], /*bias=*/true),
                      fold_batchnorm(c->weight, c->bias, bn, 0));
}

// torchvision's downsample shortcut: a strided 1x1 conv and a BatchNorm, registered as
// downsample.0 / downsample.1, only where the block changes resolution or width.
torch::nn::Sequential make_downsample(int64_t in, int64_t out, int64_t stride) {
  if (stride == 1 && in == out) return nullptr;
  return torch::nn::Sequential(conv(in, out, 1, stride), torch::nn::BatchNorm2d(out));
}

// A convolution and its BatchNorm, or the convolution alone once the BatchNorm is folded into it.
torch::Tensor conv_bn(torch::nn::Conv2d& conv, torch::nn::BatchNorm2d& bn, bool folded,
                      const torch::Tensor& x,
                      const std::shared_ptr<const core::ReplicaGroup>& group) {
  return folded ? conv(x) : apply_batchnorm(*bn, conv(x), group);
}

// The block's shortcut: the input itself, the downsample pair, or its folded convolution.
torch::Tensor shortcut(torch::nn::Sequential& downsample, torch::nn::Conv2d& folded_downsample,
                       bool folded, const torch::Tensor& x,
                       const std::shared_ptr<const core::ReplicaGroup>& group) {
  if (downsample.is_empty()) return x;
  if (folded) return folded_downsample(x);
  return apply_batchnorm(*std::dynamic_pointer_cast<torch::nn::BatchNorm2dImpl>(downsample->ptr(1)),
                         downsample->ptr<torch::nn::Conv2dImpl>(0)->forward(x), group);
}

// The folded convolution of a downsample pair (downsample.0, downsample.1).
torch::nn::Conv2d folded_downsample(const torch::nn::Sequential& downsample) {
  return folded(torch::nn::Conv2d(downsample->ptr<torch::nn::Conv2dImpl>(0)),
                *std::dynamic_pointer_cast<torch::nn::BatchNorm2dImpl>(downsample->ptr(1)));
}

int64_t downsample_macs(const torch::nn::Sequential& downsample, int64_t h, int64_t w) {
  if (downsample.is_empty()) return 0;
  int64_t oh = 0, ow = 0;
  return conv2d_macs(torch::nn::Conv2d(downsample->ptr<torch::nn::Conv2dImpl>(0)), h, w, &oh, &ow);
}

struct DepthSpec {
  bool bottleneck;
  std::vector<int64_t> blocks;
};

DepthSpec depth_spec(int64_t depth) {
  switch (depth) {
    case 18:
      return {false, {2, 2, 2, 2}};
    case 34:
      return {false, {3, 4, 6, 3}};
    case 50:
      return {true, {3, 4, 6, 3}};
    case 101:
      return {true, {3, 4, 23, 3}};
    case 152:
      return {true, {3, 8, 36, 3}};
    default:
      throw Error("depth: unknown ResNet depth " + std::to_string(depth) +
                  " (use 18, 34, 50, 101 or 152)");
  }
}

}  // namespace

void ResNetOptions::check() const {
  depth_spec(depth);
  if (width < 8 || width % 8 != 0)
    throw Error("width must be a positive multiple of 8 (torchvision: 64), got " +
                std::to_string(width));
}

ResidualBlockImpl::ResidualBlockImpl(int64_t in_channels, int64_t planes, int64_t stride,
                                     bool bottleneck) {
  struct Stage {
    int64_t in, out, kernel, stride;
  };
  const int64_t out_channels = planes * expansion(bottleneck);
  const std::vector<Stage> stages =
      bottleneck ? std::vector<Stage>{{in_channels, planes, 1, 1},
                                      {planes, planes, 3, stride},
                                      {planes, out_channels, 1, 1}}
                 : std::vector<Stage>{{in_channels, planes, 3, stride}, {planes, planes, 3, 1}};
  for (size_t i = 0; i < stages.size(); ++i) {
    const Stage& stage = stages[i];
    const std::string number = std::to_string(i + 1);
    convs.push_back(
        register_module("conv" + number, conv(stage.in, stage.out, stage.kernel, stage.stride)));
    bns.push_back(register_module("bn" + number, torch::nn::BatchNorm2d(stage.out)));
  }
  downsample = make_downsample(in_channels, out_channels, stride);
  if (!downsample.is_empty()) register_module("downsample", downsample);
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = x;
  for (size_t i = 0; i < convs.size(); ++i) {
    y = conv_bn(convs[i], bns[i], folded_, y, batchnorm_group);
    if (i + 1 < convs.size()) y = F::relu(y);
  }
  return F::relu(y + shortcut(downsample, downsample_folded, folded_, x, batchnorm_group));
}

void ResidualBlockImpl::fold_batchnorm() {
  if (folded_) return;
  for (size_t i = 0; i < convs.size(); ++i)
    convs[i] = replace_module("conv" + std::to_string(i + 1), folded(convs[i], *bns[i]));
  if (!downsample.is_empty())
    downsample_folded = register_module("downsample_folded", folded_downsample(downsample));
  folded_ = true;
}

int64_t ResidualBlockImpl::macs(int64_t h, int64_t w, int64_t* out_h, int64_t* out_w) const {
  int64_t total = downsample_macs(downsample, h, w);
  for (const auto& convolution : convs) {
    total += conv2d_macs(convolution, h, w, out_h, out_w);
    h = *out_h;
    w = *out_w;
  }
  return total;
}

ResNetImpl::ResNetImpl(const ResNetOptions& options) : options_(options) {
  options.check();
  const DepthSpec spec = depth_spec(options.depth);
  conv1 = register_module("conv1", conv(3, options.width, 7, 2));
  bn1 = register_module("bn1", torch::nn::BatchNorm2d(options.width));
  int64_t in_channels = options.width;
  torch::nn::Sequential* layers[] = {&layer1, &layer2, &layer3, &layer4};
  for (int64_t stage = 0; stage < 4; ++stage) {
    const int64_t planes = options.width << stage;
    torch::nn::Sequential layer;
    for (int64_t block = 0; block < spec.blocks[stage]; ++block) {
      const int64_t stride = (stage > 0 && block == 0) ? 2 : 1;
      layer->push_back(ResidualBlock(in_channels, planes, stride, spec.bottleneck));
      in_channels = planes * ResidualBlockImpl::expansion(spec.bottleneck);
    }
    *layers[stage] = register_module("layer" + std::to_string(stage + 1), layer);
  }
  out_channels_ = in_channels;

  // torchvision's initialisation, so that a randomly initialised encoder behaves like theirs.
  for (auto& module : modules(/*include_self=*/false)) {
    if (auto* c = module->as<torch::nn::Conv2dImpl>()) {
      torch::nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    } else if (auto* b = module->as<torch::nn::BatchNorm2dImpl>()) {
      torch::nn::init::ones_(b->weight);
      torch::nn::init::zeros_(b->bias);
    }
  }
  // An encoder loaded from torchvision carries no classifier: fc.* is skipped on purpose.
  if (!options.weights.empty()) load_state_dict(*this, options.weights, {"fc."});
  train(is_training());
}

torch::Tensor ResNetImpl::forward(const torch::Tensor& images) {
  if (images.dim() != 4 || images.size(1) != 3)
    throw Error("ResNet: images must be [N, 3, H, W], got " + c10::str(images.sizes()));
  const torch::Tensor input =
      channels_last_ ? images.contiguous(at::MemoryFormat::ChannelsLast) : images;
  auto x = F::relu(conv_bn(conv1, bn1, folded_, input, batchnorm_group));
  x = F::max_pool2d(x, F::MaxPool2dFuncOptions(3).stride(2).padding(1));
  x = layer4->forward(layer3->forward(layer2->forward(layer1->forward(x))));
  return channels_last_ ? x.contiguous() : x;
}

void ResNetImpl::use_channels_last() {
  torch::NoGradGuard no_grad;
  for (auto& p : parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
  channels_last_ = true;
}

int64_t ResNetImpl::macs(int64_t h, int64_t w) const {
  int64_t oh = 0, ow = 0;
  int64_t total = conv2d_macs(conv1, h, w, &oh, &ow);
  // Max pooling (3x3, stride 2, padding 1) halves the size, rounding up.
  h = (oh + 1) / 2;
  w = (ow + 1) / 2;
  for (const auto* layer : {&layer1, &layer2, &layer3, &layer4}) {
    for (const auto& block : (*layer)->children()) {
      total += block->as<ResidualBlockImpl>()->macs(h, w, &oh, &ow);
      h = oh;
      w = ow;
    }
  }
  return total;
}

void ResNetImpl::train(bool on) {
  refuse_training_when_folded(folded_, on, "encoder");
  torch::nn::Module::train(on);
  if (!options_.frozen_bn) return;
  for (auto& module : modules(/*include_self=*/false))
    if (module->as<torch::nn::BatchNorm2dImpl>()) module->eval();
}

void ResNetImpl::fold_batchnorm() {
  if (folded_) return;
  eval();
  conv1 = replace_module("conv1", folded(conv1, *bn1));
  for (const auto* layer : {&layer1, &layer2, &layer3, &layer4}) {
    for (const auto& block : (*layer)->children()) block->as<ResidualBlockImpl>()->fold_batchnorm();
  }
  folded_ = true;
}

}  // namespace mvpose::models
