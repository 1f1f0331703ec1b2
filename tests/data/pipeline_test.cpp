#include "data/pipeline.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/options.h"
#include "data/fixture.h"
#include "data/transforms.h"
#include "dots.h"

namespace mvpose::data {
namespace {

using testing::expect_dots_at;
using testing::max_reprojection_error;
using testing::red_channel;

// A distorted 640x480 camera looking down the world y axis at a 3x3 grid of points ~3 m away.
geometry::Camera source_camera(geometry::DistortionModel model) {
  geometry::Camera camera;
  camera.name = "src";
  camera.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix() *
             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  camera.t = Eigen::Vector3d(150.0, -80.0, 3200.0);
  camera.K << 700.0, 0.0, 322.0, 0.0, 705.0, 236.0, 0.0, 0.0, 1.0;
  camera.distortion = {model, {-0.25, 0.08, 2e-3, -1e-3, 0.0}};
  camera.width = 640;
  camera.height = 480;
  return camera;
}

// Points in front of the camera, off-centre so that distortion matters, ~60 px apart.
Eigen::Matrix3Xd grid_points(const geometry::Camera& camera) {
  Eigen::Matrix3Xd points(3, 9);
  for (int i = 0; i < 9; ++i) {
    const Eigen::Vector3d in_cam(700.0 + 280.0 * (i % 3), 350.0 + 280.0 * (i / 3),
                                 3000.0 + 90.0 * i);
    points.col(i) = camera.R.transpose() * (in_cam - camera.t);
  }
  return points;
}

RawSample one_view_sample(const geometry::Camera& camera, const Eigen::Matrix3Xd& points) {
  RawSample raw;
  raw.id = {"test", "S1", "Walk", 1, 0, {camera.name}};
  raw.joints_3d = points;
  RawView view;
  view.camera = camera;
  view.image =
      render_dots(camera.width, camera.height, camera.project(points, true), 1.5, false, 0);
  const Box tight = projected_box(camera, points);
  view.box = {tight.top - 20, tight.left - 20, tight.bottom + 20, tight.right + 20};
  raw.views.push_back(view);
  return raw;
}

// Intensity of an 8-bit BGR image's red channel in [0, 1] as [H, W].
torch::Tensor red_of(const cv::Mat& bgr) {
  std::vector<cv::Mat> channels;
  cv::split(bgr, channels);
  cv::Mat red;
  channels[2].convertTo(red, CV_32F, 1.0 / 255.0);
  return torch::from_blob(red.data, {red.rows, red.cols}, torch::kFloat32).clone();
}

torch::Tensor points_tensor(const Eigen::Matrix2Xd& pixels) {
  torch::Tensor out = torch::empty({pixels.cols(), 2}, torch::kFloat32);
  for (Eigen::Index j = 0; j < pixels.cols(); ++j) {
    out[j][0] = pixels(0, j);
    out[j][1] = pixels(1, j);
  }
  return out;
}

TEST(Pipeline, ProjectionsAndImageDotsAgreeForBothDistortionModels) {
  for (const auto model : {geometry::DistortionModel::kOpenCV, geometry::DistortionModel::kH36M}) {
    for (const bool augment : {false, true}) {
      const auto camera = source_camera(model);
      const auto points = grid_points(camera);
      PipelineOptions options;
      options.input_size = 160;
      options.crop_scale = 1.1;
      options.augment = augment;
      const Sample sample = Pipeline(options).process(one_view_sample(camera, points), 7);
      SCOPED_TRACE(core::enum_name(model) + (augment ? " augmented" : ""));
      ASSERT_EQ(sample.images.sizes(), (torch::IntArrayRef{1, 3, 160, 160}));
      ASSERT_EQ(sample.joints_2d.sizes(), (torch::IntArrayRef{1, 9, 2}));
      EXPECT_LT(max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d), 0.5);
      // P must also be K [R | t] of the tensors it comes with.
      const auto rt = torch::cat({sample.R[0], sample.t[0].view({3, 1})}, 1);
      EXPECT_TRUE(torch::allclose(sample.proj[0], torch::matmul(sample.K[0], rt), 1e-4, 1e-2));
      EXPECT_GE(expect_dots_at(red_channel(sample.images[0]), sample.joints_2d[0]), 7);
    }
  }
}

TEST(Pipeline, RotationAugmentationRollsTheCameraAboutItsAxis) {
  const auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  const auto raw = one_view_sample(camera, grid_points(camera));
  PipelineOptions options;
  options.input_size = 128;
  const Sample plain = Pipeline(options).process(raw, 3);
  options.augment = true;
  options.color_jitter = 0.0;
  const Sample rolled = Pipeline(options).process(raw, 3);
  // Same optical axis (third row of R), different roll, same principal point.
  EXPECT_TRUE(torch::allclose(plain.R[0][2], rolled.R[0][2], 0, 1e-6));
  EXPECT_FALSE(torch::allclose(plain.R[0][0], rolled.R[0][0], 0, 1e-3));
  // Points turn about the crop centre (63.5, 63.5): distances to it are kept.
  const auto centre = torch::tensor({63.5f, 63.5f});
  EXPECT_TRUE(torch::allclose((plain.joints_2d[0] - centre).norm(2, {1}),
                              (rolled.joints_2d[0] - centre).norm(2, {1}), 0, 1e-2));
}

// Scale and shift augmentation change where the crop is and how much of the image it holds, never
// whether its labels match it. A scale draw is a zoom about the crop centre: every distance
// between two joints changes by one factor in [1 / (1 + s), 1 / (1 - s)]. A shift draw moves the
// crop: every joint moves by about the same vector (re-pointing the camera adds a little
// perspective), each component at most the shift times the crop side.
TEST(Pipeline, ScaleAndShiftAugmentationMoveTheCropWithItsCamera) {
  const auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  const auto raw = one_view_sample(camera, grid_points(camera));
  PipelineOptions options;
  options.input_size = 128;
  options.rotation_deg = 0.0;
  options.color_jitter = 0.0;
  const Sample plain = Pipeline(options).process(raw, 0);
  const torch::Tensor plain_spans =
      (plain.joints_2d[0].slice(0, 1) - plain.joints_2d[0][0]).norm(2, {1});
  options.augment = true;

  options.scale_jitter = 0.25;
  std::vector<double> factors;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Sample zoomed = Pipeline(options).process(raw, seed);
    SCOPED_TRACE("scale, seed " + std::to_string(seed));
    const torch::Tensor spans =
        (zoomed.joints_2d[0].slice(0, 1) - zoomed.joints_2d[0][0]).norm(2, {1});
    const torch::Tensor ratios = spans / plain_spans;
    const double factor = ratios.mean().item<double>();
    EXPECT_LT((ratios - factor).abs().max().item<double>(), 1e-3 * factor);
    EXPECT_GE(factor, 1.0 / 1.25 - 1e-6);
    EXPECT_LE(factor, 1.0 / 0.75 + 1e-6);
    factors.push_back(factor);
    EXPECT_LT(max_reprojection_error(zoomed.proj, zoomed.joints_3d, zoomed.joints_2d), 0.5);
    EXPECT_GE(expect_dots_at(red_channel(zoomed.images[0]), zoomed.joints_2d[0]), 3);
  }
  EXPECT_GT(*std::max_element(factors.begin(), factors.end()) -
                *std::min_element(factors.begin(), factors.end()),
            0.1);

