#include "data/transforms.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::data {
namespace {

using mvpose::testing::error_of;

namespace fs = std::filesystem;

const std::array<double, 3> kMean{0.485, 0.456, 0.406}, kStd{0.229, 0.224, 0.225};

TEST(Normalisation, IsImageNetsInRgbOrder) {
  const cv::Mat blue(4, 5, CV_8UC3, cv::Scalar(255, 0, 0));  // BGR
  const torch::Tensor t = to_normalised_tensor(to_rgb_float(blue), kMean, kStd);
  ASSERT_EQ(t.sizes(), (torch::IntArrayRef{3, 4, 5}));
  EXPECT_NEAR(t[0][2][3].item<float>(), (0.0 - 0.485) / 0.229, 1e-5);  // R
  EXPECT_NEAR(t[1][2][3].item<float>(), (0.0 - 0.456) / 0.224, 1e-5);  // G
  EXPECT_NEAR(t[2][2][3].item<float>(), (1.0 - 0.406) / 0.225, 1e-5);  // B
  const cv::Mat back = to_bgr_image(t, kMean, kStd);
  EXPECT_EQ(back.at<cv::Vec3b>(1, 1), cv::Vec3b(255, 0, 0));
}

TEST(ColorJitter, IsSeededBoundedAndOffAtZeroStrength) {
  cv::Mat base(8, 8, CV_32FC3);
  cv::randu(base, 0.0, 1.0);
  cv::Mat a = base.clone(), b = base.clone(), c = base.clone(), off = base.clone();
  core::Random r1(3), r2(3), r3(4), r4(3);
  color_jitter(&a, 0.4, &r1);
  color_jitter(&b, 0.4, &r2);
  color_jitter(&c, 0.4, &r3);
  color_jitter(&off, 0.0, &r4);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 1e-3);
  EXPECT_EQ(cv::norm(off, base, cv::NORM_INF), 0.0);
  double lo, hi;
  cv::minMaxLoc(a.reshape(1), &lo, &hi);
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);

  // On a uniform grey image contrast and saturation change nothing, so the result is the grey
  // level times the first draw, the brightness factor in [1 - 0.4, 1 + 0.4].
  cv::Mat grey(4, 4, CV_32FC3, cv::Scalar::all(0.5));
  core::Random draws(3);
  color_jitter(&grey, 0.4, &draws);
  const double brightness = 0.6 + 0.8 * core::Random(3).uniform();
  EXPECT_NEAR(grey.at<cv::Vec3f>(2, 1)[1], 0.5 * brightness, 1e-6);
}

TEST(ReadImage, MissingCorruptAndTruncatedFilesAreErrorsNamingTheFile) {
  const fs::path dir = fs::temp_directory_path() / "mvpose_read_image_test";
  fs::create_directories(dir);
  const std::string missing = (dir / "missing.jpg").string();
  fs::remove(missing);
  EXPECT_NE(error_of([&] {
              read_image(missing);
            }).find("cannot read image " + missing + ": No such file"),
            std::string::npos);
  const std::string garbage = (dir / "garbage.jpg").string();
  std::ofstream(garbage) << "this is not an image";
  EXPECT_NE(error_of([&] { read_image(garbage); }).find(garbage + ": not a decodable image"),
            std::string::npos);
  const std::string good = (dir / "good.jpg").string();
  cv::Mat noise(40, 40, CV_8UC3);
  cv::randu(noise, 0, 255);
  cv::imwrite(good, noise);
  EXPECT_EQ(read_image(good).size(), cv::Size(40, 40));
  const auto size = fs::file_size(good);
  fs::copy_file(good, dir / "truncated.jpg", fs::copy_options::overwrite_existing);
  fs::resize_file(dir / "truncated.jpg", size / 2);
  const std::string truncated = (dir / "truncated.jpg").string();
  EXPECT_NE(error_of([&] { read_image(truncated); }).find(truncated + ": truncated JPEG"),
            std::string::npos);
  // Cut short and given its end marker again: libjpeg decodes it with a warning of its own,
  // which names no file; read_image refuses it by name.
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string patched = (dir / "patched.jpg").string();
  std::ofstream(patched, std::ios::binary) << bytes.substr(0, bytes.size() / 2) << "\xFF\xD9";
  EXPECT_NE(error_of([&] { read_image(patched); }).find(patched + ": corrupt JPEG data"),
            std::string::npos)
      << error_of([&] { read_image(patched); });
  // A header claiming 8191x62503 pixels over no data (found by fuzzing: 1.5 GB allocated, then
  // minutes of decoding guesses): refused from the header.
  const size_t frame = bytes.find("\xFF\xC0");
  ASSERT_NE(frame, std::string::npos);
  const size_t scan = bytes.find("\xFF\xDA");
  ASSERT_NE(scan, std::string::npos);
  const size_t scan_header = 2 + (static_cast<unsigned char>(bytes[scan + 2]) << 8) +
                             static_cast<unsigned char>(bytes[scan + 3]);
  std::string huge = bytes.substr(0, scan + scan_header) + "\xFF\xD9";  // the scan, no data
  huge.replace(frame + 5, 4, std::string("\xF4\x27\x1F\xFF", 4));       // height 62503, width 8191
  const std::string claimed = (dir / "huge.jpg").string();
  std::ofstream(claimed, std::ios::binary) << huge;
  EXPECT_NE(error_of([&] { read_image(claimed); }).find(claimed + ": a JPEG of 8191x62503 pixels"),
            std::string::npos)
      << error_of([&] { read_image(claimed); });
}

