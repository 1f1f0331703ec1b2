#include "synth/body.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/math.h"
#include "core/random.h"
#include "data/joints.h"

namespace mvpose::synth {
namespace {

using Eigen::Vector3d;

TEST(Body, ParentsFollowTheH36mBonesByName) {
  const auto& set = data::h36m17();
  const auto& parents = joint_parents();
  // Every h36m17 bone (pair of names) must be a parent-child link of the kinematic tree.
  for (const auto& [a, b] : set.bones)
    EXPECT_TRUE(parents[a] == b || parents[b] == a) << set.joints[a] << "-" << set.joints[b];
  EXPECT_EQ(parents[set.index_of("Pelvis")], -1);
  EXPECT_EQ(set.index_of("RAnkle"), joint::kRAnkle);
  EXPECT_EQ(set.index_of("Nose"), joint::kNose);
  EXPECT_EQ(set.index_of("LWrist"), joint::kLWrist);
}

TEST(Body, RestPoseMatchesHandDerivedPositions) {
  const BodyShape shape = mean_body_shape();
  PoseAngles pose;
  pose.yaw = core::kPi / 2;  // body forward = world +y, body left = world -x
  const auto x = forward_kinematics(shape, pose, Vector3d(100, 200, 0), false);
  const auto& l = shape.bone_length;
  EXPECT_NEAR((x[joint::kLHip] - Vector3d(100 - l[joint::kLHip], 200, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR((x[joint::kRHip] - Vector3d(100 + l[joint::kRHip], 200, 0)).norm(), 0, 1e-9);
  const Vector3d ankle(100 + l[joint::kRHip], 200, -l[joint::kRKnee] - l[joint::kRAnkle]);
  EXPECT_NEAR((x[joint::kRAnkle] - ankle).norm(), 0, 1e-9);
  EXPECT_NEAR(x[joint::kThorax].z(), l[joint::kSpine] + l[joint::kThorax], 1e-9);
  EXPECT_GT(x[joint::kNose].y(), x[joint::kThorax].y());  // the face is in front
}

TEST(Body, HipFlexionOfNinetyDegreesPutsTheKneeInFront) {
  const BodyShape shape = mean_body_shape();
  PoseAngles pose;
  pose.hip_flex = {core::kPi / 2, 0.0};
  const auto x = forward_kinematics(shape, pose, Vector3d::Zero(), false);
  const Vector3d expected = x[joint::kRHip] + Vector3d(shape.bone_length[joint::kRKnee], 0, 0);
  EXPECT_NEAR((x[joint::kRKnee] - expected).norm(), 0, 1e-9);
  pose.knee_flex = {core::kPi / 2, 0.0};
  const auto y = forward_kinematics(shape, pose, Vector3d::Zero(), false);
  EXPECT_NEAR(y[joint::kRAnkle].z(), y[joint::kRKnee].z() - shape.bone_length[joint::kRAnkle],
              1e-9);
}

TEST(Body, BoneLengthsHoldForAnyPoseAndGroundingPutsFeetOnTheFloor) {
  const BodyShape shape = random_body_shape(7);
  Random rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    PoseAngles pose;
    pose.yaw = rng.uniform(-3, 3);
    pose.spine_flex = rng.uniform(-1, 1);
    pose.spine_twist = rng.uniform(-1, 1);
    for (int s = 0; s < 2; ++s) {
      pose.hip_flex[s] = rng.uniform(-1, 2);
      pose.knee_flex[s] = rng.uniform(0, 2);
      pose.shoulder_flex[s] = rng.uniform(-1, 3);
      pose.shoulder_abduct[s] = rng.uniform(0, 2);
      pose.elbow_flex[s] = rng.uniform(0, 2);
    }
    const auto x = forward_kinematics(shape, clamp_to_limits(pose), Vector3d(5, 6, 0), true);
    for (int j = 0; j < joint::kCount; ++j) {
      const int p = joint_parents()[j];
      if (p < 0) continue;
      EXPECT_NEAR((x[j] - x[p]).norm(), shape.bone_length[j], 1e-6);
    }
    EXPECT_NEAR(std::min(x[joint::kRAnkle].z(), x[joint::kLAnkle].z()), shape.ankle_height, 1e-9);
  }
}

TEST(Body, JointLimitsClampImpossibleAngles) {
  PoseAngles pose;
  pose.knee_flex = {-0.5, 4.0};
  pose.elbow_flex = {-1.0, 0.3};
  const PoseAngles c = clamp_to_limits(pose);
  EXPECT_EQ(c.knee_flex[0], 0.0);
  EXPECT_LT(c.knee_flex[1], 2.6);
  EXPECT_EQ(c.elbow_flex[0], 0.0);
  EXPECT_EQ(c.elbow_flex[1], 0.3);
}

TEST(Body, SubjectsDifferButStaySymmetricAndDeterministic) {
  const BodyShape a = random_body_shape(1), b = random_body_shape(2), a2 = random_body_shape(1);
  EXPECT_EQ(a.bone_length, a2.bone_length);
  EXPECT_NE(a.bone_length, b.bone_length);
  EXPECT_EQ(a.bone_length[joint::kRKnee], a.bone_length[joint::kLKnee]);
  EXPECT_EQ(a.bone_length[joint::kRElbow], a.bone_length[joint::kLElbow]);
}

TEST(Body, RetargetKeepsDirectionsAndSetsTheSubjectsLengths) {
  const BodyShape from = mean_body_shape(), to = random_body_shape(11, 0.1, 0.1);
  PoseAngles pose;
  pose.shoulder_flex = {1.0, 0.2};
  pose.knee_flex = {0.8, 0.1};
  const auto x = forward_kinematics(from, pose, Vector3d::Zero(), false);
  const auto y = retarget(x, to);
  for (int j = 0; j < joint::kCount; ++j) {
    const int p = joint_parents()[j];
    if (p < 0) continue;
    EXPECT_NEAR((y[j] - y[p]).norm(), to.bone_length[j], 1e-6);
    EXPECT_NEAR((y[j] - y[p]).normalized().dot((x[j] - x[p]).normalized()), 1.0, 1e-9);
  }
}

TEST(Body, ClothingIsPerSubjectAndUnknownColourModeIsAnError) {
  const Appearance a = random_appearance(5, 0.04), b = random_appearance(6, 0.04);
  EXPECT_NE(a.top_bgr, b.top_bgr);
  EXPECT_EQ(core::parse_enum<synth::LimbColourMode>("per_limb", "limb_colour_mode"),
            LimbColourMode::kPerLimb);
  EXPECT_THROW(core::parse_enum<synth::LimbColourMode>("rainbow", "limb_colour_mode"), Error);
}

}  // namespace
}  // namespace mvpose::synth
