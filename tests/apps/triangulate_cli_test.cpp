// `mvpose triangulate` run as a process on a rig and observations made here with OpenCV.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "../sanitizers/address_sanitizer.h"
#include "../test_support.h"
#include "core/math.h"

namespace {

namespace fs = std::filesystem;

struct TestCamera {
  std::string name;
  Eigen::Matrix3d K;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  std::vector<double> dist;
};

// Four cameras on a circle of radius 4000 (mm) at head height, each looking at the origin.
std::vector<TestCamera> make_cameras() {
  std::vector<TestCamera> cameras;
  for (int i = 0; i < 4; ++i) {
    const double azimuth = 0.3 + i * mvpose::core::kPi / 2;
    const Eigen::Vector3d centre(4000.0 * std::cos(azimuth), 4000.0 * std::sin(azimuth), 1600.0);
    const Eigen::Vector3d z = (Eigen::Vector3d(0, 0, 900.0) - centre).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    TestCamera c;
    c.name = "cam" + std::to_string(i);
    c.K << 1100.0 + 10 * i, 0.0, 500.0, 0.0, 1100.0 + 10 * i, 490.0, 0.0, 0.0, 1.0;
    c.R << x.transpose(), y.transpose(), z.transpose();
    c.t = -c.R * centre;
    c.dist = {-0.2 + 0.01 * i, 0.15, 0.001, -0.0008, -0.01};
    cameras.push_back(c);
  }
  return cameras;
}

std::string rig_yaml(const std::vector<TestCamera>& cameras) {
  std::ostringstream out;
  out << std::setprecision(17) << "cameras:\n";
  for (const auto& c : cameras) {
    out << "  - name: \"" << c.name << "\"\n    image_size: [1000, 980]\n    K: [";
    for (int r = 0; r < 3; ++r)
      out << (r ? ", " : "") << "[" << c.K(r, 0) << ", " << c.K(r, 1) << ", " << c.K(r, 2) << "]";
    out << "]\n    R: [";
    for (int r = 0; r < 3; ++r)
      out << (r ? ", " : "") << "[" << c.R(r, 0) << ", " << c.R(r, 1) << ", " << c.R(r, 2) << "]";
    out << "]\n    t: [" << c.t.x() << ", " << c.t.y() << ", " << c.t.z() << "]\n    dist: [";
    for (size_t k = 0; k < c.dist.size(); ++k) out << (k ? ", " : "") << c.dist[k];
    out << "]\n    dist_model: opencv\n";
  }
  return out.str();
}

// OpenCV's own projection with distortion: an implementation independent of mvpose's.
Eigen::Vector2d cv_project(const TestCamera& c, const Eigen::Vector3d& world) {
  cv::Mat k(3, 3, CV_64F), r(3, 3, CV_64F), rvec;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      k.at<double>(i, j) = c.K(i, j);
      r.at<double>(i, j) = c.R(i, j);
    }
  cv::Rodrigues(r, rvec);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << c.t.x(), c.t.y(), c.t.z());
  std::vector<cv::Point2d> image;
  cv::projectPoints(std::vector<cv::Point3d>{{world.x(), world.y(), world.z()}}, rvec, tvec, k,
                    c.dist, image);
  return Eigen::Vector2d(image[0].x, image[0].y);
}

Eigen::Vector3d true_point(int frame, int joint) {
  return Eigen::Vector3d(300.0 * std::sin(1.3 * joint + frame), 250.0 * std::cos(0.7 * joint),
                         900.0 + 400.0 * std::sin(0.9 * joint - frame));
}

struct CliResult {
  int exit_code;
  std::string log;
};

class TriangulateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvpose_triangulate_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cameras_ = make_cameras();
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    const auto path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }

  CliResult run_cli(const std::string& rig, const std::string& points,
                    const std::string& extra = "") {
    const auto log = (dir_ / "log.txt").string();
    const std::string command = std::string(MVPOSE_CLI_PATH) + " triangulate --cameras '" + rig +
                                "' --points '" + points + "' --out '" + out() + "' " + extra +
                                " > '" + log + "' 2>&1";
    const int status = std::system(command.c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text.str()};
  }

  std::string out() const { return (dir_ / "points3d.csv").string(); }

  // Observations of frames 0..2, joints 0..4 in every camera, in a scrambled row order.
  std::string good_observations() const {
    std::ostringstream csv;
    csv << std::setprecision(17) << "frame,joint,camera,u,v,confidence\n";
    for (int frame = 2; frame >= 0; --frame)
      for (int joint : {3, 0, 4, 1, 2})
        for (size_t v = 0; v < cameras_.size(); ++v) {
          // (1, 2) is seen by one camera only; (2, 4) by two, a third with confidence 0.
          if (frame == 1 && joint == 2 && v != 1) continue;
          if (frame == 2 && joint == 4 && v == 3) continue;
          const double confidence = (frame == 2 && joint == 4 && v == 0) ? 0.0 : 0.5 + 0.1 * v;
          const auto uv = cv_project(cameras_[v], true_point(frame, joint));
          csv << frame << "," << joint << "," << cameras_[v].name << "," << uv.x() << "," << uv.y()
              << "," << confidence << "\n";
        }
    return csv.str();
  }

  void expect_failure(const CliResult& result, const std::string& where, const std::string& says) {
    EXPECT_NE(result.exit_code, 0) << result.log;
    EXPECT_NE(result.log.find(where), std::string::npos)
        << "expected '" << where << "' in: " << result.log;
    EXPECT_NE(result.log.find(says), std::string::npos)
        << "expected '" << says << "' in: " << result.log;
    EXPECT_FALSE(fs::exists(out())) << "output written despite the error";
  }

  fs::path dir_;
  std::vector<TestCamera> cameras_;
};

TEST_F(TriangulateCli, RecoversExactPointsSortedWithViewCountsAndNaNForOneView) {
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto obs = write("obs.csv", good_observations());
  // Exact data: enough inverse iterations that DLT-SII reaches the null vector.
  for (const std::string method : {"sii", "svd"}) {
    const auto result = run_cli(rig, obs, "--method " + method + " --iterations 8");
    ASSERT_EQ(result.exit_code, 0) << result.log;
    const auto rows = mvpose::testing::read_csv_rows(out());
    ASSERT_EQ(rows.size(), 1u + 15u);
    EXPECT_EQ(rows[0], (std::vector<std::string>{"frame", "joint", "x", "y", "z", "views",
                                                 "reprojection_px", "cameras"}));
    for (size_t r = 1; r < rows.size(); ++r) {
      ASSERT_EQ(rows[r].size(), 8u);
      const int frame = std::stoi(rows[r][0]), joint = std::stoi(rows[r][1]);
      EXPECT_EQ(frame, static_cast<int>((r - 1) / 5));
      EXPECT_EQ(joint, static_cast<int>((r - 1) % 5));
      const int views = std::stoi(rows[r][5]);
      const Eigen::Vector3d x(std::stod(rows[r][2]), std::stod(rows[r][3]), std::stod(rows[r][4]));
      if (frame == 1 && joint == 2) {
        EXPECT_EQ(views, 1);
        EXPECT_TRUE(x.array().isNaN().all()) << x.transpose();
        continue;
      }
      EXPECT_EQ(views, frame == 2 && joint == 4 ? 2 : 4);
      EXPECT_EQ(std::count(rows[r][7].begin(), rows[r][7].end(), ';'), views - 1) << rows[r][7];
      EXPECT_LT(std::stod(rows[r][6]), 1e-3) << "reprojection of exact data";
      EXPECT_LT((x - true_point(frame, joint)).norm(), 1e-3)
          << method << " frame " << frame << " joint " << joint << ": " << x.transpose();
    }
    EXPECT_NE(result.log.find("1 of 15 points have fewer than 2 views"), std::string::npos)
        << result.log;
  }
}

