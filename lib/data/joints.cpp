#include "data/joints.h"

#include "core/error.h"

namespace mvpose::data {

int JointSet::index_of(const std::string& joint) const {
  for (int i = 0; i < size(); ++i)
    if (joints[i] == joint) return i;
  throw Error("joint '" + joint + "' is not in joint set '" + name + "'");
}

const JointSet& h36m17() {
  static const JointSet set{
      "h36m17",
      {"RAnkle", "RKnee", "RHip", "LHip", "LKnee", "LAnkle", "Pelvis", "Spine", "Thorax", "HeadTop",
       "RWrist", "RElbow", "RShoulder", "LShoulder", "LElbow", "LWrist", "Nose"},
      {{0, 1},
       {1, 2},
       {2, 6},
       {6, 3},
       {3, 4},
       {4, 5},
       {6, 7},
       {7, 8},
       {8, 16},
       {16, 9},
       {8, 12},
       {12, 11},
       {11, 10},
       {8, 13},
       {13, 14},
       {14, 15}},
      6};
  return set;
}

const JointSet& totalcapture16() {
  static const JointSet set{"totalcapture16",
                            {"Hips", "RightUpLeg", "RightLeg", "RightFoot", "LeftUpLeg", "LeftLeg",
                             "LeftFoot", "Spine", "Neck", "Head", "LeftArm", "LeftForeArm",
                             "LeftHand", "RightArm", "RightForeArm", "RightHand"},
                            {{0, 1},
                             {1, 2},
                             {2, 3},
                             {0, 4},
                             {4, 5},
                             {5, 6},
                             {0, 7},
                             {7, 8},
                             {8, 9},
                             {8, 10},
                             {10, 11},
                             {11, 12},
                             {8, 13},
                             {13, 14},
                             {14, 15}},
                            0};
  return set;
}

const JointSet& joint_set(const std::string& name) {
  if (name == "h36m17") return h36m17();
  if (name == "totalcapture16") return totalcapture16();
  throw Error("unknown joint set '" + name + "' (h36m17|totalcapture16)");
}

const std::vector<double>& typical_bone_lengths_mm(const JointSet& set) {
  // In the order of h36m17's bones: the right leg from the ankle (shin, thigh, hip), the left leg
  // from the hip, spine, thorax to nose, nose to head top, then each arm from the shoulder.
  static const std::vector<double> h36m = {454, 442, 132, 132, 442, 454, 233, 257,
                                           121, 115, 151, 278, 252, 151, 278, 252};
  static const std::vector<double> none;
  return set.name == "h36m17" ? h36m : none;
}

double typical_skeleton_length_mm(const JointSet& set) {
  double total = 0.0;
  for (const double length : typical_bone_lengths_mm(set)) total += length;
  return total;
}

std::vector<int> map_joints(const JointSet& from, const JointSet& to) {
  std::vector<int> indices;
  std::string missing;
  for (const auto& joint : to.joints) {
    int found = -1;
    for (int i = 0; i < from.size(); ++i)
      if (from.joints[i] == joint) found = i;
    if (found < 0) missing += (missing.empty() ? "" : ", ") + joint;
    indices.push_back(found);
  }
  if (!missing.empty())
    throw Error("joint set '" + from.name + "' lacks joints of '" + to.name + "': " + missing);
  return indices;
}

}  // namespace mvpose::data
