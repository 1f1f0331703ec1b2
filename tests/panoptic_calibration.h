#pragma once

// The cameras of a CMU Panoptic camera_parameters.json as the file states them (x = K (R X + t)
// in centimetres, OpenCV's distortion), read with nlohmann alone: what the tests hold mvpose's
// importer and predictions against, independent of both.

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvpose::testing {

struct PanopticCamera {
  std::string name;
  cv::Matx33d K, R;
  cv::Vec3d rvec, tvec;  ///< R as a Rodrigues vector, for cv::projectPoints
  std::vector<double> dist;
};

/// The named cameras of `file`, in the order asked; throws std::runtime_error for a name the file
/// lacks.
inline std::vector<PanopticCamera> read_panoptic_cameras(const std::string& file,
                                                         const std::vector<std::string>& names) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  const auto calibration = nlohmann::json::parse(text.str());
  std::vector<PanopticCamera> cameras;
  for (const auto& name : names) {
    const nlohmann::json* entry = nullptr;
    for (const auto& camera : calibration["cameras"])
      if (camera["name"] == name) entry = &camera;
    if (entry == nullptr) throw std::runtime_error(file + " has no camera " + name);
    PanopticCamera camera;
    camera.name = name;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) {
        camera.K(r, k) = (*entry)["K"][r][k].get<double>();
        camera.R(r, k) = (*entry)["R"][r][k].get<double>();
      }
      camera.tvec[r] = (*entry)["t"][r][0].get<double>();
    }
    cv::Rodrigues(camera.R, camera.rvec);
    camera.dist = (*entry)["distCoef"].get<std::vector<double>>();
    cameras.push_back(camera);
  }
  return cameras;
}

}  // namespace mvpose::testing
