#include "geometry/triangulation.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"

namespace mvpose::geometry {
namespace {

// Conditioning (why float32 works, and why σ = 1e-3 means something).
// Raw P maps millimetres to pixels: a row u p³ᵀ - p¹ᵀ of A has entries from ~1 (pixels) to ~10⁷
// (pixels x millimetres), so the spectrum of AᵀA depends on image size, focal length and world
// unit, and a fixed shift σ is either swamped by it or swamps its smallest eigenvalue (unit rows
// alone, with the world in millimetres, give errors of metres in float32). We therefore solve
// for the point in a normalised world frame x_world = c + s x, chosen from the rig alone:
//   c = centroid of the used camera centres, s = their mean distance to c (the rig's size),
// so the subject lies at |x| of order one (and near 0 for a rig around it, which is what makes the
// fixed start (0, 0, 0, 1) good). Each row of A is then scaled to unit length, which makes it the
// normal of the plane through the camera centre and the image line u = const: its residual at the
// homogeneous point is the (rig-relative) angular reprojection error, whatever the pixel size.
// Finally the confidences of a point are divided by their root mean square over its used views
// (the solution is invariant to that, being a null vector), so that with n used views
// trace(AᵀA) = 2n and all eigenvalues lie in [0, 2n]. In this frame σ = 1e-3 is a fixed fraction
// of the spectrum: below the second eigenvalue (of order one for a rig whose views are spread
// around the subject) by three orders of magnitude, so each iteration reduces the error by about
// (λ_min + σ) / λ_2, i.e. ~1e-3 without noise and ~2e-2 at 70 px of noise in a 1000 px image
// (λ_min grows with the squared noise, Theorem 1).
double sqrt_epsilon(torch::ScalarType type) {
  return type == torch::kDouble ? std::sqrt(std::numeric_limits<double>::epsilon())
                                : std::sqrt(std::numeric_limits<float>::epsilon());
}

// Structure of arrays: every scalar of the problem (an entry of P, a coordinate, an entry of a
// row of A) is one contiguous [V, N] slab (views outer, points inner), or [N] per point. All the
// arithmetic is then elementwise over long contiguous vectors and reductions over views run
// across slabs: no batched small-matrix products, no reductions over tiny inner dimensions, no
// LAPACK call, which is what makes the closed-form path fast on CPU and on GPU.
using Vec3 = std::array<torch::Tensor, 3>;
using Vec4 = std::array<torch::Tensor, 4>;
using Matrix3 = std::array<Vec3, 3>;

// a - b c, one fused kernel.
torch::Tensor minus(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c) {
  return torch::addcmul(a, b, c, -1);
}
// a + b c.
torch::Tensor plus(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c) {
  return torch::addcmul(a, b, c);
}
torch::Tensor dot(const Vec3& a, const Vec3& b) {
  return plus(plus(a[0] * b[0], a[1], b[1]), a[2], b[2]);
}
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {minus(a[1] * b[2], a[2], b[1]), minus(a[2] * b[0], a[0], b[2]),
          minus(a[0] * b[1], a[1], b[0])};
}

// True where the 3x3 block m (determinant det) is singular to working precision: |det| of m
// with its rows scaled to unit length (1 for a rotation, cos(atan(cx/fx)) cos(atan(cy/fy)) for
// K R, whatever the units) at most √eps, or not finite.
torch::Tensor singular_blocks(const Matrix3& m, const torch::Tensor& det) {
  const double tolerance = sqrt_epsilon(det.scalar_type());
  auto row_products = dot(m[0], m[0]).detach();
  row_products = row_products * dot(m[1], m[1]).detach() * dot(m[2], m[2]).detach();
  const auto d = det.detach();
  return (d * d).gt(tolerance * tolerance * row_products).logical_not();
}

// [rows, cols, ...] slabs of a tensor whose two leading dims are unbound (unbind's backward is
// one stack, where indexing would zero-fill a full copy per entry).
template <size_t Rows, size_t Cols>
std::array<std::array<torch::Tensor, Cols>, Rows> unbind2(const torch::Tensor& t) {
  std::array<std::array<torch::Tensor, Cols>, Rows> out;
  const auto rows = t.unbind(0);
  for (size_t r = 0; r < Rows; ++r) {
    const auto cols = rows[r].unbind(0);
    for (size_t c = 0; c < Cols; ++c) out[r][c] = cols[c];
  }
  return out;
}

struct Prepared {
  int64_t n = 0;             // points (all leading dims)
  int64_t views = 0;         // V
  std::array<Vec4, 2> rows;  // rows[j][c]: [V, N] entry c of the row for coordinate j (u, v)
  Vec3 shift;                // [N] c
  torch::Tensor scale;       // [N] s
  torch::Tensor enough;      // [N] at least two used views
  torch::Tensor valid;       // [N] enough views, no degenerate camera, distinct centres
};

Prepared prepare(const torch::Tensor& points, const torch::Tensor& projections,
                 const torch::Tensor& confidences, bool condition) {
  check_dlt_inputs(points, projections, confidences);
  const auto type = points.scalar_type();
  const int64_t views = points.size(-2);
  const int64_t n = points.numel() / (2 * views);
  const auto options = points.options();
  const auto zero = torch::zeros({}, options);
  const auto one = torch::ones({}, options);
  Prepared out;
  out.n = n;
  out.views = views;

  // One transposing copy each brings P and the points into [.., V, N] slabs.
  auto p = unbind2<3, 4>(projections.reshape({n, views * 12})
                             .to(type)
                             .t()
                             .contiguous()
                             .view({views, 3, 4, n})
                             .permute({1, 2, 0, 3}));
  auto uv = points.reshape({n, views * 2}).t().contiguous().view({views, 2, n}).unbind(1);
  torch::Tensor weight, used, used_count;
  // Without confidences every view is used and the masking below is skipped.
  const bool weighted = confidences.defined();
  if (weighted) {
    weight = confidences.reshape({n, views}).to(type).t().contiguous();  // [V, N]
    // Unused views may hold anything (zeros, NaN for a missing camera): replace them by a
    // harmless camera before any arithmetic, so that neither the result nor any gradient sees
    // them.
    used = weight > 0;  // false for NaN too
    for (auto& coordinate : uv) coordinate = torch::where(used, coordinate, zero);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) p[r][c] = torch::where(used, p[r][c], r == c ? one : zero);
    weight = torch::where(used, weight, zero);
    used_count = used.sum(0);
  } else {
    used = torch::ones({views, n}, options.dtype(torch::kBool));
    used_count = torch::full({n}, views, options.dtype(torch::kLong));
  }
  out.enough = used_count >= 2;
  out.valid = out.enough;
  out.shift = {torch::zeros({n}, options), torch::zeros({n}, options), torch::zeros({n}, options)};
  out.scale = torch::ones({n}, options);

