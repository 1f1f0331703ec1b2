#include "train/run_folder.h"

#include <spdlog/sinks/basic_file_sink.h>

#include <algorithm>
#include <filesystem>
#include <limits>

#include "core/config.h"
#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "train/checkpoint.h"

namespace mvpose::train {
namespace {

// train.log's line format: time, level, message.
const char* const kRunLogPattern = "[%Y-%m-%d %H:%M:%S.%e] [%l] %v";

namespace fs = std::filesystem;

struct Lines {
  std::vector<std::string> lines;
  /// The file ended in the middle of a line (a write cut short), which was dropped.
  bool had_partial = false;
};

Lines read_lines(const std::string& path) {
  Lines result;
  const std::string text = core::read_file(path, "run log");
  size_t begin = 0;
  while (begin < text.size()) {
    const size_t end = text.find('\n', begin);
    if (end == std::string::npos) {
      result.had_partial = true;
      break;
    }
    result.lines.push_back(text.substr(begin, end - begin));
    begin = end + 1;
  }
  return result;
}

void rewrite(const std::string& path, const std::vector<std::string>& lines) {
  core::write_file_atomic(path, [&](std::ostream& out) {
    for (const auto& line : lines) out << line << '\n';
  });
}

std::ofstream open_append(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  if (!out) throw Error("cannot append to " + path);
  return out;
}

int64_t parse_step(const std::string& text, const std::string& where) {
  try {
    size_t used = 0;
    const long long step = std::stoll(text, &used);
    if (used == text.size()) return step;
  } catch (const std::exception&) {
  }
  throw Error(where + ": expected an integer step, found '" + text + "'");
}

int64_t csv_step(const std::string& line, const std::string& where) {
  return parse_step(line.substr(0, line.find(',')), where);
}

int64_t jsonl_step(const std::string& line, const std::string& where) {
  const std::string prefix = "{\"step\":";
  if (line.rfind(prefix, 0) != 0)
    throw Error(where + ": expected a line starting with " + prefix +
                " (not an mvpose metrics log)");
  const size_t end = line.find_first_of(",}", prefix.size());
  return parse_step(line.substr(prefix.size(), end - prefix.size()), where);
}

std::string where(const std::string& path, size_t line_index) {
  return path + ":" + std::to_string(line_index + 1);
}

std::string csv_field(const LogValue& value, const std::string& path) {
  if (const auto* i = std::get_if<int64_t>(&value)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&value)) return core::format_number(*d);
  const auto& text = std::get<std::string>(value);
  if (text.find_first_of(",\n\r\"") != std::string::npos)
    throw Error(path + ": the value '" + text + "' holds a comma, quote or newline");
  return text;
}

void write_json_value(core::JsonWriter& json, const LogValue& value) {
  if (const auto* i = std::get_if<int64_t>(&value)) {
    json.value(*i);
  } else if (const auto* d = std::get_if<double>(&value)) {
    json.value(*d);
  } else {
    json.value(std::get<std::string>(value));
  }
}

int64_t row_step(const std::vector<LogValue>& row, const std::string& path) {
  if (row.empty() || !std::holds_alternative<int64_t>(row.front()))
    throw Error(path + ": the first value of a row must be the step (an integer)");
  return std::get<int64_t>(row.front());
}

void check_increasing(int64_t step, int64_t last, const std::string& path) {
  if (step < last)
    throw Error(path + ": step " + std::to_string(step) + " after step " + std::to_string(last) +
                "; rows must be logged in step order (resume with RunFolder::resume)");
}

// Keeps the header (when `header` is true) and the rows with a step <= `step`.
template <typename StepOf>
void truncate_lines(const std::string& path, bool header, int64_t step, StepOf step_of,
                    int64_t* last_step) {
  const Lines read = read_lines(path);
  std::vector<std::string> kept;
  *last_step = -1;
  for (size_t i = 0; i < read.lines.size(); ++i) {
    if (header && i == 0) {
      kept.push_back(read.lines[i]);
      continue;
    }
    const int64_t row = step_of(read.lines[i], where(path, i));
    if (row > step) continue;
    kept.push_back(read.lines[i]);
    *last_step = std::max(*last_step, row);
  }
  if (kept.size() != read.lines.size() || read.had_partial) rewrite(path, kept);
}

}  // namespace

void StepLog::truncate_after(int64_t step) {
  out_.close();
  truncate_lines(path_, header_, step, step_of_, &last_step_);
  out_ = open_append(path_);
}

void StepLog::append_line(int64_t step, const std::string& line) {
  check_increasing(step, last_step_, path_);
  out_ << line << '\n';
  out_.flush();
  if (!out_) throw Error("error while writing " + path_);
  last_step_ = step;
}

CsvLog::CsvLog(std::string path, std::vector<std::string> columns)
    : StepLog(std::move(path), true, csv_step), columns_(std::move(columns)) {
  if (columns_.empty() || columns_.front() != "step")
    throw Error(path_ + ": the first column of a metrics log must be 'step'");
  std::string header;
  for (const auto& column : columns_) header += (header.empty() ? "" : ",") + column;
  if (!fs::exists(path_) || fs::file_size(path_) == 0) {
    rewrite(path_, {header});
  } else {
    const Lines read = read_lines(path_);
    if (read.lines.empty() || read.lines.front() != header)
      throw Error(path_ + ": its header is '" + (read.lines.empty() ? "" : read.lines.front()) +
                  "', expected '" + header + "' (a log of another run or another version?)");
  }
  truncate_after(std::numeric_limits<int64_t>::max());
}

