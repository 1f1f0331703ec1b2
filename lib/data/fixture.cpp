#include "data/fixture.h"

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/io.h"
#include "core/math.h"
#include "core/random.h"
#include "data/joints.h"
#include "data/transforms.h"

namespace mvpose::data {
namespace {

// A look-at camera whose principal point is a few pixels off the image centre, as real ones are.
geometry::Camera look_at(const std::string& name, const Eigen::Vector3d& centre,
                         const Eigen::Vector3d& target, const FixtureOptions& o) {
  const double f = 1.1 * o.width;
  geometry::Camera camera =
      geometry::look_at_camera(name, centre, target, 0.0, f, o.width, o.height);
  camera.K(0, 2) += 3.0;
  camera.K(1, 2) -= 2.0;
  camera.distortion = o.distortion;
  return camera;
}

}  // namespace

geometry::Rig fixture_rig(const FixtureOptions& options) {
  geometry::Rig rig;
  for (int v = 0; v < options.views; ++v) {
    // Heights and distances vary a little so that no view is a rotated copy of another.
    const double azimuth = 2.0 * core::kPi * v / options.views + 0.3;
    const double distance = 4000.0 + 150.0 * v;
    const Eigen::Vector3d centre(distance * std::cos(azimuth), distance * std::sin(azimuth),
                                 1200.0 + 100.0 * v);
    rig.cameras.push_back(
        look_at("cam" + std::to_string(v + 1), centre, {0.0, 0.0, 900.0}, options));
  }
  return rig;
}

cv::Mat render_dots(int width, int height, const Eigen::Matrix2Xd& pixels, double sigma,
                    bool texture, uint64_t seed) {
  cv::Mat image(height, width, CV_8UC3, cv::Scalar::all(0));
  if (texture) {
    cv::RNG rng(seed);
    rng.fill(image, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(96));
  }
  const int radius = static_cast<int>(std::ceil(4.0 * sigma));
  for (Eigen::Index j = 0; j < pixels.cols(); ++j) {
    const double cu = pixels(0, j), cv_ = pixels(1, j);
    if (!std::isfinite(cu) || !std::isfinite(cv_)) continue;
    for (int v = static_cast<int>(cv_) - radius; v <= static_cast<int>(cv_) + radius; ++v) {
      for (int u = static_cast<int>(cu) - radius; u <= static_cast<int>(cu) + radius; ++u) {
        if (u < 0 || v < 0 || u >= width || v >= height) continue;
        const double d2 = (u - cu) * (u - cu) + (v - cv_) * (v - cv_);
        const double value = 255.0 * std::exp(-0.5 * d2 / (sigma * sigma));
        auto& px = image.at<cv::Vec3b>(v, u);
        for (int c = 0; c < 3; ++c)
          px[c] = static_cast<unsigned char>(std::min(255.0, std::max<double>(px[c], value)));
      }
    }
  }
  return image;
}

PlainLabels write_fixture_dataset(const std::string& root, const FixtureOptions& options) {
  PlainLabels labels;
  const geometry::Rig rig = fixture_rig(options);
  const int joints = h36m17().size();
  labels.subject_names = {"S1"};
  labels.action_names = {"Directions-1"};
  for (const auto& camera : rig.cameras) labels.camera_names.push_back(camera.name);
  labels.rigs["S1"] = rig;
  core::Random random(options.seed);
  for (int f = 0; f < options.frames; ++f) {
    Eigen::Matrix3Xd joints_3d(3, joints);
    for (int j = 0; j < joints; ++j) {
      const double x = random.uniform(-350.0, 350.0), y = random.uniform(-350.0, 350.0);
      joints_3d.col(j) << x, y, random.uniform(100.0, 1700.0);
    }
    labels.subject_idx.push_back(0);
    labels.action_idx.push_back(0);
    labels.frame_idx.push_back(f);
    for (int j = 0; j < joints; ++j)
      for (int k = 0; k < 3; ++k) labels.joints_3d.push_back(static_cast<float>(joints_3d(k, j)));
    for (const auto& camera : rig.cameras) {
      const Eigen::Matrix2Xd pixels = camera.project(joints_3d, true);
      const Box box = projected_box(camera, joints_3d);
      const double margin = 0.1 * std::max(box.bottom - box.top, box.right - box.left);
      labels.bboxes.insert(labels.bboxes.end(),
                           {static_cast<int32_t>(std::floor(box.top - margin)),
                            static_cast<int32_t>(std::floor(box.left - margin)),
                            static_cast<int32_t>(std::ceil(box.bottom + margin)),
                            static_cast<int32_t>(std::ceil(box.right + margin))});
      const cv::Mat image = render_dots(options.width, options.height, pixels, options.dot_sigma,
                                        options.texture, options.seed * 7919 + f);
      const std::string path = plain_image_path(root, "S1", "Directions-1", camera.name, f);
      core::make_directories(std::filesystem::path(path).parent_path().string());
      std::vector<unsigned char> jpeg;
      cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
      core::write_file_atomic(path, [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(jpeg.data()),
                  static_cast<std::streamsize>(jpeg.size()));
      });
    }
  }
  write_plain_labels(root, labels);
  return labels;
}

}  // namespace mvpose::data
