#include "geometry/camera.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "core/error.h"
#include "core/math.h"

namespace mvpose::geometry {
namespace {

// A camera about 3 m from the origin looking roughly at it, with real-lens distortion.
Camera example_camera(DistortionModel model) {
  Camera camera;
  camera.name = "example";
  camera.K << 1150.0, 0.0, 512.5, 0.0, 1140.0, 498.0, 0.0, 0.0, 1.0;
  camera.R = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()) *
              Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()) *
              Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()))
                 .toRotationMatrix();
  camera.t = Eigen::Vector3d(120.0, -80.0, 3000.0);
  camera.distortion.model = model;
  camera.distortion.coefficients = {-0.21, 0.25, -0.0014, -0.001, -0.003};
  camera.width = 1000;
  camera.height = 1002;
  return camera;
}

// Points in front of example_camera whose images fall inside (and near the edges of) the image.
Eigen::Matrix3Xd example_points(const Camera& camera, int count) {
  Eigen::Matrix3Xd world(3, count);
  for (int i = 0; i < count; ++i) {
    const double a = 0.37 * i, b = 0.61 * i;
    const Eigen::Vector3d cam(1100.0 * std::sin(a), 1100.0 * std::cos(b),
                              3000.0 + 400.0 * std::sin(a + b));
    world.col(i) = camera.R.transpose() * (cam - camera.t);
  }
  return world;
}

void expect_near(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected, double tolerance) {
  ASSERT_EQ(actual.rows(), expected.rows());
  ASSERT_EQ(actual.cols(), expected.cols());
  EXPECT_LE((actual - expected).cwiseAbs().maxCoeff(), tolerance) << "actual:\n"
                                                                  << actual << "\nexpected:\n"
                                                                  << expected;
}

Eigen::Matrix3d matrix3(const YAML::Node& rows) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = rows[r][c].as<double>();
  return m;
}

// ---- Real data: the Human3.6M frames shipped with mmpose and their calibrations. ----

struct RealFrame {
  Camera camera;
  Eigen::Matrix3Xd world_mm;
  Eigen::Matrix2Xd labels;
};

std::vector<RealFrame> load_h36m_frames() {
  const std::filesystem::path real = std::filesystem::path(MVPOSE_SHARED_DIR) / "data" / "real";
  const auto cameras = YAML::LoadFile((real / "h36m-cameras" / "camera-parameters.json").string());
  const auto coco = YAML::LoadFile((real / "h36m-mmpose-fixtures" / "h36m_coco.json").string());
  std::vector<RealFrame> frames;
  for (size_t i = 0; i < coco["images"].size(); ++i) {
    const auto image = coco["images"][i];
    // File names are <subject>_<action>.<camera>_<frame>.jpg.
    const auto file = image["file_name"].as<std::string>();
    const std::string subject = file.substr(0, file.find('_'));
    const auto dot = file.find('.');
    const std::string camera_id = file.substr(dot + 1, file.find('_', dot) - dot - 1);
    const auto intrinsics = cameras["intrinsics"][camera_id];
    const auto extrinsics = cameras["extrinsics"][subject][camera_id];
    RealFrame frame;
    frame.camera.name = camera_id;
    frame.camera.K = matrix3(intrinsics["calibration_matrix"]);
    frame.camera.R = matrix3(extrinsics["R"]);
    for (int r = 0; r < 3; ++r) frame.camera.t(r) = extrinsics["t"][r][0].as<double>();
    for (int k = 0; k < 5; ++k)
      frame.camera.distortion.coefficients[k] = intrinsics["distortion"][k].as<double>();
    frame.camera.width = image["width"].as<int>();
    frame.camera.height = image["height"].as<int>();
    const auto annotation = coco["annotations"][i];
    EXPECT_EQ(annotation["image_id"].as<int>(), image["id"].as<int>());
    const auto k3 = annotation["keypoints_3d"], k2 = annotation["keypoints"];
    const int joints = static_cast<int>(k3.size() / 4);
    frame.world_mm.resize(3, joints);
    frame.labels.resize(2, joints);
    for (int j = 0; j < joints; ++j) {
      for (int d = 0; d < 3; ++d) frame.world_mm(d, j) = 1000.0 * k3[4 * j + d].as<double>();
      for (int d = 0; d < 2; ++d) frame.labels(d, j) = k2[3 * j + d].as<double>();
    }
    frames.push_back(frame);
  }
  return frames;
}

bool shared_data_present() {
  return std::filesystem::exists(std::filesystem::path(MVPOSE_SHARED_DIR) / "data" / "real" /
                                 "h36m-mmpose-fixtures" / "h36m_coco.json");
}

