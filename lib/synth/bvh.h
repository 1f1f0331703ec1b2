#pragma once

// BVH motion files (Biovision hierarchy): a joint tree with offsets and per-joint rotation
// channels, then one line of channel values per frame. Positions come from forward kinematics.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvpose::synth {

struct BvhJoint {
  std::string name;  ///< joint name; an End Site is named "<parent>_End"
  int parent = -1;   ///< index into BvhMotion::joints, -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< from the parent, file units
  /// Channel names in file order ("Xposition", "Zrotation", ...); empty for End Sites.
  std::vector<std::string> channels;
  int first_channel = 0;  ///< index of the first channel in a frame's values
};

struct BvhMotion {
  std::vector<BvhJoint> joints;  ///< parents precede children
  double frame_time = 0.0;       ///< seconds per frame
  int channel_count = 0;
  /// [frames][channel_count] channel values (rotations in degrees).
  std::vector<std::vector<double>> frames;
};

/// Parses a BVH file (CRLF or LF). Errors name the file and line.
BvhMotion read_bvh(const std::string& path);
/// Parses BVH text; `origin` names it in errors.
BvhMotion parse_bvh(const std::string& text, const std::string& origin);

/// Forward kinematics of one frame: every joint's position [joints] in file units and axes.
/// A joint's local transform is its offset (plus position channels) followed by its rotation
/// channels composed in file order (intrinsic), e.g. "Zrotation Xrotation Yrotation" gives
/// R = Rz Rx Ry.
std::vector<Eigen::Vector3d> bvh_positions(const BvhMotion& motion, int frame);

}  // namespace mvpose::synth
