#include "synth/motion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

// A smooth random signal: a few sinusoids of slow random frequencies (0.1 to 0.8 Hz), zero mean,
// standard deviation about `amplitude`. Frames sampled from it are correlated like video.
struct SmoothNoise {
  double amplitude[3], frequency[3], phase[3];
  SmoothNoise(double amp, Random& rng) {
    for (int k = 0; k < 3; ++k) {
      amplitude[k] = amp * rng.uniform(0.4, 1.0);
      frequency[k] = rng.uniform(0.1, 0.8);
      phase[k] = rng.uniform(0.0, 2.0 * core::kPi);
    }
  }
  double operator()(double t) const {
    double v = 0;
    for (int k = 0; k < 3; ++k)
      v += amplitude[k] * std::sin(2 * core::kPi * frequency[k] * t + phase[k]);
    return v;
  }
};

// Key poses at random intervals, eased with a cosine: C1-continuous motion between targets.
struct KeyTrack {
  std::vector<double> times, values;
  KeyTrack(double duration, double min_gap, double max_gap, Random& rng,
           const std::function<double(Random&, int)>& draw) {
    double t = 0;
    for (int k = 0; t <= duration + max_gap; ++k) {
      times.push_back(t);
      values.push_back(draw(rng, k));
      t += rng.uniform(min_gap, max_gap);
    }
  }
  double operator()(double t) const {
    size_t k = 0;
    while (k + 2 < times.size() && times[k + 1] < t) ++k;
    const double s = std::clamp((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0);
    const double w = 0.5 - 0.5 * std::cos(core::kPi * s);
    return (1 - w) * values[k] + w * values[k + 1];
  }
};

// Small natural variation of every angle around the action's pattern.
struct Fidget {
  std::vector<SmoothNoise> noise;
  explicit Fidget(Random& rng, double scale) {
    for (int i = 0; i < 24; ++i) noise.emplace_back(scale, rng);
  }
  void apply(double t, PoseAngles* p) const {
    int i = 0;
    p->spine_flex += noise[i++](t);
    p->spine_side += 0.5 * noise[i++](t);
    p->spine_twist += noise[i++](t);
    p->neck_flex += noise[i++](t);
    p->neck_turn += 2.0 * noise[i++](t);
    for (int s = 0; s < 2; ++s) {
      p->hip_flex[s] += 0.5 * noise[i++](t);
      p->hip_abduct[s] += 0.3 * noise[i++](t);
      p->knee_flex[s] += 0.5 * noise[i++](t);
      p->shoulder_flex[s] += 1.5 * noise[i++](t);
      p->shoulder_abduct[s] += noise[i++](t);
      p->shoulder_twist[s] += 1.5 * noise[i++](t);
      p->elbow_flex[s] += 2.0 * noise[i++](t);
    }
  }
};

PoseAngles relaxed_stance(Random& rng) {
  PoseAngles p;
  for (int s = 0; s < 2; ++s) {
    p.hip_abduct[s] = rng.uniform(0.02, 0.12);
    p.knee_flex[s] = rng.uniform(0.02, 0.12);
    p.shoulder_abduct[s] = rng.uniform(0.08, 0.25);
    p.elbow_flex[s] = rng.uniform(0.1, 0.5);
    p.shoulder_twist[s] = rng.uniform(0.0, 0.4);
  }
  return p;
}

}  // namespace

std::string display_name(Action action) {
  std::string name = core::enum_name(action);
  name[0] = static_cast<char>(std::toupper(name[0]));
  return name;
}

void StageOptions::check() const {
  if (!(half_extent > 100.0))
    throw Error("half_extent must be above 100 mm (got " + std::to_string(half_extent) + ")");
  if (!(facing_spread_deg >= 0.0))
    throw Error("facing_spread_deg must be >= 0 (180 or more: uniform facing)");
}

