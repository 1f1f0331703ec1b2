#include "data/totalcapture_dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "../test_support.h"
#include "core/error.h"
#include "core/math.h"
#include "data/fixture.h"
#include "data/pipeline.h"
#include "dots.h"

namespace mvpose::data {
namespace {

using mvpose::testing::error_of;

namespace fs = std::filesystem;

const std::vector<std::string> kVicon21 = {
    "Hips",      "Spine",         "Spine1",   "Spine2",       "Spine3",    "Neck",
    "Head",      "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftShoulder",
    "LeftArm",   "LeftForeArm",   "LeftHand", "RightUpLeg",   "RightLeg",  "RightFoot",
    "LeftUpLeg", "LeftLeg",       "LeftFoot"};

// Joint j of frame f in inches: spread over a person-sized volume, distinct per frame.
Eigen::Vector3d inches(int f, int j) {
  return {-12.0 + 1.1 * j + 0.5 * f, 9.0 * std::sin(0.7 * j + f), 4.0 + 3.0 * j};
}

class TotalCaptureFiles : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the tests of this suite in parallel.
    root_ = (fs::temp_directory_path() / ("mvpose_totalcapture_test_" + std::to_string(::getpid())))
                .string();
    fs::remove_all(root_);
    FixtureOptions o;
    o.views = 8;
    o.distortion = {geometry::DistortionModel::kOpenCV, {-0.1, 0, 0, 0, 0}};
    rig_ = fixture_rig(o);
    fs::create_directories(root_);
    write_calibration(root_ + "/calibration.cal", rig_);
    write_sequence("s1", "acting1", 3);
    write_sequence("s2", "walking2", 2);
  }

  static void write_calibration(const std::string& path, const geometry::Rig& rig) {
    std::ofstream cal(path);
    cal << std::setprecision(17) << rig.cameras.size() << " 1\n";
    for (const auto& c : rig.cameras) {
      cal << "0 " << c.height - 1 << " 0 " << c.width - 1 << "\n"
          << c.K(0, 0) << " " << c.K(1, 1) << " " << c.K(0, 2) << " " << c.K(1, 2) << "\n"
          << c.distortion.coefficients[0] << "\n";
      for (int r = 0; r < 3; ++r) cal << c.R(r, 0) << " " << c.R(r, 1) << " " << c.R(r, 2) << "\n";
      cal << c.t.x() / 1000 << " " << c.t.y() / 1000 << " " << c.t.z() / 1000 << "\n";
    }
  }

  // Writes <dir>/gt_skel_gbl_pos.txt with joint j of frame f at inches_at(f, j).
  static void write_ground_truth(const std::string& dir, int frames,
                                 const std::function<Eigen::Vector3d(int, int)>& inches_at) {
    fs::create_directories(dir);
    std::ofstream gt(dir + "/gt_skel_gbl_pos.txt");
    for (const auto& joint : kVicon21) gt << joint << "\t";
    gt << "\n" << std::setprecision(10);
    for (int f = 0; f < frames; ++f)
      for (int j = 0; j < 21; ++j) {
        const auto p = inches_at(f, j);
        gt << p.x() << " " << p.y() << " " << p.z() << (j < 20 ? " " : "\n");
      }
  }

  static void write_sequence(const std::string& subject, const std::string& name, int frames) {
    write_ground_truth(root_ + "/" + subject + "/" + name, frames, inches);
    for (int f = 0; f < frames; ++f) {
      Eigen::Matrix3Xd mm(3, 21);
      for (int j = 0; j < 21; ++j) mm.col(j) = inches(f, j) * 25.4;
      // Dots only for the 16 evaluation joints: the other Vicon joints are not in the sample.
      Eigen::Matrix3Xd evaluated(3, 16);
      for (int j = 0; j < 16; ++j) {
        const auto it = std::find(kVicon21.begin(), kVicon21.end(), totalcapture16().joints[j]);
        evaluated.col(j) = mm.col(it - kVicon21.begin());
      }
      for (const auto& camera : rig_.cameras) {
        const std::string path = root_ + "/frames/" + subject + "/" + name + "/cam" +
                                 camera.name.substr(3) + "/" + frame_name(f);
        fs::create_directories(fs::path(path).parent_path());
        cv::imwrite(path,
                    render_dots(camera.width, camera.height, camera.project(evaluated, true), 1.5,
                                false, 0),
                    {cv::IMWRITE_JPEG_QUALITY, 98});
      }
    }
  }
  static std::string frame_name(int f) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.jpg", f);
    return name;
  }
  static DatasetOptions options() {
    DatasetOptions o;
    o.format = DatasetFormat::kTotalCapture;
    o.root = root_;
    return o;
  }
  static std::string root_;
  static geometry::Rig rig_;
};
std::string TotalCaptureFiles::root_;
geometry::Rig TotalCaptureFiles::rig_;