  // Rows p¹ - u p³ and p² - v p³ (Eqs. 5-6 with the opposite sign, which changes nothing).
  for (int j = 0; j < 2; ++j)
    for (int c = 0; c < 4; ++c) out.rows[j][c] = minus(p[j][c], uv[j], p[2][c]);
  if (!condition) {
    if (weighted)
      for (auto& row : out.rows)
        for (auto& entry : row) entry = entry * weight;
    return out;
  }

  // Camera centres C = -M⁻¹ p⁴ in closed form (adjugate of the 3x3 block M).
  const Matrix3 m = {Vec3{p[0][0], p[0][1], p[0][2]}, Vec3{p[1][0], p[1][1], p[1][2]},
                     Vec3{p[2][0], p[2][1], p[2][2]}};
  const Vec3 c23 = cross(m[1], m[2]), c31 = cross(m[2], m[0]), c12 = cross(m[0], m[1]);
  const auto det = dot(m[0], c23);  // [V, N]
  // A used camera whose block is singular to working precision has no finite centre: its point
  // becomes NaN. Its determinant is replaced by 1 so that the arithmetic (and the backward pass
  // of every other point sharing these tensors) stays finite.
  auto degenerate = singular_blocks(m, det);
  if (weighted) degenerate = degenerate & used;
  const auto minus_inverse_det = torch::where(degenerate, one, det).reciprocal().neg();
  const auto in_rig = (used & degenerate.logical_not()).to(type);  // [V, N]
  const auto count = in_rig.sum(0).clamp_min(1);                   // [N]
  Vec3 centres, centroid;
  for (int k = 0; k < 3; ++k) {
    centres[k] = plus(plus(c23[k] * p[0][3], c31[k], p[1][3]), c12[k], p[2][3]) * minus_inverse_det;
    centroid[k] = (centres[k] * in_rig).sum(0) / count;
  }
  Vec3 offsets;
  for (int k = 0; k < 3; ++k) offsets[k] = centres[k] - centroid[k];
  const auto distance = dot(offsets, offsets).clamp_min(std::numeric_limits<float>::min()).sqrt();
  const auto spread = (distance * in_rig).sum(0) / count;  // [N]
  // Coincident centres leave the point on a ray, not a point: NaN as well.
  const auto centroid_length = dot(centroid, centroid).detach().sqrt();
  const auto coincident = spread.detach().gt(sqrt_epsilon(type) * centroid_length).logical_not();
  const auto scale = torch::where(coincident, one, spread);
  out.valid = out.enough & (degenerate.any(0) | coincident).logical_not();
  out.shift = centroid;
  out.scale = scale;

