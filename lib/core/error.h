#pragma once

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvpose {

/// The one exception type for user-facing failures (bad input, bad config, numerical trouble).
/// Its message is meant for the user: it names the file, line or key and says what to do.
/// The CLI catches it, prints the message and exits non-zero.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// Throws Error("<what> lists '<name>' twice") when a list of names (cameras, subjects) repeats
/// one: a camera listed twice would feed the same view twice and pass for a wider rig.
inline void require_distinct(const std::vector<std::string>& names, const std::string& what) {
  for (auto it = names.begin(); it != names.end(); ++it)
    if (std::find(names.begin(), it, *it) != it) throw Error(what + " lists '" + *it + "' twice");
}

}  // namespace mvpose
