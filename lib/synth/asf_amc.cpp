#include "synth/asf_amc.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <sstream>

#include "core/error.h"
#include "core/io.h"
#include "core/math.h"

namespace mvpose::synth {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::istringstream stream(line);
  std::vector<std::string> words;
  std::string word;
  while (stream >> word) words.push_back(word);
  return words;
}

double to_number(const std::string& word, const std::string& where) {
  try {
    size_t used = 0;
    const double value = std::stod(word, &used);
    if (used == word.size()) return value;
  } catch (const std::exception&) {
  }
  throw Error(where + ": expected a number, found '" + word + "'");
}

bool is_axis_letter(char c) { return c != '\0' && std::strchr("XYZxyz", c) != nullptr; }

// Acclaim's Euler convention: for the order string "XYZ" the rotation is Rz · Ry · Rx. The
// letters are checked by the parser (is_axis_letter).
Eigen::Matrix3d euler(const Eigen::Vector3d& degrees, const std::string& order) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (char axis : order) {
    const int a = std::toupper(axis) - 'X';
    r = Eigen::AngleAxisd(degrees[a] * core::kPi / 180.0, Eigen::Vector3d::Unit(a))
            .toRotationMatrix() *
        r;
  }
  return r;
}

}  // namespace

int AsfSkeleton::index_of(const std::string& name) const {
  for (size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == name) return static_cast<int>(i);
  return -1;
}

AsfSkeleton parse_asf(const std::string& text, const std::string& origin) {
  AsfSkeleton skeleton;
  std::vector<AsfBone> unordered;
  std::map<std::string, std::string> parent_of;
  std::istringstream stream(text);
  std::string line, section;
  int number = 0;
  AsfBone* bone = nullptr;
  const auto where = [&] { return origin + ":" + std::to_string(number); };
  while (std::getline(stream, line)) {
    ++number;
    const auto words = split(line);
    if (words.empty() || words[0][0] == '#') continue;
    if (words[0][0] == ':') {
      section = words[0];
      continue;
    }
    if (section == ":units") {
      if (words[0] == "length" && words.size() > 1) {
        const double length = to_number(words[1], where());
        if (!(length > 0)) throw Error(where() + ": ASF length unit must be positive");
        skeleton.length_unit_mm = 25.4 / length;  // `length 0.45`: 1 unit = 1/0.45 inch
      }
      if (words[0] == "angle" && words.size() > 1) skeleton.degrees = words[1] == "deg";
    } else if (section == ":root") {
      if (words[0] == "order") {
        skeleton.root_order.assign(words.begin() + 1, words.end());
        for (const auto& channel : skeleton.root_order)
          if (channel.size() != 2 || !std::strchr("TtRr", channel[0]) ||
              !is_axis_letter(channel[1]))
            throw Error(where() + ": ASF root order channel '" + channel +
                        "' is not one of TX TY TZ RX RY RZ");
      }
      if (words[0] == "orientation" && words.size() >= 4) {
        const Eigen::Vector3d angles(to_number(words[1], where()), to_number(words[2], where()),
                                     to_number(words[3], where()));
        skeleton.root_axis = euler(angles, "XYZ");
      }
    } else if (section == ":bonedata") {
      if (words[0] == "begin") {
        unordered.emplace_back();
        bone = &unordered.back();
      } else if (words[0] == "end") {
        bone = nullptr;
      } else if (bone == nullptr) {
        throw Error(where() + ": ASF bone data outside begin/end");
      } else if (words[0] == "name" && words.size() > 1) {
        bone->name = words[1];
      } else if (words[0] == "direction" && words.size() >= 4) {
        for (int a = 0; a < 3; ++a) bone->direction[a] = to_number(words[1 + a], where());
      } else if (words[0] == "length" && words.size() > 1) {
        bone->length = to_number(words[1], where());
      } else if (words[0] == "axis" && words.size() >= 5) {
        const Eigen::Vector3d angles(to_number(words[1], where()), to_number(words[2], where()),
                                     to_number(words[3], where()));
        const std::string& order = words[4];
        if (order.size() != 3 || !std::all_of(order.begin(), order.end(), is_axis_letter))
          throw Error(where() + ": ASF axis order '" + order + "' is not three of X, Y, Z");
        bone->axis = euler(angles, order);
      } else if (words[0] == "dof") {
        bone->dof.assign(words.begin() + 1, words.end());
        for (const auto& d : bone->dof)
          if (d != "rx" && d != "ry" && d != "rz")
            throw Error(where() + ": ASF dof '" + d + "' is not supported (rx|ry|rz)");
      }
    } else if (section == ":hierarchy") {
      if (words[0] == "begin" || words[0] == "end") continue;
      for (size_t i = 1; i < words.size(); ++i) parent_of[words[i]] = words[0];
    }
  }
  if (!skeleton.degrees) throw Error(origin + ": ASF angles in radians are not supported");
  // Directions are unit vectors written with 6 digits: normalise them so bones keep `length`.
  for (auto& b : unordered) {
    if (b.direction.norm() < 1e-9)
      throw Error(origin + ": ASF bone '" + b.name + "' has no direction");
    b.direction.normalize();
  }
  // Order bones so parents come first.
  std::vector<bool> placed(unordered.size(), false);
  for (size_t sweep = 0; sweep <= unordered.size(); ++sweep) {
    for (size_t i = 0; i < unordered.size(); ++i) {
      if (placed[i]) continue;
      const auto found = parent_of.find(unordered[i].name);
      if (found == parent_of.end())
        throw Error(origin + ": ASF bone '" + unordered[i].name + "' is not in :hierarchy");
      const int parent = found->second == "root" ? -1 : skeleton.index_of(found->second);
      if (found->second != "root" && parent < 0) continue;
      AsfBone b = unordered[i];
      b.parent = parent;
      skeleton.bones.push_back(b);
      placed[i] = true;
    }
  }
  if (skeleton.bones.size() != unordered.size())
    throw Error(origin + ": ASF :hierarchy names a parent that is not a bone");
  return skeleton;
}

