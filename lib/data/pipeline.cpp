#include "data/pipeline.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/math.h"
#include "data/image_cache.h"
#include "data/transforms.h"

namespace mvpose::data {
namespace {

torch::Tensor to_tensor(const Eigen::MatrixXd& m) {
  torch::Tensor out = torch::empty({m.rows(), m.cols()}, torch::kFloat32);
  auto a = out.accessor<float, 2>();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) a[r][c] = static_cast<float>(m(r, c));
  return out;
}

// A box for a view without one: the projected joints, or the whole image when they are not in
// front of the camera.
Box fallback_box(const geometry::Camera& camera, const Eigen::Matrix3Xd& joints_3d) {
  Box box = projected_box(camera, joints_3d);
  if (box.empty()) box = {0.0, 0.0, double(camera.height - 1), double(camera.width - 1)};
  return box;
}

// Human3.6M's frames differ from the sizes its camera tables give by two rows for some subjects
// (camera 55011271 is 1000x1002 for S7, see the mmpose fixtures); a difference of a few rows is
// that, more is an error.
constexpr int kSizeTolerance = 2;

}  // namespace

void PipelineOptions::check() const {
  if (input_size < 8) throw Error("input_size must be >= 8, got " + std::to_string(input_size));
  if (!(crop_scale > 0.0)) throw Error("crop_scale must be > 0");
  if (!(rotation_deg >= 0.0 && rotation_deg <= 180.0))
    throw Error("augment.rotation_deg must be in [0, 180]");
  if (!(color_jitter >= 0.0 && color_jitter < 1.0))
    throw Error("augment.color_jitter must be in [0, 1)");
  if (!(scale_jitter >= 0.0 && scale_jitter < 1.0)) throw Error("augment.scale must be in [0, 1)");
  if (!(shift >= 0.0 && shift <= 0.5)) throw Error("augment.shift must be in [0, 0.5]");
}

Pipeline::Pipeline(PipelineOptions options) : options_(std::move(options)) { options_.check(); }

Sample Pipeline::process(const RawSample& raw, uint64_t seed, bool images) const {
  const int size = options_.input_size;
  const int views = static_cast<int>(raw.views.size());
  const int joints = static_cast<int>(raw.joints_3d.cols());
  if (views == 0) throw Error(raw.id.to_string() + ": sample has no views");

  Sample sample;
  sample.id = raw.id;
  sample.images = torch::zeros({views, 3, size, size}, torch::kFloat32);
  sample.K = torch::empty({views, 3, 3}, torch::kFloat32);
  sample.R = torch::empty({views, 3, 3}, torch::kFloat32);
  sample.t = torch::empty({views, 3}, torch::kFloat32);
  sample.proj = torch::empty({views, 3, 4}, torch::kFloat32);
  sample.joints_2d = torch::empty({views, joints, 2}, torch::kFloat32);
  sample.joints_3d = to_tensor(raw.joints_3d).t().contiguous();
  sample.valid = torch::zeros({views}, torch::kBool);
  sample.joints_visible = torch::full({views, joints}, kJointVisibilityUnknown, torch::kInt8);
  auto visibility = sample.joints_visible.accessor<int8_t, 2>();

  for (int v = 0; v < views; ++v) {
    const RawView& view = raw.views[v];
    // Each view draws from a stream of its own (core::Random: the same draws with every standard
    // library), so one view's validity or jitter never changes another view's draw.
    core::Random view_random = core::Random::keyed(seed, {static_cast<uint64_t>(v)});
    const double angle =
        options_.augment
            ? view_random.uniform(-options_.rotation_deg, options_.rotation_deg) * core::kPi / 180.0
            : 0.0;
    const bool valid = view.valid && !view.box.empty();
    Box box = valid ? view.box : fallback_box(view.camera, raw.joints_3d);
    double scale = options_.crop_scale;
    // Drawn only when asked for, so that the other draws of the stream stay where they were.
    if (options_.augment && options_.scale_jitter > 0.0)
      scale *= view_random.uniform(1.0 - options_.scale_jitter, 1.0 + options_.scale_jitter);
    if (options_.augment && options_.shift > 0.0) {
      const double side = std::max(box.right - box.left, box.bottom - box.top) * scale;
      const double dx = view_random.uniform(-options_.shift, options_.shift) * side;
      const double dy = view_random.uniform(-options_.shift, options_.shift) * side;
      box = {box.top + dy, box.left + dx, box.bottom + dy, box.right + dx};
    }
    // The crop's errors (a box centre where the lens model cannot be inverted) name the sample.
    geometry::Camera crop;
    try {
      crop = crop_camera(view.camera, box, scale, size, angle);
    } catch (const Error& e) {
      throw Error(raw.id.to_string() + ", camera '" + view.camera.name + "': " + e.what());
    }
    if (valid && images) {
      const cv::Mat image = !view.image.empty() ? view.image
                            : image_cache_      ? image_cache_->get(view.image_path)
                                                : read_image(view.image_path);
      if (std::abs(image.cols - view.camera.width) > kSizeTolerance ||
          std::abs(image.rows - view.camera.height) > kSizeTolerance)
        throw Error((view.image_path.empty() ? raw.id.to_string() : view.image_path) +
                    ": image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                    " but camera '" + view.camera.name + "' is calibrated for " +
                    std::to_string(view.camera.width) + "x" + std::to_string(view.camera.height));
      cv::Mat rgb = to_rgb_float(warp_image(image, view.camera, crop));
      if (options_.augment) color_jitter(&rgb, options_.color_jitter, &view_random);
      sample.images[v] = to_normalised_tensor(rgb, options_.mean, options_.std);
    }
    sample.valid[v] = valid;
    if (!view.joints_visible.empty()) {
      if (static_cast<int>(view.joints_visible.size()) != joints)
        throw Error(raw.id.to_string() + ": view " + std::to_string(v) + " has visibility for " +
                    std::to_string(view.joints_visible.size()) + " joints, the sample has " +
                    std::to_string(joints));
      for (int j = 0; j < joints; ++j)
        visibility[v][j] = view.joints_visible[j] ? kJointVisible : kJointHidden;
    }
    sample.K[v] = to_tensor(crop.K);
    sample.R[v] = to_tensor(crop.R);
    sample.t[v] = to_tensor(crop.t).view({3});
    sample.proj[v] = to_tensor(crop.projection());
    // The crop is undistorted, so the pinhole projection is exact.
    sample.joints_2d[v] = to_tensor(crop.project(raw.joints_3d, false)).t();
    sample.cameras.push_back(crop);
  }
  return sample;
}

}  // namespace mvpose::data