TEST(CameraRealH36M, H36MDistortionReproducesLabelsAndOpenCVDoesNot) {
  if (!shared_data_present())
    GTEST_SKIP() << "shared Human3.6M fixtures not found under " << MVPOSE_SHARED_DIR;
  const auto frames = load_h36m_frames();
  ASSERT_EQ(frames.size(), 4u);
  double worst_opencv = 0.0;
  for (auto frame : frames) {
    frame.camera.check();
    frame.camera.distortion.model = DistortionModel::kH36M;
    const auto h36m = frame.camera.project(frame.world_mm);
    EXPECT_LE((h36m - frame.labels).cwiseAbs().maxCoeff(), 0.01) << frame.camera.name;
    frame.camera.distortion.model = DistortionModel::kOpenCV;
    const auto opencv = frame.camera.project(frame.world_mm);
    worst_opencv = std::max(worst_opencv, (opencv - frame.labels).cwiseAbs().maxCoeff());
  }
  // The two models differ only in their tangential terms; on these frames that is ~0.19 px.
  EXPECT_GT(worst_opencv, 0.1);
}

TEST(CameraRealH36M, UndistortingLabelsRecoversPinholeProjection) {
  if (!shared_data_present())
    GTEST_SKIP() << "shared Human3.6M fixtures not found under " << MVPOSE_SHARED_DIR;
  for (auto frame : load_h36m_frames()) {
    frame.camera.distortion.model = DistortionModel::kH36M;
    expect_near(frame.camera.undistort_pixels(frame.labels),
                frame.camera.project(frame.world_mm, /*with_distortion=*/false), 0.01);
  }
}

// ---- Distortion models. ----

TEST(Distortion, OpenCVModelMatchesCvProjectPoints) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const auto world = example_points(camera, 40);
  std::vector<cv::Point3d> object;
  for (int i = 0; i < world.cols(); ++i) object.emplace_back(world(0, i), world(1, i), world(2, i));
  cv::Mat k(3, 3, CV_64F), r(3, 3, CV_64F), rvec,
      tvec = (cv::Mat_<double>(3, 1) << camera.t.x(), camera.t.y(), camera.t.z());
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      k.at<double>(i, j) = camera.K(i, j);
      r.at<double>(i, j) = camera.R(i, j);
    }
  cv::Rodrigues(r, rvec);
  const auto& c = camera.distortion.coefficients;
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << c[0], c[1], c[2], c[3], c[4]);
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, tvec, k, dist, image);
  Eigen::Matrix2Xd expected(2, world.cols());
  for (int i = 0; i < world.cols(); ++i) expected.col(i) << image[i].x, image[i].y;
  expect_near(camera.project(world), expected, 1e-6);
}

TEST(Distortion, H36MModelMatchesItsClosedForm) {
  Distortion d;
  d.model = DistortionModel::kH36M;
  d.coefficients = {-0.2, 0.24, -0.0014, -0.001, -0.003};
  const double k1 = -0.2, k2 = 0.24, p1 = -0.0014, p2 = -0.001, k3 = -0.003;
  for (const Eigen::Vector2d& x : {Eigen::Vector2d(0.3, -0.2), Eigen::Vector2d(-0.41, 0.37)}) {
    const double r2 = x.squaredNorm();
    const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    const double tan = p1 * x.y() + p2 * x.x();
    const Eigen::Vector2d expected(x.x() * (radial + tan) + p2 * r2,
                                   x.y() * (radial + tan) + p1 * r2);
    expect_near(d.apply(x), expected, 1e-15);
  }
}

TEST(Distortion, RemoveInvertsApplyForBothModels) {
  for (const auto model : {DistortionModel::kOpenCV, DistortionModel::kH36M}) {
    const Camera camera = example_camera(model);
    const auto world = example_points(camera, 40);
    // Distorted pixels, undistorted, equal the pinhole projection.
    expect_near(camera.undistort_pixels(camera.project(world)), camera.project(world, false), 1e-6);
  }
}

TEST(Distortion, RemoveThrowsWhereDistortionIsNotInvertible) {
  Distortion d;
  d.coefficients = {-0.5, 0.0, 0.0, 0.0, 0.0};
  // r (1 - r²/2) never exceeds sqrt(2/3) (1 - 1/3) ≈ 0.544, so r_d = 3 has no preimage.
  EXPECT_THROW(d.remove(Eigen::Vector2d(3.0, 0.0)), Error);
}

