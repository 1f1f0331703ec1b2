#pragma once

// Rigs, points and a finite-difference check shared by the tests of the DLT solvers. Cameras are
// built here (not with geometry::Camera), so the solvers are checked against independent
// arithmetic.

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "core/math.h"

namespace mvpose::geometry::testing {

using Projection = Eigen::Matrix<double, 3, 4>;

// A look-at camera written here (not geometry::Camera): x_cam = R (x - centre), y down.
inline Projection look_at(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double f,
                          double cx, double cy) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = y;
  r.row(2) = z;
  Eigen::Matrix3d k;
  k << f, 0, cx, 0, f * 0.999, cy, 0, 0, 1;
  Projection rt;
  rt.leftCols<3>() = r;
  rt.col(3) = -r * centre;
  return k * rt;
}

// Human3.6M-like: 4 cameras ~5 m from a subject at (0, 0, 1 m), heights 1.2-1.9 m, 1000x1000
// images, f ≈ 1145 px, world in millimetres.
inline std::vector<Projection> h36m_like_rig(int views = 4) {
  std::vector<Projection> rig;
  for (int i = 0; i < views; ++i) {
    const double azimuth = core::kPi / 4 + i * 2 * core::kPi / views + 0.1 * std::sin(3.0 * i);
    const double radius = 4600 + 300 * i;
    const Eigen::Vector3d centre(radius * std::cos(azimuth), radius * std::sin(azimuth),
                                 1200 + 230 * i);
    const Eigen::Vector3d target(40.0 * i, -30.0 * i, 950 + 20 * i);
    rig.push_back(look_at(centre, target, 1145 + 3 * i, 512 - 4 * i, 515 + 3 * i));
  }
  return rig;
}

inline torch::Tensor to_tensor(const std::vector<Projection>& rig) {  // [V, 3, 4] float64
  auto p = torch::empty({static_cast<int64_t>(rig.size()), 3, 4}, torch::kDouble);
  auto a = p.accessor<double, 3>();
  for (size_t v = 0; v < rig.size(); ++v)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) a[v][r][c] = rig[v](r, c);
  return p;
}

// Points uniform in a 2 m box around the subject: [N, 3] float64 mm.
inline torch::Tensor box_points(int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  auto x = torch::rand({n, 3}, torch::kDouble) * 2000 - 1000;
  x.select(1, 2).add_(1000);
  return x;
}

// world [N, 3], proj [V, 3, 4] -> pixels [N, V, 2] (all float64, computed here).
inline torch::Tensor project(const torch::Tensor& world, const torch::Tensor& proj) {
  auto h = torch::cat({world, torch::ones({world.size(0), 1}, world.options())}, 1);
  auto image = torch::einsum("vij,nj->nvi", {proj, h});
  return image.narrow(2, 0, 2) / image.narrow(2, 2, 1);
}

inline torch::Tensor expand_rig(const torch::Tensor& proj, int64_t n) {  // [N, V, 3, 4]
  return proj.unsqueeze(0).expand({n, proj.size(0), 3, 4}).contiguous();
}

inline torch::Tensor errors(const torch::Tensor& estimate, const torch::Tensor& truth) {  // [N] mm
  return (estimate.to(torch::kDouble) - truth).norm(2, -1);
}

inline double median_of(const torch::Tensor& x) { return x.median().item<double>(); }

// Central finite differences of sum(weights * f(x)) against autograd, in float64.
inline void expect_gradient_matches(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                    const torch::Tensor& x0, double relative_step, double tolerance,
                                    const std::string& what) {
  torch::manual_seed(18);
  const auto x = x0.clone().requires_grad_();
  const auto out = f(x);
  const auto weights = torch::randn_like(out);
  const auto analytic = torch::autograd::grad({(out * weights).sum()}, {x})[0];
  auto flat = x0.reshape(-1);
  auto numeric = torch::zeros_like(flat);
  for (int64_t i = 0; i < flat.numel(); ++i) {
    const double value = flat[i].item<double>();
    const double h = relative_step * std::max(1.0, std::abs(value));
    auto plus = flat.clone(), minus = flat.clone();
    plus[i] = value + h;
    minus[i] = value - h;
    const double up = (f(plus.view_as(x0)) * weights).sum().item<double>();
    const double down = (f(minus.view_as(x0)) * weights).sum().item<double>();
    numeric[i] = (up - down) / (2 * h);
  }
  const auto a = analytic.reshape(-1);
  const double scale = a.abs().max().item<double>();
  EXPECT_LT((a - numeric).abs().max().item<double>(), tolerance * scale) << what;
}

}  // namespace mvpose::geometry::testing
