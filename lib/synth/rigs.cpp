#include "synth/rigs.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/math.h"
#include "core/yaml_file.h"

namespace mvpose::synth {
namespace {

Eigen::Vector3d polar(double azimuth_deg, double distance, double height) {
  const double a = azimuth_deg * core::kPi / 180.0;
  return {distance * std::cos(a), distance * std::sin(a), height};
}

}  // namespace

void RigOptions::check() const {
  if (preset != "h36m" && preset != "totalcapture" && preset != "random")
    throw Error("preset '" + preset + "' is unknown (h36m|totalcapture|random)");
  if (per_sequence && preset != "random")
    throw Error("per_sequence needs rig.preset=random (the " + preset +
                " preset is one fixed studio)");
  if (min_cameras < 1 || max_cameras < min_cameras)
    throw Error("min_cameras/max_cameras must satisfy 1 <= min <= max");
  if (!(min_height < max_height) || !(0 < min_distance && min_distance < max_distance) ||
      !(0 < min_focal && min_focal <= max_focal))
    throw Error(
        "min_height/max_height, min_distance/max_distance and min_focal/max_focal "
        "must be increasing ranges");
  if (width < 16 || height < 16) throw Error("width/height must be at least 16 pixels");
  if (distortion < 0 || distortion > 5) throw Error("distortion must be in [0, 5]");
  if (!(image_scale > 0.0 && image_scale <= 4.0))
    throw Error("image_scale must be in (0, 4], got " + std::to_string(image_scale));
}

geometry::Rig scaled_rig(const geometry::Rig& rig, double scale) {
  if (scale == 1.0) return rig;
  geometry::Rig out = rig;
  for (auto& camera : out.cameras)
    camera = camera.resized(std::max(16, static_cast<int>(std::lround(camera.width * scale))),
                            std::max(16, static_cast<int>(std::lround(camera.height * scale))));
  return out;
}

geometry::Rig h36m_rig_from_file(const std::string& calibration_json, const std::string& subject) {
  const YAML::Node root = core::load_yaml_file(calibration_json, "Human3.6M calibration", "JSON");
  const auto intrinsics = root["intrinsics"];
  const auto extrinsics = root["extrinsics"];
  if (!intrinsics || !extrinsics || !extrinsics[subject])
    throw Error(calibration_json + ": expected 'intrinsics' and 'extrinsics." + subject +
                "' (karfly's camera-parameters.json layout)");
  geometry::Rig rig;
  for (const char* name : {"54138969", "55011271", "58860488", "60457274"}) {
    const auto in = intrinsics[name];
    const auto ex = extrinsics[subject][name];
    if (!in || !ex)
      throw Error(calibration_json + ": camera " + name + " is missing for " + subject);
    geometry::Camera camera;
    camera.name = name;
    try {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
          camera.K(r, c) = in["calibration_matrix"][r][c].as<double>();
          camera.R(r, c) = ex["R"][r][c].as<double>();
        }
        camera.t[r] = ex["t"][r][0].as<double>();
      }
      for (int k = 0; k < 5; ++k)
        camera.distortion.coefficients[k] = in["distortion"][k].as<double>();
    } catch (const YAML::Exception& e) {
      throw Error(calibration_json + ": camera " + name + " of " + subject +
                  " has a malformed K, R, t or distortion (" + e.what() + ")");
    }
    // The distortion the dataset's own 2D labels were made with (data/real/h36m-cameras).
    camera.distortion.model = geometry::DistortionModel::kH36M;
    // The frames' sizes, which the calibration does not state: 1000 x 1002 for these two
    // cameras, 1000 x 1000 for the others (the `w`, `h` of mmpose's and VideoPose3D's tables).
    const std::string id = name;
    camera.width = 1000;
    camera.height = id == "54138969" || id == "60457274" ? 1002 : 1000;
    geometry::accept_file_camera(&camera, calibration_json + ": " + subject);
    rig.cameras.push_back(camera);
  }
  return rig;
}

