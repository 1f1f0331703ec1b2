#pragma once

// `mvpose eval`: a trained model (checkpoint or export) over an evaluation split, summarised as
// the paper's tables: 3D-MPJPE absolute (world frame, no alignment) and root-relative, per
// action, subject, seen/unseen subject, and 2D-MPJPE per camera.

#include <string>
#include <vector>

#include "core/config_fwd.h"
#include "deploy/model_file.h"
#include "eval/results.h"

namespace mvpose::deploy {

struct EvalRequest {
  /// A checkpoint (.ckpt) or an export.
  std::string model;
  /// A config for the data.* and val.* sections (empty: the run's own config).
  std::string config;
  /// key=value overrides on top.
  std::vector<std::string> overrides;
  /// Evaluate on these cameras instead of the training ones (val.cameras).
  std::vector<std::string> cameras;
  /// Row title in the tables (empty: the model's fusion kind).
  std::string name;
  /// Files to write (empty: none): the results as JSON and the tables as markdown.
  std::string json_out;
  std::string markdown_out;
  /// Re-estimate BatchNorm's running statistics over this many batches of the training split
  /// (data.*, augmented as train.augment says, train.seed's order) before evaluating
  /// (train/batchnorm_statistics.h); 0: the model's own statistics. The file is not changed.
  int64_t bn_batches = 0;
  /// LibTorch threads (0: all cores) and device.
  int64_t threads = 0;
  std::string device = "auto";
  bool progress = true;
};

struct EvalReport {
  eval::Results results;
  /// The tables: per action, seen/unseen (when the split has both), root-relative, 2D per camera.
  std::string markdown;
};

/// The config of an evaluation: `config_file` (data.* and val.*) when given, else the model's own
/// run config; then `overrides`.
core::Config evaluation_config(const LoadedModel& model, const std::string& config_file,
                               const std::vector<std::string>& overrides);

/// Throws mvpose::Error when the model cannot run on the requested cameras (fusion on a camera
/// count other than its training one) or the evaluation split is empty.
EvalReport evaluate_model(const EvalRequest& request);

/// The markdown tables of `results` (several methods as rows).
std::string results_tables(const std::vector<eval::Results>& results);

}  // namespace mvpose::deploy
