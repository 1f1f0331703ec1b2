#pragma once

// A small rig for tests of triangulation and of the readers around it.

#include <Eigen/Core>
#include <string>

#include "geometry/camera.h"

namespace mvpose::geometry::testing {

// Three undistorted 1000x1000 cameras 3 m from the origin along x, y and -x, each looking at it
// (focal length 1000 px, principal point at the image centre).
inline Rig three_cameras() {
  Rig rig;
  const Eigen::Vector3d centres[] = {{3000, 0, 0}, {0, 3000, 0}, {-3000, 0, 0}};
  for (int i = 0; i < 3; ++i) {
    Camera c = look_at_camera("c" + std::to_string(i), centres[i], Eigen::Vector3d::Zero(), 0.0,
                              1000, 1000, 1000);
    c.K(0, 2) = c.K(1, 2) = 500;
    rig.cameras.push_back(c);
  }
  return rig;
}

}  // namespace mvpose::geometry::testing