void MotionOptions::check() const {
  if (source != "procedural" && source != "mocap" && source != "mix")
    throw Error("source '" + source + "' is unknown (procedural|mocap|mix)");
  if (!(bvh_unit_mm > 0) || !(amc_fps > 0))
    throw Error("bvh_unit_mm and motion.amc_fps must be positive");
  if (!(scale_sd >= 0 && scale_sd < 0.3) || !(bone_sd >= 0 && bone_sd < 0.3))
    throw Error("scale_sd and motion.bone_sd must be in [0, 0.3)");
  stage.check();
}

double draw_facing(const StageOptions& stage, Random& rng) {
  if (stage.facing_spread_deg >= 180.0) return rng.uniform(-core::kPi, core::kPi);
  return (stage.facing_deg + stage.facing_spread_deg * rng.normal()) * core::kPi / 180.0;
}

double facing_of(const Joints& joints) {
  const Eigen::Vector3d left = joints[joint::kLHip] - joints[joint::kRHip];
  const Eigen::Vector3d forward = left.cross(Eigen::Vector3d::UnitZ());
  return std::atan2(forward.y(), forward.x());
}

std::vector<Joints> procedural_motion(Action action, const BodyShape& shape, int frames, double fps,
                                      double facing, const StageOptions& stage, Random& rng) {
  if (frames <= 0 || !(fps > 0)) throw Error("procedural_motion: frames and fps must be positive");
  const double duration = frames / fps;
  const PoseAngles stance = relaxed_stance(rng);
  const Fidget fidget(rng, 0.04);
  const SmoothNoise sway_x(25.0, rng), sway_y(25.0, rng), turn(0.12, rng);
  const int side = rng.uniform() < 0.5 ? 0 : 1;  // the active arm of one-armed actions
  const Eigen::Vector2d forward(std::cos(facing), std::sin(facing));

  // Walking: the pelvis crosses the volume along the facing direction.
  const double leg = shape.bone_length[joint::kRKnee] + shape.bone_length[joint::kRAnkle];
  double cadence = rng.uniform(0.8, 1.0);  // gait cycles per second
  double speed = 1.45 * leg * cadence;     // mm/s: stride of about 1.45 leg lengths per cycle
  const double max_path = 1.6 * stage.half_extent;
  if (speed * duration > max_path) {
    cadence *= max_path / (speed * duration);
    speed = max_path / duration;
  }
  const double gait_phase = rng.uniform(0.0, 2 * core::kPi);

  const KeyTrack reach_flex(duration, 0.8, 1.8, rng,
                            [](Random& r, int k) { return k % 2 ? r.uniform(0.6, 2.4) : 0.2; });
  const KeyTrack reach_abduct(duration, 0.8, 1.8, rng,
                              [](Random& r, int) { return r.uniform(0.0, 1.2); });
  const KeyTrack reach_elbow(duration, 0.6, 1.5, rng,
                             [](Random& r, int) { return r.uniform(0.0, 1.2); });
  const KeyTrack lean(duration, 1.0, 2.0, rng, [](Random& r, int) { return r.uniform(0.0, 0.5); });
  const KeyTrack twist(duration, 1.0, 2.0, rng,
                       [](Random& r, int) { return r.uniform(-0.5, 0.5); });
  const KeyTrack depth(duration, 0.9, 1.8, rng, [](Random& r, int k) {
    return k % 2 ? r.uniform(0.6, 1.0) : r.uniform(0.0, 0.15);
  });
  const KeyTrack seat(duration, 1.2, 2.5, rng, [](Random& r, int k) {
    return k % 3 == 0 ? r.uniform(0.0, 0.1) : r.uniform(0.85, 1.0);
  });
  const double wave_rate = rng.uniform(1.5, 2.5);

  std::vector<Joints> out;
  out.reserve(frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    PoseAngles p = stance;
    Eigen::Vector2d pelvis(sway_x(t), sway_y(t));
    p.yaw = facing + turn(t);
    switch (action) {
      case Action::kWalking: {
        const double phi = 2 * core::kPi * cadence * t + gait_phase;
        for (int s = 0; s < 2; ++s) {
          const double q = phi + (s == 0 ? 0.0 : core::kPi);
          p.hip_flex[s] = 0.1 + 0.38 * std::sin(q);
          p.knee_flex[s] = 0.12 + 0.55 * std::pow(std::max(0.0, std::sin(q + 1.1)), 2.0);
          p.shoulder_flex[s] = -0.3 * std::sin(q);
          p.elbow_flex[s] += 0.15 + 0.15 * std::sin(q + 0.3);
        }
        p.spine_flex += 0.08;
        p.yaw = facing + 0.3 * turn(t);
        pelvis = forward * speed * (t - 0.5 * duration) + 0.2 * pelvis;
        break;
      }
      case Action::kReaching: {
        p.shoulder_flex[side] = reach_flex(t);
        p.shoulder_abduct[side] = reach_abduct(t);
        p.elbow_flex[side] = reach_elbow(t);
        p.spine_flex += lean(t) * std::min(1.0, reach_flex(t));
        p.spine_twist += twist(t);
        p.knee_flex[0] += 0.2 * lean(t);
        p.knee_flex[1] += 0.2 * lean(t);
        break;
      }
      case Action::kCrouching: {
        const double d = depth(t);
        for (int s = 0; s < 2; ++s) {
          p.hip_flex[s] = 1.9 * d;
          p.knee_flex[s] = 2.3 * d;
          p.hip_abduct[s] += 0.2 * d;
          p.shoulder_flex[s] = 0.2 + 0.9 * d;
        }
        p.spine_flex += 0.5 * d;
        break;
      }
      case Action::kSitting: {
        const double d = seat(t);
        for (int s = 0; s < 2; ++s) {
          p.hip_flex[s] = 1.5 * d;
          p.knee_flex[s] = 1.5 * d;
          p.shoulder_flex[s] = 0.5 * d;
          p.elbow_flex[s] = 0.3 + 0.6 * d;
        }
        p.spine_flex += lean(t) * 0.6 - 0.1 * d;
        break;
      }
      case Action::kWaving: {
        p.shoulder_abduct[side] = 2.2 + 0.2 * std::sin(0.7 * t);
        p.shoulder_flex[side] = 0.4;
        p.shoulder_twist[side] = -0.3;
        p.elbow_flex[side] = 0.7 + 0.45 * std::sin(2 * core::kPi * wave_rate * t);
        p.neck_turn += twist(t);
        break;
      }
    }
    fidget.apply(t, &p);
    p = clamp_to_limits(p);
    out.push_back(forward_kinematics(shape, p, Eigen::Vector3d(pelvis.x(), pelvis.y(), 0), true));
  }
  return out;
}