TEST(Distortion, RemoveFindsThePreimageInsideTheTurningRadius) {
  Distortion d;
  d.coefficients = {-0.5, 0.0, 0.0, 0.0, 0.0};
  // r - r³/2 = 0.5 has roots -1.618, 0.618 and 1; the lens maps only [0, sqrt(2/3)] onto
  // the image, so the answer is the middle one, found here by bisection on that interval.
  double lo = 0.0, hi = std::sqrt(2.0 / 3.0);
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (mid - 0.5 * mid * mid * mid < 0.5 ? lo : hi) = mid;
  }
  expect_near(d.remove(Eigen::Vector2d(0.5, 0.0)), Eigen::Vector2d(lo, 0.0), 1e-12);
}

TEST(Distortion, RemoveRefusesAPreimageOnTheBranchPastTheFold) {
  Distortion d;
  d.coefficients = {-0.3, 0.03, 0.0, 0.0, 0.0};
  // f(r) = r (1 - 0.3 r² + 0.03 r⁴) rises to 0.756 at the fold r = 1.21 (f' = 1 - 0.9 r² +
  // 0.15 r⁴ = 0 at r² = (0.9 - sqrt(0.21)) / 0.3), falls, and rises again past r = 2.13: r_d = 0.8
  // has its only preimage out there (r = 2.54, where Newton's method from r_d lands), 68 degrees
  // off the axis and no ray of the lens's image.
  const double fold = std::sqrt((0.9 - std::sqrt(0.81 - 0.6)) / 0.3);
  EXPECT_NEAR(fold * (1 - 0.3 * fold * fold + 0.03 * std::pow(fold, 4)), 0.756, 1e-3);
  EXPECT_THROW(d.remove(Eigen::Vector2d(0.8, 0.0)), Error);
  // Inside the fold the preimage is found: 0.74 = f(r) for r inside [0, fold].
  const Eigen::Vector2d x = d.remove(Eigen::Vector2d(0.0, 0.74));
  EXPECT_LT(x.norm(), fold);
  expect_near(d.apply(x), Eigen::Vector2d(0.0, 0.74), 1e-12);
}

TEST(Distortion, ParsesModelNames) {
  EXPECT_EQ(core::parse_enum<DistortionModel>("opencv", "dist_model"), DistortionModel::kOpenCV);
  EXPECT_EQ(core::parse_enum<DistortionModel>("h36m", "dist_model"), DistortionModel::kH36M);
  EXPECT_EQ(core::enum_name(DistortionModel::kH36M), "h36m");
  EXPECT_THROW(core::parse_enum<DistortionModel>("fisheye", "dist_model"), Error);
}

// ---- Camera basics. ----

TEST(Camera, ValidateRejectsSingularKAndNonRotationR) {
  Camera camera = example_camera(DistortionModel::kOpenCV);
  EXPECT_NO_THROW(camera.check());
  Camera singular = camera;
  singular.K(1, 1) = 0.0;
  EXPECT_THROW(singular.check(), Error);
  Camera scaled = camera;
  scaled.R *= 1.01;
  EXPECT_THROW(scaled.check(), Error);
  Camera reflected = camera;
  reflected.R.row(0) *= -1.0;
  EXPECT_THROW(reflected.check(), Error);
  Camera empty = camera;
  empty.width = 0;
  EXPECT_THROW(empty.check(), Error);
}

TEST(Camera, ProjectionMatrixAndCentreAgreeWithPinholeProjection) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const auto world = example_points(camera, 10);
  const Eigen::Matrix3Xd h = camera.projection() * world.colwise().homogeneous();
  expect_near(h.colwise().hnormalized(), camera.project(world, false), 1e-9);
  // The centre maps to the camera origin: R c + t = 0.
  expect_near(camera.R * camera.centre() + camera.t, Eigen::Vector3d::Zero(), 1e-9);
}

TEST(Camera, PointsBehindTheCameraProjectToNaN) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const Eigen::Vector3d behind = camera.R.transpose() * (Eigen::Vector3d(0, 0, -100) - camera.t);
  EXPECT_TRUE(camera.project(behind).array().isNaN().all());
}

TEST(Camera, RaysPassThroughTheProjectedPoints) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const auto world = example_points(camera, 10);
  const auto rays = camera.rays_world(camera.project(world, false));
  for (int i = 0; i < world.cols(); ++i) {
    const Eigen::Vector3d to_point = (world.col(i) - camera.centre()).normalized();
    EXPECT_NEAR(rays.col(i).norm(), 1.0, 1e-12);
    EXPECT_LE((rays.col(i) - to_point).norm(), 1e-9);
  }
}

// ---- Transforms: the transformed camera's projection equals the original's, mapped in 2D. ----

