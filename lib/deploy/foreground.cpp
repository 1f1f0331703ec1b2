#include "deploy/foreground.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace mvpose::deploy {

cv::Mat median_background(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw Error("a background needs at least one frame");
  const cv::Mat& first = frames.front();
  for (const auto& frame : frames)
    if (frame.size() != first.size() || frame.type() != CV_8UC3)
      throw Error("background frames must be 8-bit BGR images of one size");
  cv::Mat background(first.size(), CV_8UC3);
  const size_t n = frames.size();
  std::vector<uint8_t> values(n);
  for (int y = 0; y < first.rows; ++y)
    for (int x = 0; x < first.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        for (size_t i = 0; i < n; ++i) values[i] = frames[i].at<cv::Vec3b>(y, x)[c];
        std::nth_element(values.begin(), values.begin() + n / 2, values.end());
        background.at<cv::Vec3b>(y, x)[c] = values[n / 2];
      }
  return background;
}

data::Box foreground_box(const cv::Mat& image, const cv::Mat& background,
                         const ForegroundOptions& options) {
  const int threshold = options.threshold, max_side = options.max_side;
  const double min_area = options.min_area;
  if (max_side < 16) throw Error("foreground_box: max_side must be >= 16 pixels");
  if (image.size() != background.size() || image.type() != background.type())
    throw Error("an image and its background differ in size or type");
  cv::Mat difference, channels[3];
  cv::absdiff(image, background, difference);
  cv::split(difference, channels);
  cv::Mat largest = cv::max(cv::max(channels[0], channels[1]), channels[2]);
  // Closing gaps at full resolution costs a 1000x1000 image a tenth of a second per view.
  const double scale =
      std::min(1.0, static_cast<double>(max_side) / std::max(image.cols, image.rows));
  if (scale < 1.0) cv::resize(largest, largest, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::Mat mask = largest > threshold;
  // Specks of noise and compression are smaller than a person's limbs.
  const int side = std::max(3, (mask.cols + mask.rows) / 400 * 2 + 1);
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, {side, side}));
  // A limb that matches the background where it crosses it splits the person in pieces: close
  // gaps of about a twentieth of the image.
  const int gap = (mask.cols + mask.rows) / 40 * 2 + 1;
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, {gap, gap}));
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
  int best = 0;
  for (int i = 1; i < count; ++i)
    if (best == 0 || stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA))
      best = i;
  if (best == 0 || stats.at<int>(best, cv::CC_STAT_AREA) < min_area * mask.total()) return {};
  const double left = stats.at<int>(best, cv::CC_STAT_LEFT) / scale;
  const double top = stats.at<int>(best, cv::CC_STAT_TOP) / scale;
  return {top, left,
          std::min(image.rows - 1.0, top + stats.at<int>(best, cv::CC_STAT_HEIGHT) / scale - 1.0),
          std::min(image.cols - 1.0, left + stats.at<int>(best, cv::CC_STAT_WIDTH) / scale - 1.0)};
}

}  // namespace mvpose::deploy
