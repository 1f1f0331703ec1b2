// Every parser of user files, fed deterministically mutated copies of a valid input: each must
// either parse or throw mvpose::Error (a message naming the file), never crash, hang or let
// another exception out. Mutations: bit flips, bytes replaced by ones parsers treat specially,
// ranges deleted or repeated, truncation, and numbers inserted that overflow or are negative.
// A failing input is kept under the system temporary folder, named in the failure.

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/error.h"
#include "core/npy.h"
#include "data/totalcapture_dataset.h"
#include "deploy/model_file.h"
#include "geometry/camera.h"
#include "geometry/triangulate_observations.h"
#include "synth/asf_amc.h"
#include "synth/bvh.h"
#include "train/checkpoint.h"
#include "train/results.h"
#include "train/results_reader.h"
#include "train/trainer.h"
#include "../deploy/deploy_fixture.h"
#include "../geometry/three_cameras.h"
#include "../test_support.h"

namespace mvpose {
namespace {

namespace fs = std::filesystem;

std::string fresh_dir(const std::string& name) {
  return mvpose::testing::empty_temp_dir("mvpose_mutated_inputs", name);
}

using mvpose::testing::read_bytes;
using mvpose::testing::write_bytes;

// Mutations drawn from a fixed-seed mt19937_64 by plain modulo (its output is the same on every
// standard library; its distributions are not).
class Mutator {
 public:
  explicit Mutator(uint64_t seed) : random_(seed) {}

  std::string mutate(std::string bytes) {
    const int count = 1 + static_cast<int>(below(3));
    for (int i = 0; i < count; ++i) mutate_once(&bytes);
    return bytes;
  }

 private:
  uint64_t below(uint64_t n) { return n == 0 ? 0 : random_() % n; }

  void mutate_once(std::string* bytes) {
    static const std::array<char, 14> special = {'\0', '\n', '\r', '-', '9', 'e', '[', ']',
                                                 '{',  ':',  ',',  ' ', '"', '\xFF'};
    static const std::array<const char*, 6> numbers = {"1e308", "-1", "99999999999999999999",
                                                       "nan", "-0", "4294967296"};
    const size_t size = bytes->size();
    const size_t at = static_cast<size_t>(below(size + 1));
    switch (below(6)) {
      case 0:
        if (size) (*bytes)[at % size] ^= static_cast<char>(1 << below(8));
        break;
      case 1:
        if (size) (*bytes)[at % size] = special[below(special.size())];
        break;
      case 2:
        bytes->erase(at, 1 + below(16));
        break;
      case 3:
        bytes->insert(at, bytes->substr(at, 1 + below(32)));
        break;
      case 4:
        bytes->resize(at);
        break;
      default:
        bytes->insert(at, numbers[below(numbers.size())]);
        break;
    }
  }

