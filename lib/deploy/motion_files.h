#pragma once

// A predicted 3D joint sequence as files that animation and biomechanics tools read:
//   TRC (OpenSim markers): every joint a marker, world axes and units as given. A joint with a
//     coordinate that is not finite is written as three empty fields, which OpenSim reads as a
//     missing marker.
//   BVH (Biovision hierarchy): the skeleton as a joint tree from its root, a constant rest pose
//     and per-frame rotations whose forward kinematics put every joint in the direction the
//     prediction has it. Predicted bone lengths vary from frame to frame; a BVH bone cannot, so
//     each bone takes its median length (the mean of the middle two for an even count) over the
//     frames whose joints are all finite, and the rest pose its directions from the first such
//     frame. A frame with a joint that is not finite (a failed prediction) repeats the frame
//     written before it; failed frames before the first good one hold the rest pose at the
//     first good frame's root.
// Both write atomically (nothing half-written on failure) and throw mvpose::Error naming the file
// and the problem on bad input, writing nothing.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/joints.h"

namespace mvpose::deploy {

struct MotionSequence {
  /// Joint names (output order), bones as pairs of joint indices in either order, and the root
  /// joint (the BVH ROOT), e.g. data::h36m17() (root: Pelvis).
  data::JointSet skeleton;
  /// [frames][joints] positions in world units; a frame whose joints are not all finite is a
  /// frame the prediction failed on.
  std::vector<std::vector<Eigen::Vector3d>> frames;
  /// Frames per second (> 0).
  double fps = 0;
  /// Length unit of the positions for the TRC header: "mm", "cm" or "m"; empty means "mm".
  std::string unit;
};

/// An OpenSim TRC marker file (tab-separated, laid out as OpenSim's own writer does: every value
/// followed by a tab). Frames are numbered from 1, time = (frame - 1) / fps. `path` is the file
/// the text is for: its name goes in the header, and errors name it.
std::string trc_text(const MotionSequence& motion, const std::string& path);
/// Writes trc_text(motion, path) to `path`.
void write_trc(const MotionSequence& motion, const std::string& path);

/// A BVH file: ROOT = the skeleton's root with channels "Xposition Yposition Zposition
/// Zrotation Xrotation Yrotation" (root position = the frame's root joint), every other joint a
/// JOINT with "Zrotation Xrotation Yrotation" (R = Rz Rx Ry, degrees), each leaf closed by an End
/// Site at the leaf itself (offset 0). Axes and units are the input's. A joint with one child is
/// turned by the smallest rotation that points its bone (no twist added); a joint with several
/// children by the rotation that best fits all of them (Kabsch). Throws mvpose::Error also when
/// the bones do not form a tree over all joints from the root, or no frame is all finite; errors
/// name `path`.
std::string bvh_text(const MotionSequence& motion, const std::string& path);
/// Writes bvh_text(motion, path) to `path`.
void write_bvh(const MotionSequence& motion, const std::string& path);

}  // namespace mvpose::deploy