TEST(CameraTransform, UndistortedProjectsThePinholeImage) {
  const Camera camera = example_camera(DistortionModel::kH36M);
  const auto world = example_points(camera, 10);
  const Camera ideal = camera.undistorted();
  EXPECT_TRUE(ideal.distortion.is_zero());
  expect_near(ideal.project(world), camera.project(world, false), 1e-9);
}

TEST(CameraTransform, CropShiftsPixels) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const auto world = example_points(camera, 20);
  const Camera crop = camera.cropped(100.5, -20.0, 256, 300);
  EXPECT_EQ(crop.width, 256);
  EXPECT_EQ(crop.height, 300);
  Eigen::Matrix2Xd expected = camera.project(world);
  expected.row(0).array() -= 100.5;
  expected.row(1).array() += 20.0;
  expect_near(crop.project(world), expected, 1e-6);
}

TEST(CameraTransform, ResizeScalesAboutPixelEdges) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const auto world = example_points(camera, 20);
  const Camera small = camera.resized(250, 334);
  const double sx = 250.0 / 1000.0, sy = 334.0 / 1002.0;
  Eigen::Matrix2Xd expected = camera.project(world);
  expected.row(0) = ((expected.row(0).array() + 0.5) * sx - 0.5).matrix();
  expected.row(1) = ((expected.row(1).array() + 0.5) * sy - 0.5).matrix();
  expect_near(small.project(world), expected, 1e-6);
}

TEST(CameraTransform, RotationAboutOpticalAxisIsTheHomographyKRzKinv) {
  for (const auto model : {DistortionModel::kOpenCV, DistortionModel::kH36M}) {
    const Camera camera = example_camera(model);
    const auto world = example_points(camera, 30);
    const double angle = 0.4;
    const Camera turned = camera.rotated_about_optical_axis(angle);
    expect_near(turned.centre(), camera.centre(), 1e-9);
    Eigen::Matrix3d rz;
    rz << std::cos(angle), -std::sin(angle), 0.0, std::sin(angle), std::cos(angle), 0.0, 0.0, 0.0,
        1.0;
    const Eigen::Matrix3d h = camera.K * rz * camera.K.inverse();
    const Eigen::Matrix2Xd expected =
        (h * camera.project(world).colwise().homogeneous()).colwise().hnormalized();
    expect_near(turned.project(world), expected, 1e-6);
  }
}

TEST(CameraTransform, RotationTurnsTheCameraCounterClockwiseSeenFromBehind) {
  Camera camera;
  camera.width = camera.height = 100;
  const Camera turned = camera.rotated_about_optical_axis(core::kPi / 2);
  // Seen from behind (x right, y down), counter-clockwise by 90° takes the x axis to -y.
  const Eigen::Vector3d x_axis = turned.R.transpose() * Eigen::Vector3d::UnitX();
  expect_near(x_axis, -Eigen::Vector3d::UnitY(), 1e-12);
}

TEST(CameraTransform, RepointedAxisPassesThroughPixelWithoutRoll) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const Eigen::Vector2d pixel(700.25, 310.5);
  const Camera virt = camera.repointed_at(pixel, 256, 192, 900.0);
  expect_near(virt.centre(), camera.centre(), 1e-9);
  EXPECT_TRUE(virt.distortion.is_zero());
  // A point along this camera's ray through `pixel` lands on the virtual principal point.
  const Eigen::Vector3d ray_cam((pixel.x() - camera.K(0, 2)) / camera.K(0, 0),
                                (pixel.y() - camera.K(1, 2)) / camera.K(1, 1), 1.0);
  const Eigen::Vector3d point = camera.centre() + 2500.0 * camera.R.transpose() * ray_cam;
  expect_near(virt.project(point), Eigen::Vector2d(127.5, 95.5), 1e-6);
  // No roll: the virtual x axis is perpendicular to this camera's y axis.
  const Eigen::Matrix3d virt_from_cam = virt.R * camera.R.transpose();
  EXPECT_NEAR(virt_from_cam.row(0).dot(Eigen::Vector3d::UnitY()), 0.0, 1e-12);
  EXPECT_GT(virt_from_cam(1, 1), 0.9);
}

TEST(CameraTransform, RepointingAlongTheVerticalIsAPurePitch) {
  const Camera camera = example_camera(DistortionModel::kOpenCV);
  const double dv = 300.0;
  const Camera virt =
      camera.repointed_at(Eigen::Vector2d(camera.K(0, 2), camera.K(1, 2) + dv), 200, 200, 1000.0);
  const double pitch = std::atan(dv / camera.K(1, 1));
  Eigen::Matrix3d expected;  // rotation about x taking (0, tan(pitch), 1) to the optical axis
  expected << 1.0, 0.0, 0.0, 0.0, std::cos(pitch), -std::sin(pitch), 0.0, std::sin(pitch),
      std::cos(pitch);
  expect_near(virt.R * camera.R.transpose(), expected, 1e-12);
}

