#include "models/multiview_pose.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::models {
namespace {

// The encoder's output stride: input crops must be whole multiples of it.
constexpr int64_t kEncoderStride = 32;

}  // namespace

void ModelOptions::validate() const {
  backbone.validate();
  if (input_size < kEncoderStride || input_size % kEncoderStride != 0)
    throw Error(
        "model.input_size: must be a positive multiple of 32 (the encoder's output "
        "stride), got " +
        std::to_string(input_size));
  if (joints < 1) throw Error("model.joints: must be positive, got " + std::to_string(joints));
  if (soft_argmax.beta <= 0)
    throw Error("model.soft_argmax.beta: must be positive, got " +
                std::to_string(soft_argmax.beta));
  fusion.validate();
  decoder.validate();
  if (fusion.kind == FusionKind::kCanonical) {
    const int64_t side = input_size / kEncoderStride;
    check_ftl_channels(fusion.channels, side, side, fusion.ftl, "model.channels");
  }
}

void declare_model_options(core::Schema& schema, const std::string& prefix) {
  const ModelOptions d;
  declare_resnet_options(schema, prefix + ".backbone");
  schema
      .add_string(prefix + ".fusion", "canonical", "fusion module: baseline|fusion|canonical",
                  {"baseline", "fusion", "canonical"})
      .add_int(prefix + ".channels", d.fusion.channels, "fusion code width C (paper: 300)")
      .add_int(prefix + ".views", d.fusion.views,
               "views the fusion module is built for (fusion; canonical with ftl.combine=concat)")
      .add_string(prefix + ".ftl.layout", "per_position",
                  "FTL points: per_position (channel triplets per cell) | flattened",
                  {"per_position", "flattened"})
      .add_string(prefix + ".ftl.transform", "rotation",
                  "FTL matrices: rotation (R^T, R) | pseudo_inverse (P^+, P)",
                  {"rotation", "pseudo_inverse"})
      .add_string(prefix + ".ftl.normalisation", "frobenius",
                  "scale of P for pseudo_inverse: frobenius (metres, unit norm) | intrinsics "
                  "(K^-1 P = [R|t], metres)",
                  {"frobenius", "intrinsics"})
      .add_string(prefix + ".ftl.combine", "concat",
                  "canonical: concat world features (paper; V fixed) | mean over valid views",
                  {"concat", "mean"})
      .add_int(prefix + ".decoder.channels", d.decoder.channels, "decoder width")
      .add_int(prefix + ".decoder.kernel", d.decoder.kernel, "transposed conv kernel: 3|4")
      .add_string(prefix + ".decoder.init", d.decoder.init == DecoderInit::kSmall ? "small" : "standard",
                  "decoder weights: small (normal, std 1e-3) | standard (LibTorch's)",
                  {"small", "standard"})
      .add_int(prefix + ".joints", d.joints, "number of joints K")
      .add_int(prefix + ".input_size", d.input_size, "input crop side in pixels (multiple of 32)")
      .add_string(prefix + ".soft_argmax.normalisation", "softmax",
                  "heatmap to distribution: softmax (of beta x heatmap) | relu",
                  {"softmax", "relu"})
      .add_float(prefix + ".soft_argmax.beta", d.soft_argmax.beta, "softmax multiplier beta")
      .add_bool(prefix + ".heatmap_confidence", d.heatmap_confidence,
                "weight DLT views by heatmap confidence too (not only the validity mask)")
      .add_string(prefix + ".triangulation", d.triangulation,
                  "DLT solver: sii (paper, shifted inverse iterations) | svd", {"sii", "svd"});
  geometry::declare_dlt_options(schema, prefix + ".dlt");
}

ModelOptions model_options_from(const core::Config& config, const std::string& prefix) {
  ModelOptions options;
  options.backbone = resnet_options_from(config, prefix + ".backbone");
  options.fusion.kind = parse_fusion_kind(config.get_string(prefix + ".fusion"));
  options.fusion.channels = config.get_int(prefix + ".channels");
  options.fusion.views = config.get_int(prefix + ".views");
  options.fusion.combine = parse_view_combine(config.get_string(prefix + ".ftl.combine"));
  options.fusion.ftl.layout = parse_ftl_layout(config.get_string(prefix + ".ftl.layout"));
  options.fusion.ftl.transform = parse_ftl_transform(config.get_string(prefix + ".ftl.transform"));
  options.fusion.ftl.normalisation =
      parse_ftl_normalisation(config.get_string(prefix + ".ftl.normalisation"));
  options.decoder.channels = config.get_int(prefix + ".decoder.channels");
  options.decoder.kernel = config.get_int(prefix + ".decoder.kernel");
  options.decoder.init = parse_decoder_init(config.get_string(prefix + ".decoder.init"));
  options.joints = config.get_int(prefix + ".joints");
  options.input_size = config.get_int(prefix + ".input_size");
  options.soft_argmax.normalisation =
      parse_heatmap_normalisation(config.get_string(prefix + ".soft_argmax.normalisation"));
  options.soft_argmax.beta = config.get_float(prefix + ".soft_argmax.beta");
  options.heatmap_confidence = config.get_bool(prefix + ".heatmap_confidence");
  options.triangulation = config.get_string(prefix + ".triangulation");
  options.dlt = geometry::dlt_options_from(config, prefix + ".dlt");
  options.validate();
  return options;
}

