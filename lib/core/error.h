#pragma once

#include <stdexcept>
#include <string>

namespace mvpose {

/// The one exception type for user-facing failures (bad input, bad config, numerical trouble).
/// Its message is meant for the user: it names the file, line or key and says what to do.
/// The CLI catches it, prints the message and exits non-zero.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace mvpose
