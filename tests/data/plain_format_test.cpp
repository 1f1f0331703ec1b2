#include "data/plain_format.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "../test_support.h"
#include "core/error.h"
#include "core/npy.h"
#include "data/fixture.h"
#include "data/pipeline.h"
#include "dots.h"

namespace mvpose::data {
namespace {

using mvpose::testing::error_of;

namespace fs = std::filesystem;

// learnable-triangulation's labels file with its exact structured dtypes: two subjects, two
// cameras, S1 Directions-1 frames 0..3, S9 Greeting-2 frame 0 (a damaged trial), S1 Walking-1
// frame 0 whose camera 55011271 box is all zero. Values are simple closed forms the test checks.
const char* kMakeLabels = R"PY(
import sys
import numpy as np
out = sys.argv[1]
subjects = ['S1', 'S9']
cams = ['54138969', '55011271']
actions = ['Directions-1', 'Greeting-2', 'Walking-1']
cameras = np.empty((2, 2), dtype=[('R', np.float32, (3, 3)), ('t', np.float32, (3, 1)),
                                  ('K', np.float32, (3, 3)), ('dist', np.float32, 5)])
for s in range(2):
    for c in range(2):
        a = 0.5 + 0.25 * c + 0.125 * s
        cameras[s, c]['R'] = [[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]]
        cameras[s, c]['t'] = [[10.0 * s], [20.0 * c], [5000.0]]
        cameras[s, c]['K'] = [[1100.0 + c, 0, 500.0], [0, 1101.0 + c, 499.0], [0, 0, 1]]
        cameras[s, c]['dist'] = [-0.2, 0.25, -1.5e-3, -1e-3, -3e-3]
rows = [(0, 0, f) for f in range(4)] + [(1, 1, 0), (0, 2, 0)]
table = np.empty(len(rows), dtype=[('subject_idx', np.int8), ('action_idx', np.int8),
                                   ('frame_idx', np.int16), ('keypoints', np.float32, (17, 3)),
                                   ('bbox_by_camera_tlbr', np.int16, (2, 4))])
for i, (s, a, f) in enumerate(rows):
    table[i]['subject_idx'] = s
    table[i]['action_idx'] = a
    table[i]['frame_idx'] = f
    table[i]['keypoints'] = 100.0 * i + 10.0 * np.arange(17)[:, None] + np.arange(3)[None, :]
    table[i]['bbox_by_camera_tlbr'] = [[100 + i, 200, 500 + i, 600], [110, 210 + i, 510, 610 + i]]
table[5]['bbox_by_camera_tlbr'][1] = 0
np.save(out, dict(subject_names=subjects, camera_names=cams, action_names=actions,
                  cameras=cameras, table=table), allow_pickle=True)
)PY";

int run(const std::string& command) { return std::system(command.c_str()); }

class H36mLabels : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the tests of this suite in parallel.
    root_ = (fs::temp_directory_path() / ("mvpose_plain_format_test_" + std::to_string(::getpid())))
                .string();
    fs::remove_all(root_);
    fs::create_directories(root_);
    std::ofstream(root_ + "/make.py") << kMakeLabels;
    const std::string npy = root_ + "/human36m-multiview-labels-GTbboxes.npy";
    ASSERT_EQ(run("/usr/bin/python3 " + root_ + "/make.py " + npy), 0);
    ASSERT_EQ(run("/usr/bin/python3 " MVPOSE_SOURCE_DIR "/scripts/h36m/convert_labels.py " + npy +
                  " " + root_ + " > /dev/null"),
              0);
  }
  static DatasetOptions options() {
    DatasetOptions o;
    o.root = root_;
    return o;
  }
  static void write_image(const std::string& path, int width, int height) {
    fs::create_directories(fs::path(path).parent_path());
    cv::imwrite(path, cv::Mat(height, width, CV_8UC3, cv::Scalar(10, 20, 30)));
  }
  static std::string root_;
};
std::string H36mLabels::root_;

