#pragma once

// The three fusion modules of the paper (supplementary, "Architectures"), between the shared
// encoder and the shared decoder, acting on the encoder's [B, V, 2048, h, w] features:
//   baseline:  none; every view is decoded alone.
//   fusion:    1x1 conv 2048 -> C per view, concatenate views (V·C), two 1x1 convs -> V·C,
//              split per view, 1x1 conv C -> 2048. Tied to its number of views V.
//   canonical: 1x1 conv 2048 -> C per view, FTL with each camera's inverse into the world frame
//              (Eq. 1), concatenate (or average over views), two 1x1 convs -> one shared code
//              p_3D (Eq. 2), FTL with each camera back to its view (Eq. 3), 1x1 conv C -> 2048.

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <string>

#include "core/enum_names.h"
#include "models/ftl.h"

namespace mvpose::models {

enum class FusionKind { kBaseline, kFusion, kCanonical };
/// How canonical fusion combines the world-frame features of the views.
enum class ViewCombine {
  /// The paper's: concatenate, so the fusion convs take V x Cw channels and V is fixed.
  kConcat,
  /// Mean over the valid views: symmetric in the views, so any camera set works at test time.
  kMean,
};

constexpr core::EnumName<FusionKind> kFusionKindNames[] = {{FusionKind::kBaseline, "baseline"},
                                                           {FusionKind::kFusion, "fusion"},
                                                           {FusionKind::kCanonical, "canonical"}};
constexpr const auto& enum_names(FusionKind) { return kFusionKindNames; }
/// The method as the paper's tables name it ("canonical fusion" for canonical).
inline std::string paper_name(FusionKind kind) {
  return kind == FusionKind::kCanonical ? "canonical fusion" : std::string(core::enum_name(kind));
}
constexpr core::EnumName<ViewCombine> kViewCombineNames[] = {{ViewCombine::kConcat, "concat"},
                                                             {ViewCombine::kMean, "mean"}};
constexpr const auto& enum_names(ViewCombine) { return kViewCombineNames; }

struct FusionOptions {
  /// Which of the paper's three modules.
  FusionKind kind = FusionKind::kCanonical;
  /// Channels of the encoder features (2048 for ResNet-50/101/152, 512 for 18/34).
  int64_t feature_channels = 2048;
  /// Width C of the per-view code (the paper's 300); a multiple of 3 for the FTL.
  int64_t channels = 300;
  /// Number of views V the module is built for (fusion, and canonical with kConcat).
  int64_t views = 4;
  /// Canonical only: concatenate (the paper) or average the world-frame features.
  ViewCombine combine = ViewCombine::kConcat;
  /// Canonical only: the feature transform layers.
  FtlOptions ftl;

  /// True when the weights fix the number of views: fusion, and canonical with kConcat.
  bool tied_to_views() const {
    return kind == FusionKind::kFusion ||
           (kind == FusionKind::kCanonical && combine == ViewCombine::kConcat);
  }
  /// Throws mvpose::Error naming the key (relative to model.*) that is wrong.
  void check() const;
};

struct FusionOutput {
  torch::Tensor features;  ///< [B, V, feature_channels, h, w] per-view features for the decoder
  torch::Tensor p3d;       ///< [B, Cw, h, w] canonical only (undefined otherwise)
};

class FusionImpl : public torch::nn::Module {
 public:
  explicit FusionImpl(const FusionOptions& options = {});
  // features: [B, V, F, h, w]; proj: [B, V, 3, 4] crop pixels; valid: [B, V] bool.
  // Invalid views contribute nothing to the fused code (their own outputs are still produced).
  FusionOutput forward(const torch::Tensor& features, const torch::Tensor& proj,
                       const torch::Tensor& valid);
  /// Canonical only: p3d [B, Cw, h, w] seen by any cameras proj [B, V', 3, 4] (seen in training
  /// or not) -> [B, V', F, h, w] features for the decoder (Eq. 3, then the lift to F channels).
  torch::Tensor lift(const torch::Tensor& p3d, const torch::Tensor& proj);
  /// Channels of p_3D (ftl_world_channels(C)); 0 unless canonical.
  int64_t code_channels() const;
  /// Multiply-accumulates of the 1x1 convs for one set of `views` views at h x w.
  int64_t macs(int64_t views, int64_t h, int64_t w) const;
  const FusionOptions& options() const { return options_; }

  torch::nn::Conv2d down{nullptr}, fuse1{nullptr}, fuse2{nullptr}, up{nullptr};

 private:
  void check_views(int64_t views) const;
  FusionOptions options_;
};
TORCH_MODULE(Fusion);

}  // namespace mvpose::models
