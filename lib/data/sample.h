#pragma once

// What a dataset hands to the pipeline (RawSample: full images, calibrated cameras, boxes, 3D
// labels) and what the pipeline hands to the models (Sample / Batch: crops as tensors with the
// cameras that took them). Every format produces the same RawSample, so everything after
// Dataset::get is shared.

#include <torch/torch.h>

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "data/sample_id.h"
#include "geometry/camera.h"

namespace mvpose::data {

/// Values of Sample::joints_visible.
constexpr int8_t kJointHidden = 0;   ///< hidden by a nearer surface, or outside the image
constexpr int8_t kJointVisible = 1;  ///< seen in the view
constexpr int8_t kJointVisibilityUnknown = -1;  ///< the dataset does not say

/// Where a sample came from; enough to find its images again.
/// Box in pixels of the original image, (top, left, bottom, right) as learnable-triangulation's
/// bbox_by_camera_tlbr; all zero means the view is missing.
struct Box {
  double top = 0, left = 0, bottom = 0, right = 0;
  bool empty() const { return !(bottom > top && right > left); }
};

/// One view of a RawSample.
struct RawView {
  /// The image file; read by the pipeline unless `image` is already set.
  std::string image_path;
  /// An image already in memory (BGR, 8-bit, as cv::imread gives); takes precedence over the path.
  cv::Mat image;
  /// The camera of the full image (its distortion is zero for undistorted image sets).
  geometry::Camera camera;
  /// The person's box in the full image.
  Box box;
  /// False for a view that is missing in the dataset: no image is read and the crop is black.
  bool valid = true;
  /// Per joint: 1 where the joint is seen in this view, 0 where it is hidden (by a nearer
  /// surface, or outside the image); empty when the dataset does not say (labels/
  /// joints_visible.npy of the plain format). Only evaluation reads it: hidden joints are still
  /// labelled and trained on.
  std::vector<uint8_t> joints_visible;
};

struct RawSample {
  SampleId id;
  std::vector<RawView> views;
  /// [3, J] world millimetres.
  Eigen::Matrix3Xd joints_3d;
};

/// A multi-view sample ready for a model. V views, J joints, H x W crops.
struct Sample {
  torch::Tensor images;     ///< [V, 3, H, W] float, ImageNet-normalised RGB
  torch::Tensor K;          ///< [V, 3, 3] float, img_from_cam of the crop
  torch::Tensor R;          ///< [V, 3, 3] float, cam_from_world rotation
  torch::Tensor t;          ///< [V, 3] float, cam_from_world translation, mm
  torch::Tensor proj;       ///< [V, 3, 4] float, P = K [R | t] in crop pixels
  torch::Tensor joints_2d;  ///< [V, J, 2] float, crop pixels (undistorted projection)
  torch::Tensor joints_3d;  ///< [J, 3] float, world mm
  torch::Tensor valid;      ///< [V] bool
  /// [V, J] int8: kJointVisible, kJointHidden or kJointVisibilityUnknown.
  torch::Tensor joints_visible;
  SampleId id;
  /// The final (crop) cameras, in view order; `proj` etc. are these in tensor form.
  std::vector<geometry::Camera> cameras;
};

/// B samples stacked: every tensor of Sample with a leading B.
struct Batch {
  torch::Tensor images;          ///< [B, V, 3, H, W]
  torch::Tensor K;               ///< [B, V, 3, 3]
  torch::Tensor R;               ///< [B, V, 3, 3]
  torch::Tensor t;               ///< [B, V, 3]
  torch::Tensor proj;            ///< [B, V, 3, 4]
  torch::Tensor joints_2d;       ///< [B, V, J, 2]
  torch::Tensor joints_3d;       ///< [B, J, 3]
  torch::Tensor valid;           ///< [B, V]
  torch::Tensor joints_visible;  ///< [B, V, J] int8
  std::vector<SampleId> ids;

  int64_t size() const { return static_cast<int64_t>(ids.size()); }
};

/// Stacks samples into a batch; throws mvpose::Error when their view counts, crop sizes or joint
/// counts differ (naming the first sample that differs).
Batch collate(const std::vector<Sample>& samples);

}  // namespace mvpose::data
