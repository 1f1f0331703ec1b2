#pragma once

// Named joint sets and name-based mappings between them. Tools disagree on joint order
// (learnable-triangulation puts RAnkle first, mmpose the pelvis), so mvpose never maps by index.

#include <string>
#include <utility>
#include <vector>

namespace mvpose::data {

struct JointSet {
  std::string name;
  std::vector<std::string> joints;
  /// Bones as pairs of joint indices, for drawing.
  std::vector<std::pair<int, int>> bones;
  /// Index of the root joint (for root-relative MPJPE).
  int root = 0;

  int size() const { return static_cast<int>(joints.size()); }
  /// Index of a joint by name; throws mvpose::Error naming the set.
  int index_of(const std::string& joint) const;
};

/// Human3.6M's 17 joints in the order of learnable-triangulation (Iskakov et al. 2019), whose
/// labels the converter reads: RAnkle first, pelvis = 6.
const JointSet& h36m17();
/// TotalCapture's 16 evaluation joints (a subset of its 21 Vicon joints, by name).
const JointSet& totalcapture16();
/// Looks up a set by name ("h36m17", "totalcapture16"); throws mvpose::Error otherwise.
const JointSet& joint_set(const std::string& name);

/// A typical adult's length of each of the set's bones (in the order of `bones`), in millimetres:
/// Human3.6M's mean bone lengths, rounded, for h36m17 (synth::mean_body_shape's subject has
/// them); empty for a set without a table.
const std::vector<double>& typical_bone_lengths_mm(const JointSet& set);
/// Their sum; 0 for a set without a table.
double typical_skeleton_length_mm(const JointSet& set);

/// For each joint of `to`, its index in `from`; throws mvpose::Error naming missing joints.
std::vector<int> map_joints(const JointSet& from, const JointSet& to);

}  // namespace mvpose::data
