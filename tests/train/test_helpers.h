#pragma once

// Small helpers shared by the tests of lib/train: fresh temporary folders and running Debian's
// python3 as an independent reader of what the code writes.

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace mvpose::train::testing {

/// An empty folder under the system temporary directory.
inline std::string fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "mvpose_train_test" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

struct CommandResult {
  int status = -1;
  std::string output;
};

/// Runs a shell command, capturing stdout and stderr.
inline CommandResult run_command(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t read = 0;
  while ((read = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), read);
  result.status = ::pclose(pipe);
  return result;
}

/// Debian's python3 (with numpy, matplotlib, torch), not the first python3 on PATH.
inline const char* kPython = "/usr/bin/python3";

inline bool python_available() { return std::filesystem::exists(kPython); }

}  // namespace mvpose::train::testing
