#pragma once

// The shared test helpers (tests/test_support.h) as the tests of lib/train name them, and the
// temporary folder they all use.

#include <string>

#include "../test_support.h"

namespace mvpose::train::testing {

using mvpose::testing::CommandResult;
using mvpose::testing::kPython;
using mvpose::testing::python_available;
using mvpose::testing::read_bytes;
using mvpose::testing::run_command;
using mvpose::testing::write_bytes;

/// An empty folder <system temp>/mvpose_train_test/<name>.
inline std::string fresh_dir(const std::string& name) {
  return mvpose::testing::empty_temp_dir("mvpose_train_test", name);
}

}  // namespace mvpose::train::testing
