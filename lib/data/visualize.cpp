#include "data/visualize.h"

#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/io.h"
#include "data/transforms.h"

namespace mvpose::data {
namespace {

// A square box centred on the distorted projection of `point` (so the crop is centred on it),
// as wide as `extent` seen at the point's depth; empty when the point is behind the camera. The
// box of a cube's projected corners would not do: corners near the camera or far outside the
// image blow it up, and a polynomial distortion model beyond its range sends it off the point.
Box box_around_point(const geometry::Camera& camera, const Eigen::Vector3d& point, double extent) {
  const double depth = camera.cam_from_world(point).z();
  if (!(depth > 0.0)) return {};
  const Eigen::Vector2d centre = camera.project(point, true).col(0);
  const double half = 0.25 * (camera.K(0, 0) + camera.K(1, 1)) * extent / depth;
  if (!centre.allFinite() || !(half > 0.0)) return {};
  return {centre.y() - half, centre.x() - half, centre.y() + half, centre.x() + half};
}

}  // namespace

void draw_skeleton(cv::Mat& image, const torch::Tensor& joints_2d, const JointSet* joints,
                   const cv::Scalar& bone_colour, const cv::Scalar& joint_colour) {
  const auto p = joints_2d.to(torch::kCPU, torch::kFloat).contiguous();
  const auto a = p.accessor<float, 2>();
  const int64_t count = p.size(0);
  // Drawing at 4x sub-pixel precision (shift 2) keeps dots where the labels are; non-finite
  // points (a failed prediction) are not drawn.
  constexpr int kShift = 2;
  auto finite = [&](int64_t j) { return std::isfinite(a[j][0]) && std::isfinite(a[j][1]); };
  auto fixed = [&](int64_t j) { return cv::Point(cvRound(a[j][0] * 4), cvRound(a[j][1] * 4)); };
  if (joints && joints->size() == count)
    for (const auto& [i, j] : joints->bones)
      if (finite(i) && finite(j))
        cv::line(image, fixed(i), fixed(j), bone_colour, 1, cv::LINE_AA, kShift);
  for (int64_t j = 0; j < count; ++j)
    if (finite(j)) cv::circle(image, fixed(j), 3 * 4, joint_colour, 1, cv::LINE_AA, kShift);
}

cv::Mat draw_sample(const Sample& sample, const JointSet* joints, const PipelineOptions& options) {
  const int64_t views = sample.images.size(0);
  const bool bones = joints && joints->size() == sample.joints_2d.size(1);
  std::vector<cv::Mat> crops;
  for (int64_t v = 0; v < views; ++v) {
    cv::Mat crop = to_bgr_image(sample.images[v], options.mean, options.std);
    draw_skeleton(crop, sample.joints_2d[v], bones ? joints : nullptr, cv::Scalar(0, 200, 255),
                  cv::Scalar(0, 255, 0));
    if (!sample.valid[v].item<bool>()) {
      cv::line(crop, {0, 0}, {crop.cols - 1, crop.rows - 1}, cv::Scalar(0, 0, 255), 2);
      cv::line(crop, {crop.cols - 1, 0}, {0, crop.rows - 1}, cv::Scalar(0, 0, 255), 2);
    }
    const std::string label = v < static_cast<int64_t>(sample.id.cameras.size())
                                  ? sample.id.cameras[v]
                                  : std::to_string(v);
    cv::putText(crop, label, {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(255, 255, 255), 1);
    crops.push_back(crop);
  }
  cv::Mat row;
  cv::hconcat(crops, row);
  return row;
}

void write_sample_png(const Sample& sample, const JointSet* joints, const PipelineOptions& options,
                      const std::string& path) {
  write_png(draw_sample(sample, joints, options), path);
}

void write_png(const cv::Mat& image, const std::string& path) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", image, png)) throw Error(path + ": PNG encoding failed");
  core::write_file_atomic(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

RawSample raw_sample_around_point(const geometry::Rig& rig, const std::vector<std::string>& images,
                                  const Eigen::Vector3d& point, double extent) {
  if (images.size() != rig.cameras.size())
    throw Error("raw_sample_around_point: " + std::to_string(images.size()) + " images for " +
                std::to_string(rig.cameras.size()) + " cameras");
  RawSample sample;
  sample.id.dataset = "rig";
  sample.joints_3d.resize(3, 9);
  sample.joints_3d.col(0) = point;
  for (int c = 0; c < 8; ++c)
    sample.joints_3d.col(c + 1) =
        point + 0.5 * extent * Eigen::Vector3d(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1);
  for (size_t v = 0; v < images.size(); ++v) {
    RawView view;
    view.camera = rig.cameras[v];
    view.image_path = images[v];
    view.box = box_around_point(view.camera, point, extent);
    view.valid = !view.box.empty();
    sample.id.cameras.push_back(view.camera.name);
    sample.views.push_back(std::move(view));
  }
  return sample;
}

}  // namespace mvpose::data
