// The rig importers on files written here in exactly each tool's format (and, for Panoptic, on
// the real calibration in ../shared/data/real): the imported rig must project known 3D points
// where the source convention does, computed independently (OpenCV's projectPoints on the
// file's own values; for COLMAP, its camera model written out here).

#include "data/rig_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>

#include "../panoptic_calibration.h"
#include "../test_support.h"
#include "core/error.h"

namespace mvpose::data {
namespace {

namespace fs = std::filesystem;
using testing::error_of;

// A camera as a calibration tool stores it: Rodrigues vector and translation of cam_from_world
// (in the file's unit), K, OpenCV distortion, image size.
struct SourceCamera {
  std::string name;
  cv::Vec3d rvec, tvec;
  cv::Matx33d K;
  std::vector<double> dist;
  int width, height;
};

// Three cameras about 4 m from the origin, looking roughly at it, translations in metres.
std::vector<SourceCamera> source_cameras() {
  return {
      {"left",
       {0.10, -0.62, 0.05},
       {0.35, -0.10, 4.2},
       {1150, 0, 640.5, 0, 1148, 361.2, 0, 0, 1},
       {-0.21, 0.08, 1.2e-3, -6e-4, 0.01},
       1280,
       720},
      {"front",
       {-0.05, 0.02, 0.01},
       {-0.05, 0.12, 3.9},
       {980, 0, 512.0, 0, 985, 384.4, 0, 0, 1},
       {-0.12, 0.02, 0, 0, 0},
       1024,
       768},
      {"right",
       {0.08, 0.70, -0.03},
       {-0.25, 0.05, 4.4},
       {1420, 0, 955, 0, 1418, 541, 0, 0, 1},
       {0.03, -0.01, -2e-4, 3e-4, 0},
       1920,
       1080},
  };
}

// Points of a person-sized volume around the origin, metres.
std::vector<cv::Point3d> volume_points() {
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 20; ++i)
    points.emplace_back(0.4 * std::sin(1.3 * i), 0.5 * std::cos(0.7 * i), 0.9 * std::sin(0.3 * i));
  return points;
}

// Pixels of `points` (in the source unit) through a source camera: OpenCV's own projection.
std::vector<cv::Point2d> opencv_pixels(const SourceCamera& camera,
                                       const std::vector<cv::Point3d>& points) {
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(points, camera.rvec, camera.tvec, camera.K, camera.dist, pixels);
  return pixels;
}

// The largest distance between what `camera` (an imported camera, millimetres) gives for
// `points` (source unit, `mm_per_unit`) and `expected`.
double worst_pixel_error(const geometry::Camera& camera, const std::vector<cv::Point3d>& points,
                         double mm_per_unit, const std::vector<cv::Point2d>& expected) {
  Eigen::Matrix3Xd world(3, static_cast<int>(points.size()));
  for (size_t i = 0; i < points.size(); ++i)
    world.col(static_cast<int>(i)) << points[i].x * mm_per_unit, points[i].y * mm_per_unit,
        points[i].z * mm_per_unit;
  const Eigen::Matrix2Xd pixels = camera.project(world);
  double worst = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const double error = std::hypot(pixels(0, static_cast<int>(i)) - expected[i].x,
                                    pixels(1, static_cast<int>(i)) - expected[i].y);
    if (!std::isfinite(error)) return INFINITY;  // a point behind the camera, or NaN: no match
    worst = std::max(worst, error);
  }
  return worst;
}

// The imported rig (millimetres) has the source cameras (metres), in order: names, image sizes,
// and the pixels OpenCV gives for the same points, to 1e-6 px.
void expect_rig_matches_sources(const geometry::Rig& rig,
                                const std::vector<SourceCamera>& cameras) {
  ASSERT_EQ(rig.cameras.size(), cameras.size());
  const auto points = volume_points();
  for (size_t c = 0; c < cameras.size(); ++c) {
    EXPECT_EQ(rig.cameras[c].name, cameras[c].name);
    EXPECT_EQ(rig.cameras[c].width, cameras[c].width);
    EXPECT_EQ(rig.cameras[c].height, cameras[c].height);
    EXPECT_LT(worst_pixel_error(rig.cameras[c], points, 1000.0, opencv_pixels(cameras[c], points)),
              1e-6)
        << cameras[c].name;
  }
}

