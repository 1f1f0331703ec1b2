#include "models/multiview_pose.h"

#include <torch/torch.h>

#include "core/error.h"
#include "core/options.h"
#include "models/batchnorm_fold.h"

namespace mvpose::models {
namespace {

// The encoder's output stride: input crops must be whole multiples of it.
constexpr int64_t kEncoderStride = 32;

}  // namespace

void check_input_size(int64_t input_size, const std::string& key) {
  if (input_size < kEncoderStride || input_size % kEncoderStride != 0)
    throw Error(key + ": must be a positive multiple of 32 (the encoder's output stride), got " +
                std::to_string(input_size));
}

void ModelOptions::check() const {
  core::check_options(backbone, "backbone");
  check_input_size(input_size, "input_size");
  if (joints < 1) throw Error("joints: must be positive, got " + std::to_string(joints));
  if (soft_argmax.beta <= 0)
    throw Error("soft_argmax.beta: must be positive, got " + std::to_string(soft_argmax.beta));
  core::check_options(dlt, "dlt");
  if (pretrained_decoder && backbone.weights.empty())
    throw Error(
        "decoder.pretrained: needs backbone.weights (a pose_resnet file with deconv_layers and "
        "final_layer)");
  fusion.check();
  decoder.check();
  if (fusion.kind == FusionKind::kCanonical) {
    const int64_t side = input_size / kEncoderStride;
    check_ftl_channels(fusion.channels, side, side, fusion.ftl, "channels");
  }
}

MultiViewPoseImpl::MultiViewPoseImpl(ModelOptions options) : options_(std::move(options)) {
  options_.check();
  // The weights file is read once the whole network exists: a pose_resnet file also holds the
  // decoder's.
  ResNetOptions encoder_options = options_.backbone;
  encoder_options.weights.clear();
  encoder = register_module("encoder", ResNet(encoder_options));
  options_.fusion.feature_channels = encoder->out_channels();
  options_.decoder.in_channels = encoder->out_channels();
  options_.decoder.joints = options_.joints;
  fusion = register_module("fusion", Fusion(options_.fusion));
  decoder = register_module("decoder", Decoder(options_.decoder));
  if (!options_.backbone.weights.empty()) {
    pretrained_ = load_pretrained(*this, options_.backbone.weights, options_.pretrained_decoder);
  }
}

void MultiViewPoseImpl::decode_features(const torch::Tensor& features, ModelOutput* out,
                                        const PartMarker& mark) {
  const int64_t b = features.size(0), v = features.size(1);
  const auto heatmaps =
      decoder(features.reshape({b * v, features.size(2), features.size(3), features.size(4)}));
  if (mark) mark("decoder");
  const int64_t size = features.size(3) * kEncoderStride;
  const auto result =
      soft_argmax(heatmaps, size, features.size(4) * kEncoderStride, options_.soft_argmax);
  if (mark) mark("soft_argmax");
  out->heatmaps = heatmaps.view({b, v, heatmaps.size(1), heatmaps.size(2), heatmaps.size(3)});
  out->joints_2d = result.joints.view({b, v, -1, 2});
  out->confidence = result.confidence.view({b, v, -1});
}

ModelOutput MultiViewPoseImpl::forward(const torch::Tensor& images, const torch::Tensor& proj,
                                       const torch::Tensor& valid, const PartMarker& mark) {
  if (images.dim() != 5 || images.size(2) != 3)
    throw Error("MultiViewPose: images must be [B, V, 3, H, W], got " + c10::str(images.sizes()));
  const int64_t b = images.size(0), v = images.size(1), h = images.size(3), w = images.size(4);
  if (h % kEncoderStride != 0 || w % kEncoderStride != 0)
    throw Error("MultiViewPose: image size " + std::to_string(h) + "x" + std::to_string(w) +
                " is not a multiple of 32 (the encoder's output stride); crop to data.input_size");
  if (proj.sizes() != torch::IntArrayRef({b, v, 3, 4}) ||
      valid.sizes() != torch::IntArrayRef({b, v}))
    throw Error("MultiViewPose: proj must be [B, V, 3, 4] and valid [B, V] for images " +
                c10::str(images.sizes()) + ", got " + c10::str(proj.sizes()) + " and " +
                c10::str(valid.sizes()));
  const auto features = encoder(images.reshape({b * v, 3, h, w}));
  if (mark) mark("encoder");
  const auto fused = fusion(
      features.view({b, v, features.size(1), features.size(2), features.size(3)}), proj, valid);
  if (mark) mark("fusion");
  ModelOutput out;
  out.p3d = fused.p3d;
  decode_features(fused.features, &out, mark);

  // DLT per joint: points [B, K, V, 2], cameras [B, K, V, 3, 4], weights [B, K, V].
  const int64_t k = out.joints_2d.size(2);
  auto weight = valid.to(out.joints_2d.scalar_type()).unsqueeze(1).expand({b, k, v});
  if (options_.heatmap_confidence) weight = weight * out.confidence.permute({0, 2, 1});
  const auto points = out.joints_2d.permute({0, 2, 1, 3});
  const auto cameras = proj.to(points.scalar_type()).unsqueeze(1).expand({b, k, v, 3, 4});
  out.joints_3d = geometry::dlt(options_.triangulation, points, cameras, weight, options_.dlt);
  if (mark) mark("dlt");
  return out;
}

torch::Tensor MultiViewPoseImpl::decode(const torch::Tensor& p3d, const torch::Tensor& proj) {
  ModelOutput out;
  decode_features(fusion->lift(p3d, proj), &out);
  return out.joints_2d;
}

void MultiViewPoseImpl::fold_batchnorm() {
  eval();
  encoder->fold_batchnorm();
  decoder->fold_batchnorm();
  folded_ = true;
}

void MultiViewPoseImpl::train(bool on) {
  refuse_training_when_folded(folded_, on, "model");
  torch::nn::Module::train(on);
}

int64_t MultiViewPoseImpl::macs(int64_t views, int64_t size) const {
  const int64_t side = size / kEncoderStride;
  return views * (encoder->macs(size, size) + decoder->macs(side, side)) +
         fusion->macs(views, side, side);
}

}  // namespace mvpose::models
