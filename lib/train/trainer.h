#pragma once

// train::Trainer: the training loop of Remelli et al. 2020 (§4) from one resolved config. The
// stages run in order (by default 2D-MPJPE, then 3D-MPJPE through DLT-SII), each with a fresh
// optimiser and its schedule; a validation pass every `train.val_every` epochs keeps the best
// checkpoint by 3D-MPJPE. Everything goes into one run folder (run_folder.h).
//
// Resuming: a checkpoint holds the model, the optimiser, the scheduler, the stage, epoch and
// batch within the epoch, the step, the RNG states and running totals; the loader rebuilds any
// batch from (seed, epoch, position), so a run resumed from a checkpoint takes exactly the steps
// the uninterrupted run would have taken (on CPU, with the same thread count).
//
// Data-parallel: started as one of several processes (train/distributed.h, the torchrun
// variables), the run takes its share of every global batch (data.batch_size), sums gradients
// with the others, splits the validation passes with them, and only rank 0 writes the run
// folder. A checkpoint holds no per-process state, so a run resumes with any number of them.

#include <cstdint>
#include <string>
#include <vector>

#include "core/config_fwd.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "models/multiview_pose.h"
#include "train/nonfinite_guard.h"

namespace mvpose::eval {
struct ErrorStat;
}

namespace mvpose::train {

struct TrainerOptions {
  /// Augment the training samples (data.augment.*: rotation with the camera, colour).
  bool augment = true;
  /// Seed of the weights' initialisation, the sample order and the augmentation.
  uint64_t seed = 0;
  /// Seed of the weights' initialisation alone, in place of `seed` (-1: `seed`): runs that share
  /// one and differ in the other tell the spread over seeds that the initialisation causes from
  /// the spread that the sample order and augmentation cause.
  int64_t init_seed = -1;
  /// auto|cpu|cuda|cuda:N.
  std::string device = "auto";
  /// LibTorch threads (0: all cores).
  int64_t threads = 0;
  /// Validate the untrained model before the first step (logged as epoch 0).
  bool val_at_start = true;
  /// A validation pass every this many epochs of a stage (and always after a stage's last epoch);
  /// 0: only after each stage's last epoch.
  int64_t val_every = 1;
  /// A checkpoint every this many steps (0: only at epoch ends, which always get one).
  int64_t checkpoint_every = 0;
  /// Step checkpoints kept (best.ckpt is kept apart).
  int64_t keep_last = 3;
  /// A row of metrics_steps.csv every this many steps.
  int64_t log_every = 10;
  /// Batches per epoch (0: the whole training split), for short runs.
  int64_t max_batches = 0;
  /// MiB of decoded training images kept in memory across epochs (0: none): each image is
  /// decoded once, not once an epoch, and the batches are the same (data::ImageCache).
  int64_t image_cache_mb = 0;
  NonFiniteGuardOptions nonfinite;
  /// Data-parallel runs (distributed.h): BatchNorm statistics over the global batch (true) or
  /// over each process's share (false: N processes then train another network than one).
  bool sync_bn = true;
  /// Data-parallel runs: seconds to wait for the other processes at the rendezvous and in every
  /// collective before the run fails naming who is missing.
  int64_t dist_timeout_s = 300;

  /// The train.* keys besides the stages.
  template <typename Binder>
  void bind(Binder& b) {
    b("augment", augment,
      "augment training samples (data.augment.*: rotation with the camera, colour)");
    b("seed", seed, "seed of the initialisation, sample order and augmentation");
    b("init_seed", init_seed, "seed of the initialisation alone, in place of seed (-1: seed)");
    b("device", device, "auto|cpu|cuda|cuda:N");
    b("threads", threads, "LibTorch threads (0: all cores)");
    b("val_at_start", val_at_start,
      "validate the untrained model first (epoch 0 of metrics_epochs.csv)");
    b("val_every", val_every,
      "validation every n epochs of a stage (0: only after its last epoch)");
    b("checkpoint_every", checkpoint_every, "a checkpoint every n steps (0: only at epoch ends)");
    b("keep_last", keep_last, "step checkpoints kept (besides best.ckpt)");
    b("log_every", log_every, "a metrics_steps.csv row every n steps");
    b("max_batches", max_batches, "batches per epoch (0: the whole split)");
    b("image_cache_mb", image_cache_mb,
      "MiB of decoded training images kept in memory, each decoded once instead of every epoch "
      "(0: none); the same batches, faster where decoding is a large part of a step");
    b("max_nonfinite_steps", nonfinite.max_consecutive,
      "non-finite steps in a row after which the run stops");
    b("sync_bn", sync_bn,
      "data-parallel runs: BatchNorm statistics over the global batch (false: each process's "
      "share)");
    b("dist_timeout_s", dist_timeout_s,
      "data-parallel runs: seconds to wait for the other processes before failing");
  }
  /// Throws mvpose::Error naming the key (relative to train.*) that is wrong.
  void check() const;
};

/// Where validation samples come from: the training dataset's settings with these replaced.
struct ValidationOptions {
  /// Subjects of the validation split; empty: no validation pass.
  std::vector<std::string> subjects;
  /// Actions (or action-trials); empty: all.
  std::vector<std::string> actions;
  /// Cameras; empty: the training cameras.
  std::vector<std::string> cameras;
  /// Every stride-th frame.
  int64_t stride = 1;
  /// Batches per validation pass (0: all).
  int64_t max_batches = 0;
  /// Training samples (a fixed random subset of the training split, rounded up to whole
  /// batches) evaluated as the validation ones at every validation pass, for the training error
  /// (0: none).
  int64_t train_samples = 64;

