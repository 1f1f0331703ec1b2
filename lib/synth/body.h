#pragma once

// synth::Body: the 17-joint Human3.6M skeleton (data::h36m17 order) as a kinematic tree with
// per-subject bone lengths and joint angles, and the per-subject look (clothing, thickness) the
// renderer draws. World frame: z up, millimetres, the floor at z = 0.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/random.h"

namespace mvpose::synth {

/// Every draw of the generator comes from a keyed stream.
using core::Random;

/// h36m17 joint indices (lib/data/joints.h order); the kinematic code names joints by these.
namespace joint {
constexpr int kRAnkle = 0, kRKnee = 1, kRHip = 2, kLHip = 3, kLKnee = 4, kLAnkle = 5, kPelvis = 6,
              kSpine = 7, kThorax = 8, kHeadTop = 9, kRWrist = 10, kRElbow = 11, kRShoulder = 12,
              kLShoulder = 13, kLElbow = 14, kLWrist = 15, kNose = 16;
constexpr int kCount = 17;
}  // namespace joint

/// For each h36m17 joint, its parent in the kinematic tree (-1 for the pelvis).
const std::array<int, joint::kCount>& joint_parents();

/// A subject's skeleton: the length of the bone from each joint's parent to it (mm).
struct BodyShape {
  /// Bone length from joint_parents()[j] to j, mm (0 for the pelvis).
  std::array<double, joint::kCount> bone_length{};
  /// Height of the ankle joint above the sole (mm): where the feet meet the floor.
  double ankle_height = 80.0;
};

/// An adult of average proportions: data::typical_bone_lengths_mm, Human3.6M's mean bones.
BodyShape mean_body_shape();
/// A subject: overall scale ~ N(1, scale_sd) and each bone (left and right together) ~ N(1,
/// bone_sd).
BodyShape random_body_shape(uint64_t seed, double scale_sd = 0.06, double bone_sd = 0.04);

/// Joint angles in radians. Flexion is forward for hips/shoulders/spine, bending for knees/elbows.
struct PoseAngles {
  double yaw = 0.0;                    ///< facing: rotation of the body about world z (0 faces +x)
  double spine_flex = 0.0;             ///< torso bent forward
  double spine_side = 0.0;             ///< torso bent to the left
  double spine_twist = 0.0;            ///< upper torso turned to the left
  double neck_flex = 0.0;              ///< head bent forward
  double neck_turn = 0.0;              ///< head turned to the left
  std::array<double, 2> hip_flex{};    ///< [right, left] thigh raised forward
  std::array<double, 2> hip_abduct{};  ///< [right, left] thigh moved outward
  std::array<double, 2> knee_flex{};   ///< [right, left] knee bent
  std::array<double, 2> shoulder_flex{};    ///< [right, left] arm raised forward
  std::array<double, 2> shoulder_abduct{};  ///< [right, left] arm raised sideways
  std::array<double, 2> shoulder_twist{};   ///< [right, left] humeral rotation (inward positive)
  std::array<double, 2> elbow_flex{};       ///< [right, left] elbow bent
};

/// Clamps every angle to the human range of motion (joint limits).
PoseAngles clamp_to_limits(const PoseAngles& pose);

/// Forward kinematics: joints [17] in world mm with the pelvis at `pelvis` (x, y free; z is set
/// so that the lower ankle sits `ankle_height` above the floor when `ground` is true).
std::vector<Eigen::Vector3d> forward_kinematics(const BodyShape& shape, const PoseAngles& pose,
                                                const Eigen::Vector3d& pelvis, bool ground = true);

/// Keeps each bone's direction from `joints` and gives it `shape`'s length, from the pelvis
/// outwards (how a motion-capture clip is worn by a synthetic subject). joints: [17] world mm.
std::vector<Eigen::Vector3d> retarget(const std::vector<Eigen::Vector3d>& joints,
                                      const BodyShape& shape);

/// How a subject looks: per-subject clothing, not per-limb colours: left and right limbs differ
/// only subtly, as on real people, so that the network must learn which is which from the body.
struct Appearance {
  std::array<double, 3> top_bgr{};     ///< shirt colour (torso and upper arms)
  std::array<double, 3> bottom_bgr{};  ///< trousers colour (legs)
  std::array<double, 3> skin_bgr{};    ///< head, forearms and hands
  /// Left/right brightness difference (fraction); small by default, as in real clothing.
  double left_right_contrast = 0.04;
  int top_pattern = 0;               ///< 0 plain, 1 stripes, 2 checks, 3 speckle
  int bottom_pattern = 0;            ///< same choices
  double pattern_period = 14.0;      ///< pattern period in pixels at 1000 px image width
  double thickness = 1.0;            ///< limb radius multiplier (per subject build)
  bool long_sleeves = true;          ///< forearms in the shirt's colour rather than skin
  std::array<double, 3> shoe_bgr{};  ///< shoes
  uint64_t texture_seed = 0;         ///< seeds the speckle texture
};

/// How limb colours are chosen.
enum class LimbColourMode {
  kClothing,  ///< per-subject clothing, left and right nearly alike (default, realistic)
  kPerLimb,   ///< a distinct colour per limb (easy: for ablations only)
};
constexpr core::EnumName<LimbColourMode> kLimbColourModeNames[] = {
    {LimbColourMode::kClothing, "clothing"}, {LimbColourMode::kPerLimb, "per_limb"}};
constexpr const auto& enum_names(LimbColourMode) { return kLimbColourModeNames; }

Appearance random_appearance(uint64_t seed, double left_right_contrast);

}  // namespace mvpose::synth
