#pragma once

// The folder a training run writes:
//   config.yaml          the resolved config (written once, when the run starts)
//   metrics_steps.csv    one row per logged optimiser step
//   metrics_epochs.csv   one row per epoch (losses, validation MPJPE, learning rate)
//   metrics.jsonl        both kinds of rows as JSON objects, one per line
//   checkpoints/         step_<step>.ckpt and best.ckpt (see checkpoint.h)
//   train.log            the log, through an spdlog file sink added for the run
// Every log is keyed by the optimiser step in its first column. Rows are flushed as they are
// written, so a crash loses at most the line being written; resuming from the checkpoint of step
// S drops the rows logged after S (and a partial last line), so no row appears twice.

#include <spdlog/sinks/sink.h>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/config_fwd.h"

namespace mvpose::train {

using LogValue = std::variant<int64_t, double, std::string>;

/// What both logs are: an append-only file of rows in step order, flushed row by row, cut back to
/// a step when a run resumes.
class StepLog {
 public:
  /// Drops the rows whose step is greater than `step`.
  void truncate_after(int64_t step);
  /// The step of the last row; -1 when there is none.
  int64_t last_step() const { return last_step_; }
  const std::string& path() const { return path_; }

 protected:
  // Reads a row's step; `where` names the file and line in its errors.
  using StepOf = int64_t (*)(const std::string& line, const std::string& where);
  // `header`: the first line of the file is a header, not a row.
  StepLog(std::string path, bool header, StepOf step_of)
      : path_(std::move(path)), header_(header), step_of_(step_of) {}
  // Appends `line` as the row of `step` (not below the last one) and flushes it.
  void append_line(int64_t step, const std::string& line);

  std::string path_;

 private:
  bool header_;
  StepOf step_of_;
  std::ofstream out_;
  int64_t last_step_ = -1;
};

/// An append-only CSV with a fixed header whose first column is the step.
class CsvLog : public StepLog {
 public:
  /// Creates `path` with `columns` as header, or reopens it: an existing file must have the same
  /// header. A partial last line (from a crash) is dropped.
  CsvLog(std::string path, std::vector<std::string> columns);
  /// Appends one row (values in column order, the first an int64 step not below the last one)
  /// and flushes it.
  void append(const std::vector<LogValue>& row);

 private:
  std::vector<std::string> columns_;
};

/// An append-only JSON Lines file: one object per line, its first key "step".
class JsonlLog : public StepLog {
 public:
  explicit JsonlLog(std::string path);
  /// Appends {"step": step, fields...} and flushes it.
  void append(int64_t step, const std::vector<std::pair<std::string, LogValue>>& fields);
};

/// Adds a file sink to spdlog's default logger for as long as it lives (appending, flushed at
/// each message of level info or above).
class RunLogSink {
 public:
  explicit RunLogSink(const std::string& path);
  ~RunLogSink();
  RunLogSink(const RunLogSink&) = delete;
  RunLogSink& operator=(const RunLogSink&) = delete;

 private:
  spdlog::sink_ptr sink_;
  spdlog::level::level_enum previous_flush_level_;
};

/// Appends an error line to `dir`/train.log, when there is one, and nowhere else (for errors that
/// end a run after its log's sink is gone, which main reports on the console).
void append_error_to_run_log(const std::string& dir, const std::string& message);

/// Column names of the two CSV logs; "step" is added in front of both.
struct RunColumns {
  std::vector<std::string> steps = {"stage", "epoch", "loss", "lr", "grad_norm"};
  std::vector<std::string> epochs = {"stage", "epoch", "train_loss", "val_mpjpe", "lr"};
};

class RunFolder {
 public:
  /// Starts a new run in `dir`: writes config.yaml and creates the logs. Throws mvpose::Error when
  /// `dir` already holds a run (resume it, or choose another folder), except one that stopped
  /// before its first checkpoint, which starts again (its train.log goes on).
  static RunFolder create(const std::string& dir, const core::Config& config,
                          const RunColumns& columns = {});
  /// Reopens the run in `dir` to continue after the checkpoint of `step`: the rows logged after
  /// that step are dropped. Throws when `dir` holds no run.
  static RunFolder resume(const std::string& dir, int64_t step, const RunColumns& columns = {});

  /// Appends to metrics_steps.csv and to metrics.jsonl (as "kind": "step").
  void log_step(const std::vector<LogValue>& values);
  /// Appends to metrics_epochs.csv and to metrics.jsonl (as "kind": "epoch").
  void log_epoch(const std::vector<LogValue>& values);

  const std::string& dir() const { return dir_; }
  std::string config_path() const;
  std::string checkpoints_dir() const;
  std::string log_path() const;
  CsvLog& steps() { return *steps_; }
  CsvLog& epochs() { return *epochs_; }
  JsonlLog& jsonl() { return *jsonl_; }

 private:
  RunFolder(std::string dir, const RunColumns& columns);
  void log(CsvLog& csv, const std::vector<std::string>& columns, const char* kind,
           const std::vector<LogValue>& values);
  std::string dir_;
  RunColumns columns_;
  std::unique_ptr<CsvLog> steps_;
  std::unique_ptr<CsvLog> epochs_;
  std::unique_ptr<JsonlLog> jsonl_;
  std::unique_ptr<RunLogSink> log_sink_;
};

}  // namespace mvpose::train