  options.scale_jitter = 0.0;
  options.shift = 0.1;
  double largest = 0.0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Sample shifted = Pipeline(options).process(raw, seed);
    SCOPED_TRACE("shift, seed " + std::to_string(seed));
    const torch::Tensor moves = shifted.joints_2d[0] - plain.joints_2d[0];
    const torch::Tensor move = moves.mean(0);
    EXPECT_LT((moves - move).norm(2, {1}).max().item<double>(), 0.5);
    // 0.1 of the crop side is 12.8 crop pixels; the lens distortion bends it by a few percent.
    EXPECT_LE(move.abs().max().item<double>(), 1.1 * 12.8);
    largest = std::max(largest, move.norm().item<double>());
    EXPECT_LT(max_reprojection_error(shifted.proj, shifted.joints_3d, shifted.joints_2d), 0.5);
    EXPECT_GE(expect_dots_at(red_channel(shifted.images[0]), shifted.joints_2d[0]), 3);
  }
  EXPECT_GT(largest, 3.0);

  // Off by default, and out of range refused.
  EXPECT_EQ(PipelineOptions{}.scale_jitter, 0.0);
  EXPECT_EQ(PipelineOptions{}.shift, 0.0);
  options.shift = 0.6;
  EXPECT_THROW((Pipeline{options}), Error);
  options.shift = 0.0;
  options.scale_jitter = 1.0;
  EXPECT_THROW((Pipeline{options}), Error);
}