AsfSkeleton read_asf(const std::string& path) {
  return parse_asf(core::read_file(path, "ASF file"), path);
}

std::vector<AmcFrame> parse_amc(const std::string& text, const std::string& origin,
                                const AsfSkeleton& skeleton) {
  std::vector<AmcFrame> frames;
  std::istringstream stream(text);
  std::string line;
  int number = 0;
  while (std::getline(stream, line)) {
    ++number;
    const auto words = split(line);
    if (words.empty() || words[0][0] == '#' || words[0][0] == ':') continue;
    const std::string where = origin + ":" + std::to_string(number);
    if (words.size() == 1 && std::isdigit(static_cast<unsigned char>(words[0][0]))) {
      frames.emplace_back();
      continue;
    }
    if (frames.empty()) throw Error(where + ": AMC values before the first frame number");
    size_t expected = 0;
    if (words[0] == "root") {
      expected = skeleton.root_order.size();
    } else {
      const int bone = skeleton.index_of(words[0]);
      if (bone < 0) throw Error(where + ": AMC names bone '" + words[0] + "' absent from the ASF");
      expected = skeleton.bones[bone].dof.size();
    }
    if (words.size() - 1 != expected)
      throw Error(where + ": AMC bone '" + words[0] + "' has " + std::to_string(words.size() - 1) +
                  " values, the ASF declares " + std::to_string(expected));
    std::vector<double> values;
    for (size_t i = 1; i < words.size(); ++i) values.push_back(to_number(words[i], where));
    frames.back().values[words[0]] = values;
  }
  return frames;
}

std::vector<AmcFrame> read_amc(const std::string& path, const AsfSkeleton& skeleton) {
  return parse_amc(core::read_file(path, "AMC file"), path, skeleton);
}

std::map<std::string, Eigen::Vector3d> asf_positions(const AsfSkeleton& skeleton,
                                                     const AmcFrame& frame) {
  std::map<std::string, Eigen::Vector3d> positions;
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_angles = Eigen::Vector3d::Zero();
  std::string root_rotation_order;
  const auto root = frame.values.find("root");
  if (root != frame.values.end()) {
    for (size_t i = 0; i < skeleton.root_order.size(); ++i) {
      const std::string& channel = skeleton.root_order[i];
      const int axis = std::toupper(channel[1]) - 'X';
      if (channel[0] == 'T' || channel[0] == 't') {
        root_position[axis] = root->second[i];
      } else {
        root_angles[axis] = root->second[i];
        root_rotation_order += channel[1];
      }
    }
  }
  if (root_rotation_order.empty()) root_rotation_order = "XYZ";
  const Eigen::Matrix3d root_global =
      skeleton.root_axis * euler(root_angles, root_rotation_order) * skeleton.root_axis.transpose();
  positions["root"] = root_position;
  std::vector<Eigen::Matrix3d> global(skeleton.bones.size());
  std::vector<Eigen::Vector3d> end(skeleton.bones.size());
  for (size_t b = 0; b < skeleton.bones.size(); ++b) {
    const AsfBone& bone = skeleton.bones[b];
    Eigen::Vector3d angles = Eigen::Vector3d::Zero();
    std::string order;
    const auto values = frame.values.find(bone.name);
    for (size_t d = 0; d < bone.dof.size(); ++d) {
      const int axis = bone.dof[d][1] - 'x';
      if (values != frame.values.end()) angles[axis] = values->second[d];
      order += static_cast<char>('X' + axis);
    }
    if (order.empty()) order = "XYZ";
    const Eigen::Matrix3d parent = bone.parent < 0 ? root_global : global[bone.parent];
    const Eigen::Vector3d start = bone.parent < 0 ? root_position : end[bone.parent];
    global[b] = parent * bone.axis * euler(angles, order) * bone.axis.transpose();
    end[b] = start + bone.length * (global[b] * bone.direction);
    positions[bone.name] = end[b];
  }
  return positions;
}

}  // namespace mvpose::synth