  // In the normalised frame P' = P [[s I, c], [0, 1]], so each row r becomes (s r₁₂₃, r₁₂₃·c + r₄);
  // then unit length, times the confidence divided by its root mean square over used views.
  // Confidences are relative: divided by the point's largest first, so that tiny ones (1e-40)
  // do not underflow when squared and leave AᵀA at zero (which returns the iterations' start).
  torch::Tensor normalised_weight;
  if (weighted) {
    const auto largest = std::get<0>(weight.detach().max(0));  // [N]
    const auto relative = weight / torch::where(largest > 0, largest, one);
    const auto mean_square = (relative * relative).sum(0) / used_count.clamp_min(1);
    normalised_weight = relative * mean_square.clamp_min(std::numeric_limits<float>::min()).rsqrt();
  }
  for (auto& row : out.rows) {
    const Vec3 r123 = {row[0], row[1], row[2]};
    const Vec4 conditioned = {row[0] * scale, row[1] * scale, row[2] * scale,
                              row[3] + dot(r123, centroid)};
    auto length = conditioned[0] * conditioned[0];
    for (int c = 1; c < 4; ++c) length = plus(length, conditioned[c], conditioned[c]);
    auto factor = length.clamp_min(std::numeric_limits<float>::min()).rsqrt();
    if (weighted) factor = factor * normalised_weight;
    for (int c = 0; c < 4; ++c) row[c] = conditioned[c] * factor;
  }
  return out;
}

// The design matrix [N, 2V, 4] (rows ordered view by view, u then v).
torch::Tensor design_matrix(const Prepared& prepared) {
  std::vector<torch::Tensor> slabs;
  for (const auto& row : prepared.rows)
    for (const auto& entry : row) slabs.push_back(entry);
  return torch::stack(slabs)
      .view({2, 4, prepared.views, prepared.n})
      .permute({3, 2, 0, 1})
      .reshape({prepared.n, 2 * prepared.views, 4});
}

// x: [N] components of the unit homogeneous solutions in the normalised frame -> [..., 3].
torch::Tensor to_world(const Prepared& prepared, const Vec4& x, const torch::Tensor& points) {
  const auto options = x[3].options();
  // |w| below √eps puts the point more than 1/√eps rig sizes away: a point at infinity.
  const auto ok = prepared.valid & x[3].detach().abs().gt(sqrt_epsilon(x[3].scalar_type()));
  const auto factor = prepared.scale / torch::where(ok, x[3], torch::ones({}, options));
  auto world =
      torch::stack({plus(prepared.shift[0], x[0], factor), plus(prepared.shift[1], x[1], factor),
                    plus(prepared.shift[2], x[2], factor)},
                   1);
  world = torch::where(ok.unsqueeze(1), world,
                       torch::full({}, std::numeric_limits<double>::quiet_NaN(), options));
  std::vector<int64_t> shape(points.sizes().begin(), points.sizes().end() - 2);
  shape.push_back(3);
  return world.reshape(shape);
}

}  // namespace

