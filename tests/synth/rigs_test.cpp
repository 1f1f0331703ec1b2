#include "synth/rigs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

using Eigen::Vector3d;

TEST(Rigs, H36mPresetLoadsTheRealCalibrationWhenPresent) {
  const std::string path =
      std::string(MVPOSE_SHARED_DIR) + "/data/real/h36m-cameras/camera-parameters.json";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "Human3.6M calibration not found at " << path;
  const geometry::Rig rig = h36m_rig_from_file(path, "S1");
  ASSERT_EQ(rig.cameras.size(), 4u);
  const auto& c = rig.cameras[0];
  EXPECT_EQ(c.name, "54138969");
  // Values of camera-parameters.json, and the centre -R^T t computed from it with numpy.
  EXPECT_DOUBLE_EQ(c.K(0, 0), 1145.04940458804);
  EXPECT_DOUBLE_EQ(c.K(1, 2), 515.4514869776);
  EXPECT_DOUBLE_EQ(c.distortion.coefficients[0], -0.207098910824901);
  EXPECT_EQ(c.distortion.model, geometry::DistortionModel::kH36M);
  const Vector3d centre = -c.R.transpose() * c.t;
  EXPECT_NEAR((centre - Vector3d(1841.10702775, 4955.28462345, 1563.4453959)).norm(), 0, 1e-3);
  // Each camera's frame size is what mmpose's camera table (its cameras.pkl, transcribed beside
  // the calibration) gives as `w` and `h`.
  std::ifstream table_file(std::string(MVPOSE_SHARED_DIR) +
                           "/data/real/h36m-cameras/h36m_cameras_mmpose_pkl.json");
  ASSERT_TRUE(table_file.good());
  const auto table = nlohmann::json::parse(table_file)["cameras"];
  for (const auto& camera : rig.cameras) {
    const auto& entry = table.at("S1/" + camera.name);
    EXPECT_EQ(camera.width, entry.at("w").get<int>()) << camera.name;
    EXPECT_EQ(camera.height, entry.at("h").get<int>()) << camera.name;
  }
  // The options' default path is the shared file.
  EXPECT_NE(RigOptions().h36m_calibration.find("camera-parameters.json"), std::string::npos);
  EXPECT_THROW(h36m_rig_from_file(path, "S99"), Error);
}

TEST(Rigs, H36mBuiltinRigLooksAtTheVolume) {
  const geometry::Rig rig = h36m_builtin_rig();
  ASSERT_EQ(rig.cameras.size(), 4u);
  for (const auto& c : rig.cameras) {
    c.check();
    const Eigen::Vector3d origin = c.R * Vector3d(0, 0, 900) + c.t;
    EXPECT_GT(origin.z(), 3000.0);
    const double u = c.K(0, 0) * origin.x() / origin.z() + c.K(0, 2);
    EXPECT_GT(u, 200.0);
    EXPECT_LT(u, 800.0);
  }
}

