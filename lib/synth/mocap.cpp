#include "synth/mocap.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "data/joints.h"
#include "synth/asf_amc.h"
#include "synth/bvh.h"

namespace mvpose::synth {
namespace {

// y-up capture axes to mvpose's z-up world: (x, y, z) -> (x, -z, y), a proper rotation.
Eigen::Vector3d z_up(const Eigen::Vector3d& y_up, double unit_mm) {
  return unit_mm * Eigen::Vector3d(y_up.x(), -y_up.z(), y_up.y());
}

// For each h36m17 joint the map gives a source name; the map is written against h36m17's joint
// NAMES so a change of joint order cannot silently permute it.
std::vector<std::string> in_h36m_order(const std::map<std::string, std::string>& by_name) {
  const auto& set = data::h36m17();
  std::vector<std::string> out;
  for (const auto& joint : set.joints) out.push_back(by_name.at(joint));
  return out;
}

std::string stem(const std::filesystem::path& path) { return path.stem().string(); }

}  // namespace

const std::vector<std::string>& cmu_bvh_joint_names() {
  static const std::vector<std::string> names = in_h36m_order({
      {"Pelvis", "Hips"},
      {"RHip", "RightHip"},
      {"RKnee", "RightKnee"},
      {"RAnkle", "RightAnkle"},
      {"LHip", "LeftHip"},
      {"LKnee", "LeftKnee"},
      {"LAnkle", "LeftAnkle"},
      {"Spine", "Chest"},
      {"Thorax", "lowerneck"},
      {"Nose", "Head"},
      {"HeadTop", "Head_End"},
      {"RShoulder", "RightShoulder"},
      {"RElbow", "RightElbow"},
      {"RWrist", "RightWrist"},
      {"LShoulder", "LeftShoulder"},
      {"LElbow", "LeftElbow"},
      {"LWrist", "LeftWrist"},
  });
  return names;
}

const std::vector<std::string>& cmu_asf_joint_names() {
  static const std::vector<std::string> names = in_h36m_order({
      {"Pelvis", "root"},
      {"RHip", "rhipjoint"},
      {"RKnee", "rfemur"},
      {"RAnkle", "rtibia"},
      {"LHip", "lhipjoint"},
      {"LKnee", "lfemur"},
      {"LAnkle", "ltibia"},
      {"Spine", "lowerback"},
      {"Thorax", "thorax"},
      {"Nose", "upperneck"},
      {"HeadTop", "head"},
      {"RShoulder", "rclavicle"},
      {"RElbow", "rhumerus"},
      {"RWrist", "rradius"},
      {"LShoulder", "lclavicle"},
      {"LElbow", "lhumerus"},
      {"LWrist", "lradius"},
  });
  return names;
}

MocapClip read_bvh_clip(const std::string& path, double unit_mm) {
  const BvhMotion motion = read_bvh(path);
  std::vector<int> source;
  for (const auto& name : cmu_bvh_joint_names()) {
    int found = -1;
    for (size_t j = 0; j < motion.joints.size(); ++j)
      if (motion.joints[j].name == name) found = static_cast<int>(j);
    if (found < 0)
      throw Error(path + ": BVH has no joint '" + name +
                  "' (the CMU name map of lib/synth/mocap.h expects it)");
    source.push_back(found);
  }
  MocapClip clip;
  clip.name = stem(path);
  clip.fps = 1.0 / motion.frame_time;
  for (int f = 0; f < static_cast<int>(motion.frames.size()); ++f) {
    const auto positions = bvh_positions(motion, f);
    Joints joints;
    for (int j : source) joints.push_back(z_up(positions[j], unit_mm));
    clip.frames.push_back(std::move(joints));
  }
  return clip;
}

MocapClip read_amc_clip(const std::string& asf_path, const std::string& amc_path, double fps) {
  const AsfSkeleton skeleton = read_asf(asf_path);
  for (const auto& name : cmu_asf_joint_names())
    if (name != "root" && skeleton.index_of(name) < 0)
      throw Error(asf_path + ": ASF has no bone '" + name +
                  "' (the CMU name map of lib/synth/mocap.h expects it)");
  MocapClip clip;
  clip.name = stem(amc_path);
  clip.fps = fps;
  for (const auto& frame : read_amc(amc_path, skeleton)) {
    const auto positions = asf_positions(skeleton, frame);
    Joints joints;
    for (const auto& name : cmu_asf_joint_names())
      joints.push_back(z_up(positions.at(name), skeleton.length_unit_mm));
    clip.frames.push_back(std::move(joints));
  }
  return clip;
}

std::vector<MocapClip> load_mocap_dir(const std::string& dir, double bvh_unit_mm, double amc_fps) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir))
    throw Error("motion.mocap_dir '" + dir +
                "' is not a folder (set it to a folder of .bvh or "
                ".asf/.amc files)");
  std::vector<fs::path> files, asfs;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".bvh" || ext == ".amc") files.push_back(entry.path());
    if (ext == ".asf") asfs.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<MocapClip> clips;
  for (const auto& file : files) {
    if (file.extension() == ".bvh") {
      clips.push_back(read_bvh_clip(file.string(), bvh_unit_mm));
      continue;
    }
    const std::string prefix = stem(file).substr(0, stem(file).find('_'));
    fs::path asf = file.parent_path() / (prefix + ".asf");
    if (!fs::exists(asf)) {
      if (asfs.size() != 1)
        throw Error(file.string() + ": no ASF skeleton '" + asf.string() +
                    "' for this AMC (name it after the AMC's prefix)");
      asf = asfs[0];
    }
    clips.push_back(read_amc_clip(asf.string(), file.string(), amc_fps));
  }
  if (clips.empty()) throw Error("motion.mocap_dir '" + dir + "' holds no .bvh or .amc file");
  for (const auto& clip : clips)
    if (clip.frames.size() < 2)
      throw Error("mocap clip '" + clip.name + "' has fewer than 2 frames");
  return clips;
}

std::vector<Joints> sample_clip(const MocapClip& clip, int frames, double fps, Random& rng) {
  const double step = clip.fps / fps;  // captured frames per output frame
  const double span = step * (frames - 1);
  const double last = static_cast<double>(clip.frames.size() - 1);
  const double start = span < last ? rng.uniform(0.0, last - span) : 0.0;
  std::vector<Joints> out;
  out.reserve(frames);
  for (int f = 0; f < frames; ++f) {
    double at = start + step * f;
    // Ping-pong past the end of a short clip: continuous positions, no jump.
    const double period = 2.0 * last;
    at = std::fmod(at, period);
    if (at > last) at = period - at;
    const int i = std::min(static_cast<int>(at), static_cast<int>(last) - 1);
    const double w = at - i;
    Joints joints(clip.frames[i].size());
    for (size_t j = 0; j < joints.size(); ++j)
      joints[j] = (1 - w) * clip.frames[i][j] + w * clip.frames[i + 1][j];
    out.push_back(std::move(joints));
  }
  return out;
}

}  // namespace mvpose::synth