void check_dlt_inputs(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences) {
  if (!points.defined() || !projections.defined())
    throw Error("dlt: points and projections must be defined tensors");
  if (points.scalar_type() != torch::kFloat && points.scalar_type() != torch::kDouble)
    throw Error("dlt: points must be float32 or float64, got " +
                std::string(c10::toString(points.scalar_type())));
  if (points.dim() < 2 || points.size(-1) != 2 || points.size(-2) < 1)
    throw Error("dlt: points must be [..., V, 2] with V >= 1, got " + c10::str(points.sizes()));
  if (projections.dim() != points.dim() + 1 || projections.size(-1) != 4 ||
      projections.size(-2) != 3 ||
      projections.sizes().slice(0, points.dim() - 1) != points.sizes().slice(0, points.dim() - 1))
    throw Error("dlt: projections must be [..., V, 3, 4] matching points " +
                c10::str(points.sizes()) + ", got " + c10::str(projections.sizes()));
  if (confidences.defined() && confidences.sizes() != points.sizes().slice(0, points.dim() - 1))
    throw Error("dlt: confidences must be [..., V] matching points " + c10::str(points.sizes()) +
                ", got " + c10::str(confidences.sizes()));
  if (projections.device() != points.device() ||
      (confidences.defined() && confidences.device() != points.device()))
    throw Error("dlt: points, projections and confidences must be on the same device");
}

void DltOptions::check() const {
  if (iterations < 1 || iterations > 100)
    throw Error("iterations must be in [1, 100], got " + std::to_string(iterations));
  // The conditioned AᵀA has trace 2 per view and its second smallest eigenvalue is well below 1:
  // a shift of 1 or more outweighs it and the iterations stay near where they start.
  if (!(sigma > 0) || !(sigma < 1))
    throw Error(fmt::format("sigma must be in (0, 1) (the paper's is 0.001), got {}", sigma));
}

DltSystem build_dlt_system(const torch::Tensor& points, const torch::Tensor& projections,
                           const torch::Tensor& confidences, bool condition) {
  const auto prepared = prepare(points, projections, confidences, condition);
  DltSystem system;
  system.a = design_matrix(prepared);
  system.world_shift = torch::stack({prepared.shift[0], prepared.shift[1], prepared.shift[2]}, 1);
  system.world_scale = prepared.scale;
  system.enough_views = prepared.enough;
  system.valid = prepared.valid;
  return system;
}

torch::Tensor dlt_sii(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  return points.defined() && points.device().is_cpu()
             ? dlt_sii_fused(points, projections, confidences, options)
             : dlt_sii_composite(points, projections, confidences, options);
}