TEST_F(TotalCaptureFiles, ReadsRawFilesInMillimetresWithTheDefaultCameras) {
  const TotalCaptureDataset dataset(options());
  ASSERT_EQ(dataset.size(), 5u);
  EXPECT_EQ(dataset.views(), 4);
  const RawSample s = dataset.get(1);  // s1 acting1 frame 1
  EXPECT_EQ(s.id.subject, "s1");
  EXPECT_EQ(s.id.action, "acting");
  EXPECT_EQ(s.id.trial, 1);
  EXPECT_EQ(s.id.frame, 1);
  EXPECT_EQ(s.id.cameras, (std::vector<std::string>{"1", "3", "5", "7"}));
  ASSERT_EQ(s.joints_3d.cols(), 16);
  // totalcapture16 index 9 is Head (Vicon index 6), index 15 RightHand (Vicon 10).
  EXPECT_NEAR((s.joints_3d.col(9) - inches(1, 6) * 25.4).norm(), 0.0, 1e-6);
  EXPECT_NEAR((s.joints_3d.col(15) - inches(1, 10) * 25.4).norm(), 0.0, 1e-6);
  const auto& camera = s.views[1].camera;  // calibration camera 3
  EXPECT_NEAR((camera.t - rig_.cameras[2].t).norm(), 0.0, 1e-6);
  EXPECT_NEAR((camera.R - rig_.cameras[2].R).norm(), 0.0, 1e-12);
  EXPECT_NEAR(camera.K(0, 0), rig_.cameras[2].K(0, 0), 1e-9);
  EXPECT_DOUBLE_EQ(camera.distortion.coefficients[0], -0.1);
  EXPECT_EQ(camera.width, 320);
  EXPECT_EQ(camera.height, 240);
  EXPECT_EQ(s.views[2].image_path, root_ + "/frames/s1/acting1/cam5/000001.jpg");
  // The box holds every projected joint, with the margin around it.
  const Eigen::Matrix2Xd px = camera.project(s.joints_3d, true);
  EXPECT_LT(s.views[1].box.left, px.row(0).minCoeff());
  EXPECT_GT(s.views[1].box.bottom, px.row(1).maxCoeff());
}

TEST_F(TotalCaptureFiles, SelectsSubjectsSequencesCamerasAndStride) {
  auto o = options();
  o.subjects = {"s2"};
  EXPECT_EQ(TotalCaptureDataset(o).size(), 2u);
  o.subjects = {};
  o.actions = {"acting"};
  o.stride = 2;
  o.cameras = {"2", "8"};
  const TotalCaptureDataset dataset(o);
  EXPECT_EQ(dataset.size(), 2u);  // acting1 frames 0 and 2
  EXPECT_EQ(dataset.get(1).id.frame, 2);
  EXPECT_EQ(dataset.get(1).id.cameras, (std::vector<std::string>{"2", "8"}));
  // A sequence that none of the chosen subjects has is an error naming what they have.
  o = options();
  o.actions = {"acting", "freestlye3"};
  const std::string error = error_of([&] { TotalCaptureDataset{o}; });
  EXPECT_NE(error.find("no sequence 'freestlye3' of the subjects chosen (their sequences: acting1"),
            std::string::npos)
      << error;
}

TEST_F(TotalCaptureFiles, FramesShowTheJointsWhereTheSampleSays) {
  const TotalCaptureDataset dataset(options());
  PipelineOptions p;
  p.input_size = 160;
  p.augment = true;
  int checked = 0;
  for (size_t i = 0; i < dataset.size(); ++i) {
    const Sample sample = Pipeline(p).process(dataset.get(i), i);
    EXPECT_LT(testing::max_reprojection_error(sample.proj, sample.joints_3d, sample.joints_2d),
              0.5);
    for (int v = 0; v < 4; ++v)
      checked +=
          testing::expect_dots_at(testing::red_channel(sample.images[v]), sample.joints_2d[v]);
  }
  EXPECT_GE(checked, 20);
}

