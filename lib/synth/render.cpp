#include "synth/render.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

using Eigen::Vector3d;

// A tapered capsule (two spheres and the cone between them); a sphere when a == b.
struct Primitive {
  Vector3d a, b;
  double ra = 50, rb = 50;
  std::array<double, 3> bgr{};
  int pattern = 0;  // 0 plain, 1 stripes, 2 checks, 3 speckle
  double period_mm = 40.0;
  uint64_t seed = 0;
  std::vector<int> joints;  // h36m17 joints this primitive belongs to
  int occluder = -1;        // index of the occluder it draws, -1 for the body
};

// Largest normalised image radius (x/z, y/z) projected: a little beyond the image corner, where
// real lens polynomials are still monotonic.
double radius_limit(const geometry::Camera& camera) {
  const double x = std::max(camera.K(0, 2), camera.width - camera.K(0, 2)) / camera.K(0, 0);
  const double y = std::max(camera.K(1, 2), camera.height - camera.K(1, 2)) / camera.K(1, 1);
  return 1.5 * std::hypot(x, y);
}

// Projects world points [3, N] WITH the camera's distortion; points behind the camera or beyond
// radius_limit() are dropped. Returns the number kept.
int project(const geometry::Camera& camera, const Eigen::Matrix3Xd& world,
            std::vector<cv::Point2f>* pixels) {
  pixels->clear();
  const double limit = radius_limit(camera);
  Eigen::Matrix3Xd kept(3, world.cols());
  int n = 0;
  for (int i = 0; i < world.cols(); ++i) {
    const Vector3d c = camera.R * world.col(i) + camera.t;
    if (c.z() < 50.0 || std::hypot(c.x() / c.z(), c.y() / c.z()) > limit) continue;
    kept.col(n++) = world.col(i);
  }
  if (n == 0) return 0;
  const Eigen::Matrix2Xd uv = camera.project(kept.leftCols(n), true);
  for (int i = 0; i < n; ++i)
    pixels->emplace_back(static_cast<float>(uv(0, i)), static_cast<float>(uv(1, i)));
  return n;
}

// Surface samples of a capsule whose radii are scaled by `scale`: rings along the axis and two
// hemispherical caps, enough that the convex hull of their projection is its silhouette.
Eigen::Matrix3Xd capsule_points(const Primitive& p, double scale) {
  Vector3d d = p.b - p.a;
  const double length = d.norm();
  d = length > 1e-6 ? Vector3d(d / length) : Vector3d::UnitZ();
  Vector3d u = d.cross(Vector3d::UnitZ());
  if (u.norm() < 1e-3) u = d.cross(Vector3d::UnitX());
  u.normalize();
  const Vector3d v = d.cross(u);
  constexpr int kRing = 16, kAlong = 4;
  const double lat[2] = {0.45 * core::kPi / 2, 0.85 * core::kPi / 2};
  Eigen::Matrix3Xd out(3, kRing * (kAlong + 4) + 2);
  int n = 0;
  for (int k = 0; k < kRing; ++k) {
    const double angle = 2 * core::kPi * k / kRing;
    const Vector3d radial = std::cos(angle) * u + std::sin(angle) * v;
    for (int s = 0; s < kAlong; ++s) {
      const double w = static_cast<double>(s) / (kAlong - 1);
      const double r = scale * ((1 - w) * p.ra + w * p.rb);
      out.col(n++) = p.a + w * (p.b - p.a) + r * radial;
    }
    for (double phi : lat) {
      out.col(n++) = p.a + scale * p.ra * (std::cos(phi) * radial - std::sin(phi) * d);
      out.col(n++) = p.b + scale * p.rb * (std::cos(phi) * radial + std::sin(phi) * d);
    }
  }
  out.col(n++) = p.a - scale * p.ra * d;
  out.col(n++) = p.b + scale * p.rb * d;
  return out.leftCols(n);
}

double hash01(int64_t x, int64_t y, uint64_t seed) {
  Random r(seed ^ (static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ull) ^
           (static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4Full));
  return r.uniform();
}