void CsvLog::append(const std::vector<LogValue>& row) {
  if (row.size() != columns_.size())
    throw Error(path_ + ": a row of " + std::to_string(row.size()) + " values for " +
                std::to_string(columns_.size()) + " columns");
  std::string line;
  for (const auto& value : row) line += (line.empty() ? "" : ",") + csv_field(value, path_);
  append_line(row_step(row, path_), line);
}

JsonlLog::JsonlLog(std::string path) : StepLog(std::move(path), false, jsonl_step) {
  if (!fs::exists(path_)) rewrite(path_, {});
  truncate_after(std::numeric_limits<int64_t>::max());
}

void JsonlLog::append(int64_t step, const std::vector<std::pair<std::string, LogValue>>& fields) {
  core::JsonWriter json(0);
  json.begin_object().key("step").value(step);
  for (const auto& [name, value] : fields) write_json_value(json.key(name), value);
  json.end_object();
  append_line(step, json.str());
}

void append_error_to_run_log(const std::string& dir, const std::string& message) {
  const auto path = fs::path(dir) / "train.log";
  if (!fs::exists(path)) return;
  try {
    auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path.string(), false);
    spdlog::logger logger("run", sink);
    logger.set_pattern(kRunLogPattern);
    logger.error(message);
    logger.flush();
  } catch (const spdlog::spdlog_ex&) {
    // The console still gets the error from main.
  }
}

RunLogSink::RunLogSink(const std::string& path) {
  try {
    sink_ = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, false);
  } catch (const spdlog::spdlog_ex& e) {
    throw Error("cannot open the log file " + path + ": " + e.what());
  }
  sink_->set_pattern(kRunLogPattern);
  auto logger = spdlog::default_logger();
  logger->sinks().push_back(sink_);
  previous_flush_level_ = logger->flush_level();
  logger->flush_on(spdlog::level::info);
}

RunLogSink::~RunLogSink() {
  auto logger = spdlog::default_logger();
  auto& sinks = logger->sinks();
  sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  logger->flush_on(previous_flush_level_);
  sink_->flush();
}

RunFolder::RunFolder(std::string dir, const RunColumns& columns)
    : dir_(std::move(dir)), columns_(columns) {
  core::make_directories(checkpoints_dir());
  auto with_step = [](std::vector<std::string> names) {
    names.insert(names.begin(), "step");
    return names;
  };
  steps_ = std::make_unique<CsvLog>((fs::path(dir_) / "metrics_steps.csv").string(),
                                    with_step(columns_.steps));
  epochs_ = std::make_unique<CsvLog>((fs::path(dir_) / "metrics_epochs.csv").string(),
                                     with_step(columns_.epochs));
  jsonl_ = std::make_unique<JsonlLog>((fs::path(dir_) / "metrics.jsonl").string());
  log_sink_ = std::make_unique<RunLogSink>(log_path());
}

RunFolder RunFolder::create(const std::string& dir, const core::Config& config,
                            const RunColumns& columns) {
  const auto config_file = fs::path(dir) / "config.yaml";
  const char* const logs[] = {"metrics_steps.csv", "metrics_epochs.csv", "metrics.jsonl"};
  if (fs::exists(config_file)) {
    if (!list_checkpoints((fs::path(dir) / "checkpoints").string()).empty())
      throw Error("run folder " + dir + " already holds a run (" + config_file.string() +
                  "); resume it or choose another folder");
    // A run that stopped before its first checkpoint has nothing to continue from: it starts
    // again here, and its train.log goes on so that what stopped it stays readable.
    spdlog::warn(
        "run folder {} holds a run that stopped before its first checkpoint (see its "
        "train.log): starting it again",
        dir);
    for (const char* log : logs) fs::remove(fs::path(dir) / log);
  } else {
    for (const char* log : logs)
      if (fs::exists(fs::path(dir) / log))
        throw Error("run folder " + dir + " holds " + log +
                    " but no config.yaml; choose another folder");
  }
  core::make_directories(dir);
  config.save(config_file.string());
  return RunFolder(dir, columns);
}

RunFolder RunFolder::resume(const std::string& dir, int64_t step, const RunColumns& columns) {
  if (!fs::exists(fs::path(dir) / "config.yaml"))
    throw Error("cannot resume: " + dir + " holds no run (no config.yaml)");
  RunFolder folder(dir, columns);
  folder.steps_->truncate_after(step);
  folder.epochs_->truncate_after(step);
  folder.jsonl_->truncate_after(step);
  spdlog::info("resuming the run in {} after step {}", dir, step);
  return folder;
}

void RunFolder::log(CsvLog& csv, const std::vector<std::string>& columns, const char* kind,
                    const std::vector<LogValue>& values) {
  if (values.size() != columns.size() + 1)
    throw Error(csv.path() + ": a row of " + std::to_string(values.size()) +
                " values for the step and " + std::to_string(columns.size()) + " columns");
  csv.append(values);
  std::vector<std::pair<std::string, LogValue>> fields = {{"kind", std::string(kind)}};
  for (size_t i = 0; i < columns.size(); ++i) fields.emplace_back(columns[i], values[i + 1]);
  jsonl_->append(row_step(values, csv.path()), fields);
}

void RunFolder::log_step(const std::vector<LogValue>& values) {
  log(*steps_, columns_.steps, "step", values);
}

void RunFolder::log_epoch(const std::vector<LogValue>& values) {
  log(*epochs_, columns_.epochs, "epoch", values);
}

std::string RunFolder::config_path() const { return (fs::path(dir_) / "config.yaml").string(); }
std::string RunFolder::checkpoints_dir() const { return (fs::path(dir_) / "checkpoints").string(); }
std::string RunFolder::log_path() const { return (fs::path(dir_) / "train.log").string(); }

}  // namespace mvpose::train