// libjpeg with its warnings as errors decodes exactly what OpenCV decodes: colour and grey
// JPEGs written here, and real photographs from the test fixtures when ../shared has them.
TEST(ReadImage, DecodesJpegsAsOpenCvDoes) {
  const fs::path dir = fs::temp_directory_path() / "mvpose_read_image_same";
  fs::create_directories(dir);
  cv::Mat colour(37, 53, CV_8UC3), grey(29, 31, CV_8UC1);
  cv::randu(colour, 0, 255);
  cv::randu(grey, 0, 255);
  std::vector<std::string> paths = {(dir / "colour.jpg").string(), (dir / "grey.jpg").string()};
  cv::imwrite(paths[0], colour);
  cv::imwrite(paths[1], grey);
  const fs::path real = fs::path(MVPOSE_SOURCE_DIR) / "../shared/data/real/h36m-mmpose-fixtures";
  if (fs::exists(real))
    for (const auto& entry : fs::recursive_directory_iterator(real))
      if (entry.path().extension() == ".jpg" && paths.size() < 8)
        paths.push_back(entry.path().string());
  for (const auto& path : paths) {
    const cv::Mat ours = read_image(path);
    const cv::Mat opencv = cv::imread(path, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    ASSERT_EQ(ours.size(), opencv.size()) << path;
    ASSERT_EQ(ours.type(), opencv.type()) << path;
    EXPECT_EQ(cv::norm(ours, opencv, cv::NORM_INF), 0.0) << path;
  }
}

TEST(CropCamera, LooksAtTheBoxCentreAndScalesItsSideToTheCrop) {
  geometry::Camera camera;
  camera.name = "c";
  camera.K << 800, 0, 330, 0, 800, 250, 0, 0, 1;
  camera.width = 640;
  camera.height = 480;
  const Box box{100, 200, 300, 360};  // 160 wide, 200 tall
  const geometry::Camera crop = crop_camera(camera, box, 1.25, 100);
  // Points on the rays through the box centre and through its top and bottom edge midpoints.
  auto world = [&](double u, double v) {
    return Eigen::Vector3d((u - 330) / 800 * 3000, (v - 250) / 800 * 3000, 3000);
  };
  Eigen::Matrix3Xd points(3, 3);
  points << world(280, 200), world(280, 100), world(280, 300);
  const Eigen::Matrix2Xd px = crop.project(points, false);
  EXPECT_NEAR(px(0, 0), 49.5, 1e-6);
  EXPECT_NEAR(px(1, 0), 49.5, 1e-6);
  // 200 px of box at scale 1.25 is 250 source px -> 100 crop px: the box spans ~80 px (exactly so
  // only for a box at the principal point; off-axis the virtual camera sees it a little smaller).
  EXPECT_NEAR(px(1, 2) - px(1, 1), 80.0, 1.0);
}

}  // namespace
}  // namespace mvpose::data
