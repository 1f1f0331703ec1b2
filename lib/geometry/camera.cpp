#include "geometry/camera.h"

#include <spdlog/spdlog.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace mvpose::geometry {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Both tangential models are functions of q = (p2, p1) that turn with the image plane:
//   OpenCV: δ = r² q + 2 (q·x) x        H36M: δ = r² q + (q·x) x
// so a camera rotated about its optical axis keeps its model, with q rotated (see
// rotated_about_optical_axis).
double tangential_factor(DistortionModel model) {
  return model == DistortionModel::kOpenCV ? 2.0 : 1.0;
}

// The distortion map x -> x_d of normalised coordinates and its Jacobian.
Eigen::Vector2d distort(const Distortion& d, const Eigen::Vector2d& x, Eigen::Matrix2d* jacobian) {
  const auto& c = d.coefficients;
  const double k1 = c[0], k2 = c[1], k3 = c[4];
  const Eigen::Vector2d q(c[3], c[2]);  // (p2, p1)
  const double a = tangential_factor(d.model);
  const double r2 = x.squaredNorm();
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double qx = q.dot(x);
  if (jacobian) {
    const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
    // d/dx [radial x + r² q + a (q·x) x]
    *jacobian = (radial + a * qx) * Eigen::Matrix2d::Identity() +
                2.0 * dradial_dr2 * x * x.transpose() + 2.0 * q * x.transpose() +
                a * x * q.transpose();
  }
  return radial * x + r2 * q + a * qx * x;
}

// Whether the radial part r (1 + k1 r² + k2 r⁴ + k3 r⁶) still rises at every radius up to
// sqrt(s_max): its slope 1 + 3 k1 s + 5 k2 s² + 7 k3 s³ (s = r²) is positive on [0, s_max], which
// holds when it is at s_max and at the slope's turning points inside (a continuous function's
// least value on an interval is at an end or a turning point). Past the first radius where the
// slope vanishes the lens folds the image back, and a branch that rises again further out holds
// more preimages of a point that are not its ray.
bool radial_rises_up_to(const Distortion& d, double s_max) {
  const double k1 = d.coefficients[0], k2 = d.coefficients[1], k3 = d.coefficients[4];
  const auto slope = [&](double s) { return 1.0 + s * (3.0 * k1 + s * (5.0 * k2 + s * 7.0 * k3)); };
  if (!(slope(s_max) > 0.0)) return false;
  // Turning points: roots of 3 k1 + 10 k2 s + 21 k3 s².
  const double a = 21.0 * k3, b = 10.0 * k2, c = 3.0 * k1;
  double turning[2] = {-1.0, -1.0};
  if (a == 0.0) {
    if (b != 0.0) turning[0] = -c / b;
  } else if (b * b - 4.0 * a * c >= 0.0) {
    const double root = std::sqrt(b * b - 4.0 * a * c);
    turning[0] = (-b - root) / (2.0 * a);
    turning[1] = (-b + root) / (2.0 * a);
  }
  for (const double s : turning)
    if (s > 0.0 && s < s_max && !(slope(s) > 0.0)) return false;
  return true;
}

// Rotation by `angle` about the camera's z axis, in camera coordinates.
Eigen::Matrix3d rotation_z(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

std::string camera_label(const Camera& camera) { return "camera '" + camera.name + "'"; }

bool all_finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

}  // namespace

bool Distortion::is_zero() const {
  for (double c : coefficients)
    if (c != 0.0) return false;
  return true;
}

Eigen::Vector2d Distortion::apply(const Eigen::Vector2d& normalised) const {
  if (is_zero()) return normalised;
  return distort(*this, normalised, nullptr);
}

