#include "geometry/triangulation.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::geometry {
namespace {

void check_shapes(const torch::Tensor& points, const torch::Tensor& projections,
                  const torch::Tensor& confidences) {
  if (points.dim() < 2 || points.size(-1) != 2)
    throw Error("dlt: points must be [..., V, 2], got " + c10::str(points.sizes()));
  if (projections.dim() != points.dim() + 1 || projections.size(-1) != 4 ||
      projections.size(-2) != 3 || projections.size(-3) != points.size(-2))
    throw Error("dlt: projections must be [..., V, 3, 4] matching points " +
                c10::str(points.sizes()) + ", got " + c10::str(projections.sizes()));
  if (confidences.defined() && confidences.sizes() != points.sizes().slice(0, points.dim() - 1))
    throw Error("dlt: confidences must be [..., V] matching points " + c10::str(points.sizes()) +
                ", got " + c10::str(confidences.sizes()));
}

torch::Tensor dehomogenise(const DltSystem& system, const torch::Tensor& x, at::IntArrayRef lead) {
  // x: [N, 4] normalised homogeneous solution -> [..., 3] world
  auto xyz = x.slice(1, 0, 3) / x.slice(1, 3, 4);
  auto world = system.world_shift + system.world_scale.unsqueeze(1) * xyz;
  const auto nan = torch::full_like(world, std::numeric_limits<double>::quiet_NaN());
  world = torch::where(system.enough_views.unsqueeze(1), world, nan);
  std::vector<int64_t> shape(lead.begin(), lead.end());
  shape.push_back(3);
  return world.reshape(shape);
}

}  // namespace

DltSystem build_dlt_system(const torch::Tensor& points, const torch::Tensor& projections,
                           const torch::Tensor& confidences, bool condition) {
  check_shapes(points, projections, confidences);
  const int64_t views = points.size(-2);
  auto uv = points.reshape({-1, views, 2});
  auto proj = projections.reshape({-1, views, 3, 4}).to(uv.scalar_type());
  auto weight = confidences.defined() ? confidences.reshape({-1, views}).to(uv.scalar_type())
                                      : torch::ones({uv.size(0), views}, uv.options());
  const auto used = weight > 0;
  // Views that are not used may carry anything (zeros, NaN for a missing camera): replace them by
  // a harmless camera so that neither the result nor its gradient sees them.
  const auto used_view = used.unsqueeze(-1).unsqueeze(-1);
  uv = torch::where(used.unsqueeze(-1), uv, torch::zeros_like(uv));
  auto harmless = torch::eye(3, 4, proj.options()).expand_as(proj);
  proj = torch::where(used_view, proj, harmless);
  weight = torch::where(used, weight, torch::zeros_like(weight));
  DltSystem system;
  system.enough_views = used.sum(1) >= 2;

  const int64_t n = uv.size(0);
  system.world_shift = torch::zeros({n, 3}, uv.options());
  system.world_scale = torch::ones({n}, uv.options());
  if (condition) {
    // Conditioning (why float32 works): raw P maps millimetres to pixels, so AᵀA spans many
    // orders of magnitude and the paper's shift σ = 1e-3 is meaningless against it. We move the
    // world origin to the centroid of the used camera centres and scale it by their mean
    // distance to that centroid (the rig's size, metres for a room), so the subject lies at
    // coordinates of order one; then each row of A is scaled to unit length, so AᵀA has trace 2V
    // whatever the image size and σ is a fixed fraction of its spectrum.
    auto m = proj.slice(3, 0, 3);                        // [N, V, 3, 3]
    auto p4 = proj.select(3, 3).unsqueeze(-1);           // [N, V, 3, 1]
    auto centres = -at::linalg_solve(m, p4).squeeze(-1);  // [N, V, 3], camera centres
    auto used_f = used.to(uv.scalar_type()).unsqueeze(-1);
    auto count = used_f.sum(1).clamp_min(1);
    auto centroid = (centres * used_f).sum(1) / count;  // [N, 3]
    auto spread = ((centres - centroid.unsqueeze(1)).norm(2, -1, true) * used_f).sum(1) / count;
    auto scale = spread.squeeze(1).clamp_min(1e-12);
    system.world_shift = centroid;
    system.world_scale = scale;
    // P' = P S with S = [[s I, c], [0, 1]]: columns 0..2 scaled by s, column 3 += P[:, :3] c.
    auto p4_new = p4.squeeze(-1) + torch::matmul(m, centroid.unsqueeze(1).unsqueeze(-1)).squeeze(-1);
    proj = torch::cat({m * scale.view({n, 1, 1, 1}), p4_new.unsqueeze(-1)}, 3);
  }
  // Rows u p3ᵀ - p1ᵀ and v p3ᵀ - p2ᵀ (Algorithm 1).
  auto p1 = proj.select(2, 0), p2 = proj.select(2, 1), p3 = proj.select(2, 2);  // [N, V, 4]
  auto row_u = uv.select(2, 0).unsqueeze(-1) * p3 - p1;
  auto row_v = uv.select(2, 1).unsqueeze(-1) * p3 - p2;
  auto rows = torch::stack({row_u, row_v}, 2);  // [N, V, 2, 4]
  if (condition) rows = rows / rows.norm(2, -1, true).clamp_min(1e-12);
  rows = rows * weight.unsqueeze(-1).unsqueeze(-1);
  system.a = rows.reshape({n, 2 * views, 4});
  return system;
}

torch::Tensor dlt_sii(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  if (options.iterations < 1) throw Error("dlt_sii: iterations must be >= 1");
  const auto system = build_dlt_system(points, projections, confidences, options.condition);
  const auto& a = system.a;
  const int64_t n = a.size(0);
  auto ata = torch::matmul(a.transpose(1, 2), a);
  auto shifted = ata + options.sigma * torch::eye(4, a.options()).unsqueeze(0);
  auto inverse = at::linalg_inv(shifted);  // B in Algorithm 1
  // Deterministic start: in the conditioned world the subject sits near the origin, so
  // (0, 0, 0, 1) is already close to the solution and two iterations suffice.
  auto x = torch::zeros({n, 4, 1}, a.options());
  x.select(1, 3).fill_(1.0);
  for (int64_t i = 0; i < options.iterations; ++i) {
    x = torch::matmul(inverse, x);
    x = x / x.norm(2, 1, true);
  }
  return dehomogenise(system, x.squeeze(-1), points.sizes().slice(0, points.dim() - 2));
}

torch::Tensor dlt_svd(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences, const DltOptions& options) {
  const auto system = build_dlt_system(points, projections, confidences, options.condition);
  auto svd = at::linalg_svd(system.a, /*full_matrices=*/false);
  auto x = std::get<2>(svd).select(1, 3);  // last row of Vᴴ
  return dehomogenise(system, x, points.sizes().slice(0, points.dim() - 2));
}

int64_t count_underdetermined(const torch::Tensor& confidences, int64_t views) {
  if (!confidences.defined()) return views >= 2 ? 0 : 1;
  return ((confidences > 0).sum(-1) < 2).sum().item<int64_t>();
}

}  // namespace mvpose::geometry
