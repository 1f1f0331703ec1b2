#pragma once

// yaml-cpp keeps both entries of a key written twice and lookups see the first, so the second
// value would be ignored without a word: every reader of user YAML (configs, rigs) refuses it.

#include <yaml-cpp/yaml.h>

#include <optional>
#include <set>
#include <string>

namespace mvpose::core {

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
