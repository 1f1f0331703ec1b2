#pragma once

// Feature Transform Layer (Worrall et al. 2017; Remelli et al. 2020, §3.2 and supplementary
// "Feature Transform Layer"): reshape a feature map into a set of points, multiply every point by
// one matrix, reshape back. No learnable parameters; differentiable in the features (and in P).
//
// Canonical fusion uses it twice (Eqs. 1 and 3): z_i^w = FTL(z_i | P_i^-1) takes view i's
// features to the world frame, f_i = FTL(p_3D | P_i) takes the shared code back to view i. The
// paper leaves the point layout, the matrix and the scale of P open; each is a switch here.

#include <torch/types.h>

#include <cstdint>
#include <string>

#include "core/enum_names.h"

namespace mvpose::models {

/// How channels become points.
enum class FtlLayout {
  /// At each spatial position, consecutive channel triplets (3k, 3k+1, 3k+2) form point k.
  kPerPosition,
  /// The whole [C, h, w] map, flattened in memory order, is cut into consecutive triplets.
  kFlattened,
};

/// Which matrices map view features to the world frame and back.
enum class FtlTransform {
  /// To the world with the 4x3 pseudo-inverse P⁺ of the normalised P (3-vectors lift to
  /// 4-vectors: C channels become 4C/3), back with P itself (4-vectors to 3-vectors).
  kPseudoInverse,
  /// To the world with Rᵀ of the camera, back with R: invertible and norm-preserving, what the
  /// supplementary asks of an FTL matrix. Intrinsics and translation are left out.
  kRotation,
};

/// How P (crop pixels, world millimetres) is scaled before kPseudoInverse uses it.
enum class FtlNormalisation {
  /// World in metres, then P scaled to unit Frobenius norm (P keeps the crop's pixel scale).
  kFrobenius,
  /// K⁻¹ P = [R | t] with t in metres (independent of the crop's size and focal length).
  kIntrinsics,
};

constexpr core::EnumName<FtlLayout> kFtlLayoutNames[] = {{FtlLayout::kPerPosition, "per_position"},
                                                         {FtlLayout::kFlattened, "flattened"}};
constexpr const auto& enum_names(FtlLayout) { return kFtlLayoutNames; }
constexpr core::EnumName<FtlTransform> kFtlTransformNames[] = {
    {FtlTransform::kPseudoInverse, "pseudo_inverse"}, {FtlTransform::kRotation, "rotation"}};
constexpr const auto& enum_names(FtlTransform) { return kFtlTransformNames; }
constexpr core::EnumName<FtlNormalisation> kFtlNormalisationNames[] = {
    {FtlNormalisation::kFrobenius, "frobenius"}, {FtlNormalisation::kIntrinsics, "intrinsics"}};
constexpr const auto& enum_names(FtlNormalisation) { return kFtlNormalisationNames; }

struct FtlOptions {
  /// Per-position triplets keep every point inside one spatial cell, so the transform acts on
  /// what the network computes at that cell; the flattened layout mixes neighbouring cells.
  FtlLayout layout = FtlLayout::kPerPosition;
  /// Rotation by default: the invertible, norm-preserving map the supplementary ("Feature
  /// Transform Layer") asks of an FTL matrix, and the one with which ResNet-152 + fusion has the
  /// model size of the paper's Table 4 (`mvpose bench model`). The pseudo-inverse form is a
  /// switch (model.ftl.transform) for experiments that compare them.
  FtlTransform transform = FtlTransform::kRotation;
  /// Only used by kPseudoInverse.
  FtlNormalisation normalisation = FtlNormalisation::kFrobenius;
  /// Metres per world unit of P (mvpose's world is in millimetres).
  double metres_per_unit = 1e-3;
};

/// P = λ K [R | t] split into K (upper triangular, positive diagonal, K[2][2] = 1), R (proper
/// rotation) and t, by an RQ decomposition; the sign of P is fixed so that det(KR) > 0.
struct ProjectionFactors {
  torch::Tensor k;  ///< [N, 3, 3]
  torch::Tensor r;  ///< [N, 3, 3] cam_from_world rotation
  torch::Tensor t;  ///< [N, 3] cam_from_world translation, world units
};
// proj: [N, 3, 4]
ProjectionFactors decompose_projection(const torch::Tensor& proj);

/// The per-point matrices of one camera each.
struct FtlMatrices {
  torch::Tensor world_from_view;  ///< [N, Dw, 3]: Rᵀ (Dw = 3) or P⁺ (Dw = 4)
  torch::Tensor view_from_world;  ///< [N, 3, Dw]: R or P
};
// proj: [N, 3, 4] crop pixels, world units
FtlMatrices ftl_matrices(const torch::Tensor& proj, const FtlOptions& options);

/// Point dimension in the world frame: 4 for kPseudoInverse, 3 for kRotation.
int64_t ftl_world_dim(const FtlOptions& options);
/// Channels of a world-frame map made from `view_channels` view channels (4C/3 or C).
int64_t ftl_world_channels(int64_t view_channels, const FtlOptions& options);
/// Throws mvpose::Error (naming `what`) unless a [C, h, w] view map can be cut into points and
/// its world-frame map back again.
void check_ftl_channels(int64_t view_channels, int64_t h, int64_t w, const FtlOptions& options,
                        const std::string& what);

// features: [N, C, h, w]; matrices: [N, Dout, Din] -> [N, C Dout / Din, h, w]
torch::Tensor ftl_apply(const torch::Tensor& features, const torch::Tensor& matrices,
                        FtlLayout layout);

// features: [N, C, h, w] view frame; proj: [N, 3, 4] -> [N, ftl_world_channels(C), h, w]
torch::Tensor ftl_to_world(const torch::Tensor& features, const torch::Tensor& proj,
                           const FtlOptions& options);
// features: [N, Cw, h, w] world frame; proj: [N, 3, 4] -> [N, C, h, w] in that camera's frame
torch::Tensor ftl_to_view(const torch::Tensor& features, const torch::Tensor& proj,
                          const FtlOptions& options);

}  // namespace mvpose::models