TEST(Rigs, TotalCaptureCamerasDifferInHeightDistanceAndTiltAndAreNoRing) {
  const geometry::Rig rig = totalcapture_rig();
  ASSERT_EQ(rig.cameras.size(), 8u);
  std::vector<double> heights, distances, tilts, azimuths;
  for (const auto& c : rig.cameras) {
    c.check();
    EXPECT_EQ(c.width, 1920);
    EXPECT_EQ(c.height, 1080);
    EXPECT_FALSE(c.distortion.is_zero());
    const Vector3d centre = -c.R.transpose() * c.t;
    heights.push_back(centre.z());
    distances.push_back(centre.head<2>().norm());
    azimuths.push_back(std::atan2(centre.y(), centre.x()));
    tilts.push_back(std::asin(c.R.row(2).z()));  // optical axis elevation
  }
  const auto spread = [](const std::vector<double>& v) {
    return *std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end());
  };
  EXPECT_GT(spread(heights), 1500.0);
  EXPECT_GT(spread(distances), 1500.0);
  EXPECT_GT(spread(tilts), 0.2);
  // Not a rotated copy: a rotation about z keeps height and ground distance, so if cameras
  // 2,4,6,8 were a rotated copy of 1,3,5,7 every odd camera would have an even twin in
  // (height, distance). Some odd camera has none within 300 mm.
  double worst = 0;
  for (int a = 0; a < 8; a += 2) {
    double best = 1e18;
    for (int b = 1; b < 8; b += 2)
      best = std::min(best, std::hypot(heights[a] - heights[b], distances[a] - distances[b]));
    worst = std::max(worst, best);
  }
  EXPECT_GT(worst, 300.0);
  // Azimuth gaps are irregular.
  std::vector<double> sorted = azimuths;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> gaps;
  for (size_t i = 0; i < sorted.size(); ++i)
    gaps.push_back(i + 1 < sorted.size() ? sorted[i + 1] - sorted[i]
                                         : sorted[0] + 2 * core::kPi - sorted[i]);
  EXPECT_GT(spread(gaps), 0.2);
  // Every camera sees the volume centre at mid height.
  for (const auto& c : rig.cameras) {
    const Vector3d p = c.R * Vector3d(0, 0, 900) + c.t;
    const double u = c.K(0, 0) * p.x() / p.z() + c.K(0, 2),
                 v = c.K(1, 1) * p.y() / p.z() + c.K(1, 2);
    EXPECT_TRUE(p.z() > 0 && u > 0 && u < 1920 && v > 0 && v < 1080) << c.name;
  }
}

TEST(Rigs, RandomRigsAreDeterministicPerSeedAndVary) {
  RigOptions options;
  options.min_cameras = 2;
  options.max_cameras = 5;
  Random a(1), b(1), c(2);
  int na = 0, nb = 0, nc = 0;
  const auto ra = random_rig(options, a, &na), rb = random_rig(options, b, &nb),
             rc = random_rig(options, c, &nc);
  ASSERT_EQ(ra.cameras.size(), 5u);
  EXPECT_EQ(na, nb);
  EXPECT_GE(na, 2);
  EXPECT_LE(na, 5);
  EXPECT_EQ(ra.cameras[0].R, rb.cameras[0].R);
  EXPECT_NE(ra.cameras[0].t, rc.cameras[0].t);
  for (const auto& cam : ra.cameras) {
    cam.check();
    const double height = (-cam.R.transpose() * cam.t).z();
    EXPECT_GE(height, options.min_height - 1e-6);
    EXPECT_LE(height, options.max_height + 1e-6);
  }
}

TEST(Rigs, ScaledRigProjectsWhereTheResizedImageShowsThePoint) {
  Random rng(5);
  RigOptions options;
  int active = 0;
  const geometry::Rig rig = random_rig(options, rng, &active);
  const geometry::Rig scaled = scaled_rig(rig, 0.25);
  ASSERT_EQ(scaled.cameras.size(), rig.cameras.size());
  Eigen::Matrix3Xd world(3, 2);
  world << 100.0, -300.0, 50.0, 200.0, 900.0, 1500.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    EXPECT_EQ(scaled.cameras[c].width, 250);
    EXPECT_EQ(scaled.cameras[c].height, 250);
    // cv::resize's sampling by hand: pixel edges scale, so u' = (u + 0.5) s - 0.5.
    const Eigen::Matrix2Xd uv = rig.cameras[c].project(world, true);
    const Eigen::Matrix2Xd uv_scaled = scaled.cameras[c].project(world, true);
    for (int k = 0; k < 2; ++k)
      for (int a = 0; a < 2; ++a)
        EXPECT_NEAR(uv_scaled(a, k), (uv(a, k) + 0.5) * 0.25 - 0.5, 1e-9) << c << " " << k;
  }
  EXPECT_EQ(scaled_rig(rig, 1.0).cameras[0].K, rig.cameras[0].K);
  options.image_scale = 0.0;
  EXPECT_THROW(options.check(), Error);
}

TEST(Rigs, BadOptionsAreErrors) {
  RigOptions options;
  options.preset = "ring";
  EXPECT_THROW(options.check(), Error);
  options = RigOptions();
  options.min_cameras = 4;
  options.max_cameras = 3;
  EXPECT_THROW(options.check(), Error);
}

}  // namespace
}  // namespace mvpose::synth
