#pragma once

// synth motion: procedural actions from a kinematic model with joint limits, and the placement of
// any motion (procedural or motion capture) in the capture volume with a favoured facing.
// Frames of a sequence are correlated like video: every angle is a smooth function of time.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/config.h"
#include "synth/body.h"
#include "synth/random.h"

namespace mvpose::synth {

/// One frame's joints [17] (h36m17 order), world mm, z up.
using Joints = std::vector<Eigen::Vector3d>;

enum class Action { kWalking, kReaching, kCrouching, kSitting, kWaving };
/// "walking" | "reaching" | "crouching" | "sitting" | "waving"; throws mvpose::Error otherwise.
Action parse_action(const std::string& name);
std::string to_string(Action action);
/// Action names as they appear in action_names (capitalised: "Walking").
std::string display_name(Action action);

/// Where actors stand and which way they face.
struct StageOptions {
  /// Capture volume half-extent in x and y around the origin (mm): pelvis paths stay inside.
  double half_extent = 1500.0;
  /// Favoured facing direction (degrees about world z; 0 faces +x).
  double facing_deg = 90.0;
  /// Spread of the facing direction per sequence (degrees, standard deviation of a normal);
  /// 180 or more gives uniform facing (PAPER.md, Hazards: real actors favour a direction).
  double facing_spread_deg = 35.0;
  void validate() const;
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
  void validate() const;
};

void declare_motion_options(core::Schema& schema, const std::string& prefix);
MotionOptions motion_options_from(const core::Config& config, const std::string& prefix);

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
