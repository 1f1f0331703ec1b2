#pragma once

// Motion-capture clips worn by synthetic subjects: BVH and ASF/AMC files read with forward
// kinematics, mapped BY JOINT NAME onto h36m17, converted to millimetres in mvpose's z-up world.
//
// CMU name map (the CMU database's skeleton; BVH names from its cgspeed conversion, ASF names of
// the original; an ASF position is the END of the named bone):
//   h36m17     BVH joint        ASF bone end
//   Pelvis     Hips             root
//   RHip       RightHip         rhipjoint
//   RKnee      RightKnee        rfemur
//   RAnkle     RightAnkle       rtibia
//   LHip       LeftHip          lhipjoint
//   LKnee      LeftKnee         lfemur
//   LAnkle     LeftAnkle        ltibia
//   Spine      Chest            lowerback
//   Thorax     lowerneck        thorax
//   Nose       Head             upperneck
//   HeadTop    Head_End         head
//   RShoulder  RightShoulder    rclavicle
//   RElbow     RightElbow       rhumerus
//   RWrist     RightWrist       rradius
//   LShoulder  LeftShoulder     lclavicle
//   LElbow     LeftElbow        lhumerus
//   LWrist     LeftWrist        lradius

#include <map>
#include <string>
#include <vector>

#include "synth/motion.h"

namespace mvpose::synth {

struct MocapClip {
  std::string name;  ///< file stem, e.g. "131_01"
  double fps = 120.0;
  std::vector<Joints> frames;  ///< [frames][17] h36m17, world mm, z up (as captured)
};

/// For each h36m17 joint (in order), the source joint name for CMU BVH files.
const std::vector<std::string>& cmu_bvh_joint_names();
/// For each h36m17 joint (in order), the source bone name for CMU ASF files ("root" = pelvis).
const std::vector<std::string>& cmu_asf_joint_names();

/// Reads a BVH clip. `unit_mm`: millimetres per file unit (CMU: 25.4 / 0.45); the file is y-up.
MocapClip read_bvh_clip(const std::string& path, double unit_mm);
/// Reads an AMC clip with its ASF skeleton (units from the ASF); `fps`: the capture rate, which
/// AMC files do not store (CMU: 120).
MocapClip read_amc_clip(const std::string& asf_path, const std::string& amc_path, double fps);

/// Every *.bvh and *.amc in `dir` (an AMC pairs with the ASF named by its prefix before '_',
/// `02_01.amc` with `02.asf`, or with the only ASF of the folder). Sorted by file name.
/// Throws mvpose::Error when the folder is missing or holds no clip.
std::vector<MocapClip> load_mocap_dir(const std::string& dir, double bvh_unit_mm, double amc_fps);

/// A window of `frames` frames at `fps` starting at a random time (linear interpolation between
/// captured frames; a clip shorter than the window plays forwards then backwards).
std::vector<Joints> sample_clip(const MocapClip& clip, int frames, double fps, Random& rng);

}  // namespace mvpose::synth