TEST(Pipeline, SameSeedSameSampleOtherSeedOtherAugmentation) {
  const auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  const auto raw = one_view_sample(camera, grid_points(camera));
  PipelineOptions options;
  options.input_size = 64;
  options.augment = true;
  const Pipeline pipeline(options);
  const Sample a = pipeline.process(raw, 11), b = pipeline.process(raw, 11),
               c = pipeline.process(raw, 12);
  EXPECT_TRUE(torch::equal(a.images, b.images));
  EXPECT_TRUE(torch::equal(a.proj, b.proj));
  EXPECT_FALSE(torch::allclose(a.proj, c.proj));
}

TEST(Pipeline, EveryTransformStepKeepsImageAndCameraTogether) {
  const auto source = source_camera(geometry::DistortionModel::kOpenCV);
  const auto points = grid_points(source);
  const cv::Mat image = render_dots(640, 480, source.project(points, true), 1.5, false, 0);
  const Box box = projected_box(source, points);
  // The pipeline's steps one by one; each step's camera maps the source image by one warp.
  struct Step {
    std::string name;
    geometry::Camera camera;
  };
  std::vector<Step> steps;
  steps.push_back({"crop", source.cropped(box.left - 20, box.top - 20, 280, 260)});
  steps.push_back({"undistort", steps.back().camera.undistorted()});
  const Eigen::Vector2d centre(0.5 * (box.left + box.right), 0.5 * (box.top + box.bottom));
  const Eigen::Vector2d centre_undistorted = source.undistort_pixels(centre).col(0);
  steps.push_back({"virtual camera", source.repointed_at(centre_undistorted, 250, 250, 690.0)});
  steps.push_back({"resize", steps.back().camera.resized(180, 180)});
  steps.push_back({"rotation", steps.back().camera.rotated_about_optical_axis(0.45)});
  for (const auto& step : steps) {
    SCOPED_TRACE(step.name);
    const cv::Mat warped = warp_image(image, source, step.camera);
    ASSERT_EQ(warped.cols, step.camera.width);
    const Eigen::Matrix2Xd expected = step.camera.project(points, true);
    if (step.camera.distortion.is_zero()) {
      torch::Tensor P = torch::empty({1, 3, 4}, torch::kFloat64);
      const auto p = step.camera.projection();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) P[0][r][c] = p(r, c);
      torch::Tensor X = torch::empty({points.cols(), 3}, torch::kFloat64);
      for (Eigen::Index j = 0; j < points.cols(); ++j)
        for (int k = 0; k < 3; ++k) X[j][k] = points(k, j);
      EXPECT_LT(max_reprojection_error(P, X, points_tensor(expected).unsqueeze(0)), 0.5);
    }
    EXPECT_GE(expect_dots_at(red_of(warped), points_tensor(expected)), 7);
  }
}

TEST(Pipeline, InvalidViewHasZeroImageAndStillAProjection) {
  const auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  RawSample raw = one_view_sample(camera, grid_points(camera));
  raw.views[0].valid = false;
  raw.views[0].box = {};
  raw.views[0].image = cv::Mat();
  raw.views[0].image_path = "/nonexistent/never_read.jpg";
  PipelineOptions options;
  options.input_size = 64;
  const Sample sample = Pipeline(options).process(raw, 0);
  EXPECT_FALSE(sample.valid[0].item<bool>());
  EXPECT_EQ(sample.images.abs().max().item<float>(), 0.0f);
  EXPECT_LT(max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d), 0.5);
}

TEST(Pipeline, MissingImageIsAnErrorNamingTheFile) {
  const auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  RawSample raw = one_view_sample(camera, grid_points(camera));
  raw.views[0].image = cv::Mat();
  raw.views[0].image_path = "/nonexistent/img_000001.jpg";
  try {
    Pipeline(PipelineOptions{}).process(raw, 0);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("cannot read image /nonexistent/img_000001.jpg: No such file"),
        std::string::npos)
        << e.what();
  }
}

