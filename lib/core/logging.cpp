#include "core/logging.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>

#include "core/clock.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

std::string format_duration(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(text, sizeof text, "%02ld:%02ld", s / 60, s % 60);
  return text;
}

}  // namespace

void set_log_level(const std::string& level) {
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off")
    throw Error("unknown log level '" + level + "' (trace|debug|info|warn|error|off)");
  spdlog::set_level(parsed);
}

bool stderr_is_terminal() { return ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label, size_t total, double log_every_seconds)
    : label_(std::move(label)),
      total_(total),
      log_every_seconds_(log_every_seconds),
      start_seconds_(now_seconds()),
      last_report_seconds_(start_seconds_),
      // Drawn only where info lines are shown (not by the quiet ranks of a data-parallel run).
      terminal_(stderr_is_terminal() && spdlog::should_log(spdlog::level::info)) {}

Progress::~Progress() {
  if (!finished_ && done_ > 0) finish();
}

void Progress::advance(size_t steps, const std::string& status) {
  done_ += steps;
  if (!status.empty()) status_ = status;
  const double now = now_seconds();
  if (terminal_ && now - last_report_seconds_ > 0.1) {
    last_report_seconds_ = now;
    draw(false);
  } else if (!terminal_ && now - last_report_seconds_ > log_every_seconds_) {
    last_report_seconds_ = now;
    draw(false);
  }
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final_line) {
  const double elapsed = now_seconds() - start_seconds_;
  const double fraction = total_ ? static_cast<double>(done_) / total_ : 1.0;
  const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  const double eta = rate > 0 && total_ > done_ ? (total_ - done_) / rate : 0.0;
  char numbers[128];
  std::snprintf(numbers, sizeof numbers, "%zu/%zu %.1f/s %s<%s", done_, total_, rate,
                format_duration(elapsed).c_str(), format_duration(eta).c_str());
  if (terminal_) {
    constexpr int kWidth = 28;
    const int filled = static_cast<int>(fraction * kWidth);
    std::string bar(filled, '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r\033[K%s [%s] %s %s", label_.c_str(), bar.c_str(), numbers,
                 status_.c_str());
    if (final_line) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  } else {
    spdlog::info("{} {:.0f}% {} {}", label_, 100.0 * fraction, numbers, status_);
  }
}

}  // namespace mvpose::core
