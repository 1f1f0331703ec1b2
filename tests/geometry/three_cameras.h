#pragma once

// A small rig for tests of triangulation and of the readers around it.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "geometry/camera.h"

namespace mvpose::geometry::testing {

// Three undistorted 1000x1000 cameras 3 m from the origin along x, y and -x, each looking at it
// (focal length 1000 px, principal point at the image centre).
inline Rig three_cameras() {
  Rig rig;
  const Eigen::Vector3d centres[] = {{3000, 0, 0}, {0, 3000, 0}, {-3000, 0, 0}};
  for (int i = 0; i < 3; ++i) {
    Camera c;
    c.name = "c" + std::to_string(i);
    const Eigen::Vector3d z = -centres[i].normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    c.R << x.transpose(), z.cross(x).transpose(), z.transpose();
    c.t = -c.R * centres[i];
    c.K << 1000, 0, 500, 0, 1000, 500, 0, 0, 1;
    c.width = c.height = 1000;
    rig.cameras.push_back(c);
  }
  return rig;
}

}  // namespace mvpose::geometry::testing