MultiViewPoseImpl::MultiViewPoseImpl(ModelOptions options) : options_(std::move(options)) {
  options_.validate();
  encoder = register_module("encoder", ResNet(options_.backbone));
  options_.fusion.feature_channels = encoder->out_channels();
  options_.decoder.in_channels = encoder->out_channels();
  options_.decoder.joints = options_.joints;
  fusion = register_module("fusion", Fusion(options_.fusion));
  decoder = register_module("decoder", Decoder(options_.decoder));
}

void MultiViewPoseImpl::decode_features(const torch::Tensor& features, ModelOutput* out) {
  const int64_t b = features.size(0), v = features.size(1);
  const auto heatmaps =
      decoder(features.reshape({b * v, features.size(2), features.size(3), features.size(4)}));
  const int64_t size = features.size(3) * kEncoderStride;
  const auto result =
      soft_argmax(heatmaps, size, features.size(4) * kEncoderStride, options_.soft_argmax);
  out->heatmaps = heatmaps.view({b, v, heatmaps.size(1), heatmaps.size(2), heatmaps.size(3)});
  out->joints_2d = result.joints.view({b, v, -1, 2});
  out->confidence = result.confidence.view({b, v, -1});
}

ModelOutput MultiViewPoseImpl::forward(const torch::Tensor& images, const torch::Tensor& proj,
                                       const torch::Tensor& valid) {
  if (images.dim() != 5 || images.size(2) != 3)
    throw Error("MultiViewPose: images must be [B, V, 3, H, W], got " + c10::str(images.sizes()));
  const int64_t b = images.size(0), v = images.size(1), h = images.size(3), w = images.size(4);
  if (h % kEncoderStride != 0 || w % kEncoderStride != 0)
    throw Error("MultiViewPose: image size " + std::to_string(h) + "x" + std::to_string(w) +
                " is not a multiple of 32 (the encoder's output stride); crop to model.input_size");
  if (proj.sizes() != torch::IntArrayRef({b, v, 3, 4}) ||
      valid.sizes() != torch::IntArrayRef({b, v}))
    throw Error("MultiViewPose: proj must be [B, V, 3, 4] and valid [B, V] for images " +
                c10::str(images.sizes()) + ", got " + c10::str(proj.sizes()) + " and " +
                c10::str(valid.sizes()));
  const auto features = encoder(images.reshape({b * v, 3, h, w}));
  const auto fused = fusion(
      features.view({b, v, features.size(1), features.size(2), features.size(3)}), proj, valid);
  ModelOutput out;
  out.p3d = fused.p3d;
  decode_features(fused.features, &out);

  // DLT per joint: points [B, K, V, 2], cameras [B, K, V, 3, 4], weights [B, K, V].
  const int64_t k = out.joints_2d.size(2);
  auto weight = valid.to(out.joints_2d.scalar_type()).unsqueeze(1).expand({b, k, v});
  if (options_.heatmap_confidence) weight = weight * out.confidence.permute({0, 2, 1});
  const auto points = out.joints_2d.permute({0, 2, 1, 3});
  const auto cameras = proj.to(points.scalar_type()).unsqueeze(1).expand({b, k, v, 3, 4});
  out.joints_3d = options_.triangulation == "svd"
                      ? geometry::dlt_svd(points, cameras, weight, options_.dlt)
                      : geometry::dlt_sii(points, cameras, weight, options_.dlt);
  return out;
}

torch::Tensor MultiViewPoseImpl::decode(const torch::Tensor& p3d, const torch::Tensor& proj) {
  ModelOutput out;
  decode_features(fusion->lift(p3d, proj), &out);
  return out.joints_2d;
}

int64_t MultiViewPoseImpl::macs(int64_t views, int64_t size) const {
  const int64_t side = size / kEncoderStride;
  return views * (encoder->macs(size, size) + decoder->macs(side, side)) +
         fusion->macs(views, side, side);
}

}  // namespace mvpose::models