TEST(Pipeline, ImageOfTheWrongSizeIsAnError) {
  auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  RawSample raw = one_view_sample(camera, grid_points(camera));
  raw.views[0].camera.width = 1000;
  try {
    Pipeline(PipelineOptions{}).process(raw, 0);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("image is 640x480 but camera 'src' is calibrated for 1000x480"),
        std::string::npos)
        << e.what();
  }
}

TEST(Pipeline, ACropTheLensCannotBeInvertedAtIsAnErrorNamingSampleAndCamera) {
  auto camera = source_camera(geometry::DistortionModel::kOpenCV);
  // r (1 - r²/2) never exceeds 0.544: a box centred 0.7 focal lengths off the axis has no ray.
  camera.distortion.coefficients = {-0.5, 0.0, 0.0, 0.0, 0.0};
  RawSample raw = one_view_sample(camera, grid_points(camera));
  const double u = camera.K(0, 2) + 0.7 * camera.K(0, 0), v = camera.K(1, 2);
  raw.views[0].box = {v - 40, u - 40, v + 40, u + 40};
  try {
    Pipeline(PipelineOptions{}).process(raw, 0);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("test:S1/Walk-1/frame 000000, camera 'src': "), std::string::npos)
        << message;
    EXPECT_NE(message.find("undistortion did not converge"), std::string::npos) << message;
  }
}

TEST(Pipeline, OptionsComeFromTheConfig) {
  core::Schema schema;
  core::declare_options<data::PipelineOptions>(schema, "data");
  const auto config = core::Config::resolve(
      schema, "",
      {"data.input_size=128", "data.crop_scale=1.25", "data.augment.rotation_deg=10",
       "data.augment.scale=0.2", "data.augment.shift=0.05"});
  const auto options = core::read_options<data::PipelineOptions>(config, "data");
  EXPECT_EQ(options.input_size, 128);
  EXPECT_DOUBLE_EQ(options.crop_scale, 1.25);
  EXPECT_DOUBLE_EQ(options.rotation_deg, 10.0);
  EXPECT_DOUBLE_EQ(options.color_jitter, 0.3);
  EXPECT_DOUBLE_EQ(options.scale_jitter, 0.2);
  EXPECT_DOUBLE_EQ(options.shift, 0.05);
  EXPECT_FALSE(options.augment);
  EXPECT_THROW(core::read_options<data::PipelineOptions>(
                   core::Config::resolve(schema, "", {"data.crop_scale=0"}), "data"),
               Error);
}