Eigen::Vector2d Distortion::remove(const Eigen::Vector2d& distorted) const {
  if (is_zero()) return distorted;
  // Newton's method from x = x_d: the distortion of a real lens is a small perturbation of the
  // identity inside the image, so this converges quadratically in a few steps.
  constexpr int kMaxIterations = 50;
  constexpr double kTolerance = 1e-14;  // normalised units: ~1e-11 px at f = 1000 px
  Eigen::Vector2d x = distorted;
  for (int i = 0; i < kMaxIterations; ++i) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = distort(*this, x, &jacobian) - distorted;
    if (!residual.allFinite()) break;
    const double det = jacobian.determinant();
    if (residual.norm() <= kTolerance * (1.0 + distorted.norm())) {
      // Past the radius where r (1 + k1 r² + ...) turns back, other preimages exist (folded,
      // mirrored through the centre, or on a branch that rises again further out): only the one
      // inside that radius, where the lens keeps orientation, is the ray.
      if (det > 0.0 && x.dot(distorted) >= 0.0 && radial_rises_up_to(*this, x.squaredNorm()))
        return x;
      break;
    }
    if (!std::isfinite(det) || std::abs(det) < 1e-12) break;
    x -= jacobian.inverse() * residual;
  }
  std::ostringstream message;
  message << "undistortion did not converge for normalised point (" << distorted.x() << ", "
          << distorted.y() << ") with " << core::enum_name(model) << " coefficients [";
  for (size_t i = 0; i < coefficients.size(); ++i) message << (i ? ", " : "") << coefficients[i];
  message << "]: the point lies outside the region where the distortion is invertible";
  throw Error(message.str());
}

double orthogonality_error(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& R) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

double accept_file_rotation(Camera* camera, const std::string& where) {
  const double error = orthogonality_error(camera->R);
  if (!std::isfinite(error) || error <= kRotationExactness || error > kRotationTolerance ||
      !(camera->R.determinant() > 0.0))
    return error;
  spdlog::warn(
      "{}: {}: R is off a rotation by {:.1e} (|RᵀR - I|, tolerance {:g}); using the "
      "nearest rotation",
      where, camera_label(*camera), error, kRotationTolerance);
  camera->R = nearest_rotation(camera->R);
  return error;
}

