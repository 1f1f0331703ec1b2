#include "models/fusion.h"

#include <torch/nn/functional/activation.h>
#include <torch/torch.h>

#include "core/error.h"
#include "models/macs.h"

namespace mvpose::models {
namespace {

namespace F = torch::nn::functional;

torch::nn::Conv2d conv1x1(int64_t in, int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1));
}

// Views that are not valid may carry any matrix (zeros, NaN for a missing camera): give them
// [I | 0] so that the FTL stays finite; their features are masked out of the fused code anyway.
torch::Tensor harmless_proj(const torch::Tensor& proj, const torch::Tensor& valid) {
  const auto identity = torch::eye(3, 4, proj.options()).expand_as(proj);
  return torch::where(valid.unsqueeze(-1).unsqueeze(-1), proj, identity);
}

// x: [B, V, C, h, w]; valid: [B, V] -> x with invalid views set to zero (where, not a product,
// so that NaN in a missing view cannot leak).
torch::Tensor mask_views(const torch::Tensor& x, const torch::Tensor& valid) {
  const auto mask = valid.view({valid.size(0), valid.size(1), 1, 1, 1});
  return torch::where(mask, x, torch::zeros_like(x));
}

}  // namespace

void FusionOptions::check() const {
  if (kind == FusionKind::kBaseline) return;
  if (channels < 1 || feature_channels < 1)
    throw Error("channels: must be positive, got " + std::to_string(channels));
  if (views < 1) throw Error("views: must be positive, got " + std::to_string(views));
  // A flattened rotation FTL depends on the map size too: forward() checks it.
  const bool size_dependent =
      ftl.layout == FtlLayout::kFlattened && ftl.transform == FtlTransform::kRotation;
  if (kind == FusionKind::kCanonical && !size_dependent)
    check_ftl_channels(channels, 1, 1, ftl, "channels");
}

FusionImpl::FusionImpl(const FusionOptions& options) : options_(options) {
  options_.check();
  if (options_.kind == FusionKind::kBaseline) return;
  const int64_t c = options_.channels, v = options_.views;
  down = register_module("down", conv1x1(options_.feature_channels, c));
  if (options_.kind == FusionKind::kFusion) {
    fuse1 = register_module("fuse1", conv1x1(v * c, v * c));
    fuse2 = register_module("fuse2", conv1x1(v * c, v * c));
  } else {
    const int64_t cw = code_channels();
    const int64_t in = options_.combine == ViewCombine::kConcat ? v * cw : cw;
    fuse1 = register_module("fuse1", conv1x1(in, cw));
    fuse2 = register_module("fuse2", conv1x1(cw, cw));
  }
  up = register_module("up", conv1x1(c, options_.feature_channels));
}

int64_t FusionImpl::code_channels() const {
  if (options_.kind != FusionKind::kCanonical) return 0;
  return ftl_world_channels(options_.channels, options_.ftl);
}

void FusionImpl::check_views(int64_t views) const {
  if (options_.kind == FusionKind::kFusion && views != options_.views)
    throw Error("model.fusion=fusion is built for model.views=" + std::to_string(options_.views) +
                " views (its convs take V x C channels), got " + std::to_string(views) +
                " views; build it for this camera set or use model.fusion=canonical with "
                "model.ftl.combine=mean");
  if (options_.kind == FusionKind::kCanonical && options_.combine == ViewCombine::kConcat &&
      views != options_.views)
    throw Error("model.ftl.combine=concat fixes the number of views to model.views=" +
                std::to_string(options_.views) + " by construction (the fusion convs take V x " +
                std::to_string(code_channels()) + " channels), got " + std::to_string(views) +
                " views; use model.ftl.combine=mean for other camera sets");
}

