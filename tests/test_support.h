#pragma once

// Helpers every test folder shares.

#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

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

/// A file's bytes ("" when it cannot be read).
inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

/// Replaces a file's content with `bytes`.
inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

/// An empty folder <system temp>/<suite>/<name>.
inline std::string empty_temp_dir(const std::string& suite, const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / suite / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

/// An empty folder <system temp>/mvpose_test/<name>, for the tests of train, deploy and scripts,
/// whose folder names are unique among them.
inline std::string fresh_dir(const std::string& name) {
  return empty_temp_dir("mvpose_test", name);
}

/// The rows of a CSV file (header included) split at commas, an empty field kept where a line
/// ends in a comma; no quoting (for the files tests write or expect).
inline std::vector<std::vector<std::string>> read_csv_rows(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::stringstream fields_in(line);
    for (std::string field; std::getline(fields_in, field, ',');) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    rows.push_back(fields);
  }
  return rows;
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

/// Debian's python3 (with numpy, matplotlib, torch), not the first python3 on PATH: the
/// independent reader of what the code writes.
inline const char* kPython = "/usr/bin/python3";

inline bool python_available() { return std::filesystem::exists(kPython); }

/// What spdlog's default logger writes while it lives (warnings included), for tests of what a
/// user is told.
class CapturedLog {
 public:
  CapturedLog() : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(text_)) {
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~CapturedLog() {
    auto& sinks = spdlog::default_logger()->sinks();
    for (auto it = sinks.begin(); it != sinks.end(); ++it)
      if (*it == sink_) {
        sinks.erase(it);
        break;
      }
  }
  CapturedLog(const CapturedLog&) = delete;
  CapturedLog& operator=(const CapturedLog&) = delete;
  std::string text() const { return text_.str(); }

 private:
  std::ostringstream text_;
  spdlog::sink_ptr sink_;
};

}  // namespace mvpose::testing
