#include "data/visualize.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/error.h"
#include "data/fixture.h"
#include "data/rig_import.h"
#include "dots.h"
#include "geometry/triangulate_observations.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

TEST(RigLookAtPoint, IsWhereTheOpticalAxesMeet) {
  // Two cameras at (±2000, 0, 0) turned to look at (0, 0, 3000): closed-form intersection.
  geometry::Rig rig;
  for (const double side : {-1.0, 1.0}) {
    geometry::Camera c;
    c.name = side < 0 ? "a" : "b";
    const double angle = std::atan2(2000.0, 3000.0) * -side;
    c.R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix().transpose();
    c.t = -c.R * Eigen::Vector3d(2000.0 * side, 0, 0);
    rig.cameras.push_back(c);
  }
  EXPECT_NEAR((geometry::rig_look_at_point(rig) - Eigen::Vector3d(0, 0, 3000)).norm(), 0.0, 1e-6);
}

TEST(VizSample, DrawsADatasetSampleFromTheConfig) {
  const fs::path dir = fs::temp_directory_path() / "mvpose_viz_dataset_test";
  fs::remove_all(dir);
  FixtureOptions fixture;
  fixture.frames = 2;
  write_fixture_dataset((dir / "root").string(), fixture);
  const std::string png = (dir / "sample.png").string();
  const std::string command = std::string(MVPOSE_CLI_PATH) +
                              " viz sample data.root=" + (dir / "root").string() +
                              " data.input_size=64 --index 1 --out " + png + " 2> /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  const cv::Mat drawn = cv::imread(png);
  ASSERT_FALSE(drawn.empty());
  EXPECT_EQ(drawn.cols, 4 * 64);
  EXPECT_EQ(drawn.rows, 64);
  EXPECT_NE(std::system((std::string(MVPOSE_CLI_PATH) + " viz sample data.root=" +
                         (dir / "root").string() + " --index 2 --out " + png + " 2> /dev/null")
                            .c_str()),
            0);
}

TEST(RawSampleAroundPoint, CropsAreCentredOnThePointUnderStrongDistortion) {
  // A ring of cameras with strong barrel distortion and a cube whose corners reach far outside
  // the images: each crop still has the point at its centre pixel ((64 - 1) / 2 = 31.5).
  FixtureOptions fixture;
  fixture.distortion.coefficients = {-0.35, 0.12, 0.0, 0.0, 0.0};
  const geometry::Rig rig = fixture_rig(fixture);
  const Eigen::Vector3d point(150.0, -100.0, 1000.0);
  RawSample raw =
      raw_sample_around_point(rig, std::vector<std::string>(4, "unused.jpg"), point, 3000.0);
  for (auto& view : raw.views) view.image = cv::Mat(fixture.height, fixture.width, CV_8UC3);
  PipelineOptions options;
  options.input_size = 64;
  const Sample sample = Pipeline(options).process(raw, 0);
  for (int v = 0; v < 4; ++v) {
    EXPECT_TRUE(sample.valid[v].item<bool>());
    EXPECT_NEAR(sample.joints_2d[v][0][0].item<float>(), 31.5, 1e-3) << "view " << v;
    EXPECT_NEAR(sample.joints_2d[v][0][1].item<float>(), 31.5, 1e-3) << "view " << v;
  }
}