std::string numbers(const std::vector<double>& values) {
  std::ostringstream out;
  out.precision(17);
  out << "[";
  for (size_t i = 0; i < values.size(); ++i) out << (i ? ", " : " ") << values[i];
  out << ",]";
  return out.str();
}

// calibration.toml as aniposelib's CameraGroup.dump writes it (toml.dump of get_dicts()).
std::string anipose_toml(const std::vector<SourceCamera>& cameras) {
  std::ostringstream out;
  out.precision(17);
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& camera = cameras[c];
    out << "[cam_" << c << "]\nname = \"" << camera.name << "\"\nsize = [ " << camera.width << ", "
        << camera.height << ",]\nmatrix = [ ";
    for (int r = 0; r < 3; ++r)
      out << numbers({camera.K(r, 0), camera.K(r, 1), camera.K(r, 2)}) << ", ";
    out << "]\ndistortions = " << numbers(camera.dist)
        << "\nrotation = " << numbers({camera.rvec[0], camera.rvec[1], camera.rvec[2]})
        << "\ntranslation = " << numbers({camera.tvec[0], camera.tvec[1], camera.tvec[2]})
        << "\n\n";
  }
  out << "[metadata]\nadjusted = false\nerror = 0.41\n";
  return out.str();
}

TEST(RigImport, AniposeCamerasProjectAsOpenCVDoesInMillimetres) {
  const auto dir = testing::fresh_dir("rig_import_anipose");
  const auto cameras = source_cameras();
  testing::write_bytes(dir + "/calibration.toml", anipose_toml(cameras));
  const auto rig = import_anipose(dir + "/calibration.toml", LengthUnit::kMetre);
  EXPECT_EQ(rig.unit, "mm");
  expect_rig_matches_sources(rig, cameras);
  const auto points = volume_points();
  // The same file read in millimetres: translations 1000x smaller, so the same pixels for points
  // given in "millimetres" that are the metres' numbers.
  const auto in_mm = import_anipose(dir + "/calibration.toml", LengthUnit::kMillimetre);
  EXPECT_LT(worst_pixel_error(in_mm.cameras[0], points, 1.0, opencv_pixels(cameras[0], points)),
            1e-6);
}

TEST(RigImport, AniposeRefusesFisheyeAndNamesTheLineOfBadToml) {
  const auto dir = testing::fresh_dir("rig_import_anipose_bad");
  auto text = anipose_toml(source_cameras());
  testing::write_bytes(dir + "/fisheye.toml",
                       text.substr(0, text.find("[cam_1]")) + "fisheye = true\n");
  auto error = error_of([&] { import_anipose(dir + "/fisheye.toml", LengthUnit::kMetre); });
  EXPECT_NE(error.find("fisheye"), std::string::npos) << error;
  EXPECT_NE(error.find("[cam_0]"), std::string::npos) << error;

  testing::write_bytes(dir + "/broken.toml", "[cam_0]\nname = \"a\"\nsize = [ 10, \n");
  error = error_of([&] { import_anipose(dir + "/broken.toml", LengthUnit::kMetre); });
  EXPECT_NE(error.find("broken.toml:"), std::string::npos) << error;

  testing::write_bytes(dir + "/rational.toml",
                       "[cam_0]\nname = \"a\"\nsize = [ 10, 10,]\nmatrix = [ [ 5, 0, 5,], [ 0, 5, "
                       "5,], [ 0, 0, 1,],]\ndistortions = [ 0, 0, 0, 0, 0, 0, 0, 0,]\nrotation "
                       "= [ 0, 0, 0,]\ntranslation = [ 0, 0, 5,]\n");
  error = error_of([&] { import_anipose(dir + "/rational.toml", LengthUnit::kMetre); });
  EXPECT_NE(error.find("8 distortion coefficients"), std::string::npos) << error;
}