torch::Tensor dlt_sii_composite(const torch::Tensor& points, const torch::Tensor& projections,
                                const torch::Tensor& confidences, const DltOptions& options) {
  options.check();
  const auto prepared = prepare(points, projections, confidences, options.condition);
  // The 10 distinct entries of AᵀA + σI, [N] each, summed over views across slabs. Points that
  // cannot be triangulated get the identity so that their (masked) arithmetic stays finite.
  const double sigma = options.sigma;
  const auto& rows = prepared.rows;
  std::array<Vec4, 4> h;
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k <= i; ++k) {
      const auto entry = plus(rows[0][i] * rows[0][k], rows[1][i], rows[1][k]).sum(0);
      const auto fallback = torch::full({}, i == k ? 1.0 : 0.0, entry.options());
      h[i][k] = torch::where(prepared.valid, entry, fallback);
      if (i == k) h[i][k] = h[i][k] + sigma;
    }

  // Cholesky factor L of AᵀA + σI (B = (AᵀA + σI)⁻¹ in Algorithm 1, never formed); only the
  // off-diagonal entries and the reciprocals of the diagonal are needed. The matrix is symmetric
  // positive definite with eigenvalues >= σ, so no pivoting is needed.
  const auto i00 = h[0][0].rsqrt();
  const auto l10 = h[1][0] * i00, l20 = h[2][0] * i00, l30 = h[3][0] * i00;
  const auto i11 = minus(h[1][1], l10, l10).rsqrt();
  const auto l21 = minus(h[2][1], l20, l10) * i11, l31 = minus(h[3][1], l30, l10) * i11;
  const auto i22 = minus(minus(h[2][2], l20, l20), l21, l21).rsqrt();
  const auto l32 = minus(minus(h[3][2], l30, l20), l31, l21) * i22;
  const auto i33 = minus(minus(minus(h[3][3], l30, l30), l31, l31), l32, l32).rsqrt();

  const auto back_substitute = [&](const Vec4& y) -> Vec4 {  // Lᵀ z = y
    const auto z3 = y[3] * i33;
    const auto z2 = minus(y[2], l32, z3) * i22;
    const auto z1 = minus(minus(y[1], l21, z2), l31, z3) * i11;
    const auto z0 = minus(minus(minus(y[0], l10, z1), l20, z2), l30, z3) * i00;
    return {z0, z1, z2, z3};
  };
  const auto forward_substitute = [&](const Vec4& x) -> Vec4 {  // L y = x
    const auto y0 = x[0] * i00;
    const auto y1 = minus(x[1], l10, y0) * i11;
    const auto y2 = minus(minus(x[2], l20, y0), l21, y1) * i22;
    const auto y3 = minus(minus(minus(x[3], l30, y0), l31, y1), l32, y2) * i33;
    return {y0, y1, y2, y3};
  };
  const auto normalised = [](const Vec4& z) -> Vec4 {
    const auto inverse_norm =
        plus(plus(plus(z[0] * z[0], z[1], z[1]), z[2], z[2]), z[3], z[3]).rsqrt();
    return {z[0] * inverse_norm, z[1] * inverse_norm, z[2] * inverse_norm, z[3] * inverse_norm};
  };

  // Deterministic start x = (0, 0, 0, 1), the centroid of the rig in the normalised frame (the
  // paper starts from a random vector). For it L y = x has y = (0, 0, 0, 1/l33): the first
  // iteration is a back substitution alone (the factor 1/l33 goes with the normalisation).
  const auto zeros = torch::zeros_like(i00);
  Vec4 x = normalised(back_substitute({zeros, zeros, zeros, torch::ones_like(i00)}));
  for (int64_t iteration = 1; iteration < options.iterations; ++iteration)
    x = normalised(back_substitute(forward_substitute(x)));
  return to_world(prepared, x, points);
}

torch::Tensor dlt_svd(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  const auto prepared = prepare(points, projections, confidences, options.condition);
  const int64_t n = prepared.n;
  auto a = design_matrix(prepared);
  if (a.size(1) < 4) a = torch::cat({a, torch::zeros({n, 4 - a.size(1), 4}, a.options())}, 1);
  // SVD's backward divides by differences of singular values: points that cannot be triangulated
  // get a stand-in with distinct singular values (4, 3, 2, 1) so that theirs stays finite.
  auto stand_in = torch::zeros({a.size(1), 4}, a.options());
  stand_in.narrow(0, 0, 4).copy_(torch::diag(torch::arange(4, 0, -1, a.options())));
  a = torch::where(prepared.valid.view({n, 1, 1}), a, stand_in);
  const auto x = std::get<2>(at::linalg_svd(a, /*full_matrices=*/false)).select(1, 3).unbind(1);
  return to_world(prepared, {x[0], x[1], x[2], x[3]}, points);
}

torch::Tensor dlt(DltMethod method, const torch::Tensor& points, const torch::Tensor& projections,
                  const torch::Tensor& confidences, const DltOptions& options) {
  return method == DltMethod::kSvd ? dlt_svd(points, projections, confidences, options)
                                   : dlt_sii(points, projections, confidences, options);
}

int64_t count_underdetermined(const torch::Tensor& confidences, int64_t views) {
  if (!confidences.defined()) return views >= 2 ? 0 : 1;
  return ((confidences > 0).sum(-1) < 2).sum().item<int64_t>();
}

torch::Tensor degenerate_cameras(const torch::Tensor& projections) {
  if (!projections.defined() || projections.dim() < 2 || projections.size(-1) != 4 ||
      projections.size(-2) != 3)
    throw Error("degenerate_cameras: projections must be [..., 3, 4], got " +
                (projections.defined() ? c10::str(projections.sizes()) : std::string("undefined")));
  const auto p = projections.detach();
  Matrix3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[r][c] = p.select(-2, r).select(-1, c);
  return singular_blocks(m, dot(m[0], cross(m[1], m[2])));
}

}  // namespace mvpose::geometry