  std::mt19937_64 random_;
};

// Feeds `count` mutations of `seed_bytes`, written to `path`, to `parse`.
void expect_parse_or_error(const std::string& what, const std::string& seed_bytes,
                           const std::string& path, int count,
                           const std::function<void(const std::string&)>& parse) {
  // The seed itself parses: otherwise the mutations test nothing but the first check.
  write_bytes(path, seed_bytes);
  ASSERT_NO_THROW(parse(path)) << what << ": the seed input does not parse";
  Mutator mutator(0x6d76706f7365ULL ^ std::hash<std::string>{}(what));
  int parsed = 0, refused = 0;
  for (int i = 0; i < count; ++i) {
    const std::string input = mutator.mutate(seed_bytes);
    write_bytes(path, input);
    try {
      parse(path);
      ++parsed;
    } catch (const Error&) {
      ++refused;
    } catch (const std::exception& e) {
      const std::string kept = path + ".failure." + std::to_string(i);
      write_bytes(kept, input);
      ADD_FAILURE() << what << ": mutation " << i << " threw a non-mvpose exception: " << e.what()
                    << " (input kept as " << kept << ")";
    }
  }
  // Both outcomes occur, so the mutations reach past the first check.
  EXPECT_GT(refused, 0) << what;
  ::testing::Test::RecordProperty(what + " parsed", parsed);
}

geometry::Rig three_cameras() {
  geometry::Rig rig = geometry::testing::three_cameras();
  rig.unit = "mm";
  for (auto& camera : rig.cameras) camera.distortion.coefficients = {-0.1, 0.01, 0.0, 0.0, 0.0};
  return rig;
}

TEST(MutatedInputs, RigFilesAndObservations) {
  const std::string dir = fresh_dir("rig");
  const geometry::Rig rig = three_cameras();
  geometry::write_rig_yaml(rig, dir + "/seed.yaml");
  expect_parse_or_error("rig YAML", read_bytes(dir + "/seed.yaml"), dir + "/rig.yaml", 1500,
                        [](const std::string& path) { geometry::read_rig_yaml(path); });
  const std::string observations =
      "frame,joint,camera,u,v,confidence\n"
      "0,0,c0,512.5,490.25,1\n0,0,c1,480,501,0.5\n0,0,c2,500,500,1\n"
      "1,3,c0,300,700,1\n1,3,c2,650,720,0.9\n";
  expect_parse_or_error("observation CSV", observations, dir + "/obs.csv", 1500,
                        [&](const std::string& path) {
                          const auto parsed = geometry::read_observations_csv(path, rig);
                          geometry::triangulate_observations(rig, parsed);
                        });
}

TEST(MutatedInputs, ConfigsWithBases) {
  const std::string dir = fresh_dir("config");
  std::ofstream(dir + "/base.yaml") << "model:\n  backbone:\n    depth: 18\n    width: 16\n";
  const std::string child =
      "_base_: base.yaml\n"
      "data:\n  root: data/small\n  subjects: [S1, S5]\n  input_size: 64\n"
      "model:\n  input_size: 64\n  fusion: canonical\n  soft_argmax:\n    beta: 1.0\n"
      "train:\n  stage1:\n    epochs: 3\n    optim:\n      algorithm: adam\n      lr: 1.0e-3\n";
  expect_parse_or_error("config YAML", child, dir + "/child.yaml", 1500,
                        [](const std::string& path) {
                          core::Config::resolve(train::run_schema(), path);
                        });
}

TEST(MutatedInputs, NpyCheckpointsExportsAndResults) {
  const std::string dir = fresh_dir("binary");
  core::write_npy(dir + "/seed.npy",
                  core::make_npy(std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12},
                                 {3, 4}));
  expect_parse_or_error("npy", read_bytes(dir + "/seed.npy"), dir + "/array.npy", 1500,
                        [](const std::string& path) { core::read_npy(path); });

  torch::nn::Linear net(3, 2);
  torch::optim::SGD optimizer(net->parameters(), torch::optim::SGDOptions(0.1).momentum(0.9));
  net->forward(torch::ones({1, 3})).sum().backward();
  optimizer.step();
  train::Checkpoint checkpoint = train::capture_checkpoint(*net, &optimizer);
  checkpoint.config_yaml = "model:\n  fusion: canonical\n";
  checkpoint.step = 7;
  checkpoint.metric = 12.5;
  train::save_checkpoint(dir + "/seed.ckpt", checkpoint);
  expect_parse_or_error("checkpoint", read_bytes(dir + "/seed.ckpt"), dir + "/run.ckpt", 800,
                        [](const std::string& path) { train::load_checkpoint(path); });

  const core::Config config = deploy::testing::tiny_training_config();
  deploy::testing::write_untrained_checkpoint(config, dir + "/model.ckpt");
  deploy::export_model(dir + "/model.ckpt", dir + "/seed.pt");
  expect_parse_or_error("export", read_bytes(dir + "/seed.pt"), dir + "/model.pt", 300,
                        [](const std::string& path) { deploy::load_model(path); });

