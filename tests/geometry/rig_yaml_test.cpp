#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"
#include "geometry/camera.h"

namespace mvpose::geometry {
namespace {

std::filesystem::path temp_dir() {
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_rig_yaml_test";
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = (temp_dir() / name).string();
  std::ofstream(path) << text;
  return path;
}

std::string error_of(const std::string& path) {
  try {
    read_rig_yaml(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// One well-formed camera, lines 2..7 of the file; `extra` is appended inside its map.
std::string camera_text(const std::string& name, const std::string& k, const std::string& r,
                        const std::string& extra = "") {
  return "  - name: \"" + name + "\"\n" +
         "    image_size: [1000, 1002]\n"
         "    K: " +
         k + "\n" + "    R: " + r + "\n" +
         "    t: [-346.05, 546.98, 5474.48]\n"
         "    dist: [-0.207, 0.247, -0.0014, -0.00097, -0.003]\n" +
         extra;
}

const std::string kGoodK = "[[1145.0, 0.0, 512.5], [0.0, 1143.8, 515.5], [0.0, 0.0, 1.0]]";
const std::string kGoodR = "[[1, 0, 0], [0, 0, -1], [0, 1, 0]]";

TEST(RigYaml, WriteThenReadGivesTheSameRigExactly) {
  Rig rig;
  rig.unit = "m";
  // Names with quotes, backslashes, a line break and a tab survive the file.
  const std::string names[] = {"cam \"0\"", "q\"x\\y", "line\nbreak\tand tab"};
  for (int i = 0; i < 3; ++i) {
    Camera c;
    c.name = names[i];
    c.K << 1000.0 + i / 3.0, 0.1, 320.25, 0.0, 1001.0 / 7.0, 240.5, 0.0, 0.0, 1.0;
    c.R = Eigen::AngleAxisd(0.7 * i + 0.1, Eigen::Vector3d(1.0, 2.0, 3.0).normalized())
              .toRotationMatrix();
    c.t = Eigen::Vector3d(1.0 / 3.0, -2.0e3, 4.5e3 + i);
    c.distortion.model = i % 2 ? DistortionModel::kH36M : DistortionModel::kOpenCV;
    c.distortion.coefficients = {-0.2 / 3.0, 0.01, 1e-4, -2e-4, 1.0 / 7.0};
    c.width = 640 + i;
    c.height = 480;
    rig.cameras.push_back(c);
  }
  const auto path = (temp_dir() / "round_trip.yaml").string();
  write_rig_yaml(rig, path);
  const Rig back = read_rig_yaml(path);
  EXPECT_EQ(back.unit, "m");
  ASSERT_EQ(back.cameras.size(), rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera &a = rig.cameras[i], &b = back.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.K, b.K);
    EXPECT_EQ(a.R, b.R);
    EXPECT_EQ(a.t, b.t);
    EXPECT_EQ(a.distortion.model, b.distortion.model);
    EXPECT_EQ(a.distortion.coefficients, b.distortion.coefficients);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
  }
}

TEST(RigYaml, OptionalKeysDefaultToNoOpenCVDistortion) {
  const auto path = write_temp("minimal.yaml",
                               "cameras:\n"
                               "  - name: 54138969\n"
                               "    image_size: [1000, 1002]\n"
                               "    K: " +
                                   kGoodK +
                                   "\n"
                                   "    R: " +
                                   kGoodR +
                                   "\n"
                                   "    t: [0, 0, 10]\n"
                                   "    comment: extra keys are ignored\n");
  const Rig rig = read_rig_yaml(path);
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_EQ(rig.cameras[0].name, "54138969");
  EXPECT_TRUE(rig.cameras[0].distortion.is_zero());
  EXPECT_EQ(rig.cameras[0].distortion.model, DistortionModel::kOpenCV);
  EXPECT_EQ(rig.cameras[0].K(1, 1), 1143.8);
}

TEST(RigYaml, ReadsJsonToo) {
  const auto path = write_temp(
      "rig.json", "{\"cameras\": [{\"name\": \"a\", \"image_size\": [10, 20], \"K\": " + kGoodK +
                      ", \"R\": " + kGoodR + ", \"t\": [1, 2, 3], \"dist_model\": \"h36m\"}]}");
  const Rig rig = read_rig_yaml(path);
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_EQ(rig.cameras[0].distortion.model, DistortionModel::kH36M);
  EXPECT_EQ(rig.cameras[0].t, Eigen::Vector3d(1, 2, 3));
}

// A real calibration stores R to a few decimals, so RᵀR is off I by up to about 1e-4 (here 4
// decimals: 1.1e-4); such an R is read as the nearest rotation, one further off than
// kRotationTolerance is not.
TEST(RigYaml, ARotationRoundedInTheFileIsReadAsTheNearestRotation) {
  const Eigen::Matrix3d exact =
      Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  auto rounded_text = [&](int decimals, Eigen::Matrix3d* rounded) {
    const double scale = std::pow(10.0, decimals);
    std::ostringstream text;
    text.precision(17);
    text << "[";
    for (int r = 0; r < 3; ++r) {
      text << (r ? ", [" : "[");
      for (int c = 0; c < 3; ++c) {
        (*rounded)(r, c) = std::round(exact(r, c) * scale) / scale;
        text << (c ? ", " : "") << (*rounded)(r, c);
      }
      text << "]";
    }
    return text.str() + "]";
  };
  Eigen::Matrix3d four;
  const auto path =
      write_temp("rounded4.yaml", "cameras:\n" + camera_text("a", kGoodK, rounded_text(4, &four)));
  const double off = (four.transpose() * four - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  ASSERT_GT(off, kRotationExactness) << "the rounded matrix must be off a rotation to test this";
  const Rig rig = read_rig_yaml(path);
  const Eigen::Matrix3d R = rig.cameras.at(0).R;
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R - exact).cwiseAbs().maxCoeff(), 1e-4);  // rounding was at most 5e-5 per entry
  EXPECT_GT((R - four).cwiseAbs().maxCoeff(), 0.0);    // R was replaced, not kept

  // Two decimals leave RᵀR off by more than the tolerance: refused, with file and line.
  Eigen::Matrix3d two;
  const auto coarse =
      write_temp("rounded2.yaml", "cameras:\n" + camera_text("a", kGoodK, rounded_text(2, &two)));
  ASSERT_GT((two.transpose() * two - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            kRotationTolerance);
  const std::string message = error_of(coarse);
  EXPECT_NE(message.find(coarse + ":2:"), std::string::npos) << message;
  EXPECT_NE(message.find("not a rotation"), std::string::npos) << message;
}

struct BadRig {
  std::string label;
  std::string text;
  int line;
  std::string says;
};

TEST(RigYaml, EachMalformedInputNamesFileAndLine) {
  const std::string good = camera_text("a", kGoodK, kGoodR);  // lines 2..7
  const std::vector<BadRig> cases = {
      {"missing_key",
       "cameras:\n" + good + "  - name: b\n    image_size: [10, 10]\n    R: " + kGoodR +
           "\n    t: [0, 0, 1]\n",
       8, "missing key 'K'"},
      {"wrong_shape", "cameras:\n" + camera_text("a", "[[1, 0, 0], [0, 1, 0]]", kGoodR), 4, "3x3"},
      {"short_row", "cameras:\n" + camera_text("a", "[[1, 0, 0], [0, 1], [0, 0, 1]]", kGoodR), 4,
       "list of 3"},
      {"non_numeric", "cameras:\n" + camera_text("a", kGoodK, "[[1, 0, 0], [0, 0, -1], [0, x, 0]]"),
       5, "not a finite number: 'x'"},
      {"duplicate", "cameras:\n" + good + camera_text("a", kGoodK, kGoodR), 8,
       "duplicate camera name 'a'"},
      {"singular_k",
       "cameras:\n" + camera_text("a", "[[0, 0, 512], [0, 1143.8, 515.5], [0, 0, 1]]", kGoodR), 2,
       "singular"},
      {"not_rotation", "cameras:\n" + camera_text("a", kGoodK, "[[1, 0, 0], [0, 2, 0], [0, 0, 1]]"),
       2, "not a rotation"},
      {"reflection", "cameras:\n" + camera_text("a", kGoodK, "[[-1, 0, 0], [0, 1, 0], [0, 0, 1]]"),
       2, "not a rotation"},
      {"unknown_model",
       "cameras:\n" + camera_text("a", kGoodK, kGoodR, "    dist_model: fisheye\n"), 8,
       "dist_model: unknown value 'fisheye' (opencv|h36m)"},
      {"short_dist",
       "cameras:\n" + good + "  - name: b\n    image_size: [10, 10]\n    K: " + kGoodK +
           "\n    R: " + kGoodR + "\n    t: [0, 0, 1]\n    dist: [0.1, 0.2]\n",
       13, "dist"},
      {"bad_size", "cameras:\n  - name: a\n    image_size: [640, -1]\n", 3, "positive integer"},
      {"no_cameras", "rig: 1\n", 1, "missing key 'cameras'"},
      {"empty_name", "cameras:\n" + camera_text("", kGoodK, kGoodR), 2, "camera 0: name is empty"},
      {"repeated_key", "cameras:\n" + camera_text("a", kGoodK, kGoodR, "    t: [0, 0, 1]\n"), 8,
       "camera 0: key 't' is given twice"},
      {"bad_unit", "unit: [m]\ncameras:\n" + camera_text("a", kGoodK, kGoodR), 1,
       "'unit' must be the name of the world unit"},
      // Checked when read, not when a command first scales by it.
      {"unknown_unit", "unit: ft\ncameras:\n" + camera_text("a", kGoodK, kGoodR), 1,
       "unit 'ft' is none of mm, cm, m"},
      {"bad_yaml", "cameras:\n  - name: [unclosed\n", 3, "not valid YAML"},
  };
  for (const auto& c : cases) {
    const auto path = write_temp(c.label + ".yaml", c.text);
    const auto message = error_of(path);
    const std::string where = path + ":" + std::to_string(c.line) + ":";
    EXPECT_NE(message.find(where), std::string::npos)
        << c.label << ": expected '" << where << "' in: " << message;
    EXPECT_NE(message.find(c.says), std::string::npos)
        << c.label << ": expected '" << c.says << "' in: " << message;
  }
}

TEST(RigYaml, MissingFileIsAnError) {
  EXPECT_NE(error_of((temp_dir() / "absent.yaml").string()).find("absent.yaml"), std::string::npos);
}

}  // namespace
}  // namespace mvpose::geometry
