#pragma once

// Triangulation of 2D observations from a calibrated rig: the work behind `mvpose triangulate`.
// Observations are distorted pixels in the cameras' raw images; they are undistorted with each
// camera's own model, then all (frame, joint) points are triangulated at once by the DLT
// (triangulation.h) in float64.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "geometry/camera.h"
#include "geometry/triangulation.h"

namespace mvpose::geometry {

struct TriangulateOptions {
  /// Which DLT solver to use.
  DltMethod method = DltMethod::kSii;
  /// Iterations and shift for DLT-SII (ignored by the SVD but for conditioning).
  DltOptions dlt;
  /// Points solved per DLT call: the solvers' intermediates, about 2 KB per point in float64,
  /// then stay near 10 MB for any number of points (all 250,000 points of a million
  /// observations at once took hundreds of MB). Each point's solution is its own, so the result
  /// does not depend on it.
  int64_t points_per_solve = 1 << 12;
  /// RANSAC over views (0: off): for a point seen in 3 or more views, every pair of its views is
  /// triangulated, the views that reproject within this many pixels of their observation are
  /// the pair's inliers, and the point is triangulated again from the largest set of inliers
  /// (on a tie, the one with the smaller sum of errors). Its other views are left out.
  double ransac_threshold_px = 0;
};

/// Where an observation comes from, for error messages: a file and line, the file's name shared
/// by all its rows (a "file:line" string per row took a heap block of about 100 bytes beside
/// each 80-byte observation).
struct SourceLine {
  std::shared_ptr<const std::string> file;
  int64_t line = 0;

  SourceLine() = default;
  SourceLine(std::shared_ptr<const std::string> file, int64_t line)
      : file(std::move(file)), line(line) {}
  /// A label for an observation made in code rather than read (shown as it is).
  SourceLine(const char* label) : file(std::make_shared<const std::string>(label)) {}

  /// "file:line", or the label.
  std::string str() const;
};

/// One 2D detection of one joint in one camera.
struct Observation {
  int64_t frame = 0;
  int64_t joint = 0;
  size_t camera = 0;                                ///< index into Rig::cameras
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< distorted (raw image) pixel
  double confidence = 1.0;                          ///< 0 removes the view
  SourceLine where;                                 ///< for error messages
};

/// One triangulated (frame, joint).
struct TriangulatedPoint {
  int64_t frame = 0;
  int64_t joint = 0;
  Eigen::Vector3d world = Eigen::Vector3d::Zero();  ///< rig world units; NaN if views < 2
  int views = 0;  ///< views used: positive confidence (and, with RANSAC, inliers)
  /// Mean distance in pixels between the used views' observations and the point reprojected
  /// with their cameras' distortion; NaN when the point is.
  double reprojection_px = std::numeric_limits<double>::quiet_NaN();
  std::vector<size_t> cameras;  ///< the views used, as indices into Rig::cameras
};

/// Reads `frame,joint,camera,u,v[,confidence]` (header line required). Errors name file and line:
/// unknown camera name, non-numeric or non-finite field, negative confidence, missing column.
std::vector<Observation> read_observations_csv(const std::string& path, const Rig& rig);

/// Triangulates every (frame, joint), sorted by frame then joint. Throws mvpose::Error if one
/// camera observes the same (frame, joint) twice or a pixel cannot be undistorted.
std::vector<TriangulatedPoint> triangulate_observations(
    const Rig& rig, const std::vector<Observation>& observations,
    const TriangulateOptions& options = {});

/// Writes `frame,joint,x,y,z,views,reprojection_px,cameras` atomically (NaN written as `nan`;
/// `cameras` the names of the views used, joined by ';', quoted as CSV needs).
void write_points_csv(const std::string& path, const std::vector<TriangulatedPoint>& points,
                      const Rig& rig);

}  // namespace mvpose::geometry
