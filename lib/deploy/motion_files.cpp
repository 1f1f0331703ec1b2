#include "deploy/motion_files.h"

#include <spdlog/fmt/fmt.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <optional>
#include <ostream>
#include <sstream>

#include "core/error.h"
#include "core/io.h"
#include "core/math.h"

namespace mvpose::deploy {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Frame = std::vector<Vector3d>;  // [joints] positions

bool all_finite(const Frame& joints) {
  return std::all_of(joints.begin(), joints.end(),
                     [](const Vector3d& joint) { return joint.allFinite(); });
}

// What both formats need: frames, a rate, and joints that match the skeleton's names.
void check_motion(const MotionSequence& motion, const std::string& path) {
  const auto fail = [&](const std::string& problem) { throw Error(path + ": " + problem); };
  const data::JointSet& skeleton = motion.skeleton;
  if (skeleton.size() == 0) fail("the skeleton has no joints");
  for (const auto& name : skeleton.joints)  // both formats separate names by whitespace
    if (name.empty() ||
        std::any_of(name.begin(), name.end(), [](unsigned char c) { return std::isspace(c); }))
      fail("joint name '" + name + "' is empty or holds whitespace");
  if (motion.frames.empty()) fail("the motion has no frames");
  if (!(motion.fps > 0) || !std::isfinite(motion.fps))
    fail(fmt::format("fps must be positive, got {}", motion.fps));
  for (size_t f = 0; f < motion.frames.size(); ++f)
    if (motion.frames[f].size() != skeleton.joints.size())
      fail(fmt::format("frame {} has {} joints but skeleton '{}' has {}", f + 1,
                       motion.frames[f].size(), skeleton.name, skeleton.size()));
}

// The skeleton as a tree hanging from its root.
struct Tree {
  std::vector<int> parent;  // -1 for the root
  std::vector<std::vector<int>> children;
  std::vector<int> order;  // depth first from the root, children in bone order: the BVH's order
};

void visit(int joint, int parent, const std::vector<std::vector<int>>& neighbours, Tree* tree) {
  tree->parent[joint] = parent;
  tree->order.push_back(joint);
  for (const int next : neighbours[joint]) {
    if (next == parent || tree->parent[next] != -2) continue;  // -2: not reached yet
    tree->children[joint].push_back(next);
    visit(next, joint, neighbours, tree);
  }
}

Tree build_tree(const data::JointSet& skeleton, const std::string& path) {
  const auto fail = [&](const std::string& problem) {
    throw Error(path + ": skeleton '" + skeleton.name + "' " + problem);
  };
  const int joints = skeleton.size();
  if (skeleton.root < 0 || skeleton.root >= joints)
    fail(fmt::format("has root {}, outside its {} joints", skeleton.root, joints));
  std::vector<std::vector<int>> neighbours(joints);
  for (const auto& [a, b] : skeleton.bones) {
    if (a < 0 || b < 0 || a >= joints || b >= joints || a == b)
      fail(fmt::format("has a bad bone ({}, {})", a, b));
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  // A tree over J joints has J - 1 bones and reaches every joint; with that count, reaching
  // every joint also rules out cycles.
  if (static_cast<int>(skeleton.bones.size()) != joints - 1)
    fail(fmt::format("has {} bones; a tree over its {} joints has {}", skeleton.bones.size(),
                     joints, joints - 1));
  Tree tree{std::vector<int>(joints, -2), std::vector<std::vector<int>>(joints), {}};
  visit(skeleton.root, -1, neighbours, &tree);
  std::string unreached;
  for (int j = 0; j < joints; ++j)
    if (tree.parent[j] == -2) unreached += (unreached.empty() ? "" : ", ") + skeleton.joints[j];
  if (!unreached.empty())
    fail("does not connect " + unreached + " to its root " + skeleton.joints[skeleton.root]);
  return tree;
}

Vector3d unit_or_zero(const Vector3d& v) {
  const double norm = v.norm();
  return norm > 0 ? Vector3d(v / norm) : Vector3d::Zero();
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Each joint's offset from its parent in the rest pose (world axes, all rotations identity): the
// bone's direction in the first good frame where it has a length, its median length over the good
// frames.
std::vector<Vector3d> rest_offsets(const Tree& tree, const std::vector<const Frame*>& good) {
  std::vector<Vector3d> offsets(tree.parent.size(), Vector3d::Zero());
  for (size_t c = 0; c < offsets.size(); ++c) {
    const int p = tree.parent[c];
    if (p < 0) continue;
    std::vector<double> lengths;
    Vector3d direction = Vector3d::Zero();
    for (const Frame* frame : good) {
      const Vector3d bone = (*frame)[c] - (*frame)[p];
      lengths.push_back(bone.norm());
      if (direction.isZero(0)) direction = unit_or_zero(bone);
    }
    offsets[c] = direction * median(lengths);
  }
  return offsets;
}

// The smallest rotation taking direction `from` onto `to`; identity where either has no length.
Matrix3d swing(const Vector3d& from, const Vector3d& to) {
  if (from.isZero(0) || to.isZero(0)) return Matrix3d::Identity();
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

// Wahba's problem by Kabsch's SVD: the rotation R minimising sum |R from_i - to_i|^2, the sign of
// the last singular vector fixed so that R is no reflection. None when the vectors lie on one line
// (or are zero): the turn about that line is then undefined.
std::optional<Matrix3d> best_rotation(const std::vector<Vector3d>& from,
                                      const std::vector<Vector3d>& to) {
  Matrix3d covariance = Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) covariance += to[i] * from[i].transpose();
  const Eigen::JacobiSVD<Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vector3d& s = svd.singularValues();
  if (!(s[1] > 1e-12 * s[0])) return std::nullopt;
  Matrix3d sign = Matrix3d::Identity();
  sign(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * sign * svd.matrixV().transpose();
}

// Every joint's global rotation in one good frame: the one that turns its children's rest offsets
// onto the frame's bones. A leaf keeps its parent's.
std::vector<Matrix3d> global_rotations(const Tree& tree, const std::vector<Vector3d>& offsets,
                                       const Frame& frame) {
  std::vector<Matrix3d> rotations(tree.parent.size());
  for (const int j : tree.order) {
    const Matrix3d parent = tree.parent[j] < 0 ? Matrix3d::Identity() : rotations[tree.parent[j]];
    rotations[j] = parent;
    const auto& children = tree.children[j];
    if (children.empty()) continue;
    // The frame's bones at their rest lengths, so the fit weighs each bone as the rest pose does.
    std::vector<Vector3d> rest, now;
    for (const int c : children) {
      rest.push_back(offsets[c]);
      now.push_back(unit_or_zero(frame[c] - frame[j]) * offsets[c].norm());
    }
    if (children.size() > 1)
      if (const auto fit = best_rotation(rest, now)) {
        rotations[j] = *fit;
        continue;
      }
    // One child (or children on one line): swing the longest bone, add no twist.
    size_t k = 0;
    for (size_t i = 1; i < rest.size(); ++i)
      if (rest[i].norm() > rest[k].norm()) k = i;
    rotations[j] = swing(parent * rest[k], now[k]) * parent;
  }
  return rotations;
}

// Angles (z, x, y) in degrees with R = Rz(z) Rx(x) Ry(y): the channel order "Zrotation Xrotation
// Yrotation", composed intrinsically as synth::bvh_positions does.
Vector3d zxy_degrees(const Matrix3d& r) {
  const double cos_x = std::hypot(r(2, 0), r(2, 2));
  const double x = std::atan2(r(2, 1), cos_x);
  // At x = +-90 degrees only z + y (or z - y) is defined; z then takes it all.
  const double z = cos_x > 1e-9 ? std::atan2(-r(0, 1), r(1, 1)) : std::atan2(r(1, 0), r(0, 0));
  // y from what z and x leave, so that rounding in z near the lock is made up for in y.
  const Matrix3d rest =
      (Eigen::AngleAxisd(z, Vector3d::UnitZ()) * Eigen::AngleAxisd(x, Vector3d::UnitX()))
          .toRotationMatrix()
          .transpose() *
      r;
  const double y = std::atan2(rest(0, 2), rest(0, 0));
  return Vector3d(z, x, y) * (180.0 / core::kPi);
}

std::string number(double value) { return fmt::format("{:.8f}", value); }

void write_joint(std::ostream& out, const data::JointSet& skeleton, const Tree& tree,
                 const std::vector<Vector3d>& offsets, int joint, int depth) {
  const std::string indent(2 * depth, ' ');
  const Vector3d& offset = offsets[joint];
  out << indent << (depth == 0 ? "ROOT " : "JOINT ") << skeleton.joints[joint] << "\n"
      << indent << "{\n"
      << indent << "  OFFSET " << number(offset.x()) << " " << number(offset.y()) << " "
      << number(offset.z()) << "\n"
      << indent << "  CHANNELS " << (depth == 0 ? "6 Xposition Yposition Zposition " : "3 ")
      << "Zrotation Xrotation Yrotation\n";
  for (const int child : tree.children[joint])
    write_joint(out, skeleton, tree, offsets, child, depth + 1);
  // The leaf joint is the bone's end; its End Site adds no length.
  if (tree.children[joint].empty())
    out << indent << "  End Site\n"
        << indent << "  {\n"
        << indent << "    OFFSET 0 0 0\n"
        << indent << "  }\n";
  out << indent << "}\n";
}

}  // namespace

std::string trc_text(const MotionSequence& motion, const std::string& path) {
  check_motion(motion, path);
  const std::string unit = motion.unit.empty() ? "mm" : motion.unit;
  if (unit != "mm" && unit != "cm" && unit != "m")
    throw Error(path + ": TRC unit must be mm, cm or m, got '" + unit + "'");
  const auto& names = motion.skeleton.joints;
  const size_t frames = motion.frames.size();
  std::ostringstream out;
  out << "PathFileType\t4\t(X/Y/Z)\t" << std::filesystem::path(path).filename().string() << "\n"
      << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
         "OrigDataStartFrame\tOrigNumFrames\n"
      << fmt::format("{}\t{}\t{}\t{}\t{}\t{}\t1\t{}\n", motion.fps, motion.fps, frames,
                     names.size(), unit, motion.fps, frames);
  // Every value is followed by a tab, as OpenSim writes: its reader counts fields up to the
  // last tab, so a missing last marker still has its three (empty) fields.
  out << "Frame#\tTime\t";
  for (const auto& name : names) out << name << "\t\t\t";
  out << "\n\t\t";
  for (size_t m = 1; m <= names.size(); ++m) out << fmt::format("X{0}\tY{0}\tZ{0}\t", m);
  out << "\n\n";
  for (size_t f = 0; f < frames; ++f) {
    out << f + 1 << "\t" << fmt::format("{:.6f}", f / motion.fps) << "\t";
    for (const Vector3d& joint : motion.frames[f])
      out << (joint.allFinite()
                  ? fmt::format("{:.6f}\t{:.6f}\t{:.6f}\t", joint.x(), joint.y(), joint.z())
                  : "\t\t\t");
    out << "\n";
  }
  return out.str();
}

void write_trc(const MotionSequence& motion, const std::string& path) {
  core::write_string_atomic(path, trc_text(motion, path));
}

std::string bvh_text(const MotionSequence& motion, const std::string& path) {
  check_motion(motion, path);
  const data::JointSet& skeleton = motion.skeleton;
  const Tree tree = build_tree(skeleton, path);
  std::vector<const Frame*> good;
  for (const auto& frame : motion.frames)
    if (all_finite(frame)) good.push_back(&frame);
  if (good.empty()) throw Error(path + ": no frame has all its joints finite; BVH needs one");
  const std::vector<Vector3d> offsets = rest_offsets(tree, good);

  // One line of channel values per frame, in the hierarchy's joint order.
  const int root = skeleton.root;
  std::vector<double> values(3 + 3 * tree.order.size(), 0.0);  // the rest pose
  for (int a = 0; a < 3; ++a) values[a] = (*good.front())[root][a];
  std::vector<std::vector<double>> lines;
  for (const auto& frame : motion.frames) {
    if (all_finite(frame)) {  // otherwise hold the values of the frame before
      const std::vector<Matrix3d> rotations = global_rotations(tree, offsets, frame);
      for (int a = 0; a < 3; ++a) values[a] = frame[root][a];
      for (size_t i = 0; i < tree.order.size(); ++i) {
        const int j = tree.order[i];
        const Matrix3d parent =
            tree.parent[j] < 0 ? Matrix3d::Identity() : rotations[tree.parent[j]];
        const Vector3d angles = zxy_degrees(parent.transpose() * rotations[j]);
        for (int a = 0; a < 3; ++a) values[3 + 3 * i + a] = angles[a];
      }
    }
    lines.push_back(values);
  }

  std::ostringstream out;
  out << "HIERARCHY\n";
  write_joint(out, skeleton, tree, offsets, root, 0);
  out << "MOTION\n"
      << "Frames: " << lines.size() << "\n"
      << "Frame Time: " << number(1.0 / motion.fps) << "\n";
  for (const auto& line : lines) {
    for (size_t v = 0; v < line.size(); ++v) out << (v > 0 ? " " : "") << number(line[v]);
    out << "\n";
  }
  return out.str();
}

void write_bvh(const MotionSequence& motion, const std::string& path) {
  core::write_string_atomic(path, bvh_text(motion, path));
}

}  // namespace mvpose::deploy
