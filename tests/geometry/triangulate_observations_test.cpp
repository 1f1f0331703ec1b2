#include "geometry/triangulate_observations.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../test_support.h"
#include "core/error.h"
#include "core/math.h"
#include "three_cameras.h"

namespace mvpose::geometry {
namespace {

using testing::three_cameras;

// Pinhole projection written out here: x_cam = R X + t, u = fx x/z + cx.
Eigen::Vector2d pinhole(const Camera& c, const Eigen::Vector3d& world) {
  const Eigen::Vector3d x = c.R * world + c.t;
  return Eigen::Vector2d(1000 * x.x() / x.z() + 500, 1000 * x.y() / x.z() + 500);
}

TEST(TriangulateObservations, RecoversPointsSortedByFrameThenJoint) {
  const Rig rig = three_cameras();
  const Eigen::Vector3d a(100, -50, 200), b(-30, 20, -10);
  std::vector<Observation> obs;
  for (size_t v = 0; v < 3; ++v) {
    obs.push_back({5, 1, v, pinhole(rig.cameras[v], a), 1.0, "a"});
    obs.push_back({2, 7, v, pinhole(rig.cameras[v], b), 0.5, "b"});
  }
  for (const auto method : {DltMethod::kSii, DltMethod::kSvd}) {
    TriangulateOptions options;
    options.method = method;
    // Exact data: enough inverse iterations that DLT-SII reaches the null vector to 1e-6.
    options.dlt.iterations = 8;
    const auto points = triangulate_observations(rig, obs, options);
    ASSERT_EQ(points.size(), 2u);
    EXPECT_EQ(points[0].frame, 2);
    EXPECT_EQ(points[0].joint, 7);
    EXPECT_EQ(points[0].views, 3);
    EXPECT_LT((points[0].world - b).norm(), 1e-6);
    EXPECT_LT((points[1].world - a).norm(), 1e-6);
  }
}

// Points are solved in slices of points_per_solve; a point's solution is its own, so slicing
// changes no bit.
TEST(TriangulateObservations, SolvingInSlicesGivesTheSamePoints) {
  const Rig rig = three_cameras();
  std::vector<Observation> obs;
  for (int64_t frame = 0; frame < 23; ++frame)
    for (size_t v = 0; v < 3; ++v) {
      const double f = static_cast<double>(frame);
      const Eigen::Vector3d x(100.0 * std::sin(f), -50.0 + 7.0 * f, 200.0 * std::cos(f));
      // Noise, so that the solvers' answers are not exact and any difference would show.
      obs.push_back({frame, 0, v, pinhole(rig.cameras[v], x) + Eigen::Vector2d(0.3 * v, -0.2 * v),
                     0.4 + 0.2 * v, "a"});
    }
  for (const auto method : {DltMethod::kSii, DltMethod::kSvd}) {
    TriangulateOptions whole;
    whole.method = method;
    TriangulateOptions sliced = whole;
    sliced.points_per_solve = 5;
    const auto expected = triangulate_observations(rig, obs, whole);
    const auto points = triangulate_observations(rig, obs, sliced);
    ASSERT_EQ(points.size(), expected.size());
    for (size_t i = 0; i < points.size(); ++i) {
      EXPECT_EQ(points[i].frame, expected[i].frame);
      EXPECT_EQ(points[i].views, expected[i].views);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(points[i].world[k], expected[i].world[k]) << i;
    }
  }
  TriangulateOptions none;
  none.points_per_solve = 0;
  EXPECT_NE(mvpose::testing::error_of([&] {
              triangulate_observations(rig, obs, none);
            }).find("points_per_solve must be positive"),
            std::string::npos);
}

TEST(TriangulateObservations, ZeroConfidenceViewsDoNotCountAndOneViewGivesNaN) {
  const Rig rig = three_cameras();
  const Eigen::Vector3d a(10, 20, 30);
  std::vector<Observation> obs = {{0, 0, 0, pinhole(rig.cameras[0], a), 1.0, "x:2"},
                                  {0, 0, 1, Eigen::Vector2d(1e9, -1e9), 0.0, "x:3"}};
  const auto points = triangulate_observations(rig, obs);
  ASSERT_EQ(points.size(), 1u);
  EXPECT_EQ(points[0].views, 1);
  EXPECT_TRUE(points[0].world.array().isNaN().all());
}

// Confidences are relative weights: all of them at 1e-40 give the point that all at 1 give (SII
// returned the iterations' start, near the rig's centre, when their squares underflowed).
TEST(TriangulateObservations, TinyConfidencesWeighLikeLargeOnes) {
  const Rig rig = three_cameras();
  const Eigen::Vector3d a(100, -50, 200);
  for (const auto method : {DltMethod::kSii, DltMethod::kSvd}) {
    TriangulateOptions options;
    options.method = method;
    options.dlt.iterations = 8;
    for (const double confidence : {1.0, 1e-40, 1e-300}) {
      std::vector<Observation> obs;
      for (size_t v = 0; v < 3; ++v)
        obs.push_back({0, 0, v, pinhole(rig.cameras[v], a), confidence, "a"});
      const auto points = triangulate_observations(rig, obs, options);
      ASSERT_EQ(points.size(), 1u);
      EXPECT_LT((points[0].world - a).norm(), 1e-6) << "confidence " << confidence;
    }
  }
}

// What has no finite answer comes out NaN with a warning that says why, not a number.
TEST(TriangulateObservations, DegenerateInputsAreNaNWithAWarning) {
  Rig rig = three_cameras();
  Camera twin = rig.cameras[0];
  twin.name = "twin";
  twin.R = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix() * twin.R;
  twin.t = -twin.R * Eigen::Vector3d(3000, 0, 0);  // c0's centre, turned a little
  rig.cameras.push_back(twin);
  const Eigen::Vector3d a(100, -50, 200);
  std::vector<Observation> obs = {{0, 0, 0, pinhole(rig.cameras[0], a), 1.0, "a"},
                                  {0, 0, 3, pinhole(rig.cameras[3], a), 1.0, "a"},
                                  {1, 0, 0, Eigen::Vector2d(1e308, 500), 1.0, "b"},
                                  {1, 0, 1, pinhole(rig.cameras[1], a), 1.0, "b"}};
  mvpose::testing::CapturedLog log;
  const auto points = triangulate_observations(rig, obs);
  ASSERT_EQ(points.size(), 2u);
  for (const auto& point : points) {
    EXPECT_EQ(point.views, 2);
    EXPECT_TRUE(point.world.array().isNaN().all()) << point.world.transpose();
  }
  EXPECT_NE(log.text().find("cameras 'c0' and 'twin' share their centre"), std::string::npos)
      << log.text();
  EXPECT_NE(log.text().find("2 of 2 points seen in 2 or more views have no finite solution"),
            std::string::npos)
      << log.text();
}

// Two views whose lines meet behind both cameras (the pixels of a point there, as disagreeing
// observations can give): the DLT's solution is that point, finite, and no position of what the
// cameras saw; it is written as NaN and counted in a warning. A point in front stays.
TEST(TriangulateObservations, ASolutionBehindACameraThatSawItIsNaNWithAWarning) {
  const Rig rig = three_cameras();
  // c0 at (3000, 0, 0) and c1 at (0, 3000, 0) look at the origin; this point lies behind both.
  const Eigen::Vector3d behind(6000, 6000, 0), in_front(100, -50, 200);
  ASSERT_LT((rig.cameras[0].R * behind + rig.cameras[0].t).z(), 0.0);
  ASSERT_LT((rig.cameras[1].R * behind + rig.cameras[1].t).z(), 0.0);
  std::vector<Observation> obs;
  for (size_t v = 0; v < 2; ++v) {
    obs.push_back({0, 0, v, pinhole(rig.cameras[v], behind), 1.0, "behind"});
    obs.push_back({1, 0, v, pinhole(rig.cameras[v], in_front), 1.0, "in front"});
  }
  mvpose::testing::CapturedLog log;
  TriangulateOptions options;
  options.dlt.iterations = 8;
  const auto points = triangulate_observations(rig, obs, options);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0].views, 2);
  EXPECT_TRUE(points[0].world.array().isNaN().all()) << points[0].world.transpose();
  EXPECT_LT((points[1].world - in_front).norm(), 1e-6);
  EXPECT_NE(log.text().find("1 of 2 points seen in 2 or more views are solved behind a camera "
                            "that saw them (first: frame 0, joint 0)"),
            std::string::npos)
      << log.text();
}

