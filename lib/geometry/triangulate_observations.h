#pragma once

// Triangulation of 2D observations from a calibrated rig: the work behind `mvpose triangulate`.
// Observations are distorted pixels in the cameras' raw images; they are undistorted with each
// camera's own model, then all (frame, joint) points are triangulated at once by the DLT
// (triangulation.h) in float64.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "geometry/camera.h"
#include "geometry/triangulation.h"

namespace mvpose::geometry {

enum class DltMethod {
  kSii,  ///< Algorithm 1, shifted inverse iterations
  kSvd,  ///< the last right singular vector
};

/// Parses "sii" | "svd"; throws mvpose::Error otherwise.
DltMethod parse_dlt_method(const std::string& name);

struct TriangulateOptions {
  /// Which DLT solver to use.
  DltMethod method = DltMethod::kSii;
  /// Iterations and shift for DLT-SII (ignored by the SVD but for conditioning).
  DltOptions dlt;
};

/// One 2D detection of one joint in one camera.
struct Observation {
  int64_t frame = 0;
  int64_t joint = 0;
  size_t camera = 0;                                ///< index into Rig::cameras
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< distorted (raw image) pixel
  double confidence = 1.0;                          ///< 0 removes the view
  std::string where;                                ///< "file:line" for error messages
};

/// One triangulated (frame, joint).
struct TriangulatedPoint {
  int64_t frame = 0;
  int64_t joint = 0;
  Eigen::Vector3d world = Eigen::Vector3d::Zero();  ///< rig world units; NaN if views < 2
  int views = 0;                                    ///< views with positive confidence
};

/// Reads `frame,joint,camera,u,v[,confidence]` (header line required). Errors name file and line:
/// unknown camera name, non-numeric or non-finite field, negative confidence, missing column.
std::vector<Observation> read_observations_csv(const std::string& path, const Rig& rig);

/// Triangulates every (frame, joint), sorted by frame then joint. Throws mvpose::Error if one
/// camera observes the same (frame, joint) twice or a pixel cannot be undistorted.
std::vector<TriangulatedPoint> triangulate_observations(
    const Rig& rig, const std::vector<Observation>& observations,
    const TriangulateOptions& options = {});

/// Writes `frame,joint,x,y,z,views` atomically (NaN coordinates written as `nan`).
void write_points_csv(const std::string& path, const std::vector<TriangulatedPoint>& points);

}  // namespace mvpose::geometry
