#pragma once

// Training checkpoints: everything a run needs to continue exactly where it stopped, in one file.
//
// File layout (integers little-endian):
//   "MVPOSECK"  u32 format version  u64 payload size  u32 CRC-32 of the payload  payload
// The payload is a list of named sections (u32 name size, name, u64 data size, data): "meta"
// (counters, scheduler, metric: YAML), "config" (the resolved config YAML), "rng" (our
// std::mt19937_64), "torch_rng" (the default CPU generator), "model" (parameters and buffers by
// name) and "optimizer" (torch::optim's own archive). The size and the checksum make a truncated
// or corrupted file fail to load with an error naming it, instead of restoring garbage.

#include <torch/torch.h>

#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "train/optim.h"

namespace mvpose::train {

struct Checkpoint {
  /// Parameters and buffers by their dotted module path ("encoder.layer1.0.conv1.weight"), CPU.
  std::map<std::string, torch::Tensor> model;
  /// torch::optim's serialised state (momentum buffers, Adam moments, parameter groups); empty
  /// when no optimiser was captured.
  std::string optimizer;
  SchedulerState scheduler;
  /// Name and index of the stage, epochs completed in it, batches completed in the epoch after
  /// those (0 at an epoch's end), optimiser steps since the run began.
  std::string stage;
  int64_t stage_index = 0;
  int64_t epoch = 0;
  int64_t batch = 0;
  int64_t step = 0;
  /// State of the default torch CPU generator (uint8 tensor).
  torch::Tensor torch_rng;
  /// State of our own std::mt19937_64 (its stream text); empty when not captured.
  std::string rng;
  /// The resolved config the run was started with.
  std::string config_yaml;
  /// Running totals of the training loop (loss sums of the unfinished epoch, skipped steps), so
  /// that a resumed run reports what an uninterrupted one would.
  std::map<std::string, double> counters;
  /// Validation metric of this checkpoint for choosing the best one; NaN when not measured.
  double metric = std::numeric_limits<double>::quiet_NaN();
};

/// A checkpoint with the model's parameters and buffers, the optimiser's state (when given) and
/// the default CPU generator's state; counters, scheduler, config and `rng` are left to the caller.
Checkpoint capture_checkpoint(const torch::nn::Module& model,
                              const torch::optim::Optimizer* optimizer);

/// Copies the checkpoint into `model` (every parameter and buffer by name, same shape and dtype:
/// anything missing, unexpected or mismatched is an error listing the names), into `optimizer`
/// (when given) and into the default CPU generator. `origin` names the file in errors.
void restore_checkpoint(const Checkpoint& checkpoint, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer,
                        const std::string& origin = "checkpoint");

/// The stream state of `rng`, and back; restore throws mvpose::Error on malformed text.
std::string rng_state(const std::mt19937_64& rng);
void restore_rng(std::mt19937_64& rng, const std::string& state);

/// The file's bytes; and back (throws mvpose::Error naming `origin` when corrupt or truncated).
std::string encode_checkpoint(const Checkpoint& checkpoint);
Checkpoint decode_checkpoint(const std::string& bytes, const std::string& origin);

/// Writes atomically (temporary file, fsync, rename).
void save_checkpoint(const std::string& path, const Checkpoint& checkpoint);
/// Reads and verifies; throws mvpose::Error naming `path` when missing, truncated or corrupt.
Checkpoint load_checkpoint(const std::string& path);

struct CheckpointStoreOptions {
  /// Number of most recent checkpoints kept (older ones are deleted), at least 1.
  int64_t keep_last = 3;
  /// Whether a smaller metric is better (errors) or a larger one (accuracies).
  bool lower_is_better = true;
};

/// A folder of checkpoints: step_<step>.ckpt for the newest `keep_last`, and best.ckpt, a copy of
/// the one with the best metric so far.
class CheckpointStore {
 public:
  explicit CheckpointStore(std::string dir, CheckpointStoreOptions options = {});

  /// Writes step_<checkpoint.step>.ckpt, prunes older ones, and updates best.ckpt when the metric
  /// is finite and better than the best so far. Returns the path written.
  std::string save(const Checkpoint& checkpoint);
  /// The step checkpoints in the folder, oldest first.
  std::vector<std::string> checkpoints() const;
  std::string best_path() const;
  /// The best metric so far (NaN when none).
  double best_metric() const { return best_metric_; }

 private:
  std::string dir_;
  CheckpointStoreOptions options_;
  double best_metric_ = std::numeric_limits<double>::quiet_NaN();
};

/// The step checkpoints in `dir`, oldest first (other files are ignored).
std::vector<std::string> list_checkpoints(const std::string& dir);

/// The file name of the step checkpoint of `step`: step_<12 digits>.ckpt, which
/// list_checkpoints finds and sorts by step.
std::string step_checkpoint_name(int64_t step);
/// The file name of the best checkpoint of a folder: best.ckpt.
std::string best_checkpoint_name();

struct LoadedCheckpoint {
  std::string path;
  Checkpoint checkpoint;
  /// Newer files that failed to load, each "path: reason".
  std::vector<std::string> rejected;
};

/// Loads the newest step checkpoint in `dir`. When it is truncated or corrupt and `fall_back`
/// is true, logs a warning and tries the previous one, and so on; otherwise throws its error.
/// Throws mvpose::Error when the folder holds no loadable checkpoint.
LoadedCheckpoint load_latest_good(const std::string& dir, bool fall_back = true);

}  // namespace mvpose::train
