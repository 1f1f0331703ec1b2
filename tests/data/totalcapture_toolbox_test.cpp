// scripts/totalcapture/convert_toolbox.py on annotations written here exactly as the
// TotalCapture-Toolbox's gendb.py writes them (a pickled list of per-image dicts, cameras in its
// Human3.6M-style record, 2D joints from its own projection with TotalCapture's one radial
// coefficient, boxes as its two corners, frames as
// <images>/s_01_act_02_subact_02_ca_01/000000.jpg). Read back by PlainDataset, the converted
// dataset must give the fixture's world joints, project them onto the toolbox's 2D joints through
// mvpose's camera model, and find every frame's image.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../test_support.h"
#include "core/npy.h"
#include "data/joints.h"
#include "data/plain_format.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;

const std::string kConverter = MVPOSE_SOURCE_DIR "/scripts/totalcapture/convert_toolbox.py";

// Subjects 1 and 4, walking2 (action 2, subaction 2), frames 0 and 1, cameras 1-3. The world
// joints and their 2D projections are also saved as .npy for the test to compare with.
constexpr const char* kToolboxFixture = R"(
import pickle, sys, numpy as np
out, shift = sys.argv[1], float(sys.argv[2])
rng = np.random.default_rng(4)
def rotation(yaw):
    # cameras on a ring at 1.5 m height looking at the origin: x right, y down, z forward
    centre = np.array([4 * np.cos(yaw), 4 * np.sin(yaw), 1.5])
    z = -centre / np.linalg.norm(centre)
    x = np.cross(z, [0, 0, 1]); x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z]), centre
cameras = []
for c in range(3):
    R, centre = rotation(0.4 + 2.1 * c)
    t = -R @ centre  # metres: x_cam = R x + t, as calibration.cal
    cameras.append(dict(R=R, t=t, fx=1500.0 + 20 * c, fy=1490.0 + 20 * c, cx=960.0 + c,
                        cy=540.0 - c, distor=-0.1 - 0.05 * c))
def project_cam_to_uv(xyz, cam):  # the toolbox's formula
    xy1 = xyz / xyz[2]
    r2 = xy1[0] ** 2 + xy1[1] ** 2
    d = 1 + cam['distor'] * r2
    xy1 = xy1 * np.array([d, d, np.ones_like(d)])
    K = np.array([[cam['fx'], 0, cam['cx']], [0, cam['fy'], cam['cy']], [0, 0, 1]])
    return (K @ xy1)[:2]
items, worlds, labels = [], [], []
for s in (1, 4):
    for frame in (0, 1):
        world_m = rng.normal(0, 0.3, (3, 16)) + np.array([[0.1 * s], [0.0], [1.0]])
        worlds.append(world_m.T * 1000)
        for c, cam in enumerate(cameras):
            xyz = cam['R'] @ world_m + cam['t'][:, None]
            p2d = project_cam_to_uv(xyz, cam)
            if s == 4 and c == 1 and frame == 1:
                p2d = p2d + shift
            labels.append(p2d.T)
            root = xyz[:, :1]
            corners = [root + np.array([[d], [e], [0]]) for d, e in ((-1.0, -0.9), (1.0, 1.1))]
            tl, br = (project_cam_to_uv(p, cam)[:, 0] for p in corners)
            record = dict(R=cam['R'], T=cam['R'].T @ (-cam['t'] * 1000), fx=cam['fx'],
                          fy=cam['fy'], cx=cam['cx'], cy=cam['cy'],
                          k=np.array([[cam['distor']], [0.0], [0.0]]), p=np.zeros((2, 1)),
                          name='cam%d' % (c + 1))
            folder = 's_%02d_act_%02d_subact_%02d_ca_%02d' % (s, 2, 2, c + 1)
            items.append(dict(image=folder + '/%06d.jpg' % frame, joints_2d=p2d.T,
                              joints_3d=(xyz * 1000).T, joints_vis=np.ones((16, 3)),
                              center=tuple(project_cam_to_uv(root, cam)[:, 0]),
                              scale=(1.0, 1.0), box=tuple(np.concatenate([br, tl])),
                              video_id='TC_S%d_walking2_cam%d.mp4' % (s, c + 1),
                              image_id=frame, subject=s, action=2, subaction=2, camera_id=c,
                              camera=record, source='totalcapture', bone_vec={},
                              joints_gt=world_m.T * 1000))