// Five real synchronised Panoptic HD views (frame 00004500), no ground truth shipped. The pelvis
// of the man in the dark T-shirt and khaki shorts (the one seen in all five views), picked by eye
// in each raw (distorted) 1920x1080 image at the centre of the hips below the waistband:
//   00_03 (414, 861)  back view      00_06 (1333, 641)  from above, front
//   00_12 (635, 664)  side view      00_13 (785, 292)   from above, front   00_23 (1265, 892) side
// Undistorted with the dome's calibration and triangulated by the SVD DLT, they give
// (981.7, -767.0, -161.5) mm (Panoptic world, y down); a numpy DLT on the same picks (normalised
// coordinates, fixed-point undistortion) gives (981.5, -767.5, -161.2). Reprojected with
// distortion the point lands 0.1 to 5.1 px from the picks (the pelvis is inside the body, so
// picks by eye disagree by a few px): a wrong unit, distortion model or R/t convention would be
// off by tens to hundreds of pixels. Cropped around that point (a 2 m square at its depth),
// `mvpose viz sample --point 981.7,-767.0,-161.5` shows the man, centred, in every view.
TEST(VizSample, CropsRealPanopticViewsAroundATriangulatedPelvis) {
  const std::string demo = std::string(MVPOSE_SHARED_DIR) + "/data/real/panoptic-multiview-demo";
  if (!fs::exists(demo)) GTEST_SKIP() << demo << " is absent";
  const std::vector<std::string> names{"00_03", "00_06", "00_12", "00_13", "00_23"};
  const std::vector<Eigen::Vector2d> pelvis{
      {414, 861}, {1333, 641}, {635, 664}, {785, 292}, {1265, 892}};
  // The five HD cameras of the demo frames, in mm, from the dome's calibration file.
  const geometry::Rig rig = import_panoptic(demo + "/camera_parameters.json", names);
  ASSERT_EQ(rig.cameras.size(), names.size());
  std::vector<std::string> images;
  std::vector<geometry::Observation> observations;
  for (size_t v = 0; v < names.size(); ++v) {
    images.push_back(demo + "/" + names[v] + "/" + names[v] + "_00004500.jpg");
    geometry::Observation o;
    o.camera = v;
    o.pixel = pelvis[v];
    observations.push_back(o);
  }
  geometry::TriangulateOptions triangulate;
  triangulate.method = geometry::DltMethod::kSvd;
  const auto points = geometry::triangulate_observations(rig, observations, triangulate);
  ASSERT_EQ(points.size(), 1u);
  ASSERT_EQ(points[0].views, 5);
  const Eigen::Vector3d point = points[0].world;
  // The numpy reference (see above).
  EXPECT_LT((point - Eigen::Vector3d(981.463, -767.477, -161.215)).norm(), 2.0) << point;
  for (size_t v = 0; v < names.size(); ++v) {
    const Eigen::Vector2d seen = rig.cameras[v].project(point, true).col(0);
    EXPECT_LT((seen - pelvis[v]).norm(), 6.0) << names[v] << " reprojects at " << seen.transpose();
  }

  // In process: every view's crop is centred on the pelvis.
  PipelineOptions options;
  options.input_size = 192;
  const Sample sample =
      Pipeline(options).process(raw_sample_around_point(rig, images, point, 2000), 0);
  EXPECT_LT(testing::max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d), 0.5);
  EXPECT_EQ(sample.valid.sum().item<int64_t>(), 5);
  for (int v = 0; v < 5; ++v) {
    EXPECT_NEAR(sample.joints_2d[v][0][0].item<float>(), 95.5, 1.0) << names[v];
    EXPECT_NEAR(sample.joints_2d[v][0][1].item<float>(), 95.5, 1.0) << names[v];
  }

  const fs::path dir = fs::temp_directory_path() / "mvpose_viz_test";
  fs::create_directories(dir);
  geometry::write_rig_yaml(rig, (dir / "panoptic_rig.yaml").string());
  const std::string png = (dir / "panoptic.png").string();
  fs::remove(png);
  std::ostringstream command;
  command << MVPOSE_CLI_PATH << " viz sample --rig " << (dir / "panoptic_rig.yaml").string()
          << " --point " << point.x() << "," << point.y() << "," << point.z()
          << " --extent 2000 --out " << png << " data.input_size=192 --images ";
  for (size_t i = 0; i < images.size(); ++i) command << (i ? "," : "") << images[i];
  ASSERT_EQ(std::system((command.str() + " 2> /dev/null").c_str()), 0);
  const cv::Mat drawn = cv::imread(png);
  ASSERT_FALSE(drawn.empty());
  EXPECT_EQ(drawn.cols, 5 * 192);
  EXPECT_EQ(drawn.rows, 192);
}

}  // namespace
}  // namespace mvpose::data
