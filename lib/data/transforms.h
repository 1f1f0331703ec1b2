#pragma once

// The image transforms of the sample pipeline, each paired with the camera transform that
// matches it (geometry::Camera), so that a crop and its camera never drift apart.

#include <array>
#include <opencv2/core.hpp>
#include <string>

#include "core/random.h"
#include "data/sample.h"
#include "geometry/camera.h"

namespace mvpose::data {

/// The virtual camera of a square crop: the source camera re-pointed at the (undistorted) centre
/// of `box`, seeing a square of side max(box width, box height) * scale as `size` x `size`
/// pixels, then rolled by `rotation` radians about its optical axis. No distortion. The crop is
/// then one warp (warp_image), so undistortion, re-pointing, resizing and rotation sample the
/// source image once.
geometry::Camera crop_camera(const geometry::Camera& source, const Box& box, double scale, int size,
                             double rotation = 0.0);

/// The box of `joints_3d` [3, J] projected into `camera` (with distortion); empty when a joint is
/// behind the camera.
Box projected_box(const geometry::Camera& camera, const Eigen::Matrix3Xd& joints_3d);

/// `box` grown by `margin` times its larger side on every side and clipped to `camera`'s image;
/// empty when less than two pixels of it are inside (the person is not in this view).
Box grown_box(const Box& box, double margin, const geometry::Camera& camera);

/// The box a person is cropped to, as the synthetic data's boxes are made: `points` [3, N] (those
/// finite and in front of `camera`) projected, grown by `margin` (grown_box); empty when no point
/// is in front of the camera or the box falls outside the image.
Box box_around(const geometry::Camera& camera, const Eigen::Matrix3Xd& points, double margin);

/// `image` (taken by `source`) as `target` sees it: target.width x target.height, bilinear,
/// black outside the source image. Both cameras must share their centre.
cv::Mat warp_image(const cv::Mat& image, const geometry::Camera& source,
                   const geometry::Camera& target);

/// Reads an image file as 8-bit BGR; throws mvpose::Error naming the file when it is missing,
/// unreadable, or a truncated or corrupt JPEG (which OpenCV would decode partially without
/// failing, libjpeg printing a warning that names no file). JPEGs are decoded by libjpeg with
/// its warnings treated as errors, as cv::imdecode decodes them otherwise (no EXIF rotation).
cv::Mat read_image(const std::string& path);

/// Random brightness, contrast and saturation, each a factor in [1 - strength, 1 + strength]
/// (torchvision's ColorJitter). `rgb`: H x W float RGB in [0, 1], changed in place and clamped.
void color_jitter(cv::Mat* rgb, double strength, core::Random* random);

/// 8-bit BGR (OpenCV's order) -> float RGB in [0, 1].
cv::Mat to_rgb_float(const cv::Mat& bgr);

/// H x W float RGB in [0, 1] -> [3, H, W] float, (x - mean) / std per channel.
torch::Tensor to_normalised_tensor(const cv::Mat& rgb, const std::array<double, 3>& mean,
                                   const std::array<double, 3>& std);

/// The inverse of to_normalised_tensor, to 8-bit BGR (for drawing). image: [3, H, W].
cv::Mat to_bgr_image(const torch::Tensor& image, const std::array<double, 3>& mean,
                     const std::array<double, 3>& std);

}  // namespace mvpose::data