struct Buffers {
  cv::Mat image;  // CV_8UC3
  cv::Mat ids;    // CV_16U: 0 background, 1 + primitive index
  cv::Mat depth;  // CV_32F: camera depth of the front-most primitive
};

// Draws a capsule: nested silhouettes give it cylinder-like shading (brighter towards the light),
// and the clothing pattern is anchored to the limb's projected axis so it moves with the limb.
void draw_capsule(const geometry::Camera& camera, const Primitive& p, int id, double depth,
                  Buffers* out) {
  std::vector<cv::Point2f> outer;
  if (project(camera, capsule_points(p, 1.0), &outer) < 3) return;
  std::vector<cv::Point2f> hull;
  cv::convexHull(outer, hull);
  const cv::Rect image_rect(0, 0, out->image.cols, out->image.rows);
  const cv::Rect roi = cv::boundingRect(hull) & image_rect;
  if (roi.area() <= 0) return;

  const double focal = camera.K(0, 0);
  const double radius_px = focal * 0.5 * (p.ra + p.rb) / depth;
  constexpr int kLayers = 4;
  const double scales[kLayers] = {1.0, 0.78, 0.55, 0.32};
  const double shades[kLayers + 1] = {0.0, 0.5, 0.68, 0.84, 1.0};
  cv::Mat layers = cv::Mat::zeros(roi.size(), CV_8U);
  for (int k = 0; k < kLayers; ++k) {
    std::vector<cv::Point2f> points;
    if (k == 0) {
      points = outer;
    } else if (project(camera, capsule_points(p, scales[k]), &points) < 3) {
      continue;
    }
    // Light from the upper left of the image: inner layers shift towards it.
    const cv::Point2f shift(static_cast<float>(-0.35 * (1 - scales[k]) * radius_px - roi.x),
                            static_cast<float>(-0.45 * (1 - scales[k]) * radius_px - roi.y));
    std::vector<cv::Point2f> layer_hull;
    cv::convexHull(points, layer_hull);
    std::vector<cv::Point> polygon;
    for (const auto& q : layer_hull)
      polygon.emplace_back(cv::Point(cvRound(q.x + shift.x), cvRound(q.y + shift.y)));
    cv::fillConvexPoly(layers, polygon, cv::Scalar(k + 1));
  }
  // Pattern coordinates: along and across the projected axis, in pattern periods.
  std::vector<cv::Point2f> ends;
  Eigen::Matrix3Xd axis(3, 2);
  axis << p.a, p.b;
  cv::Point2f origin(static_cast<float>(roi.x), static_cast<float>(roi.y)), along(1, 0);
  if (project(camera, axis, &ends) == 2) {
    origin = ends[0];
    const cv::Point2f d = ends[1] - ends[0];
    const float n = std::hypot(d.x, d.y);
    if (n > 1e-3f) along = d / n;
  }
  const double period_px = std::max(3.0, focal * p.period_mm / depth);
  for (int y = 0; y < roi.height; ++y) {
    const uint8_t* layer = layers.ptr<uint8_t>(y);
    cv::Vec3b* pixel = out->image.ptr<cv::Vec3b>(roi.y + y) + roi.x;
    uint16_t* ids = out->ids.ptr<uint16_t>(roi.y + y) + roi.x;
    float* depths = out->depth.ptr<float>(roi.y + y) + roi.x;
    for (int x = 0; x < roi.width; ++x) {
      if (layer[x] == 0) continue;
      const float dx = static_cast<float>(roi.x + x) - origin.x;
      const float dy = static_cast<float>(roi.y + y) - origin.y;
      const double w = (dx * along.x + dy * along.y) / period_px;
      const double q = (-dx * along.y + dy * along.x) / period_px;
      double pattern = 1.0;
      if (p.pattern == 1) pattern = w - std::floor(w) < 0.5 ? 1.0 : 0.7;
      if (p.pattern == 2)
        pattern = (static_cast<int64_t>(std::floor(w) + std::floor(q)) & 1) ? 0.72 : 1.0;
      if (p.pattern == 3)
        pattern = 0.8 + 0.35 * hash01(static_cast<int64_t>(std::floor(3 * w)),
                                      static_cast<int64_t>(std::floor(3 * q)), p.seed);
      const double gain = shades[layer[x]] * pattern;
      for (int c = 0; c < 3; ++c) pixel[x][c] = cv::saturate_cast<uint8_t>(p.bgr[c] * gain + 12.0);
      ids[x] = static_cast<uint16_t>(id + 1);
      depths[x] = static_cast<float>(depth);
    }
  }
}

