#pragma once

// Acclaim ASF (skeleton) and AMC (motion) files, as CMU's motion-capture database ships them.
// Forward kinematics follows the Acclaim convention: a bone's global rotation is
// parent · C · M · C⁻¹ (C from the bone's `axis`, M from the frame's dof values), and the bone's
// end is its start plus length · rotation · direction (direction given in the rest pose's world).

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace mvpose::synth {

struct AsfBone {
  std::string name;
  int parent = -1;  ///< index into AsfSkeleton::bones, -1 when attached to the root
  Eigen::Vector3d direction = Eigen::Vector3d::UnitY();  ///< unit vector, rest-pose world
  double length = 0.0;                                   ///< file length units
  Eigen::Matrix3d axis = Eigen::Matrix3d::Identity();    ///< C
  std::vector<std::string> dof;                          ///< "rx", "ry", "rz" in file order
};

struct AsfSkeleton {
  std::vector<AsfBone> bones;    ///< parents precede children
  double length_unit_mm = 25.4;  ///< millimetres per file length unit (25.4 / `length`)
  bool degrees = true;
  std::vector<std::string> root_order;  ///< e.g. TX TY TZ RX RY RZ
  Eigen::Matrix3d root_axis = Eigen::Matrix3d::Identity();
  int index_of(const std::string& name) const;  ///< -1 if absent
};

/// One AMC frame: the root's values and each bone's dof values, by name.
struct AmcFrame {
  std::map<std::string, std::vector<double>> values;
};

/// Parses an ASF file; errors name the file and line.
AsfSkeleton read_asf(const std::string& path);
AsfSkeleton parse_asf(const std::string& text, const std::string& origin);
/// Parses an AMC file against `skeleton` (checks bone names and value counts).
std::vector<AmcFrame> read_amc(const std::string& path, const AsfSkeleton& skeleton);
std::vector<AmcFrame> parse_amc(const std::string& text, const std::string& origin,
                                const AsfSkeleton& skeleton);

/// Forward kinematics of one frame: the root position (name "root") and each bone's END
/// position (by bone name), file units and axes.
std::map<std::string, Eigen::Vector3d> asf_positions(const AsfSkeleton& skeleton,
                                                     const AmcFrame& frame);

}  // namespace mvpose::synth
