#pragma once

#include <cstddef>
#include <string>

namespace mvpose::core {

/// Sets spdlog's level from a name (trace|debug|info|warn|error|off); throws on an unknown name.
void set_log_level(const std::string& level);

/// True when stderr is a terminal (progress bars draw only then).
bool stderr_is_terminal();

/// A progress report for a loop of known length: a bar redrawn in place on a terminal, a log
/// line every `log_every_seconds` otherwise. `status` is free text (loss, MPJPE, ...).
class Progress {
 public:
  Progress(std::string label, size_t total, double log_every_seconds = 10.0);
  ~Progress();
  void advance(size_t steps = 1, const std::string& status = "");
  void finish();

 private:
  void draw(bool final_line);
  std::string label_;
  size_t total_;
  size_t done_ = 0;
  double log_every_seconds_;
  double start_seconds_;
  double last_report_seconds_;
  std::string status_;
  bool terminal_;
  bool finished_ = false;
};

}  // namespace mvpose::core