void draw_box(const geometry::Camera& camera, const Occluder& box, int id, double depth,
              Buffers* out) {
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(box.yaw, Vector3d::UnitZ()).toRotationMatrix();
  const Vector3d half(0.5 * box.size.x(), 0.5 * box.size.y(), 0.5 * box.size.z());
  const Vector3d centre = box.centre + Vector3d(0, 0, half.z());
  const Vector3d eye = camera.centre();
  const Vector3d light = Vector3d(0.3, -0.4, 0.85).normalized();
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      const Vector3d normal = rz * (sign * Vector3d::Unit(axis));
      const Vector3d face = centre + normal * half[axis];
      if (normal.dot(eye - face) <= 0) continue;
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      // The face as a grid of small quads: distortion bends its edges, and a face that reaches
      // beyond the field of view still draws the part inside it.
      const double gain = 0.55 + 0.45 * std::max(0.0, normal.dot(light));
      const cv::Scalar colour(box.bgr[0] * gain, box.bgr[1] * gain, box.bgr[2] * gain);
      constexpr int kCells = 6;
      for (int i = 0; i < kCells; ++i) {
        for (int k = 0; k < kCells; ++k) {
          Eigen::Matrix3Xd corners(3, 4);
          const double s1[4] = {0, 1, 1, 0}, s2[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            const double a = -1 + 2.0 * (i + s1[c]) / kCells, b = -1 + 2.0 * (k + s2[c]) / kCells;
            corners.col(c) =
                face + rz * (a * half[a1] * Vector3d::Unit(a1) + b * half[a2] * Vector3d::Unit(a2));
          }
          std::vector<cv::Point2f> pixels;
          if (project(camera, corners, &pixels) != 4) continue;
          std::vector<cv::Point> polygon;
          for (const auto& q : pixels) polygon.emplace_back(cvRound(q.x), cvRound(q.y));
          cv::fillConvexPoly(out->image, polygon, colour);
          cv::fillConvexPoly(out->ids, polygon, cv::Scalar(id + 1));
          cv::fillConvexPoly(out->depth, polygon, cv::Scalar(depth));
        }
      }
    }
  }
}

std::array<double, 3> scaled(const std::array<double, 3>& bgr, double gain) {
  return {bgr[0] * gain, bgr[1] * gain, bgr[2] * gain};
}