  template <typename Binder>
  void bind(Binder& b) {
    b("subjects", subjects, "subjects of the validation split (empty: no validation pass)");
    b("actions", actions, "actions or action-trials (empty: all)");
    b("cameras", cameras, "cameras (empty: the training cameras)");
    b("stride", stride, "every n-th frame");
    b("max_batches", max_batches, "batches per validation pass (0: all)");
    b("train_samples", train_samples,
      "training samples evaluated with each validation pass (0: none)");
  }
  /// Throws mvpose::Error naming the key (relative to val.*) that is wrong.
  void check() const;
};

/// The whole schema of a training run: data.*, val.*, model.*, train.* (stages and trainer).
core::Schema run_schema();

/// The network of a run_schema() config: model.* with data.input_size as its crop side. Throws
/// mvpose::Error naming the key that is wrong (model.views must have been resolved: not 0).
models::ModelOptions model_options(const core::Config& config);

/// The dataset options of the validation split (data.* with val.* applied).
data::DatasetOptions validation_dataset_options(const core::Config& config);

/// The loader options training draws its batches with: data.*, shuffled in train.seed's order,
/// whole batches only (one process; the trainer adds the shards of a data-parallel run).
data::LoaderOptions training_loader_options(const core::Config& config);

/// The metric a validation pass gives its checkpoint for the choice of best.ckpt: the pass's mean
/// 3D-MPJPE, or NaN (no candidate) when a prediction was not finite or none was made. The mean
/// leaves non-finite errors out, so a model failing on some samples could otherwise look best.
double best_checkpoint_metric(const eval::ErrorStat& validation_mpjpe);

/// What a finished run reports; also written to summary.json in the run folder (a folder without
/// it holds an unfinished run).
struct TrainSummary {
  /// Steps taken since the run began (skipped ones included).
  int64_t steps = 0;
  /// Steps skipped for non-finite loss or gradients.
  int64_t skipped_steps = 0;
  /// Bad samples left out by the training loader (data.skip_bad_samples), counted when loaded
  /// (a batch loaded ahead of a kill is counted again when the resumed run loads it).
  int64_t skipped_samples = 0;
  /// 3D-MPJPE (mm) of the last validation pass and the best one; NaN without validation.
  double last_val_mpjpe = 0.0;
  double best_val_mpjpe = 0.0;
  /// The last checkpoint written and best.ckpt (empty when no validation ran).
  std::string last_checkpoint;
  std::string best_checkpoint;
  double seconds = 0.0;
};

/// Starts a new run in `run_dir` from a resolved run_schema() config. `run_dir` must not hold a
/// run, except one that stopped before its first checkpoint, which starts again. An error that
/// ends the run is also written to its train.log.
TrainSummary train(const core::Config& config, const std::string& run_dir);

/// Continues a run from `path`: a run folder (its newest loadable checkpoint) or a checkpoint
/// file in a run folder's checkpoints/. With `fall_back`, a corrupt or truncated newest
/// checkpoint is reported and the previous one used; otherwise it is an error. `overrides` may
/// set only train.device, train.threads and data.workers, which change where and how fast the
/// run computes and not what; others are refused with the fork_training() command that applies
/// them. A run folder that holds no checkpoint yet starts again from its config.yaml.
TrainSummary resume_training(const std::string& path, bool fall_back,
                             const std::vector<std::string>& overrides = {});

/// Continues the run at `from` (as resume_training() finds its checkpoint) in the new folder
/// `run_dir` under `overrides` of any key: a finished first stage forked into second stages that
/// differ. The new folder gets the old run's logs, a copy of the checkpoint that records the new
/// config (so resuming an interrupted fork is exact) and FORKED_FROM, which says from what and
/// how. `run_dir` must not exist or be empty; if the overrides do not fit the checkpoint, no
/// folder is left.
TrainSummary fork_training(const std::string& from, const std::string& run_dir, bool fall_back,
                           const std::vector<std::string>& overrides);

}  // namespace mvpose::train