// intri.yml / extri.yml written through OpenCV's FileStorage, as EasyMocap's write_camera does:
// names, K_, dist_ and (here for two cameras) H_ / W_; R_ (Rodrigues), Rot_ and T_.
void write_intri_extri(const std::string& dir, const std::vector<SourceCamera>& cameras,
                       bool sizes) {
  cv::FileStorage intri(dir + "/intri.yml", cv::FileStorage::WRITE);
  cv::FileStorage extri(dir + "/extri.yml", cv::FileStorage::WRITE);
  for (cv::FileStorage* storage : {&intri, &extri}) {
    *storage << "names"
             << "[";
    for (const auto& camera : cameras) *storage << camera.name;
    *storage << "]";
  }
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& camera = cameras[c];
    intri << "K_" + camera.name << cv::Mat(camera.K);
    intri << "dist_" + camera.name << cv::Mat(camera.dist).reshape(1, 1);
    // Camera 0 has its size as integers, camera 1 as reals (both occur), camera 2 none.
    if (sizes && c == 0) {
      intri << "H_" + camera.name << camera.height;
      intri << "W_" + camera.name << camera.width;
    }
    if (sizes && c == 1) {
      intri << "H_" + camera.name << static_cast<double>(camera.height);
      intri << "W_" + camera.name << static_cast<double>(camera.width);
    }
    cv::Mat rotation;
    cv::Rodrigues(camera.rvec, rotation);
    extri << "R_" + camera.name << cv::Mat(camera.rvec);
    if (c != 1) extri << "Rot_" + camera.name << rotation;  // camera 1: the Rodrigues vector only
    extri << "T_" + camera.name << cv::Mat(camera.tvec);
  }
}

TEST(RigImport, OpenCVIntriExtriProjectAsOpenCVDoes) {
  const auto dir = testing::fresh_dir("rig_import_opencv");
  const auto cameras = source_cameras();
  write_intri_extri(dir, cameras, true);
  // The third camera has no H_ / W_: --image-size gives it.
  const auto rig = import_opencv_intri_extri(dir + "/intri.yml", dir + "/extri.yml",
                                             LengthUnit::kMetre, {1920, 1080});
  expect_rig_matches_sources(rig, cameras);
  const auto error = error_of([&] {
    import_opencv_intri_extri(dir + "/intri.yml", dir + "/extri.yml", LengthUnit::kMetre);
  });
  EXPECT_NE(error.find("'right'"), std::string::npos) << error;
  EXPECT_NE(error.find("--image-size"), std::string::npos) << error;
}

// A distortion that is not an opencv-matrix (a plain list, as a hand-written file may hold) is
// refused naming the file and key, not read as no distortion or left to OpenCV's assertion.
TEST(RigImport, OpenCVDistortionThatIsNoMatrixIsAnErrorNamingFileAndKey) {
  const auto dir = testing::fresh_dir("rig_import_opencv_dist");
  const std::string matrix_3x3 = "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ ";
  std::ofstream(dir + "/intri.yml")
      << "%YAML:1.0\n---\nnames:\n   - \"a\"\n"
      << "K_a: " << matrix_3x3 << "1000., 0., 500., 0., 1000., 500., 0., 0., 1. ]\n"
      << "dist_a: [ 0.1, 0.2, 0., 0., 0. ]\nH_a: 1000\nW_a: 1000\n";
  std::ofstream(dir + "/extri.yml")
      << "%YAML:1.0\n---\nnames:\n   - \"a\"\n"
      << "Rot_a: " << matrix_3x3 << "1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"
      << "T_a: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
      << "   data: [ 0., 0., 3. ]\n";
  const auto error = error_of([&] {
    import_opencv_intri_extri(dir + "/intri.yml", dir + "/extri.yml", LengthUnit::kMetre);
  });
  EXPECT_NE(error.find("intri.yml: 'dist_a' is not an opencv-matrix"), std::string::npos) << error;
}

