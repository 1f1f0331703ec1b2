#pragma once

// models::MultiViewPose: the whole network of Remelli et al. 2020 (Fig. 2): shared encoder ->
// fusion (baseline | fusion | canonical) -> shared decoder -> soft-argmax -> DLT-SII.

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "geometry/triangulation.h"
#include "models/decoder.h"
#include "models/fusion.h"
#include "models/pretrained.h"
#include "models/resnet.h"
#include "models/soft_argmax.h"

namespace mvpose::models {

struct ModelOptions {
  /// The encoder (feature channels follow from its depth).
  ResNetOptions backbone;
  /// The fusion module; its feature_channels are set from the backbone.
  FusionOptions fusion;
  /// The decoder; its in_channels and joints are set from the backbone and `joints`.
  DecoderOptions decoder;
  /// Turning heatmaps into 2D joints.
  SoftArgmaxOptions soft_argmax;
  /// Take the decoder's weights from model.backbone.weights too (a pose_resnet file: its
  /// deconv_layers and final_layer; models/pretrained.h).
  bool pretrained_decoder = false;
  /// Number of joints K.
  int64_t joints = 17;
  /// Side of the square input crops in pixels (a multiple of 32: the encoder's output stride).
  /// Not a model.* key: a run's crops are data.input_size (train::model_options).
  int64_t input_size = 256;
  /// Weight each view's two DLT rows by the heatmap confidence as well as the validity mask.
  bool heatmap_confidence = false;
  /// The triangulation layer: the paper's shifted inverse iterations, or the smallest right
  /// singular vector (its backward is NaN when singular values repeat).
  geometry::DltMethod triangulation = geometry::DltMethod::kSii;
  geometry::DltOptions dlt;

  /// The model.* keys: the fusion module's and the decoder's fields sit directly under model.*
  /// (model.fusion is the kind, model.channels its code width), as the paper names them.
  template <typename Binder>
  void bind(Binder& b) {
    b.section("backbone", backbone);
    b("fusion", fusion.kind, "fusion module: baseline|fusion|canonical");
    b("channels", fusion.channels, "fusion code width C (paper: 300)");
    b("views", fusion.views,
      "views the fusion module is built for (fusion; canonical with ftl.combine=concat); "
      "0 in a training config: the training split's");
    b("ftl.layout", fusion.ftl.layout,
      "FTL points: per_position (channel triplets per cell) | flattened");
    b("ftl.transform", fusion.ftl.transform,
      "FTL matrices: rotation (R^T, R) | pseudo_inverse (P^+, P)");
    b("ftl.normalisation", fusion.ftl.normalisation,
      "scale of P for pseudo_inverse: frobenius (metres, unit norm) | intrinsics "
      "(K^-1 P = [R|t], metres)");
    b("ftl.combine", fusion.combine,
      "canonical: concat world features (paper; V fixed) | mean over valid views");
    b("decoder.channels", decoder.channels, "decoder width");
    b("decoder.kernel", decoder.kernel, "transposed conv kernel: 3|4");
    b("decoder.init", decoder.init,
      "decoder weights: small (normal, std 1e-3) | standard (LibTorch's)");
    b("decoder.upsampling", decoder.upsampling,
      "transposed convs computed as: subpixel (3x3 conv + pixel shuffle, faster on CPU) | "
      "transposed (LibTorch's); the same weights and function");
    b("decoder.pretrained", pretrained_decoder,
      "decoder weights from model.backbone.weights too (a pose_resnet file)");
    b("joints", joints, "number of joints K");
    b("soft_argmax.normalisation", soft_argmax.normalisation,
      "heatmap to distribution: softmax (of beta x heatmap) | relu");
    b("soft_argmax.beta", soft_argmax.beta, "softmax multiplier beta");
    b("heatmap_confidence", heatmap_confidence,
      "weight DLT views by heatmap confidence too (not only the validity mask)");
    b("triangulation", triangulation, "DLT solver: sii (paper, shifted inverse iterations) | svd");
    b.section("dlt", dlt);
  }
  /// Throws mvpose::Error naming the key (relative to model.*) that is wrong.
  void check() const;
};

/// Throws mvpose::Error("<key>: must be a positive multiple of 32 ...") unless `input_size` is a
/// crop side the encoder takes whole.
void check_input_size(int64_t input_size, const std::string& key);

struct ModelOutput {
  torch::Tensor heatmaps;    ///< [B, V, K, h, w] raw heatmaps, h = H / 4
  torch::Tensor joints_2d;   ///< [B, V, K, 2] crop pixels of the input images
  torch::Tensor confidence;  ///< [B, V, K] largest heatmap cell probability
  torch::Tensor joints_3d;   ///< [B, K, 3] world units of proj; NaN with fewer than 2 valid views
  torch::Tensor p3d;         ///< [B, Cw, H / 32, W / 32] canonical only (undefined otherwise)
};

/// Called at the end of each part of a forward pass with the part's name (encoder, fusion,
/// decoder, soft_argmax, dlt): how `mvpose bench train` times the parts.
using PartMarker = std::function<void(const char* part)>;

class MultiViewPoseImpl : public torch::nn::Module {
 public:
  explicit MultiViewPoseImpl(ModelOptions options = {});
  // images: [B, V, 3, H, W] ImageNet-normalised; proj: [B, V, 3, 4] P = K [R | t] in crop pixels
  // of these images; valid: [B, V] bool (false: the view is missing and ignored).
  ModelOutput forward(const torch::Tensor& images, const torch::Tensor& proj,
                      const torch::Tensor& valid, const PartMarker& mark = {});
  /// Canonical only: p3d [B, Cw, h, w] seen by cameras proj [B, V', 3, 4] (any cameras, crop
  /// pixels of H = 32h crops) -> joints_2d [B, V', K, 2] in those crops.
  torch::Tensor decode(const torch::Tensor& p3d, const torch::Tensor& proj);
  /// Multiply-accumulates of all convolutions for one set of `views` size x size crops.
  int64_t macs(int64_t views, int64_t size) const;
  /// Folds the encoder's and the decoder's BatchNorm into their convolutions (batchnorm_fold.h):
  /// the same outputs to rounding, faster; eval mode, and training it afterwards is an error.
  void fold_batchnorm();
  /// The encoder on channels-last activations (ResNetImpl::use_channels_last): faster on CPUs.
  void use_channels_last() { encoder->use_channels_last(); }
  /// Refuses train mode once folded.
  void train(bool on = true) override;
  const ModelOptions& options() const { return options_; }
  /// Where the tensors of model.backbone.weights went; empty when it names no file.
  const std::optional<PretrainedReport>& pretrained() const { return pretrained_; }

  ResNet encoder{nullptr};
  Fusion fusion{nullptr};
  Decoder decoder{nullptr};

 private:
  // features: [B, V, F, h, w] -> out's heatmaps [B, V, K, 8h, 8w], joints_2d [B, V, K, 2] and
  // confidence [B, V, K]
  void decode_features(const torch::Tensor& features, ModelOutput* out,
                       const PartMarker& mark = {});
  ModelOptions options_;
  std::optional<PretrainedReport> pretrained_;
  bool folded_ = false;
};
TORCH_MODULE(MultiViewPose);

}  // namespace mvpose::models
