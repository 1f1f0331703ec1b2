#include "synth/render.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "synth/rigs.h"

namespace mvpose::synth {
namespace {

using Eigen::Vector3d;
using geometry::look_at_camera;

Appearance plain_look() {
  Appearance look = random_appearance(3, 0.04);
  look.top_pattern = look.bottom_pattern = 0;
  return look;
}

Joints standing(double yaw) {
  PoseAngles pose;
  pose.yaw = yaw;
  pose.shoulder_abduct = {0.3, 0.3};
  pose.elbow_flex = {0.3, 0.3};
  return forward_kinematics(mean_body_shape(), pose, Vector3d(0, 0, 0), true);
}

RenderOptions clean() {
  RenderOptions options;
  options.blur = 0;
  options.noise = 0;
  options.occluders = 0;
  return options;
}

// The body `standing` on a black background, plainly dressed and rendered without blur or noise.
RenderedView render_plain(const geometry::Camera& camera, const Joints& joints, uint64_t seed,
                          LimbColourMode mode = LimbColourMode::kClothing,
                          const std::vector<Occluder>& occluders = {}) {
  const cv::Mat background(camera.height, camera.width, CV_8UC3, cv::Scalar(0, 0, 0));
  Random rng(seed);
  return render_view(camera, background, joints, plain_look(), mode, occluders, clean(), rng);
}

Eigen::Matrix2Xd project_joints(const geometry::Camera& camera, const Joints& joints) {
  Eigen::Matrix3Xd world(3, joints.size());
  for (size_t j = 0; j < joints.size(); ++j) world.col(j) = joints[j];
  return camera.project(world, true);
}

TEST(Render, JointsProjectedWithDistortionLandOnBodyPixels) {
  // A strongly distorted camera with the body near the image edge: the distorted and the ideal
  // projections differ by many pixels, and only the distorted one may land on the body.
  auto camera =
      look_at_camera("c", Vector3d(4000, 1500, 1400), Vector3d(0, 0, 900), 0.0, 700, 400, 300);
  camera.distortion.coefficients = {-0.3, 0.08, 0, 0, 0};
  const Joints joints = standing(0.4);
  const auto view = render_plain(camera, joints, 1);
  const Eigen::Matrix2Xd uv = project_joints(camera, joints);
  int on_body = 0;
  for (int j = 0; j < joint::kCount; ++j) {
    const int u = static_cast<int>(std::lround(uv(0, j))),
              v = static_cast<int>(std::lround(uv(1, j)));
    ASSERT_TRUE(u >= 0 && v >= 0 && u < 400 && v < 300) << j;
    on_body += view.body_mask.at<uint8_t>(v, u) > 0;
  }
  EXPECT_EQ(on_body, joint::kCount);
  EXPECT_GT(cv::countNonZero(view.body_mask), 2000);
}

TEST(Render, SideViewHidesTheFarLeg) {
  // The body faces +x; a camera on its left (+y) sees the left leg in front of the right one.
  const auto camera =
      look_at_camera("side", Vector3d(0, 4000, 900), Vector3d(0, 0, 900), 0.0, 500, 320, 320);
  const Joints joints = standing(0.0);
  const auto view = render_plain(camera, joints, 2);
  EXPECT_TRUE(view.visible[joint::kLKnee]);
  EXPECT_TRUE(view.visible[joint::kLAnkle]);
  EXPECT_FALSE(view.visible[joint::kRKnee]);
  EXPECT_FALSE(view.visible[joint::kRAnkle]);
}

TEST(Render, BoxBetweenCameraAndBodyHidesJoints) {
  const auto camera =
      look_at_camera("front", Vector3d(4000, 0, 900), Vector3d(0, 0, 900), 0.0, 800, 320, 320);
  const Joints joints = standing(0.0);
  Occluder box;
  box.centre = Vector3d(2000, 0, 0);
  box.size = Vector3d(400, 900, 1100);  // hides the legs and pelvis, not the head
  box.bgr = {90, 90, 200};
  const auto view = render_plain(camera, joints, 3, LimbColourMode::kClothing, {box});
  EXPECT_FALSE(view.visible[joint::kRKnee]);
  EXPECT_FALSE(view.visible[joint::kPelvis]);
  EXPECT_TRUE(view.visible[joint::kHeadTop]);
}

TEST(Render, ClothingModeMakesLeftAndRightAlikeAndPerLimbModeDoesNot) {
  const auto camera =
      look_at_camera("front", Vector3d(4000, 0, 900), Vector3d(0, 0, 900), 0.0, 900, 320, 320);
  const Joints joints = standing(0.0);
  const auto difference = [&](LimbColourMode mode) {
    const auto view = render_plain(camera, joints, 4, mode);
    const Eigen::Matrix2Xd uv = project_joints(camera, joints);
    // Mid-thigh pixels of both legs.
    const auto at = [&](int hip, int knee) {
      const Eigen::Vector2d p = 0.5 * (uv.col(hip) + uv.col(knee));
      return cv::Vec3d(view.image.at<cv::Vec3b>(cvRound(p.y()), cvRound(p.x())));
    };
    return cv::norm(at(joint::kRHip, joint::kRKnee) - at(joint::kLHip, joint::kLKnee));
  };
  EXPECT_LT(difference(LimbColourMode::kClothing), 25.0);
  EXPECT_GT(difference(LimbColourMode::kPerLimb), 40.0);
}

TEST(Render, BackgroundHasClutterAndTheRightSize) {
  const auto camera =
      look_at_camera("c", Vector3d(4000, 1000, 1500), Vector3d(0, 0, 900), 0.0, 500, 200, 150);
  RenderOptions options;
  Random a(5), b(5);
  const cv::Mat one = render_background(camera, options, a),
                two = render_background(camera, options, b);
  EXPECT_EQ(one.size(), cv::Size(200, 150));
  EXPECT_EQ(cv::norm(one, two, cv::NORM_INF), 0.0);  // seeded
  cv::Scalar mean, sd;
  cv::meanStdDev(one, mean, sd);
  EXPECT_GT(sd[0] + sd[1] + sd[2], 30.0);  // not a plain wall
}

TEST(Render, BadOptionsAndInputsAreErrors) {
  RenderOptions options;
  options.noise = -1;
  EXPECT_THROW(options.check(), Error);
  const auto camera =
      look_at_camera("c", Vector3d(4000, 0, 900), Vector3d(0, 0, 900), 0.0, 500, 64, 64);
  Random rng(0);
  const cv::Mat wrong(10, 10, CV_8UC3);
  EXPECT_THROW(render_view(camera, wrong, standing(0), plain_look(), LimbColourMode::kClothing, {},
                           clean(), rng),
               Error);
}

}  // namespace
}  // namespace mvpose::synth