TEST_F(H36mLabels, ConverterOutputReadsBackTheSameValues) {
  auto o = options();
  o.drop_damaged = false;
  const PlainDataset dataset(o);
  ASSERT_EQ(dataset.size(), 6u);
  EXPECT_EQ(dataset.views(), 2);
  const RawSample s = dataset.get(2);  // S1 Directions-1 frame 2 (row 2)
  EXPECT_EQ(s.id.subject, "S1");
  EXPECT_EQ(s.id.action, "Directions");
  EXPECT_EQ(s.id.trial, 1);
  EXPECT_EQ(s.id.frame, 2);
  EXPECT_EQ(s.id.cameras, (std::vector<std::string>{"54138969", "55011271"}));
  for (int j = 0; j < 17; ++j)
    for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(s.joints_3d(k, j), 200.0 + 10.0 * j + k);
  EXPECT_EQ(s.views[0].box.top, 102);
  EXPECT_EQ(s.views[0].box.bottom, 502);
  EXPECT_EQ(s.views[1].box.left, 212);
  EXPECT_EQ(s.views[1].box.right, 612);
  EXPECT_EQ(s.views[0].image_path,
            root_ + "/processed/S1/Directions-1/imageSequence/54138969/img_000003.jpg");
  const auto& camera = s.views[1].camera;  // S1, camera index 1: a = 0.75
  EXPECT_EQ(camera.name, "55011271");
  EXPECT_NEAR(camera.R(0, 0), std::cos(0.75), 1e-6);
  EXPECT_NEAR(camera.R(2, 0), std::sin(0.75), 1e-6);
  EXPECT_NEAR(camera.t.y(), 20.0, 1e-6);
  EXPECT_NEAR(camera.t.z(), 5000.0, 1e-6);
  EXPECT_NEAR(camera.K(0, 0), 1101.0, 1e-6);
  EXPECT_NEAR(camera.K(1, 2), 499.0, 1e-6);
  EXPECT_EQ(camera.distortion.model, geometry::DistortionModel::kH36M);
  EXPECT_NEAR(camera.distortion.coefficients[2], -1.5e-3, 1e-9);
  EXPECT_EQ(camera.width, 1000);
  EXPECT_EQ(camera.height, 1000);
  EXPECT_EQ(s.views[0].camera.height, 1002);
}

TEST_F(H36mLabels, SelectionStrideAndDamagedTrials) {
  auto o = options();
  EXPECT_EQ(PlainDataset(o).size(), 5u);  // S9 Greeting-2 dropped by default
  o.stride = 2;
  EXPECT_EQ(PlainDataset(o).size(), 3u);  // Directions-1 frames 0 and 2, Walking-1 frame 0
  o.stride = 1;
  o.subjects = {"S9"};
  o.drop_damaged = false;
  EXPECT_EQ(PlainDataset(o).size(), 1u);
  o.subjects = {};
  o.actions = {"Walking"};
  o.cameras = {"55011271"};
  const PlainDataset walking(o);
  ASSERT_EQ(walking.size(), 1u);
  EXPECT_EQ(walking.views(), 1);
  const RawSample s = walking.get(0);
  EXPECT_FALSE(s.views[0].valid);  // all-zero box: a missing view, not an error
  EXPECT_EQ(s.id.cameras, (std::vector<std::string>{"55011271"}));
}

TEST_F(H36mLabels, UndistortedImagesSwitchPathAndDistortion) {
  auto o = options();
  o.undistorted_images = true;
  const RawSample s = PlainDataset(o).get(0);
  EXPECT_TRUE(s.views[0].camera.distortion.is_zero());
  EXPECT_NE(s.views[0].image_path.find("/imageSequence-undistorted/54138969/img_000001.jpg"),
            std::string::npos);
}

TEST_F(H36mLabels, MissingViewIsSkippedByThePipelineAndRealViewsAreRead) {
  auto o = options();
  o.actions = {"Walking-1"};
  const PlainDataset dataset(o);
  const RawSample raw = dataset.get(0);
  write_image(raw.views[0].image_path, 1000, 1002);
  PipelineOptions p;
  p.input_size = 32;
  const Sample sample = Pipeline(p).process(raw, 0);
  EXPECT_TRUE(sample.valid[0].item<bool>());
  EXPECT_FALSE(sample.valid[1].item<bool>());
  // The image (BGR 10, 20, 30) is read as RGB 30, 20, 10 and normalised with ImageNet's constants.
  EXPECT_NEAR(sample.images[0][0][16][16].item<float>(), (30 / 255.0 - 0.485) / 0.229, 1e-2);
  EXPECT_NEAR(sample.images[0][2][16][16].item<float>(), (10 / 255.0 - 0.406) / 0.225, 1e-2);
}