std::vector<Primitive> body_primitives(const Joints& x, const Appearance& look, LimbColourMode mode,
                                       double thickness) {
  using namespace joint;
  const double t = thickness * look.thickness;
  const double lr = look.left_right_contrast;
  const Vector3d up = x[kThorax] - x[kPelvis];
  const Vector3d left = x[kLHip] - x[kRHip];
  Vector3d forward = left.cross(Vector3d::UnitZ());
  forward = forward.norm() > 1e-6 ? Vector3d(forward.normalized()) : Vector3d::UnitX();
  std::vector<Primitive> parts;
  const auto add = [&](Vector3d a, Vector3d b, double ra, double rb, std::array<double, 3> bgr,
                       int pattern, std::vector<int> joints) {
    Primitive p;
    p.a = a, p.b = b, p.ra = t * ra, p.rb = t * rb, p.bgr = bgr, p.pattern = pattern;
    p.period_mm = look.pattern_period * 3.0;
    p.seed = look.texture_seed + parts.size();
    p.joints = std::move(joints);
    parts.push_back(p);
  };
  const auto top = look.top_bgr, bottom = look.bottom_bgr, skin = look.skin_bgr;
  const int tp = look.top_pattern, bp = look.bottom_pattern;
  add(x[kPelvis] + 0.1 * up, x[kThorax] - 0.05 * up, 118, 110, top, tp, {kPelvis, kSpine, kThorax});
  add(x[kRHip] + 0.25 * up, x[kRShoulder] - 0.25 * up, 72, 70, scaled(top, 1 - lr / 2), tp,
      {kRHip, kSpine, kThorax, kRShoulder, kPelvis});
  add(x[kLHip] + 0.25 * up, x[kLShoulder] - 0.25 * up, 72, 70, scaled(top, 1 + lr / 2), tp,
      {kLHip, kSpine, kThorax, kLShoulder, kPelvis});
  add(x[kRHip], x[kLHip], 100, 100, bottom, bp, {kPelvis, kRHip, kLHip, kSpine});
  add(x[kThorax], x[kNose], 48, 45, skin, 0, {kThorax, kNose});
  const Vector3d head = 0.45 * x[kNose] + 0.55 * x[kHeadTop];
  Vector3d head_axis = x[kHeadTop] - x[kNose];
  head_axis = head_axis.norm() > 1e-6 ? Vector3d(head_axis.normalized()) : Vector3d::UnitZ();
  add(head - 25 * head_axis + 15 * forward, head + 25 * head_axis, 92, 90, skin, 0,
      {kNose, kHeadTop});
  const int hips[2] = {kRHip, kLHip}, knees[2] = {kRKnee, kLKnee}, ankles[2] = {kRAnkle, kLAnkle};
  const int shoulders[2] = {kRShoulder, kLShoulder}, elbows[2] = {kRElbow, kLElbow},
            wrists[2] = {kRWrist, kLWrist};
  for (int s = 0; s < 2; ++s) {
    const double gain = s == 0 ? 1 - lr / 2 : 1 + lr / 2;
    add(x[shoulders[s]], x[elbows[s]], 50, 42, scaled(top, gain), tp, {shoulders[s], elbows[s]});
    add(x[elbows[s]], x[wrists[s]], 40, 33, look.long_sleeves ? scaled(top, gain) : skin,
        look.long_sleeves ? tp : 0, {elbows[s], wrists[s]});
    Vector3d hand = x[wrists[s]] - x[elbows[s]];
    hand = hand.norm() > 1e-6 ? Vector3d(hand.normalized()) : Vector3d::UnitZ();
    add(x[wrists[s]] + 25 * hand, x[wrists[s]] + 85 * hand, 40, 36, skin, 0, {wrists[s]});
    add(x[hips[s]], x[knees[s]], 82, 60, scaled(bottom, gain), bp, {hips[s], knees[s]});
    add(x[knees[s]], x[ankles[s]], 56, 42, scaled(bottom, gain), bp, {knees[s], ankles[s]});
    add(x[ankles[s]] - 30 * forward - 40 * Vector3d::UnitZ(),
        x[ankles[s]] + 140 * forward - 50 * Vector3d::UnitZ(), 42, 38, look.shoe_bgr, 0,
        {ankles[s]});
  }
  if (mode == LimbColourMode::kPerLimb) {
    // Each part its own hue: colour tells left from right, far easier than real images; for
    // ablations only.
    for (size_t i = 0; i < parts.size(); ++i) {
      const double h = 2 * core::kPi * static_cast<double>(i) / static_cast<double>(parts.size());
      parts[i].bgr = {127 + 120 * std::cos(h), 127 + 120 * std::cos(h + 2.1),
                      127 + 120 * std::cos(h + 4.2)};
      parts[i].pattern = 0;
    }
  }
  return parts;
}

}  // namespace

void RenderOptions::check() const {
  if (!(left_right_contrast >= 0 && left_right_contrast <= 1))
    throw Error("left_right_contrast must be in [0, 1]");
  if (!(thickness > 0.2 && thickness < 4)) throw Error("thickness must be in (0.2, 4)");
  if (occluders < 0 || occluders > 50) throw Error("occluders must be in [0, 50]");
  if (!(clutter >= 0 && clutter <= 10)) throw Error("clutter must be in [0, 10]");
  if (!(blur >= 0 && blur <= 20)) throw Error("blur must be in [0, 20] pixels");
  if (!(noise >= 0 && noise <= 100)) throw Error("noise must be in [0, 100] grey levels");
  if (jpeg_quality < 10 || jpeg_quality > 100) throw Error("jpeg_quality must be in [10, 100]");
}

