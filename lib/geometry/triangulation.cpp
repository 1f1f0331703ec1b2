#include "geometry/triangulation.h"

#include <torch/torch.h>

#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace mvpose::geometry {
namespace {

// Conditioning (why float32 works, and why σ = 1e-3 means something).
// Raw P maps millimetres to pixels: a row u p³ᵀ - p¹ᵀ of A has entries from ~1 (pixels) to ~10⁷
// (pixels x millimetres), so the spectrum of AᵀA depends on image size, focal length and world
// unit, and a fixed shift σ is either swamped by it or swamps its smallest eigenvalue (PAPER.md:
// unit rows with the world in millimetres give errors of metres in float32). We therefore solve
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
struct Prepared {
  torch::Tensor rows;    // [N, V, 2, 4] conditioned, weighted rows of A
  torch::Tensor shift;   // [N, 3] c
  torch::Tensor scale;   // [N] s
  torch::Tensor enough;  // [N] at least two used views
  torch::Tensor valid;   // [N] enough views, no degenerate camera, distinct centres
};

double sqrt_epsilon(torch::ScalarType type) {
  return type == torch::kDouble ? std::sqrt(std::numeric_limits<double>::epsilon())
                                : std::sqrt(std::numeric_limits<float>::epsilon());
}

void check_inputs(const torch::Tensor& points, const torch::Tensor& projections,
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

// Squared length along the last dim (keepdim), clamped away from 0 so that its square root and
// reciprocal square root are finite, and so are their backward passes, for zero vectors too.
torch::Tensor squared_length(const torch::Tensor& x) {
  return (x * x).sum(-1, /*keepdim=*/true).clamp_min(std::numeric_limits<float>::min());
}

// det: [...] determinants of m: [..., 3, 3] -> [...] bool. True where the block is singular to
// working precision: |det| of m with its rows scaled to unit length (1 for a rotation,
// cos(atan(cx/fx)) cos(atan(cy/fy)) for K R, whatever the units) at most √eps, or not finite.
torch::Tensor singular_blocks(const torch::Tensor& det, const torch::Tensor& m) {
  const double tolerance = sqrt_epsilon(m.scalar_type());
  const auto d = det.detach();
  const auto row_products = (m.detach() * m.detach()).sum(-1).prod(-1);
  return (d * d).gt(tolerance * tolerance * row_products).logical_not();
}

Prepared prepare(const torch::Tensor& points, const torch::Tensor& projections,
                 const torch::Tensor& confidences, bool condition) {
  check_inputs(points, projections, confidences);
  const auto type = points.scalar_type();
  const int64_t views = points.size(-2);
  const int64_t n = points.numel() / (2 * views);
  const auto options = points.options();
  const auto one = torch::ones({}, options);
  // Without confidences every view is used: the masking below is skipped (it copies P).
  const bool weighted = confidences.defined();

  auto uv = points.reshape({n, views, 2});
  auto proj = projections.reshape({n, views, 3, 4}).to(type);
  torch::Tensor weight, used, used_count;
  if (weighted) {
    weight = confidences.reshape({n, views}).to(type);
    // Unused views may hold anything (zeros, NaN for a missing camera): replace them by a
    // harmless camera before any arithmetic, so that neither the result nor any gradient sees
    // them.
    used = weight > 0;  // false for NaN too
    const auto zero = torch::zeros({}, options);
    uv = torch::where(used.unsqueeze(-1), uv, zero);
    proj = torch::where(used.view({n, views, 1, 1}), proj, torch::eye(3, 4, options));
    weight = torch::where(used, weight, zero);
    used_count = used.sum(1);
  } else {
    used = torch::ones({n, views}, options.dtype(torch::kBool));
    used_count = torch::full({n}, views, options.dtype(torch::kLong));
  }

  Prepared out;
  out.enough = used_count >= 2;
  out.valid = out.enough;
  out.shift = torch::zeros({n, 3}, options);
  out.scale = torch::ones({n}, options);

  // Rows u p³ᵀ - p¹ᵀ and v p³ᵀ - p²ᵀ (Eqs. 5-6), both at once: [N, V, 2, 4].
  auto rows = uv.unsqueeze(-1) * proj.narrow(2, 2, 1) - proj.narrow(2, 0, 2);
  if (!condition) {
    out.rows = weighted ? rows * weight.view({n, views, 1, 1}) : rows;
    return out;
  }

  // Camera centres C = -M⁻¹ p⁴ in closed form (adjugate of the 3x3 block M), no LAPACK call.
  const auto m = proj.narrow(3, 0, 3);  // [N, V, 3, 3]
  const auto m1 = m.select(2, 0), m2 = m.select(2, 1), m3 = m.select(2, 2);
  const auto adjugate = torch::stack({at::linalg_cross(m2, m3, -1), at::linalg_cross(m3, m1, -1),
                                      at::linalg_cross(m1, m2, -1)},
                                     -1);                                   // columns of adj(M)
  const auto det = (m1 * adjugate.select(-1, 0)).sum(-1);                  // [N, V]
  // A used camera whose block is singular to working precision has no finite centre: its point
  // becomes NaN. Its determinant is replaced by 1 so that the arithmetic (and the backward pass
  // of every other point sharing these tensors) stays finite.
  auto degenerate = singular_blocks(det, m);
  if (weighted) degenerate = degenerate & used;
  const auto safe_det = torch::where(degenerate, one, det);
  const auto centres =
      torch::matmul(adjugate, proj.narrow(3, 3, 1)).squeeze(-1) / (-safe_det).unsqueeze(-1);
  const auto in_rig = (used & degenerate.logical_not()).to(type).unsqueeze(-1);  // [N, V, 1]
  const auto count = in_rig.sum(1).clamp_min(1);                                 // [N, 1]
  const auto centroid = (centres * in_rig).sum(1) / count;                       // [N, 3]
  const auto spread =
      (squared_length(centres - centroid.unsqueeze(1)).sqrt() * in_rig).sum(1) / count;  // [N, 1]
  // Coincident centres leave the point on a ray, not a point: NaN as well.
  const auto coincident = spread.squeeze(1).detach()
                              .gt(sqrt_epsilon(type) * centroid.detach().norm(2, -1))
                              .logical_not();
  const auto scale = torch::where(coincident.unsqueeze(1), one, spread);  // [N, 1]
  out.valid = out.enough & (degenerate.any(1) | coincident).logical_not();
  out.shift = centroid;
  out.scale = scale.squeeze(1);

  // In the normalised frame P' = P [[s I, c], [0, 1]], so each row r becomes (s r₁₂₃, r₁₂₃·c + r₄).
  const auto r123 = rows.narrow(3, 0, 3);
  rows = torch::cat({r123 * scale.view({n, 1, 1, 1}),
                     (r123 * centroid.view({n, 1, 1, 3})).sum(-1, true) + rows.narrow(3, 3, 1)},
                    3);
  rows = rows * squared_length(rows).rsqrt();
  if (weighted) {
    const auto mean_square = (weight * weight).sum(1, true) / used_count.clamp_min(1).unsqueeze(1);
    weight = weight * mean_square.clamp_min(std::numeric_limits<float>::min()).rsqrt();
    rows = rows * weight.view({n, views, 1, 1});
  }
  out.rows = rows;
  return out;
}

// x: [N, 4] unit homogeneous solutions in the normalised frame -> [..., 3] world points.
torch::Tensor to_world(const Prepared& prepared, const torch::Tensor& x, const torch::Tensor& points) {
  const auto options = x.options();
  const auto w = x.select(1, 3);
  // |w| below √eps puts the point more than 1/√eps rig sizes away: a point at infinity.
  const auto ok = prepared.valid & w.detach().abs().gt(sqrt_epsilon(x.scalar_type()));
  const auto safe_w = torch::where(ok, w, torch::ones({}, options));
  auto world = prepared.shift + prepared.scale.unsqueeze(1) * x.narrow(1, 0, 3) / safe_w.unsqueeze(1);
  world = torch::where(ok.unsqueeze(1), world,
                       torch::full({}, std::numeric_limits<double>::quiet_NaN(), options));
  std::vector<int64_t> shape(points.sizes().begin(), points.sizes().end() - 2);
  shape.push_back(3);
  return world.reshape(shape);
}

}  // namespace

void DltOptions::validate() const {
  if (iterations < 1 || iterations > 100)
    throw Error("dlt.iterations must be in [1, 100], got " + std::to_string(iterations));
  if (!(sigma > 0) || !std::isfinite(sigma))
    throw Error("dlt.sigma must be a positive finite number, got " + std::to_string(sigma));
}

void declare_dlt_options(core::Schema& schema, const std::string& prefix) {
  const auto key = [&](const std::string& name) { return prefix.empty() ? name : prefix + "." + name; };
  const DltOptions defaults;
  schema.add_int(key("iterations"), defaults.iterations, "shifted inverse iterations T (Algorithm 1)")
      .add_float(key("sigma"), defaults.sigma, "shift added to the conditioned AᵀA (Algorithm 1)")
      .add_bool(key("condition"), defaults.condition,
                "normalise world by the rig, unit rows, normalised confidences");
}

DltOptions dlt_options_from(const core::Config& config, const std::string& prefix) {
  const auto key = [&](const std::string& name) { return prefix.empty() ? name : prefix + "." + name; };
  DltOptions options;
  options.iterations = config.get_int(key("iterations"));
  options.sigma = config.get_float(key("sigma"));
  options.condition = config.get_bool(key("condition"));
  options.validate();
  return options;
}

DltSystem build_dlt_system(const torch::Tensor& points, const torch::Tensor& projections,
                           const torch::Tensor& confidences, bool condition) {
  auto prepared = prepare(points, projections, confidences, condition);
  DltSystem system;
  system.a = prepared.rows.reshape({prepared.rows.size(0), -1, 4});
  system.world_shift = prepared.shift;
  system.world_scale = prepared.scale;
  system.enough_views = prepared.enough;
  system.valid = prepared.valid;
  return system;
}

torch::Tensor dlt_sii(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  options.validate();
  const auto prepared = prepare(points, projections, confidences, options.condition);
  const int64_t n = prepared.rows.size(0);
  const auto a = prepared.rows.reshape({n, -1, 4});
  // AᵀA by one batched product (a small-matrix kernel, not a LAPACK call per point); points that
  // cannot be triangulated get the identity so that their (masked) arithmetic stays finite.
  auto ata = torch::matmul(a.transpose(1, 2), a);
  ata = torch::where(prepared.valid.view({n, 1, 1}), ata, torch::eye(4, a.options()));
  // One contiguous [N] tensor per entry: the 4x4 algebra below is elementwise over points, which
  // vectorises on CPU and GPU alike and is differentiable by autograd.
  // (unbind, not indexing: its backward is one stack instead of a zero-filled copy per entry)
  const auto entries = ata.reshape({n, 16}).t().contiguous().unbind(0);
  const auto h = [&](int i, int j) { return entries[4 * i + j]; };
  const double sigma = options.sigma;
  // a - b c, one fused kernel.
  const auto minus = [](const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c) {
    return torch::addcmul(a, b, c, -1);
  };

  // Cholesky factor L of AᵀA + σI (B = (AᵀA + σI)⁻¹ in Algorithm 1, never formed); only the
  // off-diagonal entries and the reciprocals of the diagonal are needed. The matrix is symmetric
  // positive definite with eigenvalues >= σ, so no pivoting is needed.
  const auto i00 = (h(0, 0) + sigma).rsqrt();
  const auto l10 = h(1, 0) * i00, l20 = h(2, 0) * i00, l30 = h(3, 0) * i00;
  const auto i11 = minus(h(1, 1) + sigma, l10, l10).rsqrt();
  const auto l21 = minus(h(2, 1), l20, l10) * i11, l31 = minus(h(3, 1), l30, l10) * i11;
  const auto i22 = minus(minus(h(2, 2) + sigma, l20, l20), l21, l21).rsqrt();
  const auto l32 = minus(minus(h(3, 2), l30, l20), l31, l21) * i22;
  const auto i33 = minus(minus(minus(h(3, 3) + sigma, l30, l30), l31, l31), l32, l32).rsqrt();

  using Vec4 = std::array<torch::Tensor, 4>;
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
  const auto normalised = [](const Vec4& z) {  // [4, N] unit columns
    const auto x = torch::stack({z[0], z[1], z[2], z[3]});
    return x * (x * x).sum(0).rsqrt();
  };
  const auto unpack = [](const torch::Tensor& x) -> Vec4 {
    const auto rows = x.unbind(0);
    return {rows[0], rows[1], rows[2], rows[3]};
  };

  // Deterministic start x = (0, 0, 0, 1), the centroid of the rig in the normalised frame (the
  // paper starts from a random vector). For it L y = x has y = (0, 0, 0, 1/l33): the first
  // iteration is a back substitution alone (the factor 1/l33 goes with the normalisation).
  const auto zeros = torch::zeros_like(i00);
  auto x = normalised(back_substitute({zeros, zeros, zeros, torch::ones_like(i00)}));
  for (int64_t iteration = 1; iteration < options.iterations; ++iteration)
    x = normalised(back_substitute(forward_substitute(unpack(x))));
  return to_world(prepared, x.t(), points);
}

torch::Tensor dlt_svd(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  const auto prepared = prepare(points, projections, confidences, options.condition);
  const int64_t n = prepared.rows.size(0);
  auto a = prepared.rows.reshape({n, -1, 4});
  if (a.size(1) < 4) a = torch::cat({a, torch::zeros({n, 4 - a.size(1), 4}, a.options())}, 1);
  // SVD's backward divides by differences of singular values: points that cannot be triangulated
  // get a stand-in with distinct singular values (4, 3, 2, 1) so that theirs stays finite.
  auto stand_in = torch::zeros({a.size(1), 4}, a.options());
  stand_in.narrow(0, 0, 4).copy_(torch::diag(torch::arange(4, 0, -1, a.options())));
  a = torch::where(prepared.valid.view({n, 1, 1}), a, stand_in);
  const auto vh = std::get<2>(at::linalg_svd(a, /*full_matrices=*/false));
  return to_world(prepared, vh.select(1, 3), points);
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
  const auto m = projections.detach().narrow(-1, 0, 3);
  const auto det = (m.select(-2, 0) * at::linalg_cross(m.select(-2, 1), m.select(-2, 2), -1)).sum(-1);
  return singular_blocks(det, m);
}

}  // namespace mvpose::geometry
