#pragma once

// The one clock of timings, progress bars and timeouts.

#include <chrono>

namespace mvpose::core {

/// Seconds on the monotonic clock (std::chrono::steady_clock): only differences mean anything.
inline double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace mvpose::core