void accept_file_camera(Camera* camera, const std::string& where) {
  try {
    accept_file_rotation(camera, where);
    camera->check();
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

void Camera::check() const {
  const std::string who = camera_label(*this);
  if (width <= 0 || height <= 0)
    throw Error(who + ": image size must be positive, got " + std::to_string(width) + "x" +
                std::to_string(height));
  if (!all_finite(K)) throw Error(who + ": K has non-finite entries");
  if (K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || std::abs(K(2, 2) - 1.0) > 1e-12)
    throw Error(who + ": K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]");
  if (!(K(0, 0) > 0.0) || !(K(1, 1) > 0.0))
    throw Error(who + ": K is singular or has non-positive focal lengths (fx = " +
                std::to_string(K(0, 0)) + ", fy = " + std::to_string(K(1, 1)) + ")");
  if (!all_finite(R)) throw Error(who + ": R has non-finite entries");
  const double orthogonality = orthogonality_error(R);
  if (orthogonality > kRotationExactness || R.determinant() < 0.0) {
    std::ostringstream message;
    message << who << ": R is not a rotation (|RᵀR - I| = " << orthogonality
            << ", det = " << R.determinant() << "; a calibration file's R may be off by up to "
            << kRotationTolerance << " and is then replaced by the nearest rotation)";
    throw Error(message.str());
  }
  if (!all_finite(t)) throw Error(who + ": t has non-finite entries");
  for (double c : distortion.coefficients)
    if (!std::isfinite(c)) throw Error(who + ": distortion has non-finite coefficients");
}

Eigen::Matrix<double, 3, 4> Camera::projection() const {
  Eigen::Matrix<double, 3, 4> rt;
  rt << R, t;
  return K * rt;
}

Eigen::Vector3d Camera::centre() const { return -R.transpose() * t; }

Eigen::Vector3d Camera::cam_from_world(const Eigen::Vector3d& world) const { return R * world + t; }

Eigen::Matrix2Xd Camera::project(const Eigen::Matrix3Xd& world, bool with_distortion) const {
  Eigen::Matrix2Xd pixels(2, world.cols());
  const bool distort_points = with_distortion && !distortion.is_zero();
  for (Eigen::Index i = 0; i < world.cols(); ++i) {
    const Eigen::Vector3d cam = cam_from_world(world.col(i));
    if (!(cam.z() > 0.0)) {
      pixels.col(i).setConstant(kNaN);
      continue;
    }
    Eigen::Vector2d x = cam.head<2>() / cam.z();
    if (distort_points) x = distortion.apply(x);
    pixels.col(i) = (K * x.homogeneous()).head<2>();
  }
  return pixels;
}

Eigen::Matrix2Xd Camera::undistort_pixels(const Eigen::Matrix2Xd& pixels) const {
  if (distortion.is_zero()) return pixels;
  const Eigen::Matrix3d cam_from_img = K.inverse();
  Eigen::Matrix2Xd out(2, pixels.cols());
  for (Eigen::Index i = 0; i < pixels.cols(); ++i) {
    const Eigen::Vector2d distorted = (cam_from_img * pixels.col(i).homogeneous()).head<2>();
    out.col(i) = (K * distortion.remove(distorted).homogeneous()).head<2>();
  }
  return out;
}

Eigen::Matrix3Xd Camera::rays_world(const Eigen::Matrix2Xd& undistorted_pixels) const {
  const Eigen::Matrix3d world_from_img = R.transpose() * K.inverse();
  Eigen::Matrix3Xd rays = world_from_img * undistorted_pixels.colwise().homogeneous();
  rays.colwise().normalize();
  return rays;
}

Camera Camera::undistorted() const {
  Camera out = *this;
  out.distortion = Distortion{};
  return out;
}

Camera Camera::cropped(double x0, double y0, int crop_width, int crop_height) const {
  if (crop_width <= 0 || crop_height <= 0)
    throw Error(camera_label(*this) + ": crop size must be positive");
  Camera out = *this;
  // u' = u - x0: only the principal point moves.
  out.K(0, 2) -= x0;
  out.K(1, 2) -= y0;
  out.width = crop_width;
  out.height = crop_height;
  return out;
}

Camera Camera::resized(int new_width, int new_height) const {
  if (new_width <= 0 || new_height <= 0 || width <= 0 || height <= 0)
    throw Error(camera_label(*this) + ": resize needs positive sizes, from " +
                std::to_string(width) + "x" + std::to_string(height) + " to " +
                std::to_string(new_width) + "x" + std::to_string(new_height));
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  // Pixel edges scale, centres follow: u' = (u + 0.5) sx - 0.5, as cv::resize samples.
  Eigen::Matrix3d img_from_img;
  img_from_img << sx, 0.0, 0.5 * sx - 0.5, 0.0, sy, 0.5 * sy - 0.5, 0.0, 0.0, 1.0;
  Camera out = *this;
  out.K = img_from_img * K;
  out.width = new_width;
  out.height = new_height;
  return out;
}

Camera Camera::rotated_about_optical_axis(double angle) const {
  const Eigen::Matrix3d rz = rotation_z(angle);
  Camera out = *this;
  out.R = rz * R;
  out.t = rz * t;  // keeps the centre: -R'ᵀ t' = -Rᵀ t
  // The new normalised coordinates are x' = Rz x, and the tangential term turns with them when
  // q = (p2, p1) does, so the image warp stays the exact homography K Rz K⁻¹.
  const Eigen::Vector2d q(distortion.coefficients[3], distortion.coefficients[2]);
  const Eigen::Vector2d q_rotated = rz.topLeftCorner<2, 2>() * q;
  out.distortion.coefficients[3] = q_rotated.x();
  out.distortion.coefficients[2] = q_rotated.y();
  return out;
}

Camera Camera::repointed_at(const Eigen::Vector2d& pixel, int new_width, int new_height,
                            double focal) const {
  if (new_width <= 0 || new_height <= 0 || !(focal > 0.0))
    throw Error(camera_label(*this) + ": repointed camera needs a positive size and focal length");
  const Eigen::Vector3d z = (K.inverse() * pixel.homogeneous()).normalized();
  // 'Up' stays as close as possible to this camera's y axis: y is the camera y axis with its
  // component along the new optical axis removed, so a crop of an upright person stays upright
  // and the virtual camera has no roll relative to this one.
  const Eigen::Vector3d y_old = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d y_unnormalised = y_old - y_old.dot(z) * z;
  if (y_unnormalised.norm() < 1e-9)
    throw Error(camera_label(*this) + ": cannot repoint along the camera's own y axis");
  const Eigen::Vector3d y = y_unnormalised.normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d new_from_old;
  new_from_old << x.transpose(), y.transpose(), z.transpose();
  Camera out = *this;
  out.R = new_from_old * R;
  out.t = new_from_old * t;
  out.K << focal, 0.0, 0.5 * (new_width - 1), 0.0, focal, 0.5 * (new_height - 1), 0.0, 0.0, 1.0;
  out.distortion = Distortion{};
  out.width = new_width;
  out.height = new_height;
  return out;
}

void Camera::warp_from(const Camera& source, std::vector<float>* map_x,
                       std::vector<float>* map_y) const {
  const Eigen::Vector3d c_this = centre(), c_source = source.centre();
  const double scale = std::max({1.0, c_this.norm(), c_source.norm()});
  if ((c_this - c_source).norm() > 1e-6 * scale)
    throw Error(camera_label(*this) + " and " + camera_label(source) +
                " have different centres: an image warp cannot map one onto the other");
  // Rays go camera -> world -> source without the translation: the centres coincide.
  const Eigen::Matrix3d source_from_this = source.R * R.transpose();
  const Eigen::Matrix3d cam_from_img = K.inverse();
  const size_t count = static_cast<size_t>(width) * static_cast<size_t>(height);
  map_x->assign(count, 0.0f);
  map_y->assign(count, 0.0f);
  const bool distort_source = !source.distortion.is_zero();
  // Where a target ray misses the source image plane (behind the camera): far outside any image,
  // so cv::remap fills the border value there.
  constexpr float kOutside = -1e6f;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = static_cast<size_t>(v) * width + u;
      Eigen::Vector2d x = (cam_from_img * Eigen::Vector3d(u, v, 1.0)).head<2>();
      bool outside = false;
      if (!distortion.is_zero()) {
        // A pixel beyond the region where this camera's distortion is invertible sees no ray.
        try {
          x = distortion.remove(x);
        } catch (const Error&) {
          outside = true;
        }
      }
      const Eigen::Vector3d ray = source_from_this * x.homogeneous();
      if (outside || !(ray.z() > 0.0)) {
        (*map_x)[i] = kOutside;
        (*map_y)[i] = kOutside;
        continue;
      }
      Eigen::Vector2d xs = ray.head<2>() / ray.z();
      if (distort_source) xs = source.distortion.apply(xs);
      const Eigen::Vector3d p = source.K * xs.homogeneous();
      (*map_x)[i] = static_cast<float>(p.x());
      (*map_y)[i] = static_cast<float>(p.y());
    }
  }
}

