#pragma once

// Cameras for the models tests: look-at pinhole cameras around the origin, built in float64 from
// their definition (K, R, t) so that tests can compare against the factors they started from.

#include <torch/torch.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/math.h"

namespace mvpose::models::testing {

struct TestCamera {
  torch::Tensor k;  // [3, 3]
  torch::Tensor r;  // [3, 3] cam_from_world
  torch::Tensor t;  // [3] millimetres
  torch::Tensor proj() const { return torch::matmul(k, torch::cat({r, t.unsqueeze(1)}, 1)); }
};

// A camera at `distance` mm from the origin at the given azimuth/elevation (radians), looking at
// the origin, with focal length 1.2 x size and the principal point at the crop centre.
inline TestCamera look_at_camera(double azimuth, double elevation, double distance, int64_t size) {
  const auto f64 = torch::kFloat64;
  const auto centre = torch::tensor(
      {distance * std::cos(elevation) * std::cos(azimuth),
       distance * std::cos(elevation) * std::sin(azimuth), distance * std::sin(elevation)},
      f64);
  const auto z = -centre / centre.norm();
  const auto up = torch::tensor({0.0, 0.0, 1.0}, f64);
  const auto x = torch::cross(z, up, 0) / torch::cross(z, up, 0).norm();
  const auto y = torch::cross(z, x, 0);
  TestCamera camera;
  camera.r = torch::stack({x, y, z});
  camera.t = -torch::matmul(camera.r, centre);
  const double f = 1.2 * size, c = size / 2.0 - 0.5;
  camera.k = torch::tensor({f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0}, f64).view({3, 3});
  return camera;
}

// [B, V, 3, 4] projection matrices of V cameras spread in azimuth, varying per batch element.
inline torch::Tensor rig_proj(int64_t batch, int64_t views, int64_t size, double offset = 0.0) {
  std::vector<torch::Tensor> rows;
  for (int64_t b = 0; b < batch; ++b) {
    std::vector<torch::Tensor> cams;
    for (int64_t v = 0; v < views; ++v) {
      const double azimuth = offset + 0.3 * b + 2.0 * core::kPi * v / views;
      cams.push_back(look_at_camera(azimuth, 0.2 + 0.1 * v, 4000.0 + 300.0 * v, size).proj());
    }
    rows.push_back(torch::stack(cams));
  }
  return torch::stack(rows);
}

}  // namespace mvpose::models::testing