std::vector<Occluder> random_occluders(const geometry::Rig& rig, int active, int count,
                                       const StageOptions& stage, Random& rng) {
  std::vector<Occluder> out;
  if (active <= 0) return out;
  for (int i = 0; i < count; ++i) {
    const auto& camera = rig.cameras[rng.integer(0, active - 1)];
    const Vector3d eye = camera.centre();
    Vector3d towards(-eye.x(), -eye.y(), 0);
    const double distance = towards.norm();
    towards /= std::max(distance, 1.0);
    const Vector3d side(-towards.y(), towards.x(), 0);
    Occluder o;
    o.is_box = rng.uniform() < 0.6;
    const double along = rng.uniform(0.35, 0.6) * distance;
    o.centre = Vector3d(eye.x(), eye.y(), 0) + along * towards +
               rng.uniform(-0.5, 0.5) * stage.half_extent * side;
    o.yaw = rng.uniform(0.0, core::kPi);
    if (o.is_box) {
      o.size = Vector3d(rng.uniform(300, 900), rng.uniform(300, 900), rng.uniform(500, 1400));
    } else {
      o.size = Vector3d(rng.uniform(40, 110), 0, rng.uniform(1800, 2600));
    }
    const double v = rng.uniform(60, 220);
    o.bgr = {v * rng.uniform(0.7, 1.2), v * rng.uniform(0.7, 1.2), v * rng.uniform(0.7, 1.2)};
    out.push_back(o);
  }
  return out;
}

