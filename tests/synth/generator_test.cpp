#include "synth/generator.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "../test_support.h"
#include "core/error.h"
#include "core/npy.h"
#include "core/options.h"
#include "data/pipeline.h"
#include "data/plain_format.h"
#include "geometry/camera.h"

namespace mvpose::synth {
namespace {

namespace fs = std::filesystem;

// A tiny dataset: one training and one test subject on small random rigs, two short sequences.
core::Config tiny_config(std::vector<std::string> extra = {}) {
  core::Schema schema;
  core::declare_options<synth::SynthOptions>(schema);
  std::vector<std::string> overrides = {
      "data.train_subjects=[A]", "data.test_subjects=[B]", "data.actions=[walking, crouching]",
      "data.trials=1",           "data.frames=8",          "data.test_frame_step=3",
      "rig.preset=random",       "rig.width=160",          "rig.height=120",
      "rig.min_focal=150",       "rig.max_focal=200",      "rig.min_cameras=3",
      "rig.max_cameras=3",       "render.occluders=2"};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  return core::Config::resolve(schema, "", overrides);
}

std::string fresh_dir(const std::string& name) {
  // Per process: ctest runs the tests of this file in parallel processes.
  const auto dir =
      fs::temp_directory_path() / ("mvpose_synth_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

using mvpose::testing::read_bytes;

// Every file of a folder, by relative path, with its bytes.
std::map<std::string, std::string> snapshot(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file())
      files[fs::relative(e.path(), root).string()] = read_bytes(e.path().string());
  return files;
}

class Generated : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fresh_dir("main");
    auto options = core::read_options<synth::SynthOptions>(tiny_config({"threads=1"}));
    summary_ = generate_dataset(options, root_, "seed: 0\n");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static std::string root_;
  static SynthSummary summary_;
};
std::string Generated::root_;
SynthSummary Generated::summary_;

TEST_F(Generated, WritesTheDatasetFormat) {
  const YAML::Node meta = YAML::LoadFile(root_ + "/labels/meta.yaml");
  EXPECT_EQ(meta["joint_set"].as<std::string>(), "h36m17");
  EXPECT_EQ(meta["world_unit"].as<std::string>(), "mm");
  EXPECT_EQ(meta["subject_names"].as<std::vector<std::string>>(),
            (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(meta["camera_names"].as<std::vector<std::string>>(),
            (std::vector<std::string>{"1", "2", "3"}));
  EXPECT_EQ(meta["action_names"].as<std::vector<std::string>>(),
            (std::vector<std::string>{"Walking-1", "Crouching-1"}));
  EXPECT_TRUE(meta["generator"]);
  // Training subject: 8 frames per sequence; test subject: frames 0, 3, 6.
  const int64_t rows = 2 * 8 + 2 * 3;
  EXPECT_EQ(summary_.frames, rows);
  const auto subject = core::read_npy(root_ + "/labels/subject_idx.npy");
  const auto frame = core::read_npy(root_ + "/labels/frame_idx.npy");
  const auto joints = core::read_npy(root_ + "/labels/joints_3d.npy");
  const auto boxes = core::read_npy(root_ + "/labels/bboxes.npy");
  EXPECT_EQ(subject.dtype, "<i4");
  EXPECT_EQ(joints.dtype, "<f4");
  EXPECT_EQ(joints.shape, (std::vector<int64_t>{rows, 17, 3}));
  EXPECT_EQ(boxes.shape, (std::vector<int64_t>{rows, 3, 4}));
  const auto frames = frame.as<int32_t>();
  EXPECT_EQ(frames[16], 0);
  EXPECT_EQ(frames[17], 3);
  EXPECT_EQ(frames[18], 6);
  EXPECT_EQ(subject.as<int32_t>()[rows - 1], 1);
  // The image of every row and camera exists, named frame_idx + 1.
  EXPECT_TRUE(fs::exists(root_ + "/processed/B/Crouching-1/imageSequence/2/img_000007.jpg"));
  EXPECT_FALSE(fs::exists(root_ + "/processed/B/Crouching-1/imageSequence/2/img_000002.jpg"));
  const cv::Mat image = cv::imread(root_ + "/processed/A/Walking-1/imageSequence/1/img_000001.jpg");
  EXPECT_EQ(image.cols, 160);
  EXPECT_EQ(image.rows, 120);
  // Nothing is left beside the dataset.
  for (const auto& e : fs::directory_iterator(fs::path(root_).parent_path()))
    EXPECT_EQ(e.path().string().find(root_ + ".partial"), std::string::npos) << e.path();
}

TEST_F(Generated, SavedJointsProjectWithSavedCamerasInsideSavedBoxes) {
  const auto joints = core::read_npy(root_ + "/labels/joints_3d.npy").as<float>();
  const auto boxes = core::read_npy(root_ + "/labels/bboxes.npy").as<int32_t>();
  const auto subject = core::read_npy(root_ + "/labels/subject_idx.npy").as<int32_t>();
  const std::vector<std::string> names = {"A", "B"};
  const int64_t rows = static_cast<int64_t>(subject.size());
  int checked = 0;
  for (int64_t f = 0; f < rows; ++f) {
    const auto rig =
        geometry::read_rig_yaml(root_ + "/labels/cameras/" + names[subject[f]] + ".yaml");
    ASSERT_EQ(rig.cameras.size(), 3u);
    Eigen::Matrix3Xd world(3, 17);
    for (int j = 0; j < 17; ++j)
      for (int a = 0; a < 3; ++a) world(a, j) = joints[(f * 17 + j) * 3 + a];
    for (int c = 0; c < 3; ++c) {
      const int32_t* box = &boxes[(f * 3 + c) * 4];
      if (box[0] == 0 && box[1] == 0 && box[2] == 0 && box[3] == 0) continue;
      const Eigen::Matrix2Xd uv = rig.cameras[c].project(world, true);
      for (int j = 0; j < 17; ++j) {
        const bool inside_image =
            uv(0, j) >= 0 && uv(1, j) >= 0 && uv(0, j) <= 159 && uv(1, j) <= 119;
        if (!inside_image) continue;
        EXPECT_GE(uv(1, j), box[0]);
        EXPECT_GE(uv(0, j), box[1]);
        EXPECT_LE(uv(1, j), box[2]);
        EXPECT_LE(uv(0, j), box[3]);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 17 * 22);
}

TEST_F(Generated, SomeJointsAreHiddenInSomeViews) {
  const auto visible = core::read_npy(root_ + "/labels/joints_visible.npy");
  EXPECT_EQ(visible.dtype, "|u1");
  const auto flags = visible.as<int32_t>();
  int64_t hidden = 0;
  for (int32_t v : flags) hidden += v == 0;
  EXPECT_GT(hidden, 0);
  EXPECT_GT(summary_.hidden_joint_views, 0);
  EXPECT_LT(summary_.hidden_joint_views, summary_.joint_views);
}

TEST_F(Generated, SameSeedGivesIdenticalFilesForAnyThreadCount) {
  const std::string other = fresh_dir("threads");
  generate_dataset(core::read_options<synth::SynthOptions>(tiny_config({"threads=3"})), other,
                   "seed: 0\n");
  const auto a = snapshot(root_), b = snapshot(other);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [path, bytes] : a) {
    ASSERT_TRUE(b.count(path)) << path;
    EXPECT_TRUE(b.at(path) == bytes) << path << " differs";
  }
  const std::string reseeded = fresh_dir("seed");
  generate_dataset(
      core::read_options<synth::SynthOptions>(tiny_config({"seed=5", "data.images=false"})),
      reseeded);
  EXPECT_NE(read_bytes(reseeded + "/labels/joints_3d.npy"),
            read_bytes(root_ + "/labels/joints_3d.npy"));
  // Labels without images know no visibility: no joints_visible.npy (all zeros would say every
  // joint is hidden), and the plain reader gives "unknown".
  EXPECT_TRUE(fs::exists(root_ + "/labels/joints_visible.npy"));
  EXPECT_FALSE(fs::exists(reseeded + "/labels/joints_visible.npy"));
  EXPECT_EQ(read_bytes(reseeded + "/labels/meta.yaml").find("extra_labels"), std::string::npos);
  fs::remove_all(other);
  fs::remove_all(reseeded);
}

TEST(Generator, ExistingOutputAndBadMocapFolderFailWithoutLeavingFiles) {
  const std::string dir = fresh_dir("exists");
  fs::create_directories(dir);
  auto options = core::read_options<synth::SynthOptions>(tiny_config({"data.images=false"}));
  EXPECT_THROW(generate_dataset(options, dir), Error);
  fs::remove_all(dir);
  auto mocap = core::read_options<synth::SynthOptions>(
      tiny_config({"motion.source=mocap", "motion.mocap_dir=/nonexistent/clips"}));
  EXPECT_THROW(generate_dataset(mocap, dir), Error);
  EXPECT_FALSE(fs::exists(dir));
}

TEST(Generator, BadConfigsAreErrorsNamingTheKey) {
  const auto message = [](std::vector<std::string> extra) {
    try {
      core::read_options<synth::SynthOptions>(tiny_config(std::move(extra)));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({"data.actions=[dancing]"}).find("dancing"), std::string::npos);
  EXPECT_NE(message({"data.trials=0"}).find("data.trials"), std::string::npos);
  EXPECT_NE(message({"data.test_subjects=[A]"}).find("twice"), std::string::npos);
  EXPECT_NE(message({"render.noise=-3"}).find("render.noise"), std::string::npos);
  EXPECT_NE(message({"rig.min_cameras=5"}).find("rig.min_cameras"), std::string::npos);
  EXPECT_NE(message({"motion.source=video"}).find("motion.source"), std::string::npos);
  EXPECT_NE(message({"seed=-1"}).find("seed"), std::string::npos);
}

// rig.per_sequence: every sequence has its own random rig file, and the dataset loader and the
// sample pipeline use it (the loader's side of the format is tested in plain_format_test.cpp).
TEST(Generator, PerSequenceRigsDifferAndKeepLabelsOnTheirImages) {
  const std::string dir = fresh_dir("per_sequence");
  generate_dataset(
      core::read_options<synth::SynthOptions>(tiny_config(
          {"rig.per_sequence=true", "data.frames=3", "rig.min_cameras=2", "threads=2"})),
      dir);
  // No subject rig: every sequence has its own.
  EXPECT_FALSE(fs::exists(data::subject_rig_path(dir, "A")));
  const auto walking = geometry::read_rig_yaml(data::sequence_rig_path(dir, "A", "Walking-1"));
  const auto crouching = geometry::read_rig_yaml(data::sequence_rig_path(dir, "A", "Crouching-1"));
  ASSERT_EQ(walking.cameras.size(), 3u);
  ASSERT_EQ(crouching.cameras.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    const auto& a = walking.cameras[c];
    const auto& b = crouching.cameras[c];
    EXPECT_EQ(a.name, b.name);
    EXPECT_GT((a.R.transpose() * a.t - b.R.transpose() * b.t).norm(), 100.0) << "camera " << c;
    EXPECT_NE(a.K(0, 0), b.K(0, 0)) << "camera " << c;
  }

  data::DatasetOptions dataset_options;
  dataset_options.root = dir;
  const data::PlainDataset dataset(dataset_options);
  ASSERT_EQ(dataset.size(), 2u * 3u + 2u * 1u);
  data::PipelineOptions pipeline_options;
  pipeline_options.input_size = 64;
  const data::Pipeline pipeline(pipeline_options);
  int views = 0;
  for (size_t i = 0; i < dataset.size(); ++i) {
    const data::RawSample raw = dataset.get(i);
    const auto rig = geometry::read_rig_yaml(data::sequence_rig_path(
        dir, raw.id.subject, raw.id.action + "-" + std::to_string(raw.id.trial)));
    const data::Sample sample = pipeline.process(raw, i);
    const torch::Tensor X = sample.joints_3d.to(torch::kFloat64);
    for (int v = 0; v < 3; ++v) {
      // The sample's P (crop pixels) puts the joints on its 2D labels.
      const torch::Tensor x =
          torch::matmul(sample.proj[v].to(torch::kFloat64),
                        torch::cat({X, torch::ones({X.size(0), 1}, torch::kFloat64)}, 1).t());
      const torch::Tensor uv = (x.slice(0, 0, 2) / x.slice(0, 2, 3)).t();
      EXPECT_LT((uv - sample.joints_2d[v].to(torch::kFloat64)).norm(2, {1}).max().item<double>(),
                0.5)
          << raw.id.to_string() << " view " << v;
      // The crop camera is a rotated view from the sequence's own camera: a crop pixel's ray,
      // seen by the camera of the sequence's rig file (with its distortion), lands where that
      // camera projects the joint.
      const geometry::Camera& file_camera = rig.cameras[v];
      const geometry::Camera& crop = sample.cameras[v];
      const Eigen::Vector3d centre = -crop.R.transpose() * crop.t;
      EXPECT_LT((centre - (-file_camera.R.transpose() * file_camera.t)).norm(), 1e-6);
      const Eigen::Matrix2Xd expected = file_camera.project(raw.joints_3d, true);
      for (int j = 0; j < 17; ++j) {
        const Eigen::Vector3d ray =
            crop.R.transpose() * crop.K.inverse() *
            Eigen::Vector3d(uv[j][0].item<double>(), uv[j][1].item<double>(), 1.0);
        const Eigen::Vector3d point =
            centre + ray.normalized() * (raw.joints_3d.col(j) - centre).norm();
        const Eigen::Matrix2Xd seen = file_camera.project(point, true);
        EXPECT_LT((seen.col(0) - expected.col(j)).norm(), 0.5)
            << raw.id.to_string() << " view " << v << " joint " << j;
      }
      ++views;
    }
  }
  EXPECT_EQ(views, 8 * 3);
  fs::remove_all(dir);
}

TEST(Generator, ImageScaleRendersSmallerImagesWithMatchingCamerasAndBoxes) {
  const std::string full = fresh_dir("scale_full"), half = fresh_dir("scale_half");
  generate_dataset(
      core::read_options<synth::SynthOptions>(tiny_config({"threads=1", "data.frames=2"})), full);
  generate_dataset(core::read_options<synth::SynthOptions>(
                       tiny_config({"threads=1", "data.frames=2", "rig.image_scale=0.5"})),
                   half);
  const auto rig_full = geometry::read_rig_yaml(full + "/labels/cameras/A.yaml");
  const auto rig_half = geometry::read_rig_yaml(half + "/labels/cameras/A.yaml");
  ASSERT_EQ(rig_half.cameras.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(rig_half.cameras[c].width, 80);
    EXPECT_EQ(rig_half.cameras[c].height, 60);
    EXPECT_NEAR(rig_half.cameras[c].K(0, 0), 0.5 * rig_full.cameras[c].K(0, 0), 1e-6);
    const cv::Mat image =
        cv::imread(data::plain_image_path(half, "A", "Walking-1", rig_half.cameras[c].name, 0));
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(image.cols, 80);
    EXPECT_EQ(image.rows, 60);
  }
  // The same people and motion: the 3D labels are identical, the boxes about half as large.
  EXPECT_EQ(read_bytes(full + "/labels/joints_3d.npy"), read_bytes(half + "/labels/joints_3d.npy"));
  const auto boxes_full = core::read_npy(full + "/labels/bboxes.npy").as<int32_t>();
  const auto boxes_half = core::read_npy(half + "/labels/bboxes.npy").as<int32_t>();
  ASSERT_EQ(boxes_full.size(), boxes_half.size());
  for (size_t i = 0; i < boxes_full.size(); ++i)
    EXPECT_NEAR(boxes_half[i], 0.5 * boxes_full[i], 2.0) << i;
  fs::remove_all(full);
  fs::remove_all(half);
}

TEST(Generator, ASubjectIsTheSamePersonWhateverElseIsGenerated) {
  const std::string alone = fresh_dir("keyed_alone"), more = fresh_dir("keyed_more");
  generate_dataset(
      core::read_options<synth::SynthOptions>(tiny_config({"threads=1", "data.frames=2"})), alone);
  generate_dataset(core::read_options<synth::SynthOptions>(tiny_config(
                       {"threads=1", "data.frames=2", "data.train_subjects=[C, A, D]"})),
                   more);
  // B (test) and A (training) get the same build, clothes, rig, motion and images although
  // their places in the subject lists differ.
  for (const std::string subject : {"A", "B"}) {
    EXPECT_EQ(read_bytes(alone + "/labels/cameras/" + subject + ".yaml"),
              read_bytes(more + "/labels/cameras/" + subject + ".yaml"))
        << subject;
    const auto rig = geometry::read_rig_yaml(alone + "/labels/cameras/" + subject + ".yaml");
    const auto image = [&](const std::string& root) {
      return read_bytes(data::plain_image_path(root, subject, "Walking-1", rig.cameras[0].name, 0));
    };
    EXPECT_EQ(image(alone), image(more)) << subject;
    EXPECT_FALSE(image(alone).empty()) << subject;
  }
  EXPECT_NE(read_bytes(more + "/labels/cameras/C.yaml"),
            read_bytes(more + "/labels/cameras/D.yaml"));
  fs::remove_all(alone);
  fs::remove_all(more);
}

TEST(Generator, PerSequenceRigsNeedTheRandomPreset) {
  try {
    core::read_options<synth::SynthOptions>(
        tiny_config({"rig.per_sequence=true", "rig.preset=h36m"}));
    FAIL() << "rig.per_sequence with rig.preset=h36m was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rig.per_sequence needs rig.preset=random"),
              std::string::npos)
        << e.what();
  }
}

TEST(Generator, MocapSourceNamesActionsAfterClips) {
  const std::string clips = std::string(MVPOSE_SHARED_DIR) + "/data/real/cmu-mocap-asfamc-02";
  if (!fs::exists(clips)) GTEST_SKIP() << "CMU ASF/AMC clip not found at " << clips;
  const std::string dir = fresh_dir("mocap");
  const auto summary = generate_dataset(core::read_options<synth::SynthOptions>(tiny_config(
                                            {"motion.source=mix", "motion.mocap_dir=" + clips,
                                             "data.actions=[sitting]", "data.images=false"})),
                                        dir);
  const YAML::Node meta = YAML::LoadFile(dir + "/labels/meta.yaml");
  EXPECT_EQ(meta["action_names"].as<std::vector<std::string>>(),
            (std::vector<std::string>{"Sitting-1", "Mocap_02_01-1"}));
  EXPECT_EQ(summary.frames, 2 * 8 + 2 * 3);
  const auto joints = core::read_npy(dir + "/labels/joints_3d.npy").as<float>();
  // The mocap rows of subject A (rows 8..15): feet on the floor, head well above.
  float lowest = 1e9f, top = -1e9f;
  for (int f = 8; f < 16; ++f) {
    lowest = std::min({lowest, joints[(f * 17 + 0) * 3 + 2], joints[(f * 17 + 5) * 3 + 2]});
    top = std::max(top, joints[(f * 17 + 9) * 3 + 2]);
  }
  EXPECT_LT(lowest, 150.0f);
  EXPECT_GT(top, 1400.0f);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::synth