with open(out + '/annot/totalcapture_validation.pkl', 'wb') as f:
    pickle.dump(items, f)
np.save(out + '/worlds.npy', np.array(worlds))   # [subject x frame, 16, 3]
np.save(out + '/labels.npy', np.array(labels))   # [subject x frame x camera, 16, 2]
)";

bool python_with_numpy() {
  return testing::python_available() &&
         testing::run_command(std::string(testing::kPython) + " -c 'import numpy'").status == 0;
}

// The fixture in `dir` (annot/, images/ with one small JPEG per frame and camera); returns the
// image folder of s1 camera 1.
void write_fixture(const std::string& dir, double label_shift_px = 0.0) {
  fs::create_directories(dir + "/annot");
  for (int s : {1, 4})
    for (int c = 1; c <= 3; ++c) {
      char folder[64];
      std::snprintf(folder, sizeof folder, "/images/s_%02d_act_02_subact_02_ca_%02d", s, c);
      fs::create_directories(dir + folder);
      for (int frame : {0, 1}) {
        char file[32];
        std::snprintf(file, sizeof file, "/%06d.jpg", frame);
        cv::Mat image(24, 32, CV_8UC3, cv::Scalar(10 * s, 40 * c, 100 * frame));
        cv::imwrite(dir + folder + file, image);
      }
    }
  std::ofstream(dir + "/fixture.py") << kToolboxFixture;
  const auto made =
      testing::run_command(std::string(testing::kPython) + " " + dir + "/fixture.py " + dir + " " +
                           std::to_string(label_shift_px));
  ASSERT_EQ(made.status, 0) << made.output;
}

testing::CommandResult convert(const std::string& dir, const std::string& extra = "") {
  return testing::run_command(std::string(testing::kPython) + " " + kConverter + " --annotations " +
                              dir + "/annot/totalcapture_validation.pkl" + " --images " + dir +
                              "/images --out " + dir + "/plain" + extra);
}

TEST(TotalCaptureToolbox, ConvertedFramesGiveTheToolboxsJointsLabelsAndImages) {
  if (!python_with_numpy()) GTEST_SKIP() << testing::kPython << " with numpy not found";
  const std::string dir = testing::fresh_dir("totalcapture_toolbox");
  write_fixture(dir);
  const auto result = convert(dir);
  ASSERT_EQ(result.status, 0) << result.output;

  DatasetOptions options;
  options.root = dir + "/plain";
  const PlainDataset dataset(options);
  ASSERT_EQ(dataset.size(), 4u);
  EXPECT_EQ(dataset.views(), 3);
  EXPECT_EQ(&dataset.joints(), &totalcapture16());
  const auto worlds = core::read_npy(dir + "/worlds.npy").as<double>();
  const auto labels = core::read_npy(dir + "/labels.npy").as<double>();
  for (size_t i = 0; i < dataset.size(); ++i) {
    const RawSample sample = dataset.get(i);
    SCOPED_TRACE(sample.id.to_string());
    // The names the raw TotalCapture reader uses: s1, walking2, cameras 1-3.
    ASSERT_TRUE(sample.id.subject == "s1" || sample.id.subject == "s4");
    EXPECT_EQ(sample.id.action, "walking");
    EXPECT_EQ(sample.id.trial, 2);
    const size_t row = (sample.id.subject == "s4" ? 2 : 0) + sample.id.frame;
    for (int j = 0; j < 16; ++j)
      for (int d = 0; d < 3; ++d)
        EXPECT_NEAR(sample.joints_3d(d, j), worlds[(row * 16 + j) * 3 + d], 1e-3);
    ASSERT_EQ(sample.views.size(), 3u);
    for (size_t c = 0; c < 3; ++c) {
      const RawView& view = sample.views[c];
      EXPECT_EQ(sample.id.cameras[c], std::to_string(c + 1));
      const Eigen::Matrix2Xd projected = view.camera.project(sample.joints_3d);
      for (int j = 0; j < 16; ++j)
        for (int d = 0; d < 2; ++d)
          EXPECT_NEAR(projected(d, j), labels[((row * 3 + c) * 16 + j) * 2 + d], 1e-3);
      EXPECT_LT(view.box.top, view.box.bottom);
      EXPECT_LT(view.box.left, view.box.right);
      char file[96];
      std::snprintf(file, sizeof file, "/images/s_%02d_act_02_subact_02_ca_%02zu/%06d.jpg",
                    sample.id.subject == "s4" ? 4 : 1, c + 1, sample.id.frame);
      ASSERT_TRUE(fs::exists(view.image_path)) << view.image_path;
      EXPECT_EQ(testing::read_bytes(view.image_path), testing::read_bytes(dir + file));
    }
  }
  fs::remove_all(dir);
}

