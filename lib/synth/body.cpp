#include "synth/body.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "data/joints.h"

namespace mvpose::synth {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }
Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }
Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

double clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// Bones that come in left/right pairs share one random factor so a subject stays symmetric.
int symmetric_partner(int j) {
  using namespace joint;
  switch (j) {
    case kRAnkle:
      return kLAnkle;
    case kRKnee:
      return kLKnee;
    case kRHip:
      return kLHip;
    case kRWrist:
      return kLWrist;
    case kRElbow:
      return kLElbow;
    case kRShoulder:
      return kLShoulder;
    case kLAnkle:
      return kRAnkle;
    case kLKnee:
      return kRKnee;
    case kLHip:
      return kRHip;
    case kLWrist:
      return kRWrist;
    case kLElbow:
      return kRElbow;
    case kLShoulder:
      return kRShoulder;
    default:
      return j;
  }
}

std::array<double, 3> hsv_to_bgr(double h, double s, double v) {
  const double c = v * s;
  const double hp = std::fmod(h, 360.0) / 60.0;
  const double x = c * (1.0 - std::fabs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (hp < 1)
    r = c, g = x;
  else if (hp < 2)
    r = x, g = c;
  else if (hp < 3)
    g = c, b = x;
  else if (hp < 4)
    g = x, b = c;
  else if (hp < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = v - c;
  return {255.0 * (b + m), 255.0 * (g + m), 255.0 * (r + m)};
}

}  // namespace

const std::array<int, joint::kCount>& joint_parents() {
  using namespace joint;
  static const std::array<int, kCount> parents = [] {
    std::array<int, kCount> p{};
    p[kPelvis] = -1;
    p[kRHip] = kPelvis, p[kRKnee] = kRHip, p[kRAnkle] = kRKnee;
    p[kLHip] = kPelvis, p[kLKnee] = kLHip, p[kLAnkle] = kLKnee;
    p[kSpine] = kPelvis, p[kThorax] = kSpine, p[kNose] = kThorax, p[kHeadTop] = kNose;
    p[kRShoulder] = kThorax, p[kRElbow] = kRShoulder, p[kRWrist] = kRElbow;
    p[kLShoulder] = kThorax, p[kLElbow] = kLShoulder, p[kLWrist] = kLElbow;
    return p;
  }();
  return parents;
}

BodyShape mean_body_shape() {
  // data's typical bone lengths, each set on the bone's end away from the pelvis.
  const auto& set = data::h36m17();
  const auto& lengths = data::typical_bone_lengths_mm(set);
  const auto& parents = joint_parents();
  BodyShape shape;
  for (size_t i = 0; i < set.bones.size(); ++i) {
    const auto [a, b] = set.bones[i];
    shape.bone_length[parents[a] == b ? a : b] = lengths[i];
  }
  return shape;
}

BodyShape random_body_shape(uint64_t seed, double scale_sd, double bone_sd) {
  Random rng(seed);
  BodyShape shape = mean_body_shape();
  const double scale = clamp(rng.normal(1.0, scale_sd), 0.8, 1.2);
  std::array<double, joint::kCount> factor{};
  for (int j = 0; j < joint::kCount; ++j) {
    const int partner = symmetric_partner(j);
    factor[j] = partner < j ? factor[partner] : clamp(rng.normal(1.0, bone_sd), 0.85, 1.15);
  }
  for (int j = 0; j < joint::kCount; ++j) shape.bone_length[j] *= scale * factor[j];
  shape.ankle_height = 80.0 * scale;
  return shape;
}

PoseAngles clamp_to_limits(const PoseAngles& p) {
  PoseAngles c = p;
  c.spine_flex = clamp(p.spine_flex, -0.35, 1.4);
  c.spine_side = clamp(p.spine_side, -0.5, 0.5);
  c.spine_twist = clamp(p.spine_twist, -0.8, 0.8);
  c.neck_flex = clamp(p.neck_flex, -0.6, 0.8);
  c.neck_turn = clamp(p.neck_turn, -1.2, 1.2);
  for (int s = 0; s < 2; ++s) {
    c.hip_flex[s] = clamp(p.hip_flex[s], -0.5, 2.1);
    c.hip_abduct[s] = clamp(p.hip_abduct[s], -0.3, 0.8);
    c.knee_flex[s] = clamp(p.knee_flex[s], 0.0, 2.5);
    c.shoulder_flex[s] = clamp(p.shoulder_flex[s], -0.8, 3.0);
    c.shoulder_abduct[s] = clamp(p.shoulder_abduct[s], -0.2, 2.6);
    c.shoulder_twist[s] = clamp(p.shoulder_twist[s], -0.8, 1.2);
    c.elbow_flex[s] = clamp(p.elbow_flex[s], 0.0, 2.5);
  }
  return c;
}

std::vector<Vector3d> forward_kinematics(const BodyShape& shape, const PoseAngles& pose,
                                         const Vector3d& pelvis, bool ground) {
  using namespace joint;
  const auto& l = shape.bone_length;
  std::vector<Vector3d> x(kCount, Vector3d::Zero());
  // Body frame: x forward, y to the left, z up; yaw turns it about world z.
  const Matrix3d body = rot_z(pose.yaw);
  const Matrix3d lower = body * rot_y(0.5 * pose.spine_flex) * rot_x(-0.5 * pose.spine_side);
  const Matrix3d upper = lower * rot_z(pose.spine_twist) * rot_y(0.5 * pose.spine_flex) *
                         rot_x(-0.5 * pose.spine_side);
  x[kPelvis] = pelvis;
  x[kSpine] = x[kPelvis] + lower * Vector3d(0, 0, l[kSpine]);
  x[kThorax] = x[kSpine] + upper * Vector3d(0, 0, l[kThorax]);
  const Matrix3d head = upper * rot_z(pose.neck_turn) * rot_y(pose.neck_flex);
  x[kNose] = x[kThorax] + head * (l[kNose] * Vector3d(0.25, 0, 0.97).normalized());
  x[kHeadTop] = x[kNose] + head * (l[kHeadTop] * Vector3d(-0.2, 0, 0.98).normalized());

  // side 0 = right (-y), 1 = left (+y).
  const int hips[2] = {kRHip, kLHip}, knees[2] = {kRKnee, kLKnee}, ankles[2] = {kRAnkle, kLAnkle};
  const int shoulders[2] = {kRShoulder, kLShoulder}, elbows[2] = {kRElbow, kLElbow},
            wrists[2] = {kRWrist, kLWrist};
  for (int s = 0; s < 2; ++s) {
    const double side = s == 0 ? -1.0 : 1.0;
    x[hips[s]] = x[kPelvis] + body * Vector3d(0, side * l[hips[s]], 0);
    const Matrix3d thigh = body * rot_y(-pose.hip_flex[s]) * rot_x(side * pose.hip_abduct[s]);
    x[knees[s]] = x[hips[s]] + thigh * Vector3d(0, 0, -l[knees[s]]);
    const Matrix3d shin = thigh * rot_y(pose.knee_flex[s]);
    x[ankles[s]] = x[knees[s]] + shin * Vector3d(0, 0, -l[ankles[s]]);

    x[shoulders[s]] =
        x[kThorax] + upper * (l[shoulders[s]] * Vector3d(0, side, -0.15).normalized());
    const Matrix3d arm = upper * rot_y(-pose.shoulder_flex[s]) *
                         rot_x(side * pose.shoulder_abduct[s]) *
                         rot_z(-side * pose.shoulder_twist[s]);
    x[elbows[s]] = x[shoulders[s]] + arm * Vector3d(0, 0, -l[elbows[s]]);
    const Matrix3d forearm = arm * rot_y(-pose.elbow_flex[s]);
    x[wrists[s]] = x[elbows[s]] + forearm * Vector3d(0, 0, -l[wrists[s]]);
  }
  if (ground) {
    const double lowest = std::min(x[kRAnkle].z(), x[kLAnkle].z());
    const double shift = shape.ankle_height - lowest;
    for (auto& p : x) p.z() += shift;
  }
  return x;
}

std::vector<Vector3d> retarget(const std::vector<Vector3d>& joints, const BodyShape& shape) {
  if (joints.size() != static_cast<size_t>(joint::kCount))
    throw Error("retarget: expected 17 joints (h36m17), got " + std::to_string(joints.size()));
  const auto& parents = joint_parents();
  std::vector<Vector3d> out(joints.size());
  std::vector<bool> done(joints.size(), false);
  out[joint::kPelvis] = joints[joint::kPelvis];
  done[joint::kPelvis] = true;
  // Parents precede children after at most kCount sweeps (the tree is shallow).
  for (int sweep = 0; sweep < joint::kCount; ++sweep) {
    for (int j = 0; j < joint::kCount; ++j) {
      const int p = parents[j];
      if (done[j] || p < 0 || !done[p]) continue;
      Vector3d direction = joints[j] - joints[p];
      const double norm = direction.norm();
      direction = norm > 1e-9 ? Vector3d(direction / norm) : Vector3d(0, 0, 1);
      out[j] = out[p] + shape.bone_length[j] * direction;
      done[j] = true;
    }
  }
  return out;
}

Appearance random_appearance(uint64_t seed, double left_right_contrast) {
  Random rng(seed);
  Appearance a;
  // Clothing: muted colours, often dark or grey, like real people in a lab.
  const auto garment = [&rng]() {
    const double h = rng.uniform(0.0, 360.0);
    const double s = rng.uniform() < 0.4 ? rng.uniform(0.0, 0.15) : rng.uniform(0.2, 0.7);
    const double v = rng.uniform(0.2, 0.85);
    return hsv_to_bgr(h, s, v);
  };
  a.top_bgr = garment();
  a.bottom_bgr = garment();
  a.skin_bgr = hsv_to_bgr(rng.uniform(15.0, 35.0), rng.uniform(0.25, 0.6), rng.uniform(0.35, 0.9));
  a.left_right_contrast = left_right_contrast;
  a.top_pattern = static_cast<int>(rng.integer(0, 3));
  a.bottom_pattern = rng.uniform() < 0.6 ? 0 : static_cast<int>(rng.integer(1, 3));
  a.pattern_period = rng.uniform(8.0, 24.0);
  a.thickness = rng.uniform(0.9, 1.2);
  a.long_sleeves = rng.uniform() < 0.6;
  a.shoe_bgr = hsv_to_bgr(rng.uniform(0.0, 360.0), rng.uniform(0.0, 0.3), rng.uniform(0.1, 0.5));
  a.texture_seed = rng.next();
  return a;
}

}  // namespace mvpose::synth