FusionOutput FusionImpl::forward(const torch::Tensor& features, const torch::Tensor& proj,
                                 const torch::Tensor& valid) {
  if (features.dim() != 5)
    throw Error("Fusion: features must be [B, V, F, h, w], got " + c10::str(features.sizes()));
  const int64_t b = features.size(0), v = features.size(1), h = features.size(3),
                w = features.size(4);
  if (proj.sizes() != torch::IntArrayRef({b, v, 3, 4}) ||
      valid.sizes() != torch::IntArrayRef({b, v}))
    throw Error("Fusion: proj must be [B, V, 3, 4] and valid [B, V] for features " +
                c10::str(features.sizes()) + ", got " + c10::str(proj.sizes()) + " and " +
                c10::str(valid.sizes()));
  FusionOutput out;
  if (options_.kind == FusionKind::kBaseline) {
    out.features = features;
    return out;
  }
  check_views(v);
  const int64_t c = options_.channels;
  const auto mask = valid.to(torch::kBool);
  auto z = down(features.reshape({b * v, features.size(2), h, w}));  // [B·V, C, h, w]
  if (options_.kind == FusionKind::kFusion) {
    z = mask_views(z.view({b, v, c, h, w}), mask).reshape({b, v * c, h, w});
    z = fuse2(F::relu(fuse1(z)));  // [B, V·C, h, w]
    out.features = up(z.reshape({b * v, c, h, w})).view({b, v, -1, h, w});
    return out;
  }
  check_ftl_channels(c, h, w, options_.ftl, "model.channels");
  const auto cameras = harmless_proj(proj, mask).reshape({b * v, 3, 4});
  auto world = ftl_to_world(z, cameras, options_.ftl);  // Eq. 1: [B·V, Cw, h, w]
  const int64_t cw = world.size(1);
  world = mask_views(world.view({b, v, cw, h, w}), mask);
  torch::Tensor fused;
  if (options_.combine == ViewCombine::kConcat) {
    fused = world.reshape({b, v * cw, h, w});
  } else {
    const auto count = mask.sum(1).clamp_min(1).to(world.scalar_type()).view({b, 1, 1, 1});
    fused = world.sum(1) / count;
  }
  out.p3d = fuse2(F::relu(fuse1(fused)));  // Eq. 2: [B, Cw, h, w]
  out.features = lift(out.p3d, harmless_proj(proj, mask));
  return out;
}

torch::Tensor FusionImpl::lift(const torch::Tensor& p3d, const torch::Tensor& proj) {
  if (options_.kind != FusionKind::kCanonical)
    throw Error("decoding a p_3D code needs model.fusion=canonical (this model is '" +
                std::string(options_.kind == FusionKind::kBaseline ? "baseline" : "fusion") +
                "' and has no camera-independent code)");
  if (p3d.dim() != 4 || p3d.size(1) != code_channels() || proj.dim() != 4 ||
      proj.size(0) != p3d.size(0) || proj.size(2) != 3 || proj.size(3) != 4)
    throw Error("Fusion::lift: p3d must be [B, " + std::to_string(code_channels()) +
                ", h, w] and proj [B, V, 3, 4], got " + c10::str(p3d.sizes()) + " and " +
                c10::str(proj.sizes()));
  const int64_t b = p3d.size(0), v = proj.size(1), h = p3d.size(2), w = p3d.size(3);
  // Every view is decoded from the same code, seen through its own camera (Eq. 3).
  const auto code = p3d.unsqueeze(1).expand({b, v, p3d.size(1), h, w}).reshape({b * v, -1, h, w});
  const auto view = ftl_to_view(code, proj.reshape({b * v, 3, 4}), options_.ftl);
  return up(view).view({b, v, -1, h, w});
}

int64_t FusionImpl::macs(int64_t views, int64_t h, int64_t w) const {
  if (options_.kind == FusionKind::kBaseline) return 0;
  int64_t oh = 0, ow = 0;
  int64_t total = views * (conv2d_macs(down, h, w, &oh, &ow) + conv2d_macs(up, h, w, &oh, &ow));
  return total + conv2d_macs(fuse1, h, w, &oh, &ow) + conv2d_macs(fuse2, h, w, &oh, &ow);
}

}  // namespace mvpose::models