TEST(TotalCaptureToolbox, LabelsThatDoNotFitTheCamerasAreRefusedBeforeAnythingIsWritten) {
  if (!python_with_numpy()) GTEST_SKIP() << testing::kPython << " with numpy not found";
  const std::string dir = testing::fresh_dir("totalcapture_toolbox_shifted");
  write_fixture(dir, 5.0);  // s4 frame 1 camera 2 (item 10): 2D joints 5 px off in x and y
  const auto result = convert(dir);
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("item 10: the 3D joints projected through camera 2 land 7.07 px"),
            std::string::npos)
      << result.output;
  EXPECT_FALSE(fs::exists(dir + "/plain/labels/meta.yaml"));
  EXPECT_FALSE(fs::exists(dir + "/plain/processed"));
  fs::remove_all(dir);
}

TEST(TotalCaptureToolbox, CopiesTheFramesWhenAskedAndReplacesAnEarlierConversion) {
  if (!python_with_numpy()) GTEST_SKIP() << testing::kPython << " with numpy not found";
  const std::string dir = testing::fresh_dir("totalcapture_toolbox_copy");
  write_fixture(dir);
  ASSERT_EQ(convert(dir).status, 0);  // linked first, then copied over the links
  const auto copied = convert(dir, " --copy");
  ASSERT_EQ(copied.status, 0) << copied.output;
  DatasetOptions options;
  options.root = dir + "/plain";
  const RawSample sample = PlainDataset(options).get(0);
  const fs::path folder = fs::path(sample.views[0].image_path).parent_path();
  EXPECT_FALSE(fs::is_symlink(folder)) << folder;
  EXPECT_TRUE(fs::is_regular_file(sample.views[0].image_path));
  EXPECT_EQ(testing::read_bytes(sample.views[0].image_path),
            testing::read_bytes(dir + "/images/s_01_act_02_subact_02_ca_01/000000.jpg"));
  fs::remove_all(dir);
}

TEST(PlainFormat, AnImageFilePatternMustHoldOneIntegerConversion) {
  for (const char* good : {"%06d.jpg", "frame_%d.png", "img%3d.jpg"})
    EXPECT_NO_THROW(check_image_pattern(good, "image_file")) << good;
  for (const char* bad :
       {"%s.jpg", "%06d_%06d.jpg", "plain.jpg", "%%d.jpg", "dir/%06d.jpg", "%0123456d.jpg"})
    EXPECT_NE(
        testing::error_of([&] { check_image_pattern(bad, "image_file"); }).find("image_file: '"),
        std::string::npos)
        << bad;
  ImageNaming naming;
  naming.pattern = "%06d.jpg";
  naming.first_index = 0;
  EXPECT_EQ(plain_image_path("r", "s1", "walking2", "3", 7, false, naming),
            "r/processed/s1/walking2/imageSequence/3/000007.jpg");
  EXPECT_EQ(plain_image_path("r", "S1", "Directions-1", "54138969", 0),
            "r/processed/S1/Directions-1/imageSequence/54138969/img_000001.jpg");
  naming.pattern = "f%4d.png";
  EXPECT_EQ(plain_image_path("r", "a", "b", "c", 12, true, naming),
            "r/processed/a/b/imageSequence-undistorted/c/f  12.png");
}

}  // namespace
}  // namespace mvpose::data