TEST_F(H36mLabels, BadInputsAreErrorsNamingTheFile) {
  auto o = options();
  o.cameras = {"12345"};
  EXPECT_NE(error_of([&] {
              PlainDataset{o};
            }).find("meta.yaml: no camera '12345' (known: 54138969, 55011271)"),
            std::string::npos);
  o = options();
  o.subjects = {"S2"};
  EXPECT_NE(error_of([&] { PlainDataset{o}; }).find("no subject 'S2'"), std::string::npos);
  o = options();
  o.root = root_ + "/nowhere";
  EXPECT_NE(error_of([&] { PlainDataset{o}; }).find("nowhere/labels/meta.yaml: missing"),
            std::string::npos);

  // A copy of the labels with a NaN joint and one with a corrupt .npy.
  const std::string bad = root_ + "_bad";
  fs::remove_all(bad);
  fs::create_directories(bad);
  fs::copy(root_ + "/labels", bad + "/labels", fs::copy_options::recursive);
  auto joints = core::read_npy(bad + "/labels/joints_3d.npy");
  std::vector<float> values = joints.as<float>();
  values[17 * 3 + 4] = std::nanf("");  // row 1, joint 1, y
  core::write_npy(bad + "/labels/joints_3d.npy", core::make_npy(values, joints.shape));
  o = options();
  o.root = bad;
  const PlainDataset dataset(o);
  EXPECT_NE(
      error_of([&] {
        dataset.get(1);
      }).find("joints_3d.npy: row 1 (h36m:S1/Directions-1/frame 000001) has non-finite joints"),
      std::string::npos);
  // Frame indices stored as floats would be truncated into indices: refused, naming the dtype.
  const auto frame_idx = core::read_npy(bad + "/labels/frame_idx.npy");
  core::write_npy(bad + "/labels/frame_idx.npy",
                  core::make_npy(frame_idx.as<float>(), frame_idx.shape));
  EXPECT_NE(
      error_of([&] { PlainDataset{o}; }).find("frame_idx.npy: dtype '<f4', expected integers"),
      std::string::npos);
  std::ofstream(bad + "/labels/frame_idx.npy") << "not a numpy file";
  EXPECT_NE(error_of([&] { PlainDataset{o}; }).find("frame_idx.npy"), std::string::npos);
}

// A box that is inverted, or lies wholly outside its image, is an error naming the row, the
// sequence and the camera: before, the first silently became a missing view and the second a
// black crop that was trained on.
TEST_F(H36mLabels, InvertedOrOutsideBoxesAreErrorsNamingRowAndCamera) {
  const auto with_box = [&](const std::string& name, size_t row, size_t camera,
                            std::array<int32_t, 4> box) {
    const std::string copy = root_ + "_" + name;
    fs::remove_all(copy);
    fs::create_directories(copy);
    fs::copy(root_ + "/labels", copy + "/labels", fs::copy_options::recursive);
    auto boxes = core::read_npy(copy + "/labels/bboxes.npy");
    std::vector<int32_t> values = boxes.as<int32_t>();
    std::copy(box.begin(), box.end(), values.begin() + (row * 2 + camera) * 4);
    core::write_npy(copy + "/labels/bboxes.npy", core::make_npy(values, boxes.shape));
    auto o = options();
    o.root = copy;
    return error_of([&] { PlainDataset{o}; });
  };
  const auto inverted = with_box("inverted", 2, 0, {500, 200, 100, 600});
  EXPECT_NE(inverted.find("bboxes.npy: row 2 (S1 Directions-1 frame 2), camera '54138969': box "
                          "(top 500, left 200, bottom 100, right 600) is empty or inverted"),
            std::string::npos)
      << inverted;
  const auto outside = with_box("outside", 1, 1, {2000, 210, 2400, 610});
  EXPECT_NE(outside.find("row 1 (S1 Directions-1 frame 1), camera '55011271'"), std::string::npos)
      << outside;
  EXPECT_NE(outside.find("lies outside the 1000x1000 image"), std::string::npos) << outside;
}