cv::Mat render_background(const geometry::Camera& camera, const RenderOptions& options,
                          Random& rng) {
  const int w = camera.width, h = camera.height;
  cv::Mat image(h, w, CV_8UC3);
  // Walls: a muted colour with a vertical gradient and low-frequency blotches.
  const double base = rng.uniform(70, 190);
  const cv::Vec3d tint(rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2));
  for (int y = 0; y < h; ++y) {
    const double g = base * (0.85 + 0.3 * y / h);
    image.row(y).setTo(cv::Scalar(g * tint[0], g * tint[1], g * tint[2]));
  }
  cv::Mat blotch(std::max(2, h / 40), std::max(2, w / 40), CV_8UC3);
  cv::RNG cv_rng(rng.next());
  cv_rng.fill(blotch, cv::RNG::UNIFORM, 0, 60);
  cv::resize(blotch, blotch, image.size(), 0, 0, cv::INTER_CUBIC);
  image += blotch;
  image -= cv::Scalar(30, 30, 30);
  // Clutter: posters, shelves, cables and lights, some with stripes, mostly in the upper half.
  const int shapes = static_cast<int>(options.clutter * 70);
  const double s = w / 1000.0;
  for (int i = 0; i < shapes; ++i) {
    const cv::Scalar colour(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    const cv::Point at(static_cast<int>(rng.uniform(0, w)), static_cast<int>(rng.uniform(0, h)));
    const int kind = static_cast<int>(rng.integer(0, 4));
    const int a = static_cast<int>(rng.uniform(10, 120) * s),
              b = static_cast<int>(rng.uniform(10, 120) * s);
    if (kind == 0) {
      cv::rectangle(image, cv::Rect(at.x, at.y, a, b), colour, cv::FILLED);
    } else if (kind == 1) {
      cv::ellipse(image, at, cv::Size(a / 2, b / 2), rng.uniform(0, 180), 0, 360, colour,
                  cv::FILLED, cv::LINE_AA);
    } else if (kind == 2) {
      cv::line(image, at, at + cv::Point(a * 3 - b, b * 2 - a), colour,
               std::max(1, static_cast<int>(rng.uniform(1, 6) * s)), cv::LINE_AA);
    } else if (kind == 3) {
      for (int k = 0; k < 6; ++k)
        cv::rectangle(image, cv::Rect(at.x + k * a / 3, at.y, std::max(1, a / 6), b * 2),
                      colour * (0.6 + 0.08 * k), cv::FILLED);
    } else {
      // A person-sized upright blob: a distractor silhouette in the background.
      cv::ellipse(image, at, cv::Size(a / 4 + 5, b + 20), 0, 0, 360, colour, cv::FILLED);
      cv::circle(image, at - cv::Point(0, b + 20 + a / 6), a / 6 + 4, colour * 0.8, cv::FILLED);
    }
  }
  // The floor: 250 mm tiles over 12 m x 12 m, projected through the camera with its distortion.
  const double tile = 250.0;
  const double tone = rng.uniform(60, 170);
  const int pattern = static_cast<int>(rng.integer(0, 2));
  for (int i = -24; i < 24; ++i) {
    for (int j = -24; j < 24; ++j) {
      Eigen::Matrix3Xd corners(3, 4);
      corners << i * tile, (i + 1) * tile, (i + 1) * tile, i * tile, j * tile, j * tile,
          (j + 1) * tile, (j + 1) * tile, 0, 0, 0, 0;
      std::vector<cv::Point2f> pixels;
      if (project(camera, corners, &pixels) != 4) continue;
      std::vector<cv::Point> polygon;
      for (const auto& q : pixels) polygon.emplace_back(cvRound(q.x), cvRound(q.y));
      double g = tone;
      if (pattern == 0) g *= ((i + j) & 1) ? 0.85 : 1.0;
      if (pattern == 1) g *= (((i / 2) + (j / 2)) & 1) ? 0.8 : 1.0;
      g *= rng.uniform(0.93, 1.07);
      cv::fillConvexPoly(image, polygon, cv::Scalar(g * tint[2], g * tint[1], g * tint[0]));
    }
  }
  // Marks on the floor (tape, rugs) and a few shapes over it.
  for (int i = 0; i < static_cast<int>(options.clutter * 8); ++i) {
    const Vector3d at(rng.uniform(-4000, 4000), rng.uniform(-4000, 4000), 0);
    const double a = rng.uniform(100, 1200), b = rng.uniform(50, 800),
                 yaw = rng.uniform(0, core::kPi);
    Eigen::Matrix3Xd corners(3, 4);
    const double c = std::cos(yaw), sn = std::sin(yaw);
    const double dx[4] = {-a, a, a, -a}, dy[4] = {-b, -b, b, b};
    for (int k = 0; k < 4; ++k)
      corners.col(k) = at + Vector3d(c * dx[k] - sn * dy[k], sn * dx[k] + c * dy[k], 1.0) * 0.5;
    std::vector<cv::Point2f> pixels;
    if (project(camera, corners, &pixels) != 4) continue;
    std::vector<cv::Point> polygon;
    for (const auto& q : pixels) polygon.emplace_back(cvRound(q.x), cvRound(q.y));
    cv::fillConvexPoly(image, polygon,
                       cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)));
  }
  return image;
}

