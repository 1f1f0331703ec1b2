#pragma once

// Rigs from the calibration files other tools write (`mvpose rig import`): anipose's
// calibration.toml, OpenCV FileStorage intri.yml / extri.yml as EasyMocap writes them, CMU
// Panoptic's calibration_<sequence>.json and COLMAP's text model. Each importer converts its
// format's conventions to mvpose's (x_cam = R x_world + t, OpenCV pixel centres at whole
// numbers, OpenCV's k1, k2, p1, p2, k3) and its unit of length to millimetres; README.md
// ("Importing a rig from another tool") states each format's conventions. Human3.6M's camera JSON
// and TotalCapture's calibration.cal have readers of their own (synth::h36m_rig_from_file,
// read_totalcapture_calibration).

#include <string>
#include <utility>
#include <vector>

#include "core/enum_names.h"
#include "geometry/camera.h"
#include "geometry/length_unit.h"

namespace mvpose::data {

/// The world unit a file's translations are in; every imported rig is in millimetres.
using geometry::LengthUnit;
using geometry::millimetres_per;

/// anipose / aniposelib `calibration.toml`: one `[cam_N]` table per camera with name, size
/// [width, height], matrix (K), distortions (OpenCV, 1-5 coefficients), rotation (Rodrigues
/// vector of cam_from_world) and translation, in `unit`. A fisheye camera is refused.
geometry::Rig import_anipose(const std::string& path, LengthUnit unit);

/// OpenCV FileStorage files as EasyMocap writes them: intri.yml (`names`, K_<cam>, dist_<cam>,
/// and H_<cam> / W_<cam> where present) and extri.yml (R_<cam> a Rodrigues vector or Rot_<cam> a
/// matrix, cam_from_world; T_<cam>, in `unit`). `image_size` (width, height) is used for cameras
/// whose file gives none; a camera with neither is an error.
geometry::Rig import_opencv_intri_extri(const std::string& intri_path,
                                        const std::string& extri_path, LengthUnit unit,
                                        std::pair<int, int> image_size = {0, 0});

/// CMU Panoptic `calibration_<sequence>.json`: `cameras`, each with name, type (vga, hd, kinect-
/// color), resolution, K, distCoef, R and t (centimetres). `names` chooses cameras by name, in
/// that order (empty: all of type `type`, or all when `type` is empty).
geometry::Rig import_panoptic(const std::string& path, const std::vector<std::string>& names,
                              const std::string& type = "");

/// COLMAP's text model: cameras.txt (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL or OPENCV)
/// and images.txt (cam_from_world as quaternion QW QX QY QZ and translation); one camera per
/// image, named by the image's file name without its extension. COLMAP's reconstructions have
/// no metric scale: `millimetres_per_unit` is the user's. COLMAP puts pixel centres at half
/// numbers, so the principal point moves by -0.5 px.
geometry::Rig import_colmap(const std::string& cameras_txt, const std::string& images_txt,
                            double millimetres_per_unit);

/// The text `mvpose rig show` prints: per camera its image size, focal lengths, centre, distance
/// to the rig's look-at point and where that point lands in its image; then the baselines.
std::string describe_rig(const geometry::Rig& rig);

}  // namespace mvpose::data
