#pragma once

// A small dataset in the plain format with generated images, for benchmarks and tests: a ring of
// distorted cameras around a cloud of joints, each image black with a bright Gaussian dot at every
// joint's distorted projection (and optional noise texture). Content and labels agree by
// construction, so a pipeline that keeps images and cameras together finds the dots at joints_2d.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "data/plain_format.h"
#include "geometry/camera.h"

namespace mvpose::data {

struct FixtureOptions {
  /// Cameras of the rig.
  int views = 4;
  /// Frames (all of subject "S1", action "Directions-1").
  int frames = 4;
  /// Image width and height in pixels.
  int width = 320;
  int height = 240;
  /// Distortion of every camera (k1, k2, p1, p2, k3) and its model.
  geometry::Distortion distortion{geometry::DistortionModel::kOpenCV,
                                  {-0.2, 0.05, 1e-3, -5e-4, 0.0}};
  /// Standard deviation of the joint dots in pixels.
  double dot_sigma = 1.5;
  /// Add random noise texture to the background (realistic JPEG decode cost for benchmarks).
  bool texture = false;
  /// Seed of the joints and the texture.
  uint64_t seed = 1;
};

/// A ring of `views` cameras 4 m from the origin looking at (0, 0, 900) mm, z up, focal length
/// 1.1 x width, with `distortion`.
geometry::Rig fixture_rig(const FixtureOptions& options);

/// Writes the dataset to `root` (labels/ and processed/.../imageSequence/, JPEG quality 95) and
/// returns the labels written.
PlainLabels write_fixture_dataset(const std::string& root, const FixtureOptions& options);

/// Renders one fixture image: black (or noise), a dot at each column of `pixels` [2, J].
cv::Mat render_dots(int width, int height, const Eigen::Matrix2Xd& pixels, double sigma,
                    bool texture, uint64_t seed);

}  // namespace mvpose::data