TEST_F(TotalCaptureFiles, ViewsThatDoNotSeeThePersonAreMissingAndFramesSeenOnceLeftOut) {
  // Camera 1 turned about the vertical to look away from the person; frame 1 a kilometre up,
  // above every camera's plane; frames 0 and 2 where the others see them.
  geometry::Rig rig = rig_;
  geometry::Camera& away = rig.cameras[0];
  const Eigen::Vector3d centre = away.centre();
  const Eigen::Matrix3d half_turn = Eigen::AngleAxisd(core::kPi, Eigen::Vector3d::UnitZ()).matrix();
  away.R = away.R * half_turn.transpose();
  away.t = -away.R * centre;
  const std::string root = root_ + "_unseen";
  fs::remove_all(root);
  fs::create_directories(root);
  write_calibration(root + "/calibration.cal", rig);
  write_ground_truth(root + "/s1/freestyle3", 3, [](int f, int j) -> Eigen::Vector3d {
    return inches(f, j) + Eigen::Vector3d(0, 0, f == 1 ? 1e6 / 25.4 : 0.0);
  });
  auto o = options();
  o.root = root;
  mvpose::testing::CapturedLog log;
  const TotalCaptureDataset dataset(o);
  ASSERT_EQ(dataset.size(), 2u);
  EXPECT_EQ(dataset.get(1).id.frame, 2);
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample sample = dataset.get(i);
    EXPECT_FALSE(sample.views[0].valid);
    EXPECT_TRUE(sample.views[0].box.empty());
    for (int v = 1; v < 4; ++v) EXPECT_TRUE(sample.views[v].valid) << "view " << v;
  }
  const std::string gt = root + "/s1/freestyle3/gt_skel_gbl_pos.txt";
  EXPECT_NE(log.text().find(gt + ": camera 1 does not see the person in 3 frames (first: frame 0)"),
            std::string::npos)
      << log.text();
  EXPECT_NE(log.text().find(gt + ": camera 3 does not see the person in 1 frames (first: frame 1)"),
            std::string::npos)
      << log.text();
  EXPECT_NE(log.text().find(gt + ": 1 frames (first: frame 1) are seen by fewer than two"),
            std::string::npos)
      << log.text();

  // A camera that sees the person only beyond the image's edge: its box lies wholly outside.
  geometry::Rig shifted = rig_;
  shifted.cameras[2].K(0, 2) += 10.0 * shifted.cameras[2].width;
  write_calibration(root + "/calibration.cal", shifted);
  const RawSample outside = TotalCaptureDataset(o).get(0);
  EXPECT_TRUE(outside.views[0].valid);
  EXPECT_FALSE(outside.views[1].valid);  // camera 3
}

// What `prepare totalcapture --stride 2` leaves (frames 0 and 2 of each camera) read with
// data.stride 1: the frames without images are missing views, never samples whose images fail to
// load.
TEST_F(TotalCaptureFiles, FramesThatWereNotExtractedAreMissingViewsOrLeftOut) {
  const std::string root = root_ + "_strided";
  fs::remove_all(root);
  fs::copy(root_, root, fs::copy_options::recursive);
  const std::string frames = root + "/frames/s1/acting1/";
  // Frame 1 kept by camera 5 alone.
  for (const char* camera : {"cam1", "cam3", "cam7"}) fs::remove(frames + camera + "/000001.jpg");
  auto o = options();
  o.root = root;
  o.subjects = {"s1"};
  const std::string gt = root + "/s1/acting1/gt_skel_gbl_pos.txt";
  {
    mvpose::testing::CapturedLog log;
    const TotalCaptureDataset dataset(o);
    ASSERT_EQ(dataset.size(), 2u);
    EXPECT_EQ(dataset.get(0).id.frame, 0);
    EXPECT_EQ(dataset.get(1).id.frame, 2);
    for (size_t i = 0; i < dataset.size(); ++i)
      for (const auto& view : dataset.get(i).views) EXPECT_TRUE(view.valid);
    EXPECT_NE(log.text().find(gt + ": camera 1 has no image of 1 frames (first: frame 1) in " +
                              frames + "cam1"),
              std::string::npos)
        << log.text();
    EXPECT_NE(log.text().find(gt + ": 1 frames (first: frame 1) are seen by fewer than two"),
              std::string::npos)
        << log.text();
  }
  // With camera 3's image of frame 1 the only one gone, frame 1 is a sample with that view
  // missing: its box is where the person is, its image is not read.
  for (const char* camera : {"cam1", "cam7"})
    fs::copy_file(root_ + "/frames/s1/acting1/" + camera + "/000001.jpg",
                  frames + camera + "/000001.jpg");
  const TotalCaptureDataset one_missing(o);
  ASSERT_EQ(one_missing.size(), 3u);
  const RawSample sample = one_missing.get(1);
  EXPECT_EQ(sample.id.frame, 1);
  EXPECT_FALSE(sample.views[1].valid);
  EXPECT_FALSE(sample.views[1].box.empty());
  for (const int v : {0, 2, 3}) EXPECT_TRUE(sample.views[v].valid) << "view " << v;
  const Sample processed = Pipeline(PipelineOptions{}).process(sample, 1);
  EXPECT_FALSE(processed.valid[1].item<bool>());
  fs::remove_all(root);
}

