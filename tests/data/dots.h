#pragma once

// Finding the bright dots of generated images in pipeline crops: the image-content half of the
// pipeline tests (labels can agree with cameras while the pixels do not).

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace mvpose::data::testing {

/// Intensity-weighted centroid of the pixels above `floor` within `radius` of `guess`; NaN when
/// there are none. image: [H, W] float intensities.
inline Eigen::Vector2d dot_centroid(const torch::Tensor& image, const Eigen::Vector2d& guess,
                                    int radius = 5, double floor = 0.08) {
  const auto a = image.accessor<float, 2>();
  const int h = static_cast<int>(image.size(0)), w = static_cast<int>(image.size(1));
  double sum = 0, su = 0, sv = 0;
  const int u0 = static_cast<int>(std::lround(guess.x())),
            v0 = static_cast<int>(std::lround(guess.y()));
  for (int v = v0 - radius; v <= v0 + radius; ++v)
    for (int u = u0 - radius; u <= u0 + radius; ++u) {
      if (u < 0 || v < 0 || u >= w || v >= h) continue;
      const double value = a[v][u] - floor;
      if (value <= 0) continue;
      sum += value;
      su += value * u;
      sv += value * v;
    }
  if (sum <= 0) return Eigen::Vector2d::Constant(std::nan(""));
  return {su / sum, sv / sum};
}

/// The red channel of a normalised [3, H, W] crop in [0, 1] (ImageNet mean/std undone here, with
/// the constants written out rather than taken from the pipeline).
inline torch::Tensor red_channel(const torch::Tensor& normalised) {
  return (normalised[0] * 0.229 + 0.485).contiguous();
}

/// Checks that every well-separated, fully visible point of `points` [J, 2] has a dot in
/// `intensity` [H, W] within `tolerance` px; returns how many points were checked.
inline int expect_dots_at(const torch::Tensor& intensity, const torch::Tensor& points,
                          double tolerance = 1.0, int radius = 5) {
  const torch::Tensor contiguous = points.contiguous();
  const auto p = contiguous.accessor<float, 2>();
  const int count = static_cast<int>(points.size(0));
  const double h = intensity.size(0), w = intensity.size(1);
  int checked = 0;
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector2d q(p[j][0], p[j][1]);
    if (q.x() < radius + 1 || q.y() < radius + 1 || q.x() > w - radius - 2 ||
        q.y() > h - radius - 2)
      continue;
    bool isolated = true;
    for (int k = 0; k < count; ++k)
      if (k != j && (Eigen::Vector2d(p[k][0], p[k][1]) - q).norm() < 2.5 * radius) isolated = false;
    if (!isolated) continue;
    const Eigen::Vector2d found = dot_centroid(intensity, q, radius);
    EXPECT_LT((found - q).norm(), tolerance)
        << "point " << j << " expected at (" << q.x() << ", " << q.y() << "), dot found at ("
        << found.x() << ", " << found.y() << ")";
    ++checked;
  }
  return checked;
}

/// Max over views and joints of |P X - joints_2d| in pixels. proj [V, 3, 4], joints_3d [J, 3],
/// joints_2d [V, J, 2]; computed in float64.
inline double max_reprojection_error(const torch::Tensor& proj, const torch::Tensor& joints_3d,
                                     const torch::Tensor& joints_2d) {
  const auto P = proj.to(torch::kFloat64);
  const auto X = torch::cat(
      {joints_3d.to(torch::kFloat64), torch::ones({joints_3d.size(0), 1}, torch::kFloat64)}, 1);
  const auto x = torch::einsum("vij,nj->vni", {P, X});
  const auto uv = x.slice(2, 0, 2) / x.slice(2, 2, 3);
  return (uv - joints_2d.to(torch::kFloat64)).norm(2, {2}).max().item<double>();
}

}  // namespace mvpose::data::testing