  train::ResultsAccumulator accumulator;
  accumulator.add({"h36m", "S9", "Walking", 1, 0, {"c1", "c2"}}, {40.0, 30.0, {2.0, 3.0}});
  accumulator.add({"h36m", "S9", "Sitting", 1, 4, {"c1", "c2"}}, {50.0, 35.0, {1.0, 4.0}});
  train::write_results_json(dir + "/seed.json", {accumulator.summarize("canonical fusion", {})});
  expect_parse_or_error("eval JSON", read_bytes(dir + "/seed.json"), dir + "/eval.json", 1500,
                        [](const std::string& path) { train::read_results_json(path); });
}

TEST(MutatedInputs, MotionCaptureFiles) {
  const std::string dir = fresh_dir("mocap");
  const std::string bvh =
      "HIERARCHY\nROOT Hips\n{\n  OFFSET 0.0 0.0 0.0\n"
      "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  JOINT Chest\n  {\n    OFFSET 0.0 5.2 0.0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "    End Site\n    {\n      OFFSET 0.0 4.0 0.0\n    }\n  }\n"
      "  JOINT LeftHip\n  {\n    OFFSET 1.6 -0.5 0.0\n    CHANNELS 3 Zrotation Xrotation "
      "Yrotation\n    End Site\n    {\n      OFFSET 0.0 -7.0 0.0\n    }\n  }\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.008333\n"
      "0.1 17.0 0.2 1.0 2.0 3.0 4.0 5.0 6.0 7.0 8.0 9.0\n"
      "0.2 17.1 0.3 1.5 2.5 3.5 4.5 5.5 6.5 7.5 8.5 9.5\n";
  expect_parse_or_error("BVH", bvh, dir + "/clip.bvh", 1500,
                        [](const std::string& path) { synth::read_bvh(path); });

  const fs::path cmu = fs::path(MVPOSE_SOURCE_DIR) / "../shared/data/real/cmu-mocap-asfamc-02";
  if (!fs::exists(cmu / "02.asf")) GTEST_SKIP() << "no " << cmu << " (ASF/AMC seeds)";
  const std::string asf = read_bytes((cmu / "02.asf").string());
  expect_parse_or_error("ASF", asf, dir + "/skeleton.asf", 600,
                        [](const std::string& path) { synth::read_asf(path); });
  // The AMC header and its first three frames.
  const std::string amc_full = read_bytes((cmu / "02_01.amc").string());
  const size_t fourth = amc_full.find("\n4\n");
  ASSERT_NE(fourth, std::string::npos);
  const synth::AsfSkeleton skeleton = synth::read_asf((cmu / "02.asf").string());
  expect_parse_or_error("AMC", amc_full.substr(0, fourth + 1), dir + "/motion.amc", 1000,
                        [&](const std::string& path) { synth::read_amc(path, skeleton); });
}

TEST(MutatedInputs, TotalCaptureCalibrationAndGroundTruth) {
  const std::string dir = fresh_dir("totalcapture");
  std::ostringstream calibration;
  calibration << "2 1\n";
  for (const auto& camera : three_cameras().cameras) {
    if (camera.name == "c2") break;
    calibration << "0 1079 0 1919\n" << camera.K(0, 0) << " " << camera.K(1, 1) << " 960 540\n"
                << "-0.1\n";
    for (int r = 0; r < 3; ++r)
      calibration << camera.R(r, 0) << " " << camera.R(r, 1) << " " << camera.R(r, 2) << "\n";
    calibration << camera.t.x() / 1000 << " " << camera.t.y() / 1000 << " "
                << camera.t.z() / 1000 << "\n";
  }
  expect_parse_or_error("TotalCapture calibration", calibration.str(), dir + "/calibration.cal",
                        1500, [](const std::string& path) {
                          data::read_totalcapture_calibration(path);
                        });
  std::ostringstream ground_truth;
  for (int j = 0; j < 21; ++j) ground_truth << "J" << j << "\t";
  ground_truth << "\n";
  for (int f = 0; f < 2; ++f)
    for (int j = 0; j < 21; ++j)
      ground_truth << 0.5 * j + f << " " << 30.0 + j << " " << -2.0 * j << (j < 20 ? " " : "\n");
  expect_parse_or_error("TotalCapture ground truth", ground_truth.str(),
                        dir + "/gt_skel_gbl_pos.txt", 1500, [](const std::string& path) {
                          data::read_totalcapture_skeleton(path);
                        });
}

}  // namespace
}  // namespace mvpose
