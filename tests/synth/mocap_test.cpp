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
  // h36m bones that are one rigid bone of the CMU skeleton (the others span a joint, e.g. the
  // collar between thorax and shoulder, and really do stretch).
  const std::pair<int, int> rigid[] = {
      {joint::kRHip, joint::kRKnee},       {joint::kRKnee, joint::kRAnkle},
      {joint::kLHip, joint::kLKnee},       {joint::kLKnee, joint::kLAnkle},
      {joint::kRShoulder, joint::kRElbow}, {joint::kRElbow, joint::kRWrist},
      {joint::kLShoulder, joint::kLElbow}, {joint::kLElbow, joint::kLWrist}};
  const auto& first = clip.frames.front();
  double forward_travel = 0, tallest = 0;
  for (size_t f = 0; f < clip.frames.size(); f += 17) {
    const auto& x = clip.frames[f];
    ASSERT_EQ(x.size(), 17u);
    for (const auto& [a, b] : rigid)
      EXPECT_NEAR((x[a] - x[b]).norm(), (first[a] - first[b]).norm(), 1e-6)
          << clip.name << " frame " << f << " " << data::h36m17().joints[b];
    const double feet = std::min(x[joint::kRAnkle].z(), x[joint::kLAnkle].z());
    tallest = std::max(tallest, x[joint::kHeadTop].z() - feet);
    EXPECT_GT(x[joint::kThorax].z(), x[joint::kPelvis].z());
    EXPECT_GT(x[joint::kPelvis].z(), x[joint::kRKnee].z());
    // Left and right are not mirrored: a walking person moves forwards for the facing that the
    // hips define (forward = (LHip - RHip) x up); a mirrored skeleton would walk backwards.
    const Eigen::Vector3d left = x[joint::kLHip] - x[joint::kRHip];
    const Eigen::Vector3d forward = left.cross(Eigen::Vector3d::UnitZ()).normalized();
    if (f + 17 < clip.frames.size())
      forward_travel += forward.dot(clip.frames[f + 17][joint::kPelvis] - x[joint::kPelvis]);
    EXPECT_GT(left.dot(x[joint::kLShoulder] - x[joint::kRShoulder]), 0.0);
  }
  EXPECT_GT(forward_travel, 1000.0) << clip.name << " does not walk forwards";
  // Standing height (head top over ankle) of an adult; CMU units converted right.
  EXPECT_GT(tallest, 1250.0) << clip.name;
  EXPECT_LT(tallest, 2000.0) << clip.name;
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