TEST(RigImport, PanopticRealCalibrationProjectsAsOpenCVDoes) {
  const std::string file =
      MVPOSE_SHARED_DIR "/data/real/panoptic-multiview-demo/camera_parameters.json";
  if (!fs::exists(file)) GTEST_SKIP() << file << " is absent";
  const std::vector<std::string> names = {"00_03", "00_06", "00_12", "00_13", "00_23"};
  const auto rig = import_panoptic(file, names);
  ASSERT_EQ(rig.cameras.size(), names.size());
  EXPECT_EQ(import_panoptic(file, {}, "hd").cameras.size(), 31u);
  // The file's own values, read independently of the importer, through projectPoints in cm.
  const auto panoptic = testing::read_panoptic_cameras(file, names);
  std::vector<cv::Point3d> points;  // around the dome's centre, cm (y down)
  for (int i = 0; i < 20; ++i)
    points.emplace_back(40 * std::sin(1.3 * i), -100 + 80 * std::cos(0.7 * i), 30 * std::sin(i));
  for (size_t c = 0; c < names.size(); ++c) {
    SourceCamera source;
    source.K = panoptic[c].K;
    source.rvec = panoptic[c].rvec;
    source.tvec = panoptic[c].tvec;
    source.dist = panoptic[c].dist;
    EXPECT_EQ(rig.cameras[c].name, names[c]);
    EXPECT_EQ(rig.cameras[c].width, 1920);
    EXPECT_LT(worst_pixel_error(rig.cameras[c], points, 10.0, opencv_pixels(source, points)),
              1e-3)  // the file's R is rounded, and the importer makes it a rotation
        << names[c];
  }
  const auto error = error_of([&] { import_panoptic(file, {"00_03", "99_99"}); });
  EXPECT_NE(error.find("'99_99'"), std::string::npos) << error;
}

// COLMAP's projection (src/colmap/sensor/models.h), written out here: cam_from_world by the
// unit quaternion (w, x, y, z), the model's distortion of normalised coordinates, then
// u = fx x + cx with pixel centres at half numbers.
cv::Point2d colmap_pixel(const std::array<double, 4>& q, const cv::Vec3d& t,
                         const std::string& model, const std::vector<double>& p,
                         const cv::Point3d& point) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  const double X[3] = {point.x, point.y, point.z};
  double c[3];
  for (int i = 0; i < 3; ++i) c[i] = R[i][0] * X[0] + R[i][1] * X[1] + R[i][2] * X[2] + t[i];
  const double u = c[0] / c[2], v = c[1] / c[2];
  double du = 0, dv = 0, fx, fy, cx, cy;
  const double r2 = u * u + v * v;
  if (model == "PINHOLE") {
    fx = p[0], fy = p[1], cx = p[2], cy = p[3];
  } else if (model == "SIMPLE_RADIAL") {
    fx = fy = p[0], cx = p[1], cy = p[2];
    du = u * p[3] * r2, dv = v * p[3] * r2;
  } else {  // OPENCV
    fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    const double k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7];
    const double radial = k1 * r2 + k2 * r2 * r2;
    du = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u);
    dv = v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v);
  }
  return {fx * (u + du) + cx, fy * (v + dv) + cy};
}