// The four real Human3.6M frames of the mmpose fixtures: their 3D labels projected with the H36M
// distortion model reproduce their 2D labels; through every transform the 3D labels projected
// with the transformed camera must land where the 2D labels' own rays land.
TEST(Pipeline, RealH36mFramesKeepTheirLabelsThroughEveryTransform) {
  const std::string shared = MVPOSE_SHARED_DIR;
  const std::string fixtures = shared + "/data/real/h36m-mmpose-fixtures";
  if (!std::filesystem::exists(fixtures)) GTEST_SKIP() << fixtures << " is absent";
  const YAML::Node coco = YAML::LoadFile(fixtures + "/h36m_coco.json");
  const YAML::Node cameras =
      YAML::LoadFile(shared + "/data/real/h36m-cameras/h36m_cameras_mmpose_pkl.json")["cameras"];
  int frames = 0;
  for (const auto& image_node : coco["images"]) {
    const std::string file =
        image_node["file_name"].as<std::string>();  // S1_Directions_1.54138969_000001.jpg
    const std::string subject = file.substr(0, file.find('_'));
    const size_t dot = file.find('.');
    const std::string camera_id = file.substr(dot + 1, file.find('_', dot) - dot - 1);
    const std::string path =
        fixtures + "/" + subject + "/" + file.substr(0, file.rfind('_')) + "/" + file;
    YAML::Node annotation;
    for (const auto& a : coco["annotations"])
      if (a["image_id"].as<int>() == image_node["id"].as<int>()) annotation.reset(a);
    ASSERT_TRUE(annotation) << file;
    SCOPED_TRACE(file);

    // mmpose's camera: X_cam = Rᵀ (X - T), T in metres (h36m-cameras/SOURCE.md).
    const YAML::Node c = cameras[subject + "/" + camera_id];
    geometry::Camera camera;
    camera.name = camera_id;
    Eigen::Matrix3d r;
    Eigen::Vector3d centre;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(i, j) = c["R"][i][j].as<double>();
      centre(i) = c["T"][i][0].as<double>() * 1000.0;
    }
    camera.R = r.transpose();
    camera.t = -camera.R * centre;
    camera.K << c["f"][0][0].as<double>(), 0, c["c"][0][0].as<double>(), 0,
        c["f"][1][0].as<double>(), c["c"][1][0].as<double>(), 0, 0, 1;
    camera.distortion = {
        geometry::DistortionModel::kH36M,
        {c["k"][0][0].as<double>(), c["k"][1][0].as<double>(), c["p"][0][0].as<double>(),
         c["p"][1][0].as<double>(), c["k"][2][0].as<double>()}};
    camera.width = c["w"].as<int>();
    camera.height = c["h"].as<int>();

    Eigen::Matrix3Xd world(3, 17);
    Eigen::Matrix2Xd labels(2, 17);
    for (int j = 0; j < 17; ++j) {
      for (int k = 0; k < 3; ++k)
        world(k, j) = annotation["keypoints_3d"][4 * j + k].as<double>() * 1000.0;
      for (int k = 0; k < 2; ++k) labels(k, j) = annotation["keypoints"][3 * j + k].as<double>();
    }
    ASSERT_LT((camera.project(world, true) - labels).colwise().norm().maxCoeff(), 0.01);

    // Where the 2D labels go under a camera S of the same centre: along their own viewing rays.
    const Eigen::Matrix3Xd rays = camera.rays_world(camera.undistort_pixels(labels));
    auto labels_in = [&](const geometry::Camera& s) {
      return s.project((rays * 2000.0).colwise() + camera.centre(), true);
    };
    const auto bbox = annotation["bbox"];
    const Box box{bbox[1].as<double>(), bbox[0].as<double>(),
                  bbox[1].as<double>() + bbox[3].as<double>(),
                  bbox[0].as<double>() + bbox[2].as<double>()};
    const Eigen::Vector2d box_centre(0.5 * (box.left + box.right), 0.5 * (box.top + box.bottom));
    std::vector<std::pair<std::string, geometry::Camera>> steps;
    steps.emplace_back("crop", camera.cropped(box.left, box.top, 400, 400));
    steps.emplace_back("undistort", steps.back().second.undistorted());
    steps.emplace_back(
        "virtual camera",
        camera.repointed_at(camera.undistort_pixels(box_centre).col(0), 256, 256, 700.0));
    steps.emplace_back("rotation", steps.back().second.rotated_about_optical_axis(-0.5));
    for (const auto& [name, s] : steps)
      EXPECT_LT((s.project(world, true) - labels_in(s)).colwise().norm().maxCoeff(), 0.5) << name;

    // The whole pipeline, augmented (rotation and colour), reading the real JPEG.
    RawSample raw;
    raw.id = {"h36m", subject, "fixture", 0, 0, {camera_id}};
    raw.joints_3d = world;
    RawView view;
    view.camera = camera;
    view.image_path = path;
    view.box = box;
    raw.views.push_back(view);
    PipelineOptions options;
    options.augment = true;
    options.crop_scale = 1.2;
    const Sample sample = Pipeline(options).process(raw, 1234 + frames);
    EXPECT_LT(max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d), 0.5);
    const Eigen::Matrix2Xd expected = labels_in(sample.cameras[0]);
    const auto got = sample.joints_2d[0].to(torch::kFloat64);
    for (int j = 0; j < 17; ++j)
      EXPECT_LT(std::hypot(got[j][0].item<double>() - expected(0, j),
                           got[j][1].item<double>() - expected(1, j)),
                0.5)
          << "joint " << j;
    ++frames;
  }
  EXPECT_EQ(frames, 4);
}

}  // namespace
}  // namespace mvpose::data