std::vector<Joints> place_in_volume(std::vector<Joints> frames, double facing, double ankle_height,
                                    const StageOptions& stage, Random& rng) {
  if (frames.empty()) return frames;
  // Mean facing over the sequence (circular mean).
  double c = 0, s = 0;
  Eigen::Vector2d mean_xy = Eigen::Vector2d::Zero();
  for (const auto& frame : frames) {
    const double a = facing_of(frame);
    c += std::cos(a);
    s += std::sin(a);
    mean_xy += frame[joint::kPelvis].head<2>();
  }
  mean_xy /= static_cast<double>(frames.size());
  const double turn = facing - std::atan2(s, c);
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  double lowest = 1e18;
  for (auto& frame : frames) {
    for (auto& p : frame) {
      p.head<2>() -= mean_xy;
      p = rz * p;
    }
    lo = lo.cwiseMin(frame[joint::kPelvis].head<2>());
    hi = hi.cwiseMax(frame[joint::kPelvis].head<2>());
    lowest = std::min({lowest, frame[joint::kRAnkle].z(), frame[joint::kLAnkle].z()});
  }
  // A random centre for which the whole pelvis path stays inside the volume (or the middle when
  // the path is wider than the volume).
  Eigen::Vector3d shift(0, 0, ankle_height - lowest);
  for (int a = 0; a < 2; ++a) {
    const double min_c = -stage.half_extent - lo[a], max_c = stage.half_extent - hi[a];
    shift[a] = min_c <= max_c ? rng.uniform(min_c, max_c) : 0.5 * (min_c + max_c);
  }
  for (auto& frame : frames)
    for (auto& p : frame) p += shift;
  return frames;
}

}  // namespace mvpose::synth
