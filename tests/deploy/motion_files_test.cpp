#include "deploy/motion_files.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>

#include "../test_support.h"
#include "core/error.h"
#include "core/math.h"
#include "data/joints.h"
#include "synth/bvh.h"

namespace mvpose::deploy {
namespace {

namespace fs = std::filesystem;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using mvpose::testing::error_of;
using mvpose::testing::fresh_dir;
using mvpose::testing::read_bytes;
using Frame = std::vector<Vector3d>;

// Each joint's parent in h36m17, found here by a breadth-first walk from the root, apart from
// the writer's tree.
std::vector<int> parents_of(const data::JointSet& set) {
  std::vector<int> parent(set.size(), -2);
  parent[set.root] = -1;
  std::vector<int> queue{set.root};
  for (size_t at = 0; at < queue.size(); ++at)
    for (const auto& [a, b] : set.bones)
      for (const auto& [from, to] : {std::pair(a, b), std::pair(b, a)})
        if (from == queue[at] && parent[to] == -2) {
          parent[to] = from;
          queue.push_back(to);
        }
  return parent;
}

// A skeleton moved by forward kinematics: fixed random bone offsets (100 to 400 mm), random local
// rotations per joint and frame (up to 60 degrees), a root walking about 1 m above the ground.
// `length_noise` > 0 then rescales every bone of every frame by up to that fraction.
std::vector<Frame> random_motion(int frames, double length_noise, uint32_t seed) {
  const data::JointSet& set = data::h36m17();
  const std::vector<int> parent = parents_of(set);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const auto random_vector = [&] { return Vector3d(uniform(rng), uniform(rng), uniform(rng)); };
  std::vector<Vector3d> offsets(set.size());
  for (auto& offset : offsets) offset = random_vector().normalized() * (250 + 150 * uniform(rng));
  // Walk order: parents before children.
  std::vector<int> order{set.root};
  for (size_t at = 0; at < order.size(); ++at)
    for (int j = 0; j < set.size(); ++j)
      if (parent[j] == order[at]) order.push_back(j);
  std::vector<Frame> motion;
  for (int f = 0; f < frames; ++f) {
    Frame joints(set.size());
    std::vector<Matrix3d> global(set.size());
    for (const int j : order) {
      const Matrix3d local =
          Eigen::AngleAxisd(uniform(rng) * core::kPi / 3, random_vector().normalized()).matrix();
      if (parent[j] < 0) {
        global[j] = local;
        joints[j] = Vector3d(20.0 * f, 30.0 * std::sin(0.3 * f), 1000.0 + 5.0 * f);
      } else {
        global[j] = global[parent[j]] * local;
        const double scale = 1.0 + length_noise * uniform(rng);
        joints[j] = joints[parent[j]] + global[parent[j]] * offsets[j] * scale;
      }
    }
    motion.push_back(joints);
  }
  return motion;
}

MotionSequence sequence_of(std::vector<Frame> frames) {
  MotionSequence motion;
  motion.skeleton = data::h36m17();
  motion.frames = std::move(frames);
  motion.fps = 50.0;
  return motion;
}

// The BVH's positions of the h36m17 joints per frame (End Sites dropped), read back by the
// synth reader.
std::vector<Frame> read_back(const std::string& path) {
  const synth::BvhMotion bvh = synth::read_bvh(path);
  const data::JointSet& set = data::h36m17();
  std::vector<Frame> frames;
  for (size_t f = 0; f < bvh.frames.size(); ++f) {
    const auto positions = synth::bvh_positions(bvh, static_cast<int>(f));
    Frame joints(set.size(), Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    for (size_t b = 0; b < bvh.joints.size(); ++b) {
      const std::string& name = bvh.joints[b].name;
      if (bvh.joints[b].channels.empty()) {
        EXPECT_EQ(name, bvh.joints[bvh.joints[b].parent].name + "_End");
        continue;
      }
      joints[set.index_of(name)] = positions[b];
    }
    frames.push_back(joints);
  }
  return frames;
}

TEST(MotionFiles, BvhReproducesARigidSkeletonsPositions) {
  const std::string path = fresh_dir("motion_rigid") + "/rigid.bvh";
  const std::vector<Frame> input = random_motion(12, 0.0, 7);
  write_bvh(sequence_of(input), path);

  const synth::BvhMotion bvh = synth::read_bvh(path);
  EXPECT_NEAR(bvh.frame_time, 1.0 / 50.0, 1e-8);
  EXPECT_EQ(bvh.joints[0].name, "Pelvis");
  EXPECT_EQ(bvh.joints[0].channels.size(), 6u);
  const std::vector<Frame> output = read_back(path);
  ASSERT_EQ(output.size(), input.size());
  double extent = 0;
  for (const auto& frame : input)
    for (const auto& joint : frame) extent = std::max(extent, joint.norm());
  for (size_t f = 0; f < input.size(); ++f)
    for (int j = 0; j < data::h36m17().size(); ++j)
      EXPECT_LT((output[f][j] - input[f][j]).norm(), 1e-6 * extent)
          << "frame " << f << ", joint " << data::h36m17().joints[j];
}

TEST(MotionFiles, BvhKeepsDirectionsOfANonRigidSequence) {
  const std::string path = fresh_dir("motion_noisy") + "/noisy.bvh";
  const int frames = 10;  // even: the median is the mean of the middle two
  const std::vector<Frame> input = random_motion(frames, 0.1, 11);
  write_bvh(sequence_of(input), path);
  const std::vector<Frame> output = read_back(path);
  ASSERT_EQ(output.size(), input.size());

  const data::JointSet& set = data::h36m17();
  const std::vector<int> parent = parents_of(set);
  for (int c = 0; c < set.size(); ++c) {
    const int p = parent[c];
    if (p < 0) continue;
    std::vector<double> lengths;
    for (const auto& frame : input) lengths.push_back((frame[c] - frame[p]).norm());
    std::sort(lengths.begin(), lengths.end());
    const double median = 0.5 * (lengths[frames / 2 - 1] + lengths[frames / 2]);
    const bool only_child = std::count(parent.begin(), parent.end(), p) == 1;
    for (int f = 0; f < frames; ++f) {
      const Vector3d bone = output[f][c] - output[f][p];
      EXPECT_NEAR(bone.norm(), median, 1e-6 * median) << set.joints[c] << ", frame " << f;
      if (only_child) {
        EXPECT_LT((bone.normalized() - (input[f][c] - input[f][p]).normalized()).norm(), 1e-6)
            << set.joints[c] << ", frame " << f;
      }
    }
  }
}

TEST(MotionFiles, BvhHoldsTheLastPoseOverFailedFrames) {
  const std::string path = fresh_dir("motion_failed") + "/failed.bvh";
  std::vector<Frame> input = random_motion(5, 0.0, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  input[0][4] = Vector3d(nan, 0, 0);  // failed before any good frame
  input[3][10].z() = nan;             // failed after frame 2
  write_bvh(sequence_of(input), path);

  const synth::BvhMotion bvh = synth::read_bvh(path);
  ASSERT_EQ(bvh.frames.size(), 5u);
  EXPECT_EQ(bvh.frames[3], bvh.frames[2]);
  // Frame 0 holds the rest pose: zero rotations at the first good frame's root, which for a
  // rigid skeleton is the first good frame's pose itself.
  for (int v = 0; v < bvh.channel_count; ++v)
    EXPECT_NEAR(bvh.frames[0][v], v < 3 ? input[1][data::h36m17().root][v] : 0.0, 1e-6)
        << "channel " << v;
  const std::vector<Frame> output = read_back(path);
  for (int j = 0; j < data::h36m17().size(); ++j)
    EXPECT_LT((output[0][j] - input[1][j]).norm(), 1e-6) << data::h36m17().joints[j];
}

// A line's tab-separated fields as OpenSim's reader counts them: one per tab, and the text after
// the last tab only when there is some.
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream stream(line);
  std::string field;
  while (std::getline(stream, field, '\t')) fields.push_back(field);
  return fields;
}

TEST(MotionFiles, TrcHasTheHeaderAndValuesOpenSimReads) {
  const std::string path = fresh_dir("motion_trc") + "/walk.trc";
  MotionSequence motion = sequence_of(random_motion(3, 0.0, 5));
  motion.fps = 25.0;
  motion.frames[1][16].y() = std::numeric_limits<double>::infinity();  // the last marker
  write_trc(motion, path);

  std::vector<std::vector<std::string>> lines;
  std::istringstream text(read_bytes(path));
  for (std::string line; std::getline(text, line);) lines.push_back(fields_of(line));
  ASSERT_EQ(lines.size(), 6u + 3u);
  EXPECT_EQ(lines[0], (std::vector<std::string>{"PathFileType", "4", "(X/Y/Z)", "walk.trc"}));
  EXPECT_EQ(lines[1],
            (std::vector<std::string>{"DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                                      "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"}));
  ASSERT_EQ(lines[2].size(), 8u);
  for (const int k : {0, 1, 5}) EXPECT_DOUBLE_EQ(std::stod(lines[2][k]), 25.0);
  EXPECT_EQ(lines[2][2], "3");
  EXPECT_EQ(lines[2][3], "17");
  EXPECT_EQ(lines[2][4], "mm");
  EXPECT_EQ(lines[2][6], "1");
  EXPECT_EQ(lines[2][7], "3");

  const data::JointSet& set = data::h36m17();
  const size_t width = 2 + 3 * set.joints.size();
  ASSERT_EQ(lines[3].size(), width);
  ASSERT_EQ(lines[4].size(), width);
  EXPECT_EQ(lines[3][0], "Frame#");
  EXPECT_EQ(lines[3][1], "Time");
  for (size_t m = 0; m < set.joints.size(); ++m) {
    EXPECT_EQ(lines[3][2 + 3 * m], set.joints[m]);
    EXPECT_EQ(lines[3][3 + 3 * m], "");
    EXPECT_EQ(lines[3][4 + 3 * m], "");
    for (int a = 0; a < 3; ++a)
      EXPECT_EQ(lines[4][2 + 3 * m + a], std::string(1, "XYZ"[a]) + std::to_string(m + 1));
  }
  EXPECT_TRUE(lines[5].empty());
  for (size_t f = 0; f < 3; ++f) {
    const auto& row = lines[6 + f];
    ASSERT_EQ(row.size(), width) << "frame " << f;
    EXPECT_EQ(row[0], std::to_string(f + 1));
    EXPECT_NEAR(std::stod(row[1]), f / 25.0, 5e-7);
    for (size_t m = 0; m < set.joints.size(); ++m)
      for (int a = 0; a < 3; ++a) {
        const std::string& field = row[2 + 3 * m + a];
        if (f == 1 && m == 16) {
          EXPECT_EQ(field, "");
        } else {
          EXPECT_NEAR(std::stod(field), motion.frames[f][m][a], 5e-7);
        }
      }
  }
}

TEST(MotionFiles, BadInputIsAnErrorAndWritesNothing) {
  const std::string dir = fresh_dir("motion_bad");
  const MotionSequence good = sequence_of(random_motion(2, 0.0, 1));
  MotionSequence no_rate = good, no_frames = good, short_frame = good, no_tree = good;
  no_rate.fps = 0;
  no_frames.frames.clear();
  short_frame.frames[1].pop_back();
  no_tree.skeleton.bones.pop_back();
  const struct {
    const MotionSequence* motion;
    const char* problem;
  } cases[] = {{&no_rate, "fps"}, {&no_frames, "no frames"}, {&short_frame, "frame 2 has 16"}};
  for (const auto& bad : cases)
    for (const std::string name : {"bad.trc", "bad.bvh"}) {
      const std::string path = dir + "/" + name;
      const std::string error = error_of([&] {
        if (name == "bad.trc")
          write_trc(*bad.motion, path);
        else
          write_bvh(*bad.motion, path);
      });
      EXPECT_NE(error.find(path), std::string::npos) << error;
      EXPECT_NE(error.find(bad.problem), std::string::npos) << error;
    }
  const std::string error = error_of([&] { write_bvh(no_tree, dir + "/bad.bvh"); });
  EXPECT_NE(error.find("15 bones"), std::string::npos) << error;
  EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace mvpose::deploy