TEST(RigImport, ColmapTextModelProjectsAsColmapDoesWithItsPixelCentres) {
  const auto dir = testing::fresh_dir("rig_import_colmap");
  struct Image {
    std::string name, model;
    std::vector<double> params;
    std::array<double, 4> q;
    cv::Vec3d t;
    int width, height;
  };
  auto unit = [](std::array<double, 4> q) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (auto& v : q) v /= n;
    return q;
  };
  const std::vector<Image> images = {
      {"cams/a.jpg",
       "PINHOLE",
       {1100, 1105, 640, 360},
       unit({0.98, 0.02, -0.19, 0.01}),
       {0.3, -0.1, 4.0},
       1280,
       720},
      {"b.png",
       "SIMPLE_RADIAL",
       {990, 512, 384, -0.08},
       unit({0.99, -0.01, 0.1, 0.0}),
       {-0.2, 0.1, 3.8},
       1024,
       768},
      {"c.jpg",
       "OPENCV",
       {1400, 1398, 960, 540, -0.1, 0.02, 1e-3, -5e-4},
       unit({0.95, 0.0, 0.31, -0.02}),
       {0.1, 0.0, 4.5},
       1920,
       1080},
  };
  std::ofstream cameras_txt(dir + "/cameras.txt"), images_txt(dir + "/images.txt");
  cameras_txt.precision(17);
  images_txt.precision(17);
  cameras_txt << "# Camera list with one line of data per camera:\n"
                 "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n# Number of cameras: 3\n";
  images_txt << "# Image list with two lines of data per image:\n"
                "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& image = images[i];
    cameras_txt << i + 1 << " " << image.model << " " << image.width << " " << image.height;
    for (double p : image.params) cameras_txt << " " << p;
    cameras_txt << "\n";
    images_txt << i + 1 << " " << image.q[0] << " " << image.q[1] << " " << image.q[2] << " "
               << image.q[3] << " " << image.t[0] << " " << image.t[1] << " " << image.t[2] << " "
               << i + 1 << " " << image.name << "\n";
    // The second image has no 2D points: an empty line.
    images_txt << (i == 1 ? "" : "512.5 300.25 -1 80.0 99.5 7") << "\n";
  }
  cameras_txt.close();
  images_txt.close();

  const double mm_per_unit = 250.0;  // the user's scale
  const auto rig = import_colmap(dir + "/cameras.txt", dir + "/images.txt", mm_per_unit);
  ASSERT_EQ(rig.cameras.size(), 3u);
  EXPECT_EQ(rig.cameras[0].name, "a");
  EXPECT_EQ(rig.cameras[1].name, "b");
  const auto points = volume_points();
  for (size_t i = 0; i < images.size(); ++i) {
    std::vector<cv::Point2d> expected;
    for (const auto& point : points) {
      const cv::Point2d colmap =
          colmap_pixel(images[i].q, images[i].t, images[i].model, images[i].params, point);
      expected.emplace_back(colmap.x - 0.5, colmap.y - 0.5);  // to pixel centres at whole numbers
    }
    EXPECT_LT(worst_pixel_error(rig.cameras[i], points, mm_per_unit, expected), 1e-6)
        << images[i].name;
  }

  testing::write_bytes(dir + "/fisheye.txt", "1 OPENCV_FISHEYE 100 100 50 50 50 50 0 0 0 0\n");
  const auto error = error_of([&] { import_colmap(dir + "/fisheye.txt", dir + "/images.txt", 1); });
  EXPECT_NE(error.find("fisheye.txt:1"), std::string::npos) << error;
  EXPECT_NE(error.find("OPENCV_FISHEYE"), std::string::npos) << error;
}

TEST(RigImport, TheCommandWritesARigThatShowReadsAndRefusesAMissingUnit) {
  const auto dir = testing::fresh_dir("rig_import_command");
  testing::write_bytes(dir + "/calibration.toml", anipose_toml(source_cameras()));
  const std::string cli = MVPOSE_CLI_PATH;
  auto result = testing::run_command(cli + " rig import --from anipose " + dir +
                                     "/calibration.toml --out " + dir + "/rig.yaml");
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("--unit"), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(dir + "/rig.yaml"));

  result = testing::run_command(cli + " rig import --from anipose " + dir +
                                "/calibration.toml --unit m --cameras right,left --out " + dir +
                                "/rig.yaml");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto rig = geometry::read_rig_yaml(dir + "/rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.cameras[0].name, "right");
  EXPECT_EQ(rig.unit, "mm");
  const auto points = volume_points();
  EXPECT_LT(
      worst_pixel_error(rig.cameras[1], points, 1000.0, opencv_pixels(source_cameras()[0], points)),
      1e-6);

  result = testing::run_command(cli + " rig show " + dir + "/rig.yaml");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("2 cameras, world unit mm"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("right: 1920x1080"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("baselines: shortest"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace mvpose::data
