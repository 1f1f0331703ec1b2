#pragma once

// What every reader of user YAML (configs, rigs, dataset labels, results) shares: the file's
// tree with errors that name the file and line, and the keys it must refuse (yaml-cpp keeps both
// entries of a key written twice and lookups see the first, so the second value would be ignored
// without a word).

#include <yaml-cpp/yaml.h>

#include <optional>
#include <set>
#include <string>

#include "core/error.h"
#include "core/io.h"

namespace mvpose::core {

/// The tree of a YAML file (JSON is YAML too). Throws mvpose::Error "cannot read <what> <path>:
/// <why>" where it cannot be read (read_file), "<path>:<line>: not valid <syntax>: <message>"
/// where it does not parse.
inline YAML::Node load_yaml_file(const std::string& path, const std::string& what,
                                 const std::string& syntax = "YAML") {
  const std::string text = read_file(path, what);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(path + ":" + std::to_string(e.mark.line + 1) + ": not valid " + syntax + ": " +
                e.msg);
  }
}

/// A key of a YAML mapping that a reader must refuse.
struct BadYamlKey {
  YAML::Node key;  ///< its node, for the line in the message
  bool repeated;   ///< given twice (else: a list or a mapping used as a key)
};

/// The first key of `map` that is not a name or repeats an earlier one; nullopt when none.
inline std::optional<BadYamlKey> first_bad_key(const YAML::Node& map) {
  std::set<std::string> keys;
  for (const auto& entry : map) {
    if (!entry.first.IsScalar()) return BadYamlKey{entry.first, false};
    if (!keys.insert(entry.first.Scalar()).second) return BadYamlKey{entry.first, true};
  }
  return std::nullopt;
}

}  // namespace mvpose::core
