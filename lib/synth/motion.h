#pragma once

// synth motion: procedural actions from a kinematic model with joint limits, and the placement of
// any motion (procedural or motion capture) in the capture volume with a favoured facing.
// Frames of a sequence are correlated like video: every angle is a smooth function of time.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "synth/body.h"

namespace mvpose::synth {

/// One frame's joints [17] (h36m17 order), world mm, z up.
using Joints = std::vector<Eigen::Vector3d>;

enum class Action { kWalking, kReaching, kCrouching, kSitting, kWaving };
constexpr core::EnumName<Action> kActionNames[] = {{Action::kWalking, "walking"},
                                                   {Action::kReaching, "reaching"},
                                                   {Action::kCrouching, "crouching"},
                                                   {Action::kSitting, "sitting"},
                                                   {Action::kWaving, "waving"}};
constexpr const auto& enum_names(Action) { return kActionNames; }
/// Action names as they appear in action_names (capitalised: "Walking").
std::string display_name(Action action);

/// Where actors stand and which way they face.
struct StageOptions {
  /// Capture volume half-extent in x and y around the origin (mm): pelvis paths stay inside.
  double half_extent = 1500.0;
  /// Favoured facing direction (degrees about world z; 0 faces +x).
  double facing_deg = 90.0;
  /// Spread of the facing direction per sequence (degrees, standard deviation of a normal);
  /// 180 or more gives uniform facing. Real actors favour a direction; with uniform facing a
  /// symmetric rig looks the same from every camera.
  double facing_spread_deg = 35.0;
  void check() const;
};

/// Where the motion of each sequence comes from, and the subjects' build.
struct MotionOptions {
  /// "procedural" (data.actions), "mocap" (one action per clip of mocap_dir) or "mix" (both).
  std::string source = "procedural";
  /// Folder of .bvh and .asf/.amc clips (source mocap or mix).
  std::string mocap_dir = MVPOSE_SOURCE_DIR "/../shared/data/real/cmu-mocap-bvh-131";
  /// Millimetres per BVH unit (CMU's cgspeed BVH: 1 unit = 1/0.45 inch).
  double bvh_unit_mm = 25.4 / 0.45;
  /// Capture rate of AMC clips, which the files do not store (CMU: 120).
  double amc_fps = 120.0;
  /// Subject height spread: overall scale standard deviation.
  double scale_sd = 0.06;
  /// Per-bone length spread (standard deviation of the factor).
  double bone_sd = 0.04;
  StageOptions stage;

  /// The stage's fields sit directly under motion.*.
  template <typename Binder>
  void bind(Binder& b) {
    b("source", source, "where motion comes from", {"procedural", "mocap", "mix"});
    b("mocap_dir", mocap_dir, "folder of .bvh / .asf+.amc clips");
    b("bvh_unit_mm", bvh_unit_mm, "millimetres per BVH unit");
    b("amc_fps", amc_fps, "capture rate of AMC clips");
    b("scale_sd", scale_sd, "subject height spread (sd of scale)");
    b("bone_sd", bone_sd, "per-bone length spread (sd of factor)");
    b("half_extent", stage.half_extent, "capture volume half-extent in x and y (mm)");
    b("facing_deg", stage.facing_deg, "favoured facing direction (deg about z, 0 faces +x)");
    b("facing_spread_deg", stage.facing_spread_deg,
      "facing spread per sequence (sd, deg); >= 180 uniform");
  }
  /// Throws mvpose::Error naming the key (relative to motion.*) that is wrong.
  void check() const;
};

/// Draws a sequence's facing (radians) from the stage's favoured direction and spread.
double draw_facing(const StageOptions& stage, Random& rng);

/// A procedural sequence: `frames` frames at `fps` of `action` by a subject of `shape`, facing
/// about `facing` (radians). Returns [frames][17] world mm.
std::vector<Joints> procedural_motion(Action action, const BodyShape& shape, int frames, double fps,
                                      double facing, const StageOptions& stage, Random& rng);

/// Direction the body faces (radians about z), from the hips: forward = (LHip - RHip) x z.
double facing_of(const Joints& joints);

/// Places a motion in the volume: turns it about z so its mean facing is `facing`, moves its
/// mean pelvis to a random point of the volume (kept inside where the path allows), and
/// re-grounds it so the lowest ankle of the whole sequence is `ankle_height` above the floor.
std::vector<Joints> place_in_volume(std::vector<Joints> frames, double facing, double ankle_height,
                                    const StageOptions& stage, Random& rng);

}  // namespace mvpose::synth
