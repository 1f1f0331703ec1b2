#pragma once

// geometry::Camera: a calibrated pinhole camera with lens distortion, and the transforms the data
// pipeline applies to it. Conventions, stated once for the whole framework:
//   x_cam = R x_world + t            (COLMAP's cam_from_world; world in millimetres inside mvpose)
//   pixel = K · distort(x_cam / z)   (distortion acts on normalised image coordinates)
//   pixel centres sit at integer coordinates (OpenCV's convention): the top-left pixel covers
//   [-0.5, 0.5]², so an image of width W spans u in [-0.5, W - 0.5].
// Every transform returns a new camera and is paired with the image warp that matches it
// (`warp_from`), so that an image and its camera can never drift apart.

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "core/enum_names.h"

namespace mvpose::geometry {

enum class DistortionModel {
  kOpenCV,  ///< OpenCV's k1, k2, p1, p2, k3
  kH36M,    ///< Human3.6M's own: same radial terms, tangential terms as its 2D labels were made
};

constexpr core::EnumName<DistortionModel> kDistortionModelNames[] = {
    {DistortionModel::kOpenCV, "opencv"}, {DistortionModel::kH36M, "h36m"}};
constexpr const auto& enum_names(DistortionModel) { return kDistortionModelNames; }

struct Distortion {
  DistortionModel model = DistortionModel::kOpenCV;
  /// k1, k2, p1, p2, k3 (the same slots for both models).
  std::array<double, 5> coefficients{};
  bool is_zero() const;
  /// Distorts normalised image coordinates (x/z, y/z).
  Eigen::Vector2d apply(const Eigen::Vector2d& normalised) const;
  /// Inverts apply() iteratively (converges for the distortion of real lenses); throws
  /// mvpose::Error if it does not converge.
  Eigen::Vector2d remove(const Eigen::Vector2d& distorted) const;
};

/// The largest |RᵀR - I| (largest entry) a rotation read from a calibration file may have.
/// Files store R to 4-6 decimals, which leaves it off orthonormal by up to about 1e-4 (the Shelf
/// calibration as published: 1e-6); within this a reader replaces R by the nearest rotation
/// (accept_file_rotation), beyond it, or with det < 0, the camera is refused.
inline constexpr double kRotationTolerance = 1e-3;
/// What check() accepts: a rotation exact to rounding. Deviations above it are warned about
/// when a reader replaces R.
inline constexpr double kRotationExactness = 1e-6;

/// max |RᵀR - I| (0 for an exact rotation).
double orthogonality_error(const Eigen::Matrix3d& R);
/// The rotation nearest to R in the Frobenius norm, U Vᵀ of R = U Σ Vᵀ (for R within
/// kRotationTolerance of a rotation, the one it was rounded from, to the rounding).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& R);

class Camera;
/// What a calibration reader does with the R it read, before check(): off a rotation by more
/// than kRotationExactness but within kRotationTolerance (det > 0), R is replaced by
/// nearest_rotation with a warning naming `where` and the camera; an R exact to rounding is
/// kept as read, and anything further off is left for check() to refuse. Returns the
/// deviation R had.
double accept_file_rotation(Camera* camera, const std::string& where);
/// What every calibration reader does with a camera it read: accept_file_rotation, then
/// check(); an error is rethrown prefixed with `where` (file and line, or file and subject).
void accept_file_camera(Camera* camera, const std::string& where);

class Camera {
 public:
  std::string name;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  ///< img_from_cam (pixels)
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< cam_from_world rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      ///< cam_from_world translation (world units)
  Distortion distortion;
  int width = 0;   ///< image width in pixels
  int height = 0;  ///< image height in pixels

  /// Checks K (finite, positive focal lengths, invertible), R (orthonormal to
  /// kRotationExactness, det +1), t finite,
  /// image size positive. Throws mvpose::Error naming the camera and what is wrong.
  void check() const;

  /// P = K [R | t], 3x4, without distortion.
  Eigen::Matrix<double, 3, 4> projection() const;
  /// Camera centre in world coordinates, -Rᵀ t.
  Eigen::Vector3d centre() const;
  Eigen::Vector3d cam_from_world(const Eigen::Vector3d& world) const;