TEST(TriangulateObservations, AShiftThatOutweighsTheSystemIsRefused) {
  const Rig rig = three_cameras();
  std::vector<Observation> obs = {{0, 0, 0, {500, 500}, 1.0, "a"}, {0, 0, 1, {500, 500}, 1.0, "a"}};
  TriangulateOptions options;
  options.dlt.sigma = 1e10;
  EXPECT_NE(mvpose::testing::error_of([&] {
              triangulate_observations(rig, obs, options);
            }).find("dlt.sigma must be in (0, 1)"),
            std::string::npos);
}

TEST(TriangulateObservations, SameCameraTwiceIsAnErrorNamingBothRows) {
  const Rig rig = three_cameras();
  std::vector<Observation> obs = {{0, 0, 0, {500, 500}, 1.0, "obs.csv:2"},
                                  {0, 0, 0, {501, 500}, 1.0, "obs.csv:3"}};
  try {
    triangulate_observations(rig, obs);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("obs.csv:3: camera 'c0'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("first at obs.csv:2"), std::string::npos) << e.what();
  }
}

TEST(TriangulateObservations, CsvRoundTripAndReaderErrors) {
  const Rig rig = three_cameras();
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_triangulate_observations_test";
  std::filesystem::create_directories(dir);
  const auto obs_path = (dir / "obs.csv").string();
  std::ofstream(obs_path) << "frame,joint,camera,u,v\n3,4,c2,510.5,499.25\n";
  const auto obs = read_observations_csv(obs_path, rig);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_EQ(obs[0].camera, 2u);
  EXPECT_EQ(obs[0].confidence, 1.0);
  EXPECT_EQ(obs[0].pixel, Eigen::Vector2d(510.5, 499.25));
  EXPECT_EQ(obs[0].where.str(), obs_path + ":2");

  std::ofstream(obs_path) << "frame,joint,camera,u,v,confidence\n3,4,c2,510.5,499.25,-1\n";
  EXPECT_THROW(read_observations_csv(obs_path, rig), Error);

  const auto out_path = (dir / "points.csv").string();
  TriangulatedPoint p;
  p.frame = 1;
  p.joint = 2;
  p.world = Eigen::Vector3d(0.1, -2.5, 1.0 / 3.0);
  p.views = 3;
  p.reprojection_px = 0.25;
  p.cameras = {0, 2};
  TriangulatedPoint missing;
  missing.world.setConstant(std::nan(""));
  missing.views = 1;
  missing.cameras = {1};
  Rig named = rig;
  named.cameras[2].name = "c,2";  // a name CSV must quote
  write_points_csv(out_path, {p, missing}, named);
  std::ifstream in(out_path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(),
            "frame,joint,x,y,z,views,reprojection_px,cameras\n"
            "1,2,0.1,-2.5,0.3333333333333333,3,0.25,\"c0;c,2\"\n"
            "0,0,nan,nan,nan,1,nan,c1\n");
}

// Five cameras on a 3 m circle looking at the origin, pinhole.
Rig five_cameras() {
  Rig rig;
  for (int c = 0; c < 5; ++c) {
    const double azimuth = 2.0 * core::kPi * c / 5.0;
    rig.cameras.push_back(look_at_camera(
        "v" + std::to_string(c),
        Eigen::Vector3d(3000 * std::cos(azimuth), 3000 * std::sin(azimuth), 1200.0 + 100.0 * c),
        Eigen::Vector3d::Zero(), 0.0, 1100.0, 1000, 800));
  }
  return rig;
}

// u = K (R X + t) / z, written out here.
Eigen::Vector2d pixel_of(const Camera& c, const Eigen::Vector3d& world) {
  const Eigen::Vector3d x = c.K * (c.R * world + c.t);
  return x.head<2>() / x.z();
}

TEST(TriangulateObservations, RansacLeavesOutTheViewThatDisagreesAndReportsReprojection) {
  const Rig rig = five_cameras();
  const Eigen::Vector3d a(120, -80, 300), b(-40, 60, 900);
  std::vector<Observation> obs;
  for (size_t v = 0; v < 5; ++v) {
    // View 3 of point a is a wrong detection, 80 px off.
    const Eigen::Vector2d offset = v == 3 ? Eigen::Vector2d(80, -30) : Eigen::Vector2d::Zero();
    obs.push_back({0, 0, v, pixel_of(rig.cameras[v], a) + offset, 1.0, "a"});
    if (v < 2) obs.push_back({0, 1, v, pixel_of(rig.cameras[v], b), 1.0, "b"});  // 2 views only
  }
  TriangulateOptions options;
  options.dlt.iterations = 8;
  const auto all_views = triangulate_observations(rig, obs, options);
  ASSERT_EQ(all_views.size(), 2u);
  EXPECT_EQ(all_views[0].views, 5);
  EXPECT_GT((all_views[0].world - a).norm(), 5.0);  // the wrong view pulls the point away
  EXPECT_GT(all_views[0].reprojection_px, 5.0);
  EXPECT_EQ(all_views[0].cameras, (std::vector<size_t>{0, 1, 2, 3, 4}));
  EXPECT_LT(all_views[1].reprojection_px, 1e-6);  // exact data: it reprojects onto its pixels

  options.ransac_threshold_px = 4.0;
  const auto ransac = triangulate_observations(rig, obs, options);
  EXPECT_EQ(ransac[0].views, 4);
  EXPECT_EQ(ransac[0].cameras, (std::vector<size_t>{0, 1, 2, 4}));
  EXPECT_LT((ransac[0].world - a).norm(), 1e-6);
  EXPECT_LT(ransac[0].reprojection_px, 1e-6);
  // A point of two views has no hypothesis to test: both are kept.
  EXPECT_EQ(ransac[1].views, 2);
  EXPECT_LT((ransac[1].world - b).norm(), 1e-6);

  options.ransac_threshold_px = -1;
  EXPECT_THROW(triangulate_observations(rig, obs, options), Error);
}

// Enough points that their hypotheses (10 pairs each) are solved in more than one chunk: every
// point still loses its own wrong view, whichever it is.
TEST(TriangulateObservations, RansacOverManyPointsDropsEachPointsWrongView) {
  const Rig rig = five_cameras();
  const int points = 2000;
  std::vector<Observation> obs;
  std::vector<Eigen::Vector3d> truth;
  for (int p = 0; p < points; ++p) {
    truth.emplace_back(300.0 * std::sin(0.1 * p), 300.0 * std::cos(0.37 * p), 500.0 + (p % 7) * 60);
    for (size_t v = 0; v < 5; ++v) {
      const bool wrong = static_cast<int>(v) == p % 5;
      obs.push_back({p, 0, v,
                     pixel_of(rig.cameras[v], truth.back()) +
                         (wrong ? Eigen::Vector2d(60, 45) : Eigen::Vector2d::Zero()),
                     1.0, "p"});
    }
  }
  TriangulateOptions options;
  options.dlt.iterations = 8;
  options.ransac_threshold_px = 4.0;
  const auto solved = triangulate_observations(rig, obs, options);
  ASSERT_EQ(solved.size(), static_cast<size_t>(points));
  for (int p = 0; p < points; ++p) {
    ASSERT_EQ(solved[p].views, 4) << "point " << p;
    EXPECT_EQ(
        std::count(solved[p].cameras.begin(), solved[p].cameras.end(), static_cast<size_t>(p % 5)),
        0)
        << "point " << p;
    EXPECT_LT((solved[p].world - truth[p]).norm(), 1e-6) << "point " << p;
  }
}

}  // namespace
}  // namespace mvpose::geometry
