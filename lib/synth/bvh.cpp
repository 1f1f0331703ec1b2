#include "synth/bvh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <sstream>

#include "core/error.h"
#include "core/io.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

// Whitespace tokens with their line numbers, so errors can name the line.
struct Tokens {
  std::vector<std::string> words;
  std::vector<int> lines;
  size_t at = 0;
  std::string origin;

  bool done() const { return at >= words.size(); }
  std::string where() const {
    const size_t last = at > 0 ? at - 1 : 0;  // the token just read
    const int line = lines.empty() ? 0 : lines[std::min(last, lines.size() - 1)];
    return origin + ":" + std::to_string(line);
  }
  const std::string& next() {
    if (done()) throw Error(origin + ": unexpected end of BVH file");
    return words[at++];
  }
  void expect(const std::string& word) {
    const std::string got = next();
    if (got != word)
      throw Error(where() + ": expected '" + word + "' in BVH file, found '" + got + "'");
  }
  double number() {
    const std::string word = next();
    try {
      size_t used = 0;
      const double value = std::stod(word, &used);
      if (used != word.size()) throw std::invalid_argument(word);
      return value;
    } catch (const std::exception&) {
      throw Error(where() + ": expected a number in BVH file, found '" + word + "'");
    }
  }
};

Tokens tokenize(const std::string& text, const std::string& origin) {
  Tokens tokens;
  tokens.origin = origin;
  std::istringstream stream(text);
  std::string line;
  int number = 0;
  while (std::getline(stream, line)) {
    ++number;
    std::istringstream words(line);
    std::string word;
    while (words >> word) {
      tokens.words.push_back(word);
      tokens.lines.push_back(number);
    }
  }
  return tokens;
}

void parse_joint(Tokens& tokens, int parent, const std::string& name, BvhMotion* motion) {
  BvhJoint joint;
  joint.name = name;
  joint.parent = parent;
  tokens.expect("{");
  tokens.expect("OFFSET");
  for (int a = 0; a < 3; ++a) joint.offset[a] = tokens.number();
  const int index = static_cast<int>(motion->joints.size());
  const bool end_site = name.size() > 4 && name.compare(name.size() - 4, 4, "_End") == 0 &&
                        parent >= 0 && motion->joints[parent].name + "_End" == name;
  if (!end_site) {
    tokens.expect("CHANNELS");
    const double count = tokens.number();
    if (count < 0 || count > 6 || count != static_cast<int>(count))
      throw Error(tokens.where() + ": BVH joint '" + name + "' has a bad channel count");
    for (int c = 0; c < static_cast<int>(count); ++c) {
      const std::string channel = tokens.next();
      static const char* known[] = {"Xposition", "Yposition", "Zposition",
                                    "Xrotation", "Yrotation", "Zrotation"};
      if (std::find(std::begin(known), std::end(known), channel) == std::end(known))
        throw Error(tokens.where() + ": unknown BVH channel '" + channel + "'");
      joint.channels.push_back(channel);
    }
  }
  joint.first_channel = motion->channel_count;
  motion->channel_count += static_cast<int>(joint.channels.size());
  motion->joints.push_back(joint);
  while (true) {
    const std::string word = tokens.next();
    if (word == "}") return;
    if (word == "JOINT") {
      const std::string child = tokens.next();
      parse_joint(tokens, index, child, motion);
    } else if (word == "End") {
      tokens.expect("Site");
      parse_joint(tokens, index, name + "_End", motion);
    } else {
      throw Error(tokens.where() + ": unexpected '" + word + "' in BVH joint '" + name + "'");
    }
  }
}

}  // namespace

BvhMotion parse_bvh(const std::string& text, const std::string& origin) {
  Tokens tokens = tokenize(text, origin);
  BvhMotion motion;
  tokens.expect("HIERARCHY");
  tokens.expect("ROOT");
  const std::string root = tokens.next();
  parse_joint(tokens, -1, root, &motion);
  tokens.expect("MOTION");
  tokens.expect("Frames:");
  const double frames = tokens.number();
  tokens.expect("Frame");
  tokens.expect("Time:");
  motion.frame_time = tokens.number();
  if (frames < 0 || !(motion.frame_time > 0))
    throw Error(tokens.where() + ": BVH frame count or frame time is not positive");
  motion.frames.resize(static_cast<size_t>(frames));
  for (auto& values : motion.frames) {
    values.resize(motion.channel_count);
    for (auto& value : values) value = tokens.number();
  }
  if (!tokens.done())
    throw Error(tokens.where() + ": BVH file has more values than its " +
                std::to_string(motion.frames.size()) + " frames");
  return motion;
}

BvhMotion read_bvh(const std::string& path) {
  return parse_bvh(core::read_file(path, "BVH file"), path);
}

std::vector<Eigen::Vector3d> bvh_positions(const BvhMotion& motion, int frame) {
  if (frame < 0 || frame >= static_cast<int>(motion.frames.size()))
    throw Error("BVH frame " + std::to_string(frame) + " is out of range (0.." +
                std::to_string(motion.frames.size()) + ")");
  const auto& values = motion.frames[frame];
  std::vector<Eigen::Isometry3d> global(motion.joints.size());
  std::vector<Eigen::Vector3d> positions(motion.joints.size());
  for (size_t j = 0; j < motion.joints.size(); ++j) {
    const BvhJoint& joint = motion.joints[j];
    Eigen::Vector3d translation = joint.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const std::string& channel = joint.channels[c];
      const double value = values[joint.first_channel + c];
      const int axis = channel[0] - 'X';
      if (channel.compare(1, 8, "position") == 0) {
        translation[axis] += value;
      } else {
        rotation =
            rotation * Eigen::AngleAxisd(value * core::kPi / 180.0, Eigen::Vector3d::Unit(axis))
                           .toRotationMatrix();
      }
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.linear() = rotation;
    local.translation() = translation;
    global[j] = joint.parent < 0 ? local : global[joint.parent] * local;
    positions[j] = global[j].translation();
  }
  return positions;
}

}  // namespace mvpose::synth
