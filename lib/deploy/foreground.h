#pragma once

// Where the person is in a static camera's image, without a detector: what differs from the
// camera's background, the per-pixel median of frames spread over the recording (a person who
// moves is somewhere else in most of them). Sequence prediction starts its detections from these
// boxes; a model trained on crops centred on a person cannot find one in a whole image.

#include <opencv2/core.hpp>
#include <vector>

#include "data/sample.h"

namespace mvpose::deploy {

/// The per-pixel, per-channel median of `frames` (8-bit BGR, all the same size, at least one).
cv::Mat median_background(const std::vector<cv::Mat>& frames);

/// What counts as foreground, and where it is looked for.
struct ForegroundOptions {
  /// Grey levels by which some channel must differ from the background.
  int threshold = 30;
  /// The least share of the image a region must cover.
  double min_area = 0.002;
  /// The regions are found at this many pixels at most on the longer side: a person is far
  /// larger than a pixel there, and their cost grows with the resolution.
  int max_side = 320;
};

/// The box of the largest region where `image` differs from `background` (small specks opened
/// away), in pixels of the image; empty when no region is large enough.
data::Box foreground_box(const cv::Mat& image, const cv::Mat& background,
                         const ForegroundOptions& options = {});

}  // namespace mvpose::deploy