// A fixture dataset with a second sequence (Walking-1, the same frames) whose own rig file
// overrides the subject's: cameras 400 mm farther along x and 50 px longer focal lengths.
class SequenceRigs : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = (fs::temp_directory_path() / ("mvpose_sequence_rigs_" + std::to_string(::getpid())))
                .string();
    fs::remove_all(root_);
    FixtureOptions fixture;
    fixture.views = 2;
    fixture.frames = 2;
    PlainLabels labels = write_fixture_dataset(root_, fixture);
    labels.action_names.push_back("Walking-1");
    for (int f = 0; f < 2; ++f) {
      labels.subject_idx.push_back(0);
      labels.action_idx.push_back(1);
      labels.frame_idx.push_back(f);
    }
    labels.joints_3d.insert(labels.joints_3d.end(), labels.joints_3d.begin(),
                            labels.joints_3d.end());
    labels.bboxes.insert(labels.bboxes.end(), labels.bboxes.begin(), labels.bboxes.end());
    subject_rig_ = labels.rigs.at("S1");
    walking_rig_ = subject_rig_;
    for (auto& camera : walking_rig_.cameras) {
      camera.t += camera.R * Eigen::Vector3d(-400.0, 0.0, 0.0);  // centre moves by +400 mm in x
      camera.K(0, 0) += 50.0;
      camera.K(1, 1) += 50.0;
    }
    labels.sequence_rigs[{"S1", "Walking-1"}] = walking_rig_;
    write_plain_labels(root_, labels);
  }
  void TearDown() override { fs::remove_all(root_); }
  DatasetOptions options() const {
    DatasetOptions o;
    o.root = root_;
    return o;
  }
  std::string root_;
  geometry::Rig subject_rig_, walking_rig_;
};

TEST_F(SequenceRigs, SequenceRigFileOverridesTheSubjectRig) {
  EXPECT_TRUE(fs::exists(root_ + "/labels/cameras/S1/Walking-1.yaml"));
  const PlainDataset dataset(options());
  ASSERT_EQ(dataset.size(), 4u);
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample s = dataset.get(i);
    const geometry::Rig& expected = s.id.action == "Walking" ? walking_rig_ : subject_rig_;
    for (int v = 0; v < 2; ++v) {
      const auto& camera = s.views[v].camera;
      const auto& want = expected.cameras[v];
      EXPECT_EQ(camera.name, want.name);
      EXPECT_NEAR((camera.K - want.K).norm(), 0.0, 1e-9) << s.id.to_string();
      EXPECT_NEAR((camera.R - want.R).norm(), 0.0, 1e-9) << s.id.to_string();
      EXPECT_NEAR((camera.t - want.t).norm(), 0.0, 1e-6) << s.id.to_string();
    }
  }
  // The two sequences' centres are the 400 mm apart the rigs were made with.
  const auto centre = [](const geometry::Camera& c) -> Eigen::Vector3d {
    return -c.R.transpose() * c.t;
  };
  EXPECT_NEAR((centre(dataset.get(2).views[0].camera) - centre(dataset.get(0).views[0].camera)).x(),
              400.0, 1e-6);
}

TEST_F(SequenceRigs, MalformedOrIncompleteSequenceRigFileIsAnErrorNamingIt) {
  const std::string path = root_ + "/labels/cameras/S1/Walking-1.yaml";
  std::ofstream(path) << "cameras:\n  - name: cam1\n    K: [[1, 2], oops\n";
  std::string message = error_of([&] { PlainDataset{options()}; });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  // Selecting only Directions never reads the broken file.
  auto o = options();
  o.actions = {"Directions"};
  EXPECT_EQ(PlainDataset(o).size(), 2u);

  geometry::Rig one_camera = walking_rig_;
  one_camera.cameras.pop_back();
  geometry::write_rig_yaml(one_camera, path);
  message = error_of([&] { PlainDataset{options()}; });
  EXPECT_NE(message.find(path + ": unknown camera 'cam2'"), std::string::npos) << message;
  EXPECT_NE(message.find("every rig file must list every camera"), std::string::npos) << message;
}

TEST_F(SequenceRigs, SubjectRigIsOptionalWhenEverySequenceHasItsOwn) {
  const std::string subject = root_ + "/labels/cameras/S1.yaml";
  fs::remove(subject);
  auto o = options();
  o.actions = {"Walking-1"};
  EXPECT_EQ(PlainDataset(o).size(), 2u);
  const std::string message = error_of([&] { PlainDataset{options()}; });
  EXPECT_NE(message.find(subject + ": missing camera file of subject S1"), std::string::npos)
      << message;
}