TEST_F(TriangulateCli, HelpShowsDefaults) {
  const auto log = (dir_ / "help.txt").string();
  const std::string command = std::string(MVPOSE_CLI_PATH) + " triangulate --help > '" + log + "'";
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("--iterations"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("0.001"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("sii"), std::string::npos) << text.str();
}

TEST_F(TriangulateCli, UnknownCameraNameNamesTheLine) {
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto obs = write("obs.csv", "frame,joint,camera,u,v\n0,0,cam0,500,400\n0,0,camX,510,400\n");
  expect_failure(run_cli(rig, obs), obs + ":3", "unknown camera 'camX'");
}

TEST_F(TriangulateCli, NonNumericFieldNamesTheLine) {
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto obs = write("obs.csv", "frame,joint,camera,u,v\n0,0,cam0,500,400\n0,0,cam1,5o0,400\n");
  expect_failure(run_cli(rig, obs), obs + ":3", "not a number: '5o0'");
}

TEST_F(TriangulateCli, MissingColumnNamesTheHeader) {
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto obs = write("obs.csv", "frame,joint,camera,u\n0,0,cam0,500\n");
  expect_failure(run_cli(rig, obs), obs + ":1", "missing column 'v'");
}

TEST_F(TriangulateCli, SingularKInTheRigNamesTheRigLine) {
  auto cameras = cameras_;
  cameras[1].K(0, 0) = 0.0;  // the second camera's map starts on line 9
  const auto rig = write("rig.yaml", rig_yaml(cameras));
  const auto obs = write("obs.csv", good_observations());
  expect_failure(run_cli(rig, obs), rig + ":9", "singular");
}

TEST_F(TriangulateCli, SameCameraTwiceForOnePointNamesBothLines) {
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto obs = write("obs.csv",
                         "frame,joint,camera,u,v\n0,0,cam0,500,400\n0,0,cam1,500,400\n"
                         "0,0,cam0,501,400\n");
  expect_failure(run_cli(rig, obs), obs + ":4", "first at " + obs + ":2");
}

// The largest resident set of any finished child process so far, in bytes (ru_maxrss is in KiB).
double largest_child_bytes() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  return 1024.0 * static_cast<double>(usage.ru_maxrss);
}

// A million observations took 850 MB (the CSV held as a string per field, a "file:line" string
// per observation, the DLT's intermediates for every point at once). What a run adds to
// LibTorch's own footprint must grow by under 300 bytes per observation (it was 680; 170 now).
TEST_F(TriangulateCli, MemoryPerObservationStaysSmall) {
  if (mvpose::testing::kAddressSanitizer)
    GTEST_SKIP() << "AddressSanitizer's shadow memory and quarantine are in the resident set";
  const auto rig = write("rig.yaml", rig_yaml(cameras_));
  const auto small = write("small.csv", good_observations());
  ASSERT_EQ(run_cli(rig, small).exit_code, 0);
  const double baseline = largest_child_bytes();

  const int frames = 20000, joints = 4;  // 320,000 observations of 80,000 points
  std::ostringstream csv;
  csv << std::setprecision(9) << "frame,joint,camera,u,v,confidence\n";
  for (int frame = 0; frame < frames; ++frame)
    for (int joint = 0; joint < joints; ++joint)
      for (const auto& camera : cameras_)
        csv << frame << "," << joint << "," << camera.name << "," << 400.0 + (frame % 200) << ","
            << 380.0 + 50 * joint << ",1\n";
  const auto large = write("large.csv", csv.str());
  const auto result = run_cli(rig, large);
  ASSERT_EQ(result.exit_code, 0) << result.log;
  const double per_observation = (largest_child_bytes() - baseline) / (frames * joints * 4.0);
  EXPECT_LT(per_observation, 300.0) << "bytes per observation";
  ::testing::Test::RecordProperty("bytes per observation", static_cast<int>(per_observation));
  std::cout << "bytes per observation: " << per_observation << "\n";
}

}  // namespace
