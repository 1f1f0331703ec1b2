#pragma once

// Pictures of samples: the crops of a Sample in a row with the projected joints and bones, so a
// look at one PNG shows whether images and cameras agree.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "data/joints.h"
#include "data/pipeline.h"
#include "data/sample.h"
#include "geometry/camera.h"

namespace mvpose::data {

/// Draws joints [J, 2] (pixels of `image`) as circles of `joint_colour` and, when `joints` has J
/// joints, its bones as lines of `bone_colour` (BGR), at sub-pixel precision.
void draw_skeleton(cv::Mat& image, const torch::Tensor& joints_2d, const JointSet* joints,
                   const cv::Scalar& bone_colour, const cv::Scalar& joint_colour);

/// The sample's crops side by side (8-bit BGR), joints_2d as dots and `joints`' bones as lines
/// (no bones when `joints` is null or its size differs from J); invalid views are crossed out.
cv::Mat draw_sample(const Sample& sample, const JointSet* joints, const PipelineOptions& options);

/// Writes an 8-bit image as PNG, atomically.
void write_png(const cv::Mat& image, const std::string& path);

/// Writes draw_sample() as PNG, atomically.
void write_sample_png(const Sample& sample, const JointSet* joints, const PipelineOptions& options,
                      const std::string& path);

/// A RawSample of one rig and one image per camera (same order); each view's box is a square
/// centred on `point`'s projection, as wide as `extent` (world units) at the point's depth, so
/// the crops are centred on it. joints_3d is the point and the 8 corners of the cube of side
/// `extent` centred on it.
RawSample raw_sample_around_point(const geometry::Rig& rig, const std::vector<std::string>& images,
                                  const Eigen::Vector3d& point, double extent);

}  // namespace mvpose::data
