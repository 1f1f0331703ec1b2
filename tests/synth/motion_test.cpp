#include "synth/motion.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

std::vector<Joints> sequence(Action action, uint64_t seed, int frames = 150) {
  Random rng(seed);
  StageOptions stage;
  return procedural_motion(action, mean_body_shape(), frames, 50.0, 0.3, stage, rng);
}

TEST(Motion, FramesAreCorrelatedLikeVideo) {
  for (Action action : {Action::kWalking, Action::kReaching, Action::kCrouching, Action::kSitting,
                        Action::kWaving}) {
    const auto frames = sequence(action, 1);
    double largest = 0;
    for (size_t f = 1; f < frames.size(); ++f)
      for (int j = 0; j < joint::kCount; ++j)
        largest = std::max(largest, (frames[f][j] - frames[f - 1][j]).norm());
    // At 50 Hz a hand moving at 4 m/s travels 80 mm per frame.
    EXPECT_LT(largest, 80.0) << core::enum_name(action);
    EXPECT_GT(largest, 1.0) << core::enum_name(action) << " does not move";
  }
}

TEST(Motion, BonesKeepTheirLengthAndFeetStayOnTheFloor) {
  const BodyShape shape = mean_body_shape();
  for (Action action : {Action::kWalking, Action::kCrouching, Action::kSitting}) {
    for (const auto& frame : sequence(action, 2)) {
      EXPECT_NEAR((frame[joint::kRKnee] - frame[joint::kRHip]).norm(),
                  shape.bone_length[joint::kRKnee], 1e-6);
      EXPECT_NEAR(std::min(frame[joint::kRAnkle].z(), frame[joint::kLAnkle].z()),
                  shape.ankle_height, 1e-6);
    }
  }
}

TEST(Motion, ActionsHaveDifferentCharacter) {
  const auto range = [](const std::vector<Joints>& frames, int joint, int axis) {
    double lo = 1e18, hi = -1e18;
    for (const auto& f : frames)
      lo = std::min(lo, f[joint][axis]), hi = std::max(hi, f[joint][axis]);
    return hi - lo;
  };
  const auto walk = sequence(Action::kWalking, 3, 150);
  const auto crouch = sequence(Action::kCrouching, 3, 150);
  const auto wave = sequence(Action::kWaving, 3, 150);
  const double walk_path =
      (walk.back()[joint::kPelvis] - walk.front()[joint::kPelvis]).head<2>().norm();
  EXPECT_GT(walk_path, 1500.0);  // 3 s of walking covers metres
  EXPECT_LT((crouch.back()[joint::kPelvis] - crouch.front()[joint::kPelvis]).head<2>().norm(),
            300.0);
  EXPECT_GT(range(crouch, joint::kPelvis, 2), 300.0);  // crouching goes down and up
  EXPECT_LT(range(walk, joint::kPelvis, 2), 120.0);
  // Waving raises a hand above the head at some point.
  bool above = false;
  for (const auto& f : wave)
    above |= std::max(f[joint::kRWrist].z(), f[joint::kLWrist].z()) > f[joint::kNose].z();
  EXPECT_TRUE(above);
}

TEST(Motion, FacingFavoursOneDirectionUnlessSpreadIsUniform) {
  const auto resultant = [](const StageOptions& stage) {
    Random rng(9);
    double c = 0, s = 0;
    for (int i = 0; i < 4000; ++i) {
      const double a = draw_facing(stage, rng);
      c += std::cos(a), s += std::sin(a);
    }
    return std::hypot(c, s) / 4000;
  };
  StageOptions stage;  // default: 35 degree spread
  // Mean resultant length of a wrapped normal: exp(-sigma^2 / 2) = 0.83 for 35 degrees.
  EXPECT_NEAR(resultant(stage), std::exp(-0.5 * std::pow(35 * core::kPi / 180, 2)), 0.03);
  stage.facing_spread_deg = 180;
  EXPECT_LT(resultant(stage), 0.05);
}

TEST(Motion, PlacementTurnsMovesAndRegroundsTheSequence) {
  auto frames = sequence(Action::kReaching, 4, 50);
  for (auto& f : frames)
    for (auto& p : f) p += Eigen::Vector3d(8000, -9000, 700);  // far away and in the air
  StageOptions stage;
  Random rng(5);
  const auto placed = place_in_volume(frames, 1.0, 80.0, stage, rng);
  double c = 0, s = 0, lowest = 1e18;
  for (const auto& f : placed) {
    EXPECT_LE(std::abs(f[joint::kPelvis].x()), stage.half_extent);
    EXPECT_LE(std::abs(f[joint::kPelvis].y()), stage.half_extent);
    c += std::cos(facing_of(f)), s += std::sin(facing_of(f));
    lowest = std::min({lowest, f[joint::kRAnkle].z(), f[joint::kLAnkle].z()});
  }
  EXPECT_NEAR(std::atan2(s, c), 1.0, 1e-6);
  EXPECT_NEAR(lowest, 80.0, 1e-6);
}

TEST(Motion, UnknownActionAndBadStageAreErrors) {
  EXPECT_THROW(core::parse_enum<synth::Action>("dancing", "action"), Error);
  EXPECT_EQ(display_name(core::parse_enum<synth::Action>("sitting", "action")), "Sitting");
  StageOptions stage;
  stage.half_extent = 0;
  EXPECT_THROW(stage.check(), Error);
}

}  // namespace
}  // namespace mvpose::synth
