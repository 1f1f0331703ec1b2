#include "models/ftl.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::models {
namespace {

void check_proj(const torch::Tensor& proj, const char* what) {
  if (proj.dim() != 3 || proj.size(1) != 3 || proj.size(2) != 4)
    throw Error(std::string(what) + ": proj must be [N, 3, 4], got " + c10::str(proj.sizes()));
}

}  // namespace

ProjectionFactors decompose_projection(const torch::Tensor& proj) {
  check_proj(proj, "decompose_projection");
  // P and -P are the same camera: pick the sign that makes det(KR) = det(M) positive.
  const auto sign = torch::where(at::linalg_det(proj.slice(2, 0, 3)) < 0,
                                 -torch::ones({proj.size(0)}, proj.options()),
                                 torch::ones({proj.size(0)}, proj.options()));
  const auto p = proj * sign.view({-1, 1, 1});
  const auto m = p.slice(2, 0, 3);
  // RQ from QR: with J the row reversal, (J M)ᵀ = Q U gives M = (J Uᵀ J)(J Qᵀ), where J Uᵀ J is
  // upper triangular and J Qᵀ orthonormal.
  const auto qr = at::linalg_qr(m.flip({1}).transpose(1, 2));
  auto k = std::get<1>(qr).transpose(1, 2).flip({1, 2});
  auto r = std::get<0>(qr).transpose(1, 2).flip({1});
  // K R = (K D)(D R) for any D = diag(±1): make K's diagonal positive.
  const auto d = torch::sign(torch::diagonal(k, 0, 1, 2));
  k = k * d.unsqueeze(1);
  r = r * d.unsqueeze(2);
  const auto t = at::linalg_solve(k, p.select(2, 3).unsqueeze(2)).squeeze(2);
  ProjectionFactors factors;
  factors.k = k / k.select(1, 2).select(1, 2).view({-1, 1, 1});
  factors.r = r;
  factors.t = t;
  return factors;
}

FtlMatrices ftl_matrices(const torch::Tensor& proj, const FtlOptions& options) {
  check_proj(proj, "ftl_matrices");
  FtlMatrices matrices;
  if (options.transform == FtlTransform::kRotation) {
    const auto r = decompose_projection(proj).r;
    matrices.world_from_view = r.transpose(1, 2);
    matrices.view_from_world = r;
    return matrices;
  }
  torch::Tensor a;  // [N, 3, 4], entries of order one
  if (options.normalisation == FtlNormalisation::kIntrinsics) {
    const auto factors = decompose_projection(proj);
    a = torch::cat({factors.r, (factors.t * options.metres_per_unit).unsqueeze(2)}, 2);
  } else {
    // Raw P maps millimetres to pixels: its last column (K t, ~1e6) swamps the rest, so the world
    // goes to metres first (P [x_mm; 1] ∝ [M | p4 · metres_per_unit] [x_m; 1]).
    a = torch::cat({proj.slice(2, 0, 3), proj.slice(2, 3, 4) * options.metres_per_unit}, 2);
    a = a / a.pow(2).sum({1, 2}, /*keepdim=*/true).sqrt();
  }
  // P⁺ = Pᵀ (P Pᵀ)⁻¹, the right inverse of a full-row-rank P: P P⁺ = I₃.
  matrices.world_from_view =
      at::linalg_solve(torch::matmul(a, a.transpose(1, 2)), a).transpose(1, 2);
  matrices.view_from_world = a;
  return matrices;
}

int64_t ftl_world_dim(const FtlOptions& options) {
  return options.transform == FtlTransform::kPseudoInverse ? 4 : 3;
}

int64_t ftl_world_channels(int64_t view_channels, const FtlOptions& options) {
  return view_channels / 3 * ftl_world_dim(options);
}

void check_ftl_channels(int64_t view_channels, int64_t h, int64_t w, const FtlOptions& options,
                        const std::string& what) {
  const int64_t dim = ftl_world_dim(options);
  if (options.layout == FtlLayout::kPerPosition || dim != 3) {
    // Per position every cell holds C/3 points; a lifted map must also keep whole channels.
    if (view_channels % 3 != 0)
      throw Error(what + ": the FTL cuts channels into 3-vectors, so the channel count (" +
                  std::to_string(view_channels) + ") must be divisible by 3 (e.g. 300)");
  } else if ((view_channels * h * w) % 3 != 0) {
    throw Error(what + ": the flattened FTL cuts C x h x w = " + std::to_string(view_channels) +
                " x " + std::to_string(h) + " x " + std::to_string(w) +
                " values into 3-vectors: make it divisible by 3");
  }
}

torch::Tensor ftl_apply(const torch::Tensor& features, const torch::Tensor& matrices,
                        FtlLayout layout) {
  if (features.dim() != 4 || matrices.dim() != 3 || matrices.size(0) != features.size(0))
    throw Error("ftl_apply: features must be [N, C, h, w] and matrices [N, Dout, Din], got " +
                c10::str(features.sizes()) + " and " + c10::str(matrices.sizes()));
  const int64_t n = features.size(0), c = features.size(1), h = features.size(2),
                w = features.size(3);
  const int64_t d_out = matrices.size(1), d_in = matrices.size(2);
  const auto m = matrices.to(features.scalar_type());
  if (layout == FtlLayout::kPerPosition) {
    if (c % d_in != 0)
      throw Error("ftl_apply: " + std::to_string(c) + " channels do not split into " +
                  std::to_string(d_in) + "-vectors");
    // [N, C/Din, Din, h, w]: y[n, p, i] = Σ_j M[n, i, j] x[n, p, j] at every (h, w).
    const auto points = features.reshape({n, c / d_in, d_in, h, w});
    return torch::einsum("nij,npjhw->npihw", {m, points}).reshape({n, c / d_in * d_out, h, w});
  }
  if ((c * h * w) % d_in != 0 || (c * d_out) % d_in != 0)
    throw Error("ftl_apply: a " + c10::str(features.sizes().slice(1)) +
                " map does not split into " + std::to_string(d_in) +
                "-vectors that reshape back into whole channels");
  const auto points = features.reshape({n, c * h * w / d_in, d_in});  // memory order
  return torch::matmul(points, m.transpose(1, 2)).reshape({n, c * d_out / d_in, h, w});
}

torch::Tensor ftl_to_world(const torch::Tensor& features, const torch::Tensor& proj,
                           const FtlOptions& options) {
  return ftl_apply(features, ftl_matrices(proj, options).world_from_view, options.layout);
}

torch::Tensor ftl_to_view(const torch::Tensor& features, const torch::Tensor& proj,
                          const FtlOptions& options) {
  return ftl_apply(features, ftl_matrices(proj, options).view_from_world, options.layout);
}

}  // namespace mvpose::models
