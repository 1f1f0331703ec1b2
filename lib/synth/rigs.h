#pragma once

// Camera rigs for the synthetic generator: the Human3.6M studio (its real calibration when the
// shared calibration file is present), a TotalCapture-like studio whose eight cameras differ in
// height, distance and tilt (on a regular ring at one height, the unseen cameras would be a
// rotated copy of the training ones), and random rigs.

#include <cstdint>
#include <string>

#include "core/random.h"
#include "geometry/camera.h"

namespace mvpose::synth {

using core::Random;

struct RigOptions {
  /// "h36m" | "totalcapture" | "random".
  std::string preset = "h36m";
  /// Human3.6M calibration (karfly's camera-parameters.json); built-in values when absent.
  std::string h36m_calibration = MVPOSE_SOURCE_DIR
      "/../shared/data/real/h36m-cameras/"
      "camera-parameters.json";
  /// Random rig: draw a new rig for every sequence (subject, action, trial), written to
  /// labels/cameras/<subject>/<action>-<trial>.yaml, instead of one rig per subject.
  bool per_sequence = false;
  /// Random rig: number of cameras in use drawn in [min_cameras, max_cameras]. Every rig file
  /// lists max_cameras cameras, so all samples have max_cameras views; views beyond those in use
  /// are marked missing (all-zero bbox).
  int min_cameras = 3;
  int max_cameras = 6;
  /// Random rig: camera height range (mm).
  double min_height = 600.0, max_height = 2800.0;
  /// Random rig: distance of the camera from the volume centre (mm).
  double min_distance = 3000.0, max_distance = 6500.0;
  /// Random rig: focal length range (pixels at the image width given below).
  double min_focal = 900.0, max_focal = 1500.0;
  /// Random rig: image size.
  int width = 1000, height = 1000;
  /// Scale of the random lens distortion (1: small realistic OpenCV coefficients, 0: none).
  double distortion = 1.0;
  /// Every camera of the chosen rig (any preset) is resized by this factor before rendering, its
  /// intrinsics scaled to match (geometry::Camera::resized). Network crops are 64-256 px, so a
  /// 1000 px studio rendered at 0.25 loses little and is ~16x cheaper to render and to decode at
  /// every training step.
  double image_scale = 1.0;

  template <typename Binder>
  void bind(Binder& b) {
    b("preset", preset, "camera rig", {"h36m", "totalcapture", "random"});
    b("h36m_calibration", h36m_calibration,
      "Human3.6M camera-parameters.json (built-in values when absent)");
    b("per_sequence", per_sequence,
      "random rig: a new rig per sequence (labels/cameras/<subject>/<action>.yaml) "
      "instead of per subject");
    b("min_cameras", min_cameras,
      "random rig: fewest cameras in use (the others' views are marked missing)");
    b("max_cameras", max_cameras,
      "random rig: cameras in every rig file (= views of every sample)");
    b("min_height", min_height, "random rig: lowest camera (mm)");
    b("max_height", max_height, "random rig: highest camera (mm)");
    b("min_distance", min_distance, "random rig: nearest camera (mm)");
    b("max_distance", max_distance, "random rig: farthest camera (mm)");
    b("min_focal", min_focal, "random rig: shortest focal (px)");
    b("max_focal", max_focal, "random rig: longest focal (px)");
    b("width", width, "random rig: image width (px)");
    b("height", height, "random rig: image height (px)");
    b("distortion", distortion, "random rig: lens distortion scale (0 none, 1 realistic)");
    b("image_scale", image_scale,
      "resize every camera (and its images) by this factor, intrinsics scaled");
  }
  /// Throws mvpose::Error naming the key (relative to rig.*) that is wrong.
  void check() const;
};

/// Human3.6M's four cameras for real subject `subject` ("S1".."S11") from `calibration_json`
/// (Human3.6M distortion model), 1000x1000. Throws mvpose::Error when the file is malformed.
geometry::Rig h36m_rig_from_file(const std::string& calibration_json, const std::string& subject);
/// Built-in values close to Human3.6M's (four corner cameras about 5 m away, 1.5 m high).
geometry::Rig h36m_builtin_rig();
/// Eight 1920x1080 cameras around a 4 m volume at irregular azimuths, heights, distances and
/// tilts, with small OpenCV distortion.
geometry::Rig totalcapture_rig();
/// A new random rig of options.max_cameras cameras; `active` receives how many are in use.
geometry::Rig random_rig(const RigOptions& options, Random& rng, int* active);

/// `rig` with every camera resized by `scale` (width and height rounded, at least 16 px).
geometry::Rig scaled_rig(const geometry::Rig& rig, double scale);

}  // namespace mvpose::synth
