// scripts/h36m/convert_mmpose.py on the real Human3.6M frames of mmpose's test data
// (../shared/data/real/h36m-mmpose-fixtures): the converted dataset, read back by PlainDataset,
// must reproduce the fixtures' own world joints and 2D labels, which the test reads from
// h36m_coco.json, a file the converter never reads.

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "../test_support.h"
#include "core/error.h"
#include "data/joints.h"
#include "data/pipeline.h"
#include "data/plain_format.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

const std::string kFixtures = MVPOSE_SHARED_DIR "/data/real/h36m-mmpose-fixtures";
const std::string kConverter = MVPOSE_SOURCE_DIR "/scripts/h36m/convert_mmpose.py";

// mmpose's Human3.6M joint order (../shared/data/real/h36m-mmpose-fixtures/SOURCE.md), by name.
JointSet mmpose_joints() {
  return {"mmpose_h36m",
          {"Pelvis", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "Spine", "Thorax",
           "Nose", "HeadTop", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist"},
          {},
          0};
}

bool fixtures_present() {
  return fs::exists(kFixtures + "/test_h36m_body3d.npz") && testing::python_available() &&
         testing::run_command(std::string(testing::kPython) + " -c 'import numpy'").status == 0;
}

testing::CommandResult convert(const std::string& out, const std::string& arguments = "",
                               const std::string& annotations = kFixtures +
                                                                "/test_h36m_body3d.npz") {
  return testing::run_command(std::string(testing::kPython) + " " + kConverter + " --annotations " +
                              annotations + " --cameras " + kFixtures + "/cameras.pkl --images " +
                              kFixtures + " --out " + out + arguments);
}

// One labelled frame of h36m_coco.json.
struct CocoFrame {
  std::string file;  // S1_Directions_1.54138969_000001.jpg
  std::string subject, action, camera;
  int frame = 0;
  Eigen::Matrix3Xd world_mm;   // h36m17 order
  Eigen::Matrix2Xd labels_px;  // h36m17 order
};

std::vector<CocoFrame> coco_frames() {
  const YAML::Node coco = YAML::LoadFile(kFixtures + "/h36m_coco.json");
  const std::vector<int> order = map_joints(mmpose_joints(), h36m17());
  std::vector<CocoFrame> frames;
  for (size_t i = 0; i < coco["images"].size(); ++i) {
    // S1_Directions_1.54138969_000001.jpg: subject, video, camera, frame numbered from 1.
    const auto file = coco["images"][i]["file_name"].as<std::string>();
    const auto underscore = file.find('_'), dot = file.find('.'), last = file.rfind('_');
    CocoFrame frame;
    frame.file = file;
    frame.subject = file.substr(0, underscore);
    std::string video = file.substr(underscore + 1, dot - underscore - 1);
    const auto number = video.rfind('_');
    if (number != std::string::npos) video[number] = '-';  // Directions_1 -> Directions-1
    frame.action = video;
    frame.camera = file.substr(dot + 1, last - dot - 1);
    frame.frame = std::stoi(file.substr(last + 1)) - 1;
    const auto annotation = coco["annotations"][i];
    EXPECT_EQ(annotation["image_id"].as<int>(), coco["images"][i]["id"].as<int>());
    frame.world_mm.resize(3, 17);
    frame.labels_px.resize(2, 17);
    for (int j = 0; j < 17; ++j) {
      const int m = order[j];
      for (int d = 0; d < 3; ++d)
        frame.world_mm(d, j) = 1000.0 * annotation["keypoints_3d"][4 * m + d].as<double>();
      for (int d = 0; d < 2; ++d)
        frame.labels_px(d, j) = annotation["keypoints"][3 * m + d].as<double>();
    }
    frames.push_back(frame);
  }
  return frames;
}

DatasetOptions options_for(const std::string& root) {
  DatasetOptions o;
  o.root = root;
  return o;
}

// The one view of a converted sample that has an image (each fixture frame is seen by one camera).
int only_valid_view(const RawSample& sample) {
  int found = -1;
  for (size_t v = 0; v < sample.views.size(); ++v)
    if (!sample.views[v].box.empty()) {
      EXPECT_EQ(found, -1) << sample.id.to_string() << " has two views with boxes";
      found = static_cast<int>(v);
    }
  return found;
}

TEST(MmposeH36m, ConvertedFramesReproduceTheirWorldJointsLabelsAndImages) {
  if (!fixtures_present()) GTEST_SKIP() << kFixtures << " or Debian's python3 with numpy absent";
  const auto root = testing::fresh_dir("mmpose_h36m_converted");
  const auto result = convert(root);
  ASSERT_EQ(result.status, 0) << result.output;

  const PlainDataset dataset(options_for(root));
  const auto expected = coco_frames();
  ASSERT_EQ(dataset.size(), expected.size());
  EXPECT_EQ(dataset.views(), 2);  // the fixtures' cameras 54138969 and 55011271
  const Pipeline pipeline(PipelineOptions{});
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample sample = dataset.get(i);
    SCOPED_TRACE(sample.id.to_string());
    const auto match = std::find_if(expected.begin(), expected.end(), [&](const CocoFrame& f) {
      return f.subject == sample.id.subject && f.frame == sample.id.frame &&
             f.action ==
                 sample.id.action + (sample.id.trial ? "-" + std::to_string(sample.id.trial) : "");
    });
    ASSERT_NE(match, expected.end()) << "no fixture frame of this sample";
    const int v = only_valid_view(sample);
    ASSERT_GE(v, 0);
    const RawView& view = sample.views[v];
    EXPECT_EQ(view.camera.name, match->camera);
    EXPECT_EQ(view.camera.distortion.model, geometry::DistortionModel::kH36M);

    // World joints from the camera-frame labels and cameras.pkl equal the json's world joints.
    const Eigen::Matrix3Xd& world = sample.joints_3d;
    EXPECT_LT((world - match->world_mm).cwiseAbs().maxCoeff(), 0.01);
    // Projected through the converted camera, they land on the json's 2D labels.
    EXPECT_LT((view.camera.project(world) - match->labels_px).colwise().norm().maxCoeff(), 0.01);
    // The box holds every labelled joint.
    for (int j = 0; j < 17; ++j) {
      EXPECT_GE(match->labels_px(0, j), view.box.left);
      EXPECT_LE(match->labels_px(0, j), view.box.right);
      EXPECT_GE(match->labels_px(1, j), view.box.top);
      EXPECT_LE(match->labels_px(1, j), view.box.bottom);
    }
    // The image is the fixture's frame, at the converted path, of the camera's size.
    EXPECT_EQ(view.image_path, root + "/processed/" + sample.id.subject + "/" + match->action +
                                   "/imageSequence/" + match->camera + "/img_" +
                                   fmt::format("{:06d}", match->frame + 1) + ".jpg");
    EXPECT_EQ(fs::canonical(view.image_path),
              fs::canonical(kFixtures + "/" + match->subject + "/" +
                            match->file.substr(0, match->file.rfind('_')) + "/" + match->file));
    const cv::Mat image = cv::imread(view.image_path);
    ASSERT_FALSE(image.empty()) << view.image_path;
    EXPECT_NEAR(image.cols, view.camera.width, 2);
    EXPECT_NEAR(image.rows, view.camera.height, 2);
    // The training pipeline takes it: one valid view, the missing one black.
    const Sample crop = pipeline.process(sample, 0);
    EXPECT_TRUE(crop.valid[v].item<bool>());
    EXPECT_FALSE(crop.valid[1 - v].item<bool>());
  }
}