  /// world [3, N] -> pixels [2, N]; `with_distortion` false gives the ideal pinhole image.
  /// Points on or behind the camera plane (z <= 0) project to NaN.
  Eigen::Matrix2Xd project(const Eigen::Matrix3Xd& world, bool with_distortion = true) const;
  /// Distorted pixels -> undistorted pixels of the same K (the ideal pinhole image).
  Eigen::Matrix2Xd undistort_pixels(const Eigen::Matrix2Xd& pixels) const;
  /// Pixels (undistorted) -> unit viewing rays in world coordinates [3, N].
  Eigen::Matrix3Xd rays_world(const Eigen::Matrix2Xd& undistorted_pixels) const;

  // ---- Transforms. Each keeps the camera centre; only K, R, distortion and size change. ----

  /// The same camera with its distortion removed (the undistorted image).
  Camera undistorted() const;
  /// A crop whose top-left pixel is (x0, y0) in this image and whose size is width x height.
  Camera cropped(double x0, double y0, int width, int height) const;
  /// The image resized to width x height (pixel-centre convention kept, as cv::resize does).
  Camera resized(int width, int height) const;
  /// The camera rotated about its optical axis by `angle` radians (image content turns by
  /// -angle about the principal point: a positive angle turns the camera counter-clockwise as
  /// seen from behind it). R' = Rz(angle) R and K is kept, so the image warp is the homography
  /// K Rz K⁻¹; the tangential distortion coefficients turn with the image, so it stays exact.
  Camera rotated_about_optical_axis(double angle) const;
  /// A virtual camera with the same centre whose optical axis passes through `pixel` of this
  /// (undistorted) image, with principal point at the centre of a width x height image and focal
  /// length `focal` (pixels). No distortion. The image warp is a homography (warp_from).
  /// `pixel` is in undistorted coordinates (undistort_pixels first for a raw-image pixel). The
  /// virtual camera has no roll: its y axis is this camera's y axis with the component along the
  /// new optical axis removed, so its x axis stays perpendicular to this camera's y axis.
  Camera repointed_at(const Eigen::Vector2d& pixel, int width, int height, double focal) const;

  /// For a camera with the same centre as `source`: where each pixel of this camera's image
  /// samples `source`'s image (distortion of `source` applied), as two float maps of
  /// height x width for cv::remap. Throws if the centres differ by more than 1e-6 of the scale.
  /// Pixels whose ray points behind `source` (or lies beyond where this camera's distortion is
  /// invertible) map to -1e6: outside, so cv::remap fills the border value there.
  void warp_from(const Camera& source, std::vector<float>* map_x, std::vector<float>* map_y) const;
};

/// A rig: the cameras of one capture set-up, in a fixed order.
struct Rig {
  std::vector<Camera> cameras;
  /// The world unit of the cameras' translations as the file states it (`unit: m`); empty when
  /// it does not. Outputs in world coordinates carry it.
  std::string unit;
  /// Index of the camera named `name`; throws mvpose::Error listing the known names.
  size_t index_of(const std::string& name) const;
};

/// A camera at `centre` looking at `target` (world, z up) with `roll` about its optical axis
/// (radians), focal length `focal` pixels and the principal point at the image centre; no
/// distortion. World up is image up; looking straight up or down, the image x axis is world x.
Camera look_at_camera(const std::string& name, const Eigen::Vector3d& centre,
                      const Eigen::Vector3d& target, double roll, double focal, int width,
                      int height);

/// The point nearest to every optical axis of `rig` (least squares): where the cameras look.
/// Throws mvpose::Error for fewer than two cameras or parallel axes.
Eigen::Vector3d rig_look_at_point(const Rig& rig);

/// Reads a rig calibration YAML (README, "Rig calibration files"). Errors name file and line.
Rig read_rig_yaml(const std::string& path);
/// Writes a rig calibration YAML atomically, in the same shape read_rig_yaml reads.
void write_rig_yaml(const Rig& rig, const std::string& path);

}  // namespace mvpose::geometry