TEST(CameraTransform, WarpFromRepointedSamplesTheDistortedSource) {
  for (const auto model : {DistortionModel::kOpenCV, DistortionModel::kH36M}) {
    const Camera source = example_camera(model);
    const Camera virt = source.repointed_at(Eigen::Vector2d(600.0, 450.0), 64, 48, 500.0);
    std::vector<float> map_x, map_y;
    virt.warp_from(source, &map_x, &map_y);
    ASSERT_EQ(map_x.size(), 64u * 48u);
    ASSERT_EQ(map_y.size(), 64u * 48u);
    for (const auto& [u, v] :
         {std::pair{0, 0}, std::pair{63, 0}, std::pair{31, 17}, std::pair{5, 47}}) {
      // The world point seen at virtual pixel (u, v), from the virtual camera's closed form.
      const Eigen::Vector3d ray((u - 31.5) / 500.0, (v - 23.5) / 500.0, 1.0);
      const Eigen::Vector3d point = virt.centre() + 1800.0 * virt.R.transpose() * ray;
      const Eigen::Vector2d expected = source.project(point);
      EXPECT_NEAR(map_x[v * 64 + u], expected.x(), 1e-3);
      EXPECT_NEAR(map_y[v * 64 + u], expected.y(), 1e-3);
    }
  }
}

TEST(CameraTransform, WarpFromCropAndResizeIsTheInverse2DMap) {
  Camera source = example_camera(DistortionModel::kOpenCV).undistorted();
  const Camera target = source.cropped(200.0, 100.0, 400, 400).resized(100, 50);
  std::vector<float> map_x, map_y;
  target.warp_from(source, &map_x, &map_y);
  for (const auto& [u, v] : {std::pair{0, 0}, std::pair{99, 49}, std::pair{37, 21}}) {
    EXPECT_NEAR(map_x[v * 100 + u], (u + 0.5) / 0.25 - 0.5 + 200.0, 1e-3);
    EXPECT_NEAR(map_y[v * 100 + u], (v + 0.5) / 0.125 - 0.5 + 100.0, 1e-3);
  }
}

TEST(CameraTransform, WarpFromRejectsADifferentCentre) {
  const Camera source = example_camera(DistortionModel::kOpenCV);
  Camera moved = source;
  moved.t.x() += 10.0;
  std::vector<float> map_x, map_y;
  EXPECT_THROW(moved.warp_from(source, &map_x, &map_y), Error);
}

TEST(Rig, IndexOfNamesTheKnownCameras) {
  Rig rig;
  rig.cameras.resize(2);
  rig.cameras[0].name = "left";
  rig.cameras[1].name = "right";
  EXPECT_EQ(rig.index_of("right"), 1u);
  try {
    rig.index_of("middle");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'left', 'right'"), std::string::npos) << e.what();
  }
}

TEST(LookAtCamera, PutsTheTargetAtThePrincipalPoint) {
  const auto c = look_at_camera("x", Eigen::Vector3d(3000, 1000, 2000), Eigen::Vector3d(0, 0, 1000),
                                0.0, 1000, 640, 480);
  c.check();
  const Eigen::Vector3d p = c.R * Eigen::Vector3d(0, 0, 1000) + c.t;
  EXPECT_NEAR(p.x() / p.z(), 0.0, 1e-12);
  EXPECT_NEAR(p.y() / p.z(), 0.0, 1e-12);
  // Up in the world is up in the image (smaller row).
  const Eigen::Vector3d q = c.R * Eigen::Vector3d(0, 0, 1500) + c.t;
  EXPECT_LT(q.y() / q.z(), 0.0);
}

TEST(RigLookAtPoint, IsWhereTheOpticalAxesMeet) {
  Rig rig;
  const Eigen::Vector3d target(200, -100, 900);
  for (const Eigen::Vector3d& centre :
       {Eigen::Vector3d(4000, 0, 1500), Eigen::Vector3d(0, 3500, 1200),
        Eigen::Vector3d(-3000, -3000, 2000)})
    rig.cameras.push_back(look_at_camera("c", centre, target, 0.3, 1000, 640, 480));
  EXPECT_NEAR((rig_look_at_point(rig) - target).norm(), 0.0, 1e-6);
  rig.cameras.resize(1);
  EXPECT_THROW(rig_look_at_point(rig), Error);
}

}  // namespace
}  // namespace mvpose::geometry