TEST(MmposeH36m, BoxesFromTheProjectedJointsHoldThemWithTheMargin) {
  if (!fixtures_present()) GTEST_SKIP() << kFixtures << " or Debian's python3 with numpy absent";
  const auto root = testing::fresh_dir("mmpose_h36m_joint_boxes");
  const auto result = convert(root, " --boxes joints --margin 0.1");
  ASSERT_EQ(result.status, 0) << result.output;
  const PlainDataset dataset(options_for(root));
  const auto expected = coco_frames();
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample sample = dataset.get(i);
    const auto match = std::find_if(expected.begin(), expected.end(), [&](const CocoFrame& f) {
      return f.subject == sample.id.subject && f.frame == sample.id.frame;
    });
    ASSERT_NE(match, expected.end()) << sample.id.to_string();
    const Box& box = sample.views[only_valid_view(sample)].box;
    // A square of 1.2 times the labels' larger extent, centred on the labels' extent.
    const Eigen::Vector2d low = match->labels_px.rowwise().minCoeff();
    const Eigen::Vector2d high = match->labels_px.rowwise().maxCoeff();
    const double side = 1.2 * (high - low).maxCoeff();
    EXPECT_NEAR(box.right - box.left, side, 1.0) << sample.id.to_string();
    EXPECT_NEAR(box.bottom - box.top, side, 1.0) << sample.id.to_string();
    EXPECT_NEAR((box.left + box.right) / 2, (low.x() + high.x()) / 2, 1.0);
    EXPECT_NEAR((box.top + box.bottom) / 2, (low.y() + high.y()) / 2, 1.0);
  }
}

