#pragma once

// The synthetic renderer: a body of shaded, textured capsules projected through the real camera
// (lens distortion included, so the pipeline must undistort), painted far to near so limbs hide
// each other, with occluding objects, a cluttered room, blur and noise. Real images are hard
// because left and right look alike and limbs hide each other; data that is easier hides every
// difference between fusion methods, so every knob that makes the task hard is here, and the
// defaults are hard.

#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/random.h"
#include "geometry/camera.h"
#include "synth/body.h"
#include "synth/motion.h"

namespace mvpose::synth {

struct RenderOptions {
  /// Per-subject clothes, left and right nearly alike, or a colour per limb (easy).
  LimbColourMode limb_colour = LimbColourMode::kClothing;
  /// Left/right brightness difference in clothing mode (fraction).
  double left_right_contrast = 0.04;
  /// Limb radius multiplier (1: an average build; larger limbs hide more).
  double thickness = 1.0;
  /// Occluding objects (boxes and poles) placed between cameras and the volume, per sequence.
  int occluders = 2;
  /// Background clutter density (0: plain walls and floor).
  double clutter = 1.0;
  /// Gaussian blur sigma in pixels at 1000 px image width (0: none).
  double blur = 0.8;
  /// Sensor noise standard deviation in grey levels (0: none).
  double noise = 4.0;
  /// JPEG quality of the written images.
  int jpeg_quality = 90;

  template <typename Binder>
  void bind(Binder& b) {
    b("limb_colour", limb_colour,
      "clothing: per-subject clothes, left/right alike (hard); per_limb: easy");
    b("left_right_contrast", left_right_contrast,
      "left/right brightness difference in clothing mode (fraction)");
    b("thickness", thickness, "limb radius multiplier");
    b("occluders", occluders, "occluding boxes/poles per sequence");
    b("clutter", clutter, "background clutter density (0 plain)");
    b("blur", blur, "Gaussian blur sigma, px at 1000 px width");
    b("noise", noise, "sensor noise sd (grey levels)");
    b("jpeg_quality", jpeg_quality, "JPEG quality");
  }
  /// Throws mvpose::Error naming the key (relative to render.*) that is wrong.
  void check() const;
};

/// A static object of the scene: a vertical pole (capsule) or an upright box.
struct Occluder {
  bool is_box = true;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();        ///< world mm (box: centre of its base)
  Eigen::Vector3d size = Eigen::Vector3d(400, 400, 1000);  ///< box extents; pole: radius, -, height
  double yaw = 0.0;                                        ///< box rotation about z (rad)
  std::array<double, 3> bgr{};
};

/// Occluders between the first `active` cameras of `rig` and the capture volume (each stands on
/// the floor part-way along a camera's line of sight, off-centre so it hides part of the body in
/// some views only).
std::vector<Occluder> random_occluders(const geometry::Rig& rig, int active, int count,
                                       const StageOptions& stage, Random& rng);

/// A room as seen by `camera`: cluttered walls (shapes and textures) and a tiled floor projected
/// through the camera. [height, width] CV_8UC3.
cv::Mat render_background(const geometry::Camera& camera, const RenderOptions& options,
                          Random& rng);

struct RenderedView {
  cv::Mat image;  ///< [height, width] CV_8UC3, BGR
  /// Per h36m17 joint: true when no nearer primitive covers the joint's pixel (joints hidden by
  /// the body itself or by an occluder are still labelled; this only says which are hidden).
  std::array<bool, joint::kCount> visible{};
  /// [height, width] CV_8U: 255 where a body primitive is the front-most surface.
  cv::Mat body_mask;
};

/// Renders one view: background, then the body's primitives and the occluders painted far to
/// near, then blur and noise (noise seeded from `rng`). joints: [17] world mm.
RenderedView render_view(const geometry::Camera& camera, const cv::Mat& background,
                         const Joints& joints, const Appearance& appearance, LimbColourMode mode,
                         const std::vector<Occluder>& occluders, const RenderOptions& options,
                         Random& rng);

/// Encodes BGR as JPEG of the given quality.
std::vector<unsigned char> encode_jpeg(const cv::Mat& image, int quality);

}  // namespace mvpose::synth