size_t Rig::index_of(const std::string& name) const {
  std::string known;
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].name == name) return i;
    known += (i ? ", " : "") + ("'" + cameras[i].name + "'");
  }
  throw Error("unknown camera '" + name + "'; the rig has " + (known.empty() ? "none" : known));
}

Camera look_at_camera(const std::string& name, const Eigen::Vector3d& centre,
                      const Eigen::Vector3d& target, double roll, double focal, int width,
                      int height) {
  // Camera axes in the world: z forward (to the target), x right, y down (image rows).
  const Eigen::Vector3d forward = (target - centre).normalized();
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-6) right = Eigen::Vector3d::UnitX();
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  const Eigen::Matrix3d rolled =
      world_from_cam * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Camera camera;
  camera.name = name;
  camera.R = rolled.transpose();
  camera.t = -camera.R * centre;
  camera.K << focal, 0, 0.5 * (width - 1), 0, focal, 0.5 * (height - 1), 0, 0, 1;
  camera.width = width;
  camera.height = height;
  return camera;
}

Eigen::Vector3d rig_look_at_point(const Rig& rig) {
  if (rig.cameras.size() < 2) throw Error("rig_look_at_point: needs at least two cameras");
  // Minimises sum_i |(I - d_i d_iᵀ)(x - c_i)|² over x: one 3x3 linear system.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& camera : rig.cameras) {
    const Eigen::Vector3d d = camera.R.row(2).transpose();  // optical axis in world coordinates
    const Eigen::Matrix3d m = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += m;
    b += m * camera.centre();
  }
  if (std::abs(A.determinant()) < 1e-12)
    throw Error("rig_look_at_point: the optical axes are parallel; give the point explicitly");
  return A.ldlt().solve(b);
}

}  // namespace mvpose::geometry