// The content check for the plain format: a generated dataset with dots at the distorted
// projections of its joints, read by the dataset class and run through the pipeline.
TEST(PlainDataset, FixtureImagesShowTheirJointsWhereTheSampleSays) {
  const std::string root = (fs::temp_directory_path() / "mvpose_h36m_fixture_test").string();
  fs::remove_all(root);
  FixtureOptions fixture;
  fixture.frames = 2;
  fixture.distortion.model = geometry::DistortionModel::kH36M;
  write_fixture_dataset(root, fixture);
  DatasetOptions o;
  o.root = root;
  const PlainDataset dataset(o);
  ASSERT_EQ(dataset.size(), 2u);
  PipelineOptions p;
  p.input_size = 128;
  p.crop_scale = 1.0;
  p.augment = true;
  const Pipeline pipeline(p);
  int checked = 0;
  for (size_t i = 0; i < dataset.size(); ++i) {
    const Sample sample = pipeline.process(dataset.get(i), 100 + i);
    EXPECT_LT(testing::max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d),
              0.5);
    for (int v = 0; v < 4; ++v)
      checked += testing::expect_dots_at(testing::red_channel(sample.images[v]),
                                         sample.joints_2d[v], 1.0, 4);
  }
  EXPECT_GE(checked, 20);
}

// labels/joints_visible.npy is optional: with it each view carries its joints' visibility into
// the sample; without it the sample says "unknown"; a value other than 0 or 1 is an error.
TEST(PlainDataset, JointVisibilityIsReadWhenTheLabelsHaveIt) {
  const std::string root =
      (fs::temp_directory_path() / ("mvpose_visibility_" + std::to_string(::getpid()))).string();
  fs::remove_all(root);
  FixtureOptions fixture;
  fixture.views = 2;
  fixture.frames = 2;
  PlainLabels labels = write_fixture_dataset(root, fixture);
  DatasetOptions o;
  o.root = root;
  PipelineOptions p;
  p.input_size = 64;
  const Pipeline pipeline(p);
  {
    const RawSample raw = PlainDataset(o).get(0);
    EXPECT_TRUE(raw.views[0].joints_visible.empty());
    EXPECT_TRUE(
        pipeline.process(raw, 0).joints_visible.eq(kJointVisibilityUnknown).all().item<bool>());
  }

  const int joints = 17;
  // Joint j of view c in frame f is hidden when (f + c + j) is a multiple of 3.
  auto hidden = [](int f, int c, int j) { return (f + c + j) % 3 == 0; };
  labels.joints_visible.clear();
  for (int f = 0; f < 2; ++f)
    for (int c = 0; c < 2; ++c)
      for (int j = 0; j < joints; ++j) labels.joints_visible.push_back(hidden(f, c, j) ? 0 : 1);
  write_plain_labels(root, labels);
  const PlainDataset dataset(o);
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample raw = dataset.get(i);
    const Sample sample = pipeline.process(raw, 0);
    ASSERT_EQ(sample.joints_visible.sizes(), (torch::IntArrayRef{2, joints}));
    for (int c = 0; c < 2; ++c)
      for (int j = 0; j < joints; ++j) {
        const int want = hidden(raw.id.frame, c, j) ? 0 : 1;
        EXPECT_EQ(raw.views[c].joints_visible.at(j), want);
        EXPECT_EQ(sample.joints_visible[c][j].item<int>(), want);
      }
  }
  const Batch batch =
      collate({pipeline.process(dataset.get(0), 0), pipeline.process(dataset.get(1), 0)});
  EXPECT_EQ(batch.joints_visible.sizes(), (torch::IntArrayRef{2, 2, joints}));

  labels.joints_visible[2 * joints + 5] = 2;  // frame 1, camera 0
  write_plain_labels(root, labels);
  const std::string message = error_of([&] { PlainDataset{o}; });
  EXPECT_NE(message.find("joints_visible.npy: row 1 holds 2"), std::string::npos) << message;
  // Stored as int32, a 256 is refused as read, not taken for the byte 0.
  std::vector<int32_t> wide(labels.joints_visible.begin(), labels.joints_visible.end());
  wide[2 * joints + 5] = 256;
  core::write_npy(root + "/labels/joints_visible.npy", core::make_npy(wide, {2, 2, joints}));
  const std::string wide_message = error_of([&] { PlainDataset{o}; });
  EXPECT_NE(wide_message.find("joints_visible.npy: row 1 holds 256"), std::string::npos)
      << wide_message;
  fs::remove_all(root);
}

}  // namespace
}  // namespace mvpose::data
