#pragma once

// Helpers every test folder shares.

#include <functional>
#include <string>

#include "core/error.h"

namespace mvpose::testing {

/// Runs `f` and returns the message of the mvpose::Error it throws, or "(no error)" when it throws
/// nothing, so that `EXPECT_NE(error_of(...).find("..."), npos)` fails with a readable message.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace mvpose::testing