TEST_F(TotalCaptureFiles, BadFilesAreErrorsNamingFileAndLine) {
  auto o = options();
  o.cameras = {"1", "9"};
  EXPECT_NE(error_of([&] { TotalCaptureDataset{o}; }).find("calibration.cal: unknown camera '9'"),
            std::string::npos);

  const std::string bad = root_ + "_bad";
  fs::remove_all(bad);
  fs::create_directories(bad);
  std::ofstream(bad + "/calibration.cal") << "1 1\n0 239 0 319\n350 350 160\n";
  EXPECT_NE(error_of([&] {
              read_totalcapture_calibration(bad + "/calibration.cal");
            }).find("calibration.cal:3: camera 1 'fx fy cx cy' needs 4 numbers, found 3"),
            std::string::npos);
  std::ofstream(bad + "/calibration.cal") << "1 1\n0 239 0 319\n350 350 160 x\n";
  EXPECT_NE(error_of([&] {
              read_totalcapture_calibration(bad + "/calibration.cal");
            }).find("calibration.cal:3: 'x' is not a number"),
            std::string::npos);

  std::ofstream(bad + "/gt.txt") << "Hips\tSpine\n1 2 3 4 5 6\n1 2 3 4 5\n";
  EXPECT_NE(error_of([&] {
              read_totalcapture_skeleton(bad + "/gt.txt");
            }).find("gt.txt:3: expected 6 numbers (2 joints x 3), found 5"),
            std::string::npos);

  // A NaN in the ground truth: the sample is an error naming the file and line.
  fs::copy(root_ + "/calibration.cal", bad + "/calibration.cal",
           fs::copy_options::overwrite_existing);
  fs::create_directories(bad + "/s1/rom1");
  std::ostringstream gt;
  for (const auto& joint : kVicon21) gt << joint << "\t";
  gt << "\n";
  for (int f = 0; f < 2; ++f)
    for (int j = 0; j < 21; ++j)
      gt << (f == 1 && j == 0 ? "nan" : std::to_string(1.5 + j)) << " 2 " << 3 + 2 * j
         << (j < 20 ? " " : "\n");
  std::ofstream(bad + "/s1/rom1/gt_skel_gbl_pos.txt") << gt.str();
  o = options();
  o.root = bad;
  const TotalCaptureDataset dataset(o);
  EXPECT_NO_THROW(dataset.get(0));
  EXPECT_NE(
      error_of([&] { dataset.get(1); }).find("s1/rom1/gt_skel_gbl_pos.txt:3: non-finite joints"),
      std::string::npos);
}

TEST(PrepareTotalCapture, ExtractsVideoFramesIntoTheLoaderLayout) {
  const fs::path dir = fs::temp_directory_path() / "mvpose_prepare_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "videos" / "s1");
  const std::string video = (dir / "videos" / "s1" / "TC_S1_acting1_cam3.avi").string();
  {
    cv::VideoWriter writer(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 60.0, {64, 48});
    ASSERT_TRUE(writer.isOpened());
    for (int f = 0; f < 3; ++f)
      writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(40 + 80 * f)));
  }
  const std::string command = std::string(MVPOSE_CLI_PATH) + " prepare totalcapture --videos " +
                              (dir / "videos").string() + " --out " + (dir / "out").string() +
                              " 2> /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0);
  for (int f = 0; f < 3; ++f) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.jpg", f);
    const cv::Mat frame = cv::imread((dir / "out/frames/s1/acting1/cam3" / name).string());
    ASSERT_FALSE(frame.empty()) << name;
    EXPECT_NEAR(cv::mean(frame)[0], 40 + 80 * f, 4.0) << name;
  }
  EXPECT_NE(std::system((std::string(MVPOSE_CLI_PATH) + " prepare totalcapture --videos " +
                         dir.string() + "/out --out " + dir.string() + "/o2 2> /dev/null")
                            .c_str()),
            0);
}

}  // namespace
}  // namespace mvpose::data