RenderedView render_view(const geometry::Camera& camera, const cv::Mat& background,
                         const Joints& joints, const Appearance& appearance, LimbColourMode mode,
                         const std::vector<Occluder>& occluders, const RenderOptions& options,
                         Random& rng) {
  if (joints.size() != static_cast<size_t>(joint::kCount))
    throw Error("render_view: expected 17 joints (h36m17), got " + std::to_string(joints.size()));
  if (background.rows != camera.height || background.cols != camera.width ||
      background.type() != CV_8UC3)
    throw Error("render_view: background must be " + std::to_string(camera.width) + "x" +
                std::to_string(camera.height) + " BGR for camera " + camera.name);
  Buffers buffers;
  buffers.image = background.clone();
  buffers.ids = cv::Mat::zeros(background.size(), CV_16U);
  buffers.depth = cv::Mat(background.size(), CV_32F, cv::Scalar(1e9));

  std::vector<Primitive> parts = body_primitives(joints, appearance, mode, options.thickness);
  const size_t body_count = parts.size();
  for (size_t i = 0; i < occluders.size(); ++i) {
    Primitive p;
    p.occluder = static_cast<int>(i);
    p.a = occluders[i].centre;
    p.b = occluders[i].centre + Vector3d(0, 0, occluders[i].size.z());
    p.ra = p.rb = occluders[i].is_box ? 0.0 : occluders[i].size.x();
    p.bgr = occluders[i].bgr;
    parts.push_back(p);
  }
  // Painter's algorithm: each primitive at the depth of its centre, far ones first.
  std::vector<std::pair<double, size_t>> order;
  for (size_t i = 0; i < parts.size(); ++i) {
    const Vector3d centre = 0.5 * (parts[i].a + parts[i].b);
    const double depth = (camera.R * centre + camera.t).z();
    if (depth > 50.0) order.emplace_back(depth, i);
  }
  std::sort(order.begin(), order.end(), [](const auto& l, const auto& r) {
    return l.first != r.first ? l.first > r.first : l.second < r.second;
  });
  for (const auto& [depth, i] : order) {
    const Primitive& p = parts[i];
    if (p.occluder >= 0 && occluders[p.occluder].is_box) {
      draw_box(camera, occluders[p.occluder], static_cast<int>(i), depth, &buffers);
    } else {
      draw_capsule(camera, p, static_cast<int>(i), depth, &buffers);
    }
  }

  RenderedView view;
  // Visibility: a joint is hidden when the front-most surface at its pixel belongs to a
  // primitive it is not part of and lies clearly nearer than the joint.
  Eigen::Matrix3Xd world(3, joint::kCount);
  for (int j = 0; j < joint::kCount; ++j) world.col(j) = joints[j];
  const Eigen::Matrix2Xd uv = camera.project(world, true);
  for (int j = 0; j < joint::kCount; ++j) {
    const double depth = (camera.R * joints[j] + camera.t).z();
    view.visible[j] = false;
    if (depth <= 50.0 || !(uv(0, j) > -0.5 && uv(0, j) < camera.width - 0.5 && uv(1, j) > -0.5 &&
                           uv(1, j) < camera.height - 0.5))
      continue;
    const int u = static_cast<int>(std::lround(uv(0, j))),
              v = static_cast<int>(std::lround(uv(1, j)));
    const int id = buffers.ids.at<uint16_t>(v, u);
    bool visible = true;
    if (id > 0) {
      const Primitive& front = parts[id - 1];
      const bool own = std::find(front.joints.begin(), front.joints.end(), j) != front.joints.end();
      visible = own || buffers.depth.at<float>(v, u) > depth - 60.0;
    }
    view.visible[j] = visible;
  }
  view.body_mask = cv::Mat::zeros(background.size(), CV_8U);
  for (int y = 0; y < buffers.ids.rows; ++y) {
    const uint16_t* ids = buffers.ids.ptr<uint16_t>(y);
    uint8_t* mask = view.body_mask.ptr<uint8_t>(y);
    for (int x = 0; x < buffers.ids.cols; ++x)
      mask[x] = ids[x] > 0 && static_cast<size_t>(ids[x] - 1) < body_count ? 255 : 0;
  }

  const double sigma = options.blur * camera.width / 1000.0;
  if (sigma > 0.05) cv::GaussianBlur(buffers.image, buffers.image, cv::Size(0, 0), sigma);
  if (options.noise > 0) {
    cv::Mat noise(buffers.image.size(), CV_16SC3);
    cv::RNG cv_rng(rng.next());
    // Uniform noise of the requested standard deviation: a third of the cost of Gaussian
    // samples, and indistinguishable after JPEG compression.
    const double half_width = std::sqrt(3.0) * options.noise;
    cv_rng.fill(noise, cv::RNG::UNIFORM, -half_width, half_width + 1);
    cv::Mat sum;
    buffers.image.convertTo(sum, CV_16SC3);
    sum += noise;
    sum.convertTo(buffers.image, CV_8UC3);
  }
  view.image = buffers.image;
  return view;
}

std::vector<unsigned char> encode_jpeg(const cv::Mat& image, int quality) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality}))
    throw Error("JPEG encoding failed (image " + std::to_string(image.cols) + "x" +
                std::to_string(image.rows) + ")");
  return bytes;
}

}  // namespace mvpose::synth
