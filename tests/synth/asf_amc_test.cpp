#include "synth/asf_amc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::synth {
namespace {

using Eigen::Vector3d;

const char* kSkeleton = R"(:version 1.10
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name femur
     direction 0 0 1
     length 2
     axis 0 0 90 XYZ
    dof rx
  end
  begin
     id 2
     name tibia
     direction 1 0 0
     length 3
     axis 0 0 0 XYZ
    dof rz
  end
:hierarchy
  begin
    root femur
    femur tibia
  end
)";

const char* kMotion = R"(:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
femur 0
tibia 0
2
root 1 2 3 0 0 90
femur 90
tibia 90
)";

TEST(AsfAmc, ParsesUnitsBonesAndHierarchy) {
  const AsfSkeleton skeleton = parse_asf(kSkeleton, "s.asf");
  ASSERT_EQ(skeleton.bones.size(), 2u);
  EXPECT_NEAR(skeleton.length_unit_mm, 25.4 / 0.45, 1e-12);
  EXPECT_EQ(skeleton.bones[1].parent, 0);
  EXPECT_EQ(skeleton.root_order.size(), 6u);
}

TEST(AsfAmc, ForwardKinematicsMatchesHandDerivedPositions) {
  const AsfSkeleton skeleton = parse_asf(kSkeleton, "s.asf");
  const auto frames = parse_amc(kMotion, "m.amc", skeleton);
  ASSERT_EQ(frames.size(), 2u);
  const auto rest = asf_positions(skeleton, frames[0]);
  EXPECT_NEAR((rest.at("femur") - Vector3d(1, 2, 5)).norm(), 0, 1e-12);
  EXPECT_NEAR((rest.at("tibia") - Vector3d(4, 2, 5)).norm(), 0, 1e-12);
  // Frame 2. femur: C = Rz(90) turns its local x axis into world y, so "rx 90" is a quarter
  // turn about world y: direction z -> x. With the root's Rz(90) on top: x -> y.
  // The femur ends at root + 2 * (0, 1, 0) = (1, 4, 3).
  // tibia: global = Rz90 (root) * Ry90 (femur) * Rz90 (own); its direction x -> y (Rz90)
  // -> y (Ry90 leaves y) -> -x (Rz90). It ends at (1, 4, 3) + 3 * (-1, 0, 0).
  const auto moved = asf_positions(skeleton, frames[1]);
  EXPECT_NEAR((moved.at("femur") - Vector3d(1, 4, 3)).norm(), 0, 1e-12);
  EXPECT_NEAR((moved.at("tibia") - Vector3d(-2, 4, 3)).norm(), 0, 1e-12);
}

// Axis letters index the angles: one beyond X, Y, Z read (or wrote) past them (found by fuzzing).
TEST(AsfAmc, AxisOrdersOtherThanXyzAreErrorsNamingTheLine) {
  std::string bad_axis = kSkeleton;
  bad_axis.replace(bad_axis.find("axis 0 0 90 XYZ"), 15, "axis 0 0 90 XYW");
  EXPECT_NE(mvpose::testing::error_of([&] {
              parse_asf(bad_axis, "s.asf");
            }).find("s.asf:17: ASF axis order 'XYW' is not three of X, Y, Z"),
            std::string::npos);
  std::string short_axis = kSkeleton;
  short_axis.replace(short_axis.find("axis 0 0 90 XYZ"), 15, "axis 0 0 90 XY");
  EXPECT_NE(mvpose::testing::error_of([&] { parse_asf(short_axis, "s.asf"); }).find("s.asf:17"),
            std::string::npos);
  for (const std::string channel : {"TW", "R", "QX", "RXX"}) {
    std::string bad_root = kSkeleton;
    bad_root.replace(bad_root.find("RZ"), 2, channel);
    EXPECT_NE(mvpose::testing::error_of([&] {
                parse_asf(bad_root, "s.asf");
              }).find("s.asf:7: ASF root order channel '" + channel + "'"),
              std::string::npos)
        << channel;
  }
}

TEST(AsfAmc, MismatchedMotionIsAnErrorNamingTheLine) {
  const AsfSkeleton skeleton = parse_asf(kSkeleton, "s.asf");
  std::string bad = kMotion;
  bad.replace(bad.find("femur 90"), 8, "femur 90 1");
  try {
    parse_amc(bad, "m.amc", skeleton);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("m.amc:9"), std::string::npos) << e.what();
  }
  std::string unknown = kMotion;
  unknown.replace(unknown.find("tibia 0"), 7, "radius 0");
  EXPECT_THROW(parse_amc(unknown, "m.amc", skeleton), Error);
  EXPECT_THROW(read_asf("/nonexistent.asf"), Error);
}

TEST(AsfAmc, RealCmuClipKeepsBoneLengthsAndStandsUpright) {
  const std::string dir = std::string(MVPOSE_SHARED_DIR) + "/data/real/cmu-mocap-asfamc-02/";
  if (!std::filesystem::exists(dir + "02.asf")) GTEST_SKIP() << "CMU ASF/AMC not found in " << dir;
  const AsfSkeleton skeleton = read_asf(dir + "02.asf");
  const auto frames = read_amc(dir + "02_01.amc", skeleton);
  EXPECT_EQ(frames.size(), 343u);
  const int femur = skeleton.index_of("lfemur");
  ASSERT_GE(femur, 0);
  for (size_t f = 0; f < frames.size(); f += 30) {
    const auto p = asf_positions(skeleton, frames[f]);
    EXPECT_NEAR((p.at("lfemur") - p.at("lhipjoint")).norm(), skeleton.bones[femur].length, 1e-9);
    // y is up in CMU files: the head is well above the ankles (about 1.5 m in 56 mm units).
    const double height = p.at("head").y() - std::min(p.at("ltibia").y(), p.at("rtibia").y());
    EXPECT_GT(height * skeleton.length_unit_mm, 1300.0);
    EXPECT_LT(height * skeleton.length_unit_mm, 1900.0);
  }
}

}  // namespace
}  // namespace mvpose::synth
