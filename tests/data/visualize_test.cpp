#include "data/visualize.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "data/fixture.h"
#include "dots.h"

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
  EXPECT_NEAR((rig_look_at_point(rig) - Eigen::Vector3d(0, 0, 3000)).norm(), 0.0, 1e-6);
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

// Five real synchronised Panoptic HD views cropped around where the dome looks, drawn by
// `mvpose viz sample --rig`.
TEST(VizSample, CropsRealPanopticViewsAroundTheRigCentre) {
  const std::string demo = std::string(MVPOSE_SHARED_DIR) + "/data/real/panoptic-multiview-demo";
  if (!fs::exists(demo)) GTEST_SKIP() << demo << " is absent";
  const std::vector<std::string> names{"00_03", "00_06", "00_12", "00_13", "00_23"};
  const YAML::Node calibration = YAML::LoadFile(demo + "/camera_parameters.json");
  geometry::Rig rig;
  std::vector<std::string> images;
  for (const auto& name : names) {
    for (const auto& c : calibration["cameras"]) {
      if (c["name"].as<std::string>() != name) continue;
      geometry::Camera camera;
      camera.name = name;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          camera.K(i, j) = c["K"][i][j].as<double>();
          camera.R(i, j) = c["R"][i][j].as<double>();
        }
        camera.t(i) = c["t"][i][0].as<double>() * 10.0;  // cm -> mm
      }
      for (int k = 0; k < 5; ++k) camera.distortion.coefficients[k] = c["distCoef"][k].as<double>();
      camera.width = c["resolution"][0].as<int>();
      camera.height = c["resolution"][1].as<int>();
      rig.cameras.push_back(camera);
    }
    images.push_back(demo + "/" + name + "/" + name + "_00004500.jpg");
  }
  ASSERT_EQ(rig.cameras.size(), names.size());
  const fs::path dir = fs::temp_directory_path() / "mvpose_viz_test";
  fs::create_directories(dir);
  geometry::write_rig_yaml(rig, (dir / "panoptic_rig.yaml").string());

  // In process: every view's crop camera sees the point at the crop centre.
  const Eigen::Vector3d point = rig_look_at_point(rig);
  PipelineOptions options;
  options.input_size = 192;
  const Sample sample =
      Pipeline(options).process(raw_sample_around_point(rig, images, point, 1800), 0);
  EXPECT_LT(testing::max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d), 0.5);
  EXPECT_EQ(sample.valid.sum().item<int64_t>(), 5);
  EXPECT_NEAR(sample.joints_2d[0][0][0].item<float>(), 95.5, 1.0);

  const std::string png = (dir / "panoptic.png").string();
  fs::remove(png);
  std::string command = std::string(MVPOSE_CLI_PATH) + " viz sample --rig " +
                        (dir / "panoptic_rig.yaml").string() + " --extent 1800 --out " + png +
                        " data.input_size=192 --images ";
  for (size_t i = 0; i < images.size(); ++i) command += (i ? "," : "") + images[i];
  ASSERT_EQ(std::system((command + " 2> /dev/null").c_str()), 0);
  const cv::Mat drawn = cv::imread(png);
  ASSERT_FALSE(drawn.empty());
  EXPECT_EQ(drawn.cols, 5 * 192);
  EXPECT_EQ(drawn.rows, 192);
}

}  // namespace
}  // namespace mvpose::data
