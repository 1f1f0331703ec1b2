#include "synth/mocap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "data/joints.h"

namespace mvpose::synth {
namespace {

const std::string kBvhDir = std::string(MVPOSE_SHARED_DIR) + "/data/real/cmu-mocap-bvh-131";
const std::string kAmcDir = std::string(MVPOSE_SHARED_DIR) + "/data/real/cmu-mocap-asfamc-02";

// Properties any correct h36m17 reading of a real person has, in mvpose's z-up world (mm).
void expect_plausible_person(const MocapClip& clip) {
  ASSERT_GT(clip.frames.size(), 100u);
  const auto& parents = joint_parents();
  const auto& first = clip.frames.front();
  for (size_t f = 0; f < clip.frames.size(); f += 17) {
    const auto& x = clip.frames[f];
    ASSERT_EQ(x.size(), 17u);
    for (int j = 0; j < joint::kCount; ++j) {
      const int p = parents[j];
      if (p < 0) continue;
      // Rigid bones: the same length in every frame.
      EXPECT_NEAR((x[j] - x[p]).norm(), (first[j] - first[p]).norm(), 1e-6)
          << clip.name << " frame " << f << " " << data::h36m17().joints[j];
    }
    const double feet = std::min(x[joint::kRAnkle].z(), x[joint::kLAnkle].z());
    const double height = x[joint::kHeadTop].z() - feet;
    EXPECT_GT(height, 1300.0) << clip.name << " frame " << f;
    EXPECT_LT(height, 2000.0) << clip.name << " frame " << f;
    EXPECT_GT(x[joint::kThorax].z(), x[joint::kPelvis].z());
    EXPECT_GT(x[joint::kPelvis].z(), x[joint::kRKnee].z());
    // Left and right are not mirrored: the face is in front of the thorax for the facing that
    // the hips define (forward = (LHip - RHip) x up).
    const Eigen::Vector3d left = x[joint::kLHip] - x[joint::kRHip];
    const Eigen::Vector3d forward = left.cross(Eigen::Vector3d::UnitZ()).normalized();
    EXPECT_GT(forward.dot(x[joint::kNose] - x[joint::kThorax]), 0.0) << clip.name << " " << f;
    EXPECT_GT(left.dot(x[joint::kLShoulder] - x[joint::kRShoulder]), 0.0);
  }
}

TEST(Mocap, NameMapsFollowH36mJointNames) {
  ASSERT_EQ(cmu_bvh_joint_names().size(), 17u);
  EXPECT_EQ(cmu_bvh_joint_names()[data::h36m17().index_of("RKnee")], "RightKnee");
  EXPECT_EQ(cmu_asf_joint_names()[data::h36m17().index_of("LWrist")], "lradius");
  EXPECT_EQ(cmu_asf_joint_names()[data::h36m17().index_of("Pelvis")], "root");
}

TEST(Mocap, RealBvhClipsArePlausiblePeople) {
  if (!std::filesystem::exists(kBvhDir)) GTEST_SKIP() << "CMU BVH clips not found at " << kBvhDir;
  const auto clip = read_bvh_clip(kBvhDir + "/131_01.bvh", 25.4 / 0.45);
  EXPECT_NEAR(clip.fps, 120.0, 0.01);
  expect_plausible_person(clip);
}

TEST(Mocap, RealAsfAmcClipIsAPlausiblePerson) {
  if (!std::filesystem::exists(kAmcDir)) GTEST_SKIP() << "CMU ASF/AMC not found at " << kAmcDir;
  const auto clips = load_mocap_dir(kAmcDir, 25.4 / 0.45, 120.0);
  ASSERT_EQ(clips.size(), 1u);
  EXPECT_EQ(clips[0].name, "02_01");
  expect_plausible_person(clips[0]);
}

TEST(Mocap, PlacedClipStandsOnTheFloorInsideTheVolume) {
  if (!std::filesystem::exists(kBvhDir)) GTEST_SKIP() << "CMU BVH clips not found at " << kBvhDir;
  const auto clips = load_mocap_dir(kBvhDir, 25.4 / 0.45, 120.0);
  ASSERT_EQ(clips.size(), 3u);
  Random rng(1);
  const BodyShape shape = random_body_shape(4);
  auto frames = sample_clip(clips[0], 100, 50.0, rng);
  ASSERT_EQ(frames.size(), 100u);
  for (auto& f : frames) f = retarget(f, shape);
  StageOptions stage;
  frames = place_in_volume(std::move(frames), 0.5, shape.ankle_height, stage, rng);
  double lowest = 1e18, mean_lowest = 0;
  for (const auto& f : frames) {
    const double feet = std::min(f[joint::kRAnkle].z(), f[joint::kLAnkle].z());
    lowest = std::min(lowest, feet);
    mean_lowest += feet / frames.size();
    EXPECT_LE(std::abs(f[joint::kPelvis].x()), stage.half_extent + 1e-6);
    EXPECT_NEAR((f[joint::kLKnee] - f[joint::kLHip]).norm(), shape.bone_length[joint::kLKnee],
                1e-6);
  }
  EXPECT_NEAR(lowest, shape.ankle_height, 1e-6);
  // Walking: one foot is on the floor nearly all the time.
  EXPECT_LT(mean_lowest, shape.ankle_height + 60.0);
}

TEST(Mocap, ShortClipsPlayBackAndForthWithoutJumps) {
  MocapClip clip;
  clip.fps = 10;
  for (int f = 0; f < 5; ++f) clip.frames.push_back(Joints(17, Eigen::Vector3d(f * 10.0, 0, 0)));
  Random rng(0);
  const auto frames = sample_clip(clip, 17, 10.0, rng);
  for (size_t f = 1; f < frames.size(); ++f)
    EXPECT_NEAR(std::abs(frames[f][0].x() - frames[f - 1][0].x()), 10.0, 1e-9);
  EXPECT_THROW(load_mocap_dir("/nonexistent/mocap", 1.0, 120.0), Error);
}

}  // namespace
}  // namespace mvpose::synth
