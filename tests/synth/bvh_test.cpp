#include "synth/bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

using Eigen::Matrix4d;
using Eigen::Vector3d;

const char* kTwoBones = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Knee
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.01
1 2 3 0 0 0 0 0 0
1 2 3 90 0 0 0 90 0
)";

// Rotation matrices written out by hand (right-handed, angles in degrees), independent of the
// reader's Eigen::AngleAxis composition.
Matrix4d rot(char axis, double degrees) {
  const double a = degrees * core::kPi / 180.0, c = std::cos(a), s = std::sin(a);
  Matrix4d m = Matrix4d::Identity();
  if (axis == 'X') m.block<3, 3>(0, 0) << 1, 0, 0, 0, c, -s, 0, s, c;
  if (axis == 'Y') m.block<3, 3>(0, 0) << c, 0, s, 0, 1, 0, -s, 0, c;
  if (axis == 'Z') m.block<3, 3>(0, 0) << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}
Matrix4d translate(const Vector3d& v) {
  Matrix4d m = Matrix4d::Identity();
  m.block<3, 1>(0, 3) = v;
  return m;
}

TEST(Bvh, ParsesHierarchyChannelsAndFrames) {
  const BvhMotion motion = parse_bvh(kTwoBones, "two.bvh");
  ASSERT_EQ(motion.joints.size(), 3u);
  EXPECT_EQ(motion.joints[2].name, "Knee_End");
  EXPECT_EQ(motion.joints[1].parent, 0);
  EXPECT_EQ(motion.channel_count, 9);
  EXPECT_EQ(motion.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(motion.frame_time, 0.01);
}

TEST(Bvh, ForwardKinematicsMatchesHandDerivedPositions) {
  const BvhMotion motion = parse_bvh(kTwoBones, "two.bvh");
  const auto rest = bvh_positions(motion, 0);
  EXPECT_NEAR((rest[1] - Vector3d(1, -8, 3)).norm(), 0, 1e-12);
  EXPECT_NEAR((rest[2] - Vector3d(1, -13, 3)).norm(), 0, 1e-12);
  // Frame 1: the root turns 90 degrees about z, so the knee offset (0,-10,0) becomes (10,0,0);
  // the knee's X rotation of 90 degrees turns the foot offset (0,-5,0) into (0,0,-5) in the
  // knee's frame, which the root's z turn leaves as (0,0,-5).
  const auto moved = bvh_positions(motion, 1);
  EXPECT_NEAR((moved[1] - Vector3d(11, 2, 3)).norm(), 0, 1e-12);
  EXPECT_NEAR((moved[2] - Vector3d(11, 2, -2)).norm(), 0, 1e-12);
}

TEST(Bvh, MalformedFilesNameTheLine) {
  std::string bad = kTwoBones;
  bad.replace(bad.find("OFFSET 0 -10 0"), 14, "OFFSET 0 oops 0");
  try {
    parse_bvh(bad, "bad.bvh");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.bvh:8"), std::string::npos) << e.what();
  }
  std::string short_frames = kTwoBones;
  short_frames.replace(short_frames.find("Frames: 2"), 9, "Frames: 3");
  EXPECT_THROW(parse_bvh(short_frames, "short.bvh"), Error);
  EXPECT_THROW(read_bvh("/nonexistent/file.bvh"), Error);
}

std::string clip_path(const char* name) {
  return std::string(MVPOSE_SHARED_DIR) + "/data/real/cmu-mocap-bvh-131/" + name;
}

TEST(Bvh, RealClipForwardKinematicsMatchesHandComposedTransforms) {
  const std::string path = clip_path("131_01.bvh");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "CMU BVH clip not found at " << path;
  const BvhMotion motion = read_bvh(path);
  EXPECT_EQ(motion.frames.size(), 994u);
  const int frame = 300;
  const auto positions = bvh_positions(motion, frame);
  // Compose the chain Hips -> ... -> LeftAnkle by hand from the file's own offsets and values.
  int ankle = -1;
  for (size_t j = 0; j < motion.joints.size(); ++j)
    if (motion.joints[j].name == "LeftAnkle") ankle = static_cast<int>(j);
  ASSERT_GE(ankle, 0);
  std::vector<int> chain;
  for (int j = ankle; j >= 0; j = motion.joints[j].parent) chain.insert(chain.begin(), j);
  EXPECT_EQ(motion.joints[chain[0]].name, "Hips");
  Matrix4d global = Matrix4d::Identity();
  for (int j : chain) {
    const BvhJoint& joint = motion.joints[j];
    Matrix4d local = translate(joint.offset);
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double value = motion.frames[frame][joint.first_channel + c];
      const std::string& name = joint.channels[c];
      if (name.find("position") != std::string::npos) {
        Vector3d t = Vector3d::Zero();
        t[name[0] - 'X'] = value;
        local = translate(t) * local;
      } else {
        local = local * rot(name[0], value);
      }
    }
    global = global * local;
  }
  EXPECT_NEAR((positions[ankle] - global.block<3, 1>(0, 3)).norm(), 0, 1e-9);
  // First-frame root height of the SOURCE.md check: Y = 16.90 units.
  EXPECT_NEAR(bvh_positions(motion, 0)[0].y(), 16.90, 0.01);
}

}  // namespace
}  // namespace mvpose::synth