TEST(MmposeH36m, DamagedTrialsAreTheDatasetsOwnInItsOwnNames) {
  if (!fixtures_present()) GTEST_SKIP() << kFixtures << " or Debian's python3 with numpy absent";
  const auto root = testing::fresh_dir("mmpose_h36m_damaged");
  const auto result = convert(root, " --damaged S7/Greeting");
  ASSERT_EQ(result.status, 0) << result.output;
  auto options = options_for(root);
  EXPECT_EQ(PlainDataset(options).size(), 3u);
  options.drop_damaged = false;
  EXPECT_EQ(PlainDataset(options).size(), 4u);

  // meta.yaml's list must name the dataset's own sequences; a name it lacks is an error.
  const std::string meta = root + "/labels/meta.yaml";
  std::string text = testing::read_bytes(meta);
  const auto at = text.find("S7/Greeting");
  ASSERT_NE(at, std::string::npos) << text;
  testing::write_bytes(meta, text.replace(at, 11, "S7/Greeting-2"));
  const auto error = testing::error_of([&] { PlainDataset{options_for(root)}; });
  EXPECT_NE(error.find("meta.yaml"), std::string::npos) << error;
  EXPECT_NE(error.find("'S7/Greeting-2'"), std::string::npos) << error;
}

TEST(MmposeH36m, LabelsThatDisagreeAreRefusedAndNothingIsWritten) {
  if (!fixtures_present()) GTEST_SKIP() << kFixtures << " or Debian's python3 with numpy absent";
  const auto dir = testing::fresh_dir("mmpose_h36m_refused");
  // The fixture with one 3D joint of row 2 moved by 5 cm: it no longer projects onto its label.
  const std::string moved = dir + "/moved.npz";
  ASSERT_EQ(testing::run_command(std::string(testing::kPython) +
                                 " -c 'import numpy as np, sys; d = dict(np.load(sys.argv[1])); "
                                 "d[\"S\"][2, 5, 0] += 0.05; np.savez(sys.argv[2], **d)' " +
                                 kFixtures + "/test_h36m_body3d.npz " + moved)
                .status,
            0);
  auto result = convert(dir + "/out", "", moved);
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("moved.npz: row 2 (S7/"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("from the 2D labels"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir + "/out"));

  // A damaged trial that is not a converted sequence.
  result = convert(dir + "/out", " --damaged S7/Waiting");
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("'S7/Waiting'"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir + "/out"));

  // Images that are not where imgname says.
  result =
      testing::run_command(std::string(testing::kPython) + " " + kConverter + " --annotations " +
                           kFixtures + "/test_h36m_body3d.npz" + " --cameras " + kFixtures +
                           "/cameras.pkl --images " + dir + " --out " + dir + "/out");
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("not found"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir + "/out"));
}

}  // namespace
}  // namespace mvpose::data