geometry::Rig h36m_builtin_rig() {
  // Centres and aim points like Human3.6M's studio (corner cameras, about 5.4 m away, 1.5 m up).
  struct Spec {
    const char* name;
    Eigen::Vector3d centre;
    double focal, k1, k2;
  };
  const Spec specs[4] = {
      {"54138969", {1840, 4955, 1563}, 1145, -0.207, 0.248},
      {"55011271", {1761, -5078, 1606}, 1149, -0.194, 0.240},
      {"58860488", {-1847, 5215, 1492}, 1149, -0.208, 0.255},
      {"60457274", {-1795, -3723, 1575}, 1148, -0.204, 0.247},
  };
  geometry::Rig rig;
  for (const auto& s : specs) {
    auto camera = geometry::look_at_camera(s.name, s.centre, Eigen::Vector3d(0, 0, 500), 0.0,
                                           s.focal, 1000, 1000);
    camera.distortion.model = geometry::DistortionModel::kOpenCV;
    camera.distortion.coefficients = {s.k1, s.k2, 0.0, 0.0, 0.0};
    rig.cameras.push_back(camera);
  }
  return rig;
}

geometry::Rig totalcapture_rig() {
  // Irregular on purpose: neither azimuths, heights, distances nor aim points repeat, so cameras
  // 2,4,6,8 are not a rotated copy of 1,3,5,7.
  struct Spec {
    double azimuth_deg, distance, height, aim_height, roll, focal, k1;
  };
  const Spec specs[8] = {
      {8, 5200, 2400, 900, 0.01, 1550, -0.12},    {47, 4300, 1250, 1000, -0.02, 1300, -0.09},
      {93, 5900, 2900, 800, 0.0, 1750, -0.15},    {128, 3900, 1700, 1100, 0.02, 1200, -0.08},
      {181, 4800, 2150, 950, -0.01, 1450, -0.11}, {226, 6200, 900, 1200, 0.03, 1850, -0.07},
      {268, 4500, 2650, 850, -0.02, 1400, -0.13}, {322, 5500, 1450, 1000, 0.01, 1650, -0.10},
  };
  geometry::Rig rig;
  for (int i = 0; i < 8; ++i) {
    const Spec& s = specs[i];
    const Eigen::Vector3d aim(0.15 * s.distance * std::cos(0.7 * i) * 0.5,
                              0.15 * s.distance * std::sin(1.3 * i) * 0.5, s.aim_height);
    auto camera =
        geometry::look_at_camera(std::to_string(i + 1), polar(s.azimuth_deg, s.distance, s.height),
                                 aim, s.roll, s.focal, 1920, 1080);
    camera.distortion.model = geometry::DistortionModel::kOpenCV;
    camera.distortion.coefficients = {s.k1, 0.4 * s.k1 * s.k1, 0.0005 * (i % 3 - 1),
                                      -0.0004 * (i % 2), 0.0};
    rig.cameras.push_back(camera);
  }
  return rig;
}

geometry::Rig random_rig(const RigOptions& options, Random& rng, int* active) {
  const int count = options.max_cameras;
  *active = static_cast<int>(rng.integer(options.min_cameras, options.max_cameras));
  // Azimuths: evenly spread with large random jitter, so views cover the subject but never form
  // a regular ring.
  const double start = rng.uniform(0.0, 360.0);
  geometry::Rig rig;
  for (int i = 0; i < count; ++i) {
    const double azimuth = start + 360.0 * (i + rng.uniform(-0.3, 0.3)) / *active;
    const double distance = rng.uniform(options.min_distance, options.max_distance);
    const double height = rng.uniform(options.min_height, options.max_height);
    const Eigen::Vector3d aim(rng.normal(0, 300), rng.normal(0, 300), rng.uniform(700, 1200));
    // Farther cameras get longer lenses so the subject's size in the image stays plausible.
    const double focal = rng.uniform(options.min_focal, options.max_focal) * distance /
                         (0.5 * (options.min_distance + options.max_distance));
    auto camera =
        geometry::look_at_camera(std::to_string(i + 1), polar(azimuth, distance, height), aim,
                                 rng.normal(0, 0.03), focal, options.width, options.height);
    const double k1 = -options.distortion * rng.uniform(0.02, 0.2);
    camera.distortion.model = geometry::DistortionModel::kOpenCV;
    camera.distortion.coefficients = {k1, 0.5 * k1 * k1, options.distortion * rng.normal(0, 5e-4),
                                      options.distortion * rng.normal(0, 5e-4), 0.0};
    rig.cameras.push_back(camera);
  }
  return rig;
}

}  // namespace mvpose::synth
