#include "train/trainer.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <thread>

#include "core/clock.h"
#include "core/device.h"
#include "core/error.h"
#include "core/io.h"
#include "core/json.h"
#include "core/logging.h"
#include "core/options.h"
#include "data/loader.h"
#include "data/pipeline.h"
#include "eval/diagnostics.h"
#include "eval/evaluator.h"
#include "eval/metrics.h"
#include "models/multiview_pose.h"
#include "models/replica_batchnorm.h"
#include "train/checkpoint.h"
#include "train/distributed.h"
#include "train/optim.h"
#include "train/run_folder.h"

// GCC 12 at -O3 reports the moves of a std::variant holding a std::string inside
// std::vector<LogValue>::push_back as "may be used uninitialized" (a known false positive of its
// variant implementation); the rows below are built with push_back.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace mvpose::train {
namespace {

namespace fs = std::filesystem;

// The logs' columns: fixed ones, then the instruments (diagnostics.h) per module group and per
// joint, so a collapsed joint or an untrained module shows in its own column.
RunColumns run_columns(const std::vector<std::string>& groups,
                       const std::vector<std::string>& joints) {
  RunColumns columns{{"stage", "epoch", "loss", "lr", "grad_norm", "samples_per_s"},
                     {"stage", "epoch", "train_loss", "train_mpjpe", "train_mpjpe_2d", "val_mpjpe",
                      "val_mpjpe_root_relative", "val_mpjpe_2d", "lr", "skipped_steps",
                      "skipped_samples", "seconds"}};
  for (const auto& group : groups) columns.steps.push_back("grad_norm_" + group);
  const auto add_joint_columns = [&](std::vector<std::string>& names, const std::string& prefix) {
    names.push_back(prefix + "confidence");
    names.push_back(prefix + "spread_ratio_min");
    for (const auto& joint : joints) names.push_back(prefix + "confidence_" + joint);
    for (const auto& joint : joints) names.push_back(prefix + "spread_ratio_" + joint);
  };
  add_joint_columns(columns.steps, "");
  add_joint_columns(columns.epochs, "val_");
  return columns;
}

// The values of run_columns()' joint columns: mean confidence, the smallest spread ratio (the
// most collapsed joint), then per joint; NaN everywhere without statistics.
void append_joint_values(const eval::JointStatistics* stats, size_t joints,
                         std::vector<LogValue>* row) {
  if (!stats || !stats->confidence.defined()) {
    row->insert(row->end(), 2 + 2 * joints, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const auto ratio = stats->spread_ratio();
  const auto finite = ratio.isfinite();
  row->push_back(stats->confidence.nanmean().item<double>());
  row->push_back(finite.any().item<bool>() ? ratio.index({finite}).min().item<double>()
                                           : std::numeric_limits<double>::quiet_NaN());
  for (size_t j = 0; j < joints; ++j) row->push_back(stats->confidence[j].item<double>());
  for (size_t j = 0; j < joints; ++j) row->push_back(ratio[j].item<double>());
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Counter names kept in checkpoints.
constexpr const char* kEpochLossSum = "epoch_loss_sum";
constexpr const char* kEpochLossCount = "epoch_loss_count";
constexpr const char* kSkippedSteps = "skipped_steps";
// Bad samples the training loader left out (data.skip_bad_samples), since the run began.
constexpr const char* kSkippedSamples = "skipped_samples";
constexpr const char* kSeconds = "seconds";
constexpr const char* kLastValMpjpe = "last_val_mpjpe";

// Where a run starts or continues.
struct Position {
  size_t stage = 0;
  int64_t epoch = 0;
  int64_t batch = 0;
  int64_t step = 0;
};

// model.views 0 (the run schema's default) becomes the training split's number of views, in the
// config the run saves, so that its checkpoints rebuild the same network. A count given must be
// the split's for the fusion modules built for a fixed number of views. Returns the network's
// options as the run builds it.
models::ModelOptions resolve_views(core::Config* config, int64_t split_views) {
  if (config->get_int("model.views") == 0)
    config->set("model.views", std::to_string(split_views), "the training split's views");
  const auto options = model_options(*config);
  if (options.fusion.views != split_views && options.fusion.tied_to_views())
    throw Error(
        fmt::format("model.views is {} but the training split has {} views (data.cameras); leave "
                    "model.views at 0 to build the model for the split's",
                    options.fusion.views, split_views));
  return options;
}

class TrainingRun {
 public:
  TrainingRun(const core::Config& config, const std::string& run_dir,
              const LoadedCheckpoint* resume_from)
      : config_(config),
        options_(core::read_options<TrainerOptions>(config_, "train")),
        stages_(stages_from(config_)),
        world_(world_from_environment()) {
    if (world_.rank != 0) spdlog::set_level(spdlog::level::warn);
    // All cores (threads 0) are shared among this machine's processes.
    const int64_t cores = static_cast<int64_t>(std::max(1u, std::thread::hardware_concurrency()));
    core::set_threads(options_.threads > 0 ? options_.threads
                                           : std::max<int64_t>(1, cores / world_.local_size));
    device_ = core::resolve_device(options_.device);
    if (world_.distributed() && device_.is_cuda()) {
      // One GPU per process of this machine, by local rank.
      if (world_.local_rank >= static_cast<int>(torch::cuda::device_count()))
        throw Error(fmt::format(
            "rank {}: --nproc {} on CUDA takes one GPU per process, but this machine has {}",
            world_.rank, world_.local_size, torch::cuda::device_count()));
      device_ = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(world_.local_rank));
    }
    const auto train_set = std::shared_ptr<const data::Dataset>(
        data::make_dataset(core::read_options<data::DatasetOptions>(config_, "data")));
    const models::ModelOptions model = resolve_views(&config_, train_set->views());
    torch::manual_seed(options_.init_seed >= 0 ? static_cast<uint64_t>(options_.init_seed)
                                               : options_.seed);
    model_ = models::MultiViewPose(model);
    if (model_->pretrained()) spdlog::info("pretrained {}", model_->pretrained()->summary());
    model_->to(device_);
    if (world_.distributed()) join_replicas();
    root_ = train_set->joints().root;
    joint_names_ = train_set->joints().joints;
    for (const auto& [group, norm] :
         eval::gradient_norms_by_group(model_->named_parameters().pairs()))
      module_groups_.push_back(group);
    data::PipelineOptions pipeline = core::read_options<data::PipelineOptions>(config_, "data");
    pipeline.augment = options_.augment;
    data::LoaderOptions loader = training_loader_options(config_);
    loader.pin_memory = device_.is_cuda();
    if (world_.distributed()) {
      check_distributed_batches(loader);
      loader.shard_index = world_.rank;
      loader.shard_count = world_.size;
    }
    loader.image_cache_mb = options_.image_cache_mb;
    train_loader_ = std::make_unique<data::Loader>(train_set, data::Pipeline(pipeline), loader);
    // The validation loaders below read each image once a pass: a cache would only hold memory.
    loader.image_cache_mb = 0;
    // Evaluation runs batch b on rank b mod N (eval::EvaluatorOptions::replicas): each rank
    // loads the images of its own batches and the labels of all.
    loader.shard_index = 0;
    loader.shard_count = 1;
    loader.image_shard_index = world_.rank;
    loader.image_shard_count = world_.size;
    if (train_loader_->batches_per_epoch() == 0)
      throw Error(
          fmt::format("train: the training split has {} samples, fewer than one batch of "
                      "data.batch_size = {}",
                      train_set->size(), loader.batch_size));
    spdlog::info("training split: {} samples, {} views, {} batches per epoch", train_set->size(),
                 train_set->views(), batches_per_epoch());

    const auto validation = core::read_options<ValidationOptions>(config_, "val");
    if (!validation.subjects.empty()) {
      const auto val_set = std::shared_ptr<const data::Dataset>(
          data::make_dataset(validation_dataset_options(config_)));
      pipeline.augment = false;
      loader.shuffle = false;
      loader.drop_last = false;
      val_loader_ = std::make_unique<data::Loader>(val_set, data::Pipeline(pipeline), loader);
      spdlog::info("validation split: {} samples", val_set->size());
    }
    // The training error measured as the validation one (eval mode, no augmentation) on a fixed
    // random subset of the training split (the first batches of the loader's epoch-0 order):
    // with the validation error beside it, it tells underfitting from overfitting.
    if (validation.train_samples > 0) {
      pipeline.augment = false;
      loader.shuffle = true;
      loader.drop_last = false;
      train_eval_loader_ =
          std::make_unique<data::Loader>(train_set, data::Pipeline(pipeline), loader);
      train_eval_batches_ = (validation.train_samples + loader.batch_size - 1) / loader.batch_size;
      spdlog::info("training-error subset: {} samples",
                   std::min<int64_t>(train_eval_batches_ * loader.batch_size,
                                     static_cast<int64_t>(train_set->size())));
    }

    if (resume_from) {
      const Checkpoint& checkpoint = resume_from->checkpoint;
      position_ = {stage_of(checkpoint, resume_from->path), checkpoint.epoch, checkpoint.batch,
                   checkpoint.step};
      // The weights and the optimiser the checkpoint's stage goes on with, restored here: a
      // checkpoint that does not fit this config (a fork's overrides changed the architecture or
      // the optimiser) is refused before the run folder is touched, where a refused fork's
      // folder is still removed (fork_training).
      const OptimOptions& optim = stages_[position_.stage].optim;
      resumed_optimizer_ = make_optimizer(model_->parameters(), optim);
      restore_checkpoint(checkpoint, *model_, resumed_optimizer_.get(), resume_from->path);
      apply_optim_options(*resumed_optimizer_, optim);
      counters_ = checkpoint.counters;
      if (writes_run_folder()) {
        run_ = std::make_unique<RunFolder>(RunFolder::resume(run_dir, checkpoint.step, columns()));
        // The run goes on with the saved config and any overrides (a second stage switched on,
        // a solver swapped): config.yaml says what the run from here computes.
        config_.save(run_->config_path());
      }
      spdlog::info("resuming {} from {}: stage {} epoch {} batch {} step {}", run_dir,
                   resume_from->path, checkpoint.stage, checkpoint.epoch, checkpoint.batch,
                   checkpoint.step);
    } else if (writes_run_folder()) {
      run_ = std::make_unique<RunFolder>(RunFolder::create(run_dir, config_, columns()));
      if (model_->pretrained())
        core::write_string_atomic((fs::path(run_->dir()) / "pretrained_weights.txt").string(),
                                  model_->pretrained()->listing());
      spdlog::info(
          "new run in {} on {}, {} thread(s){}", run_dir, device_.str(), at::get_num_threads(),
          world_.distributed() ? fmt::format(" per process, {} processes", world_.size) : "");
    }
    if (writes_run_folder()) {
      CheckpointStoreOptions store;
      store.keep_last = options_.keep_last;
      store_ = std::make_unique<CheckpointStore>(run_->checkpoints_dir(), store);
    }
  }

  TrainSummary run() {
    const double start = core::now_seconds() - counter(kSeconds);
    seconds_at_start_ = start;
    if (position_.step == 0 && position_.stage == 0 && position_.epoch == 0 &&
        options_.val_at_start && val_loader_)
      validate_untrained();
    for (size_t s = position_.stage; s < stages_.size(); ++s) {
      run_stage(s);
      position_ = {s + 1, 0, 0, position_.step};
    }
    TrainSummary summary;
    summary.steps = position_.step;
    summary.skipped_steps = static_cast<int64_t>(counter(kSkippedSteps));
    summary.skipped_samples = static_cast<int64_t>(counter(kSkippedSamples));
    summary.last_val_mpjpe = counters_.count(kLastValMpjpe) ? counter(kLastValMpjpe) : kNaN;
    summary.best_val_mpjpe = store_ ? store_->best_metric() : kNaN;
    summary.last_checkpoint = last_checkpoint_;
    if (std::isfinite(summary.best_val_mpjpe)) summary.best_checkpoint = store_->best_path();
    summary.seconds = core::now_seconds() - start;
    spdlog::info(
        "run finished: {} steps ({} skipped), {} bad sample(s) left out, in {:.1f} s; "
        "last checkpoint {}",
        summary.steps, summary.skipped_steps, summary.skipped_samples, summary.seconds,
        summary.last_checkpoint);
    if (std::isfinite(summary.best_val_mpjpe))
      spdlog::info("best validation 3D-MPJPE {:.2f} mm: {}", summary.best_val_mpjpe,
                   summary.best_checkpoint);
    if (writes_run_folder()) write_summary(summary);
    if (grad_sync_)
      spdlog::info("gradient all-reduce: {} bucket(s); {:.1f} s of the run waited for it",
                   grad_sync_->buckets(), communication_seconds_);
    return summary;
  }

 private:
  // Rank 0 alone writes the run folder (logs, checkpoints, summary); the others compute.
  bool writes_run_folder() const { return world_.rank == 0; }

  // Connects to the other processes; every replica starts from rank 0's weights, with BatchNorm
  // synchronised if asked, and its gradients summed with theirs.
  void join_replicas() {
    group_ = ProcessGroup::join(world_, std::chrono::seconds(options_.dist_timeout_s));
    broadcast_weights(*model_, *group_);
    if (options_.sync_bn) models::synchronize_batchnorm(*model_, group_);
    grad_sync_ = std::make_unique<GradientSync>(model_->parameters(), group_);
    spdlog::info("rank {} of {}: {} BatchNorm, {} gradient bucket(s)", world_.rank, world_.size,
                 options_.sync_bn ? "synchronised" : "local", grad_sync_->buckets());
  }

  // data.batch_size is the global batch, split evenly (each process's mean loss then weighs
  // alike); a skipped sample would leave the processes with unequal shares, or one with none.
  void check_distributed_batches(const data::LoaderOptions& loader) const {
    if (loader.batch_size % world_.size != 0)
      throw Error(fmt::format(
          "data.batch_size = {} is the global batch of the {} processes: it must be a multiple "
          "of {}",
          loader.batch_size, world_.size, world_.size));
    if (loader.skip_bad_samples)
      throw Error(
          "data.skip_bad_samples cannot be used by a data-parallel run (the processes' shares "
          "of a batch would differ); clean the dataset or train with one process");
  }

  // summary.json: the end of the run, for scripts (a run folder without it is unfinished).
  void write_summary(const TrainSummary& summary) const {
    core::JsonWriter json;
    json.begin_object()
        .key("steps")
        .value(summary.steps)
        .key("skipped_steps")
        .value(summary.skipped_steps)
        .key("skipped_samples")
        .value(summary.skipped_samples)
        .key("last_val_mpjpe")
        .value(summary.last_val_mpjpe)
        .key("best_val_mpjpe")
        .value(summary.best_val_mpjpe)
        .key("last_checkpoint")
        .value(summary.last_checkpoint)
        .key("best_checkpoint")
        .value(summary.best_checkpoint)
        .key("seconds")
        .value(summary.seconds)
        .key("device")
        .value(device_.str())
        .key("threads")
        .value(static_cast<int64_t>(at::get_num_threads()))
        .end_object();
    core::write_string_atomic((fs::path(run_->dir()) / "summary.json").string(), json.str() + "\n");
  }

  RunColumns columns() const { return run_columns(module_groups_, joint_names_); }

  double counter(const char* name) const {
    const auto found = counters_.find(name);
    return found == counters_.end() ? 0.0 : found->second;
  }

  size_t batches_per_epoch() const {
    size_t n = train_loader_->batches_per_epoch();
    if (options_.max_batches > 0) n = std::min(n, static_cast<size_t>(options_.max_batches));
    return n;
  }

  // The index in this config's stages of the stage `checkpoint` was saved in, found by name: a
  // fork can switch stages on or off, which moves the others' indices.
  size_t stage_of(const Checkpoint& checkpoint, const std::string& path) const {
    for (size_t s = 0; s < stages_.size(); ++s)
      if (stages_[s].name == checkpoint.stage) return s;
    if (checkpoint.stage.empty() && checkpoint.stage_index >= 0 &&
        checkpoint.stage_index < static_cast<int64_t>(stages_.size()))
      return static_cast<size_t>(checkpoint.stage_index);  // a checkpoint that names no stage
    throw Error(path + ": saved in stage '" + checkpoint.stage +
                "', which this config does not run (train." + checkpoint.stage +
                ".enabled is false?)");
  }

  // The loader's epoch number: epochs of the earlier stages plus this one, so every epoch of the
  // run has its own order and augmentation.
  int run_epoch(size_t stage, int64_t epoch) const {
    int64_t total = epoch;
    for (size_t s = 0; s < stage; ++s) total += stages_[s].epochs;
    return static_cast<int>(total);
  }

  void run_stage(size_t s) {
    const Stage& stage = stages_[s];
    // A resumed run starts in the checkpoint's stage, with the optimiser restored from it.
    auto optimizer = resumed_optimizer_ ? std::move(resumed_optimizer_)
                                        : make_optimizer(model_->parameters(), stage.optim);
    LrScheduler scheduler(*optimizer, stage.schedule, stage.optim.lr, stage.epochs);
    NonFiniteGuard guard(options_.nonfinite);
    spdlog::info("{}: {} for {} epoch(s), {} lr {:g}", stage.name, core::enum_name(stage.loss),
                 stage.epochs, core::enum_name(stage.optim.algorithm), stage.optim.lr);
    for (int64_t epoch = position_.epoch; epoch < stage.epochs; ++epoch) {
      run_epoch_of_stage(s, epoch, *optimizer, scheduler, guard);
      position_.epoch = epoch + 1;
      position_.batch = 0;
    }
  }

  void run_epoch_of_stage(size_t s, int64_t epoch, torch::optim::Optimizer& optimizer,
                          LrScheduler& scheduler, NonFiniteGuard& guard) {
    const Stage& stage = stages_[s];
    const size_t batches = batches_per_epoch();
    model_->train();
    train_loader_->start_epoch(run_epoch(s, epoch), static_cast<size_t>(position_.batch));
    core::Progress progress(fmt::format("{} epoch {}/{}", stage.name, epoch + 1, stage.epochs),
                            batches);
    progress.advance(static_cast<size_t>(position_.batch));
    const auto parameters = model_->named_parameters();
    std::vector<torch::Tensor> parameter_list = model_->parameters();
    data::Batch batch;
    double window_start = core::now_seconds();
    int64_t window_samples = 0;
    for (size_t b = static_cast<size_t>(position_.batch); b < batches; ++b) {
      if (!train_loader_->next(&batch)) break;
      scheduler.set_step(epoch, static_cast<int64_t>(b), static_cast<int64_t>(batches));
      const data::Batch on_device = eval::batch_to(batch, device_);
      const models::ModelOutput out =
          model_->forward(on_device.images, on_device.proj, on_device.valid);
      const torch::Tensor loss =
          stage.loss == StageLoss::kMpjpe2d
              ? eval::mpjpe_2d_loss(out.joints_2d, on_device.joints_2d, on_device.valid)
              : eval::mpjpe_3d_loss(out.joints_3d, on_device.joints_3d);
      optimizer.zero_grad();
      // Data-parallel: this share's weight in the global batch's mean loss, whose gradient the
      // summed gradients are; the logged loss is that of the global batch.
      torch::Tensor objective = loss;
      if (grad_sync_)
        objective =
            loss * (static_cast<double>(batch.size()) / train_loader_->options().batch_size);
      objective.backward();
      if (grad_sync_) {
        grad_sync_->finish();
        communication_seconds_ += grad_sync_->take_wait_seconds();
        std::vector<torch::Tensor> global{objective.detach().reshape({1})};
        group_->sum(global);
        objective = global[0].reshape({});
      }
      const int64_t step = position_.step + 1;
      const StepVerdict verdict = guard.check(objective, parameters, step);
      const bool logging = options_.log_every > 0 && step % options_.log_every == 0;
      // Before clipping: what the loss asks of each module group.
      std::vector<std::pair<std::string, double>> group_norms;
      if (logging) group_norms = eval::gradient_norms_by_group(parameters.pairs());
      double grad_norm = kNaN;
      const double loss_value = objective.item<double>();
      if (verdict == StepVerdict::kProceed) {
        grad_norm = clip_gradients(parameter_list, stage.optim.clip_grad_norm);
        optimizer.step();
        counters_[kEpochLossSum] = counter(kEpochLossSum) + loss_value;
        counters_[kEpochLossCount] = counter(kEpochLossCount) + 1;
      } else {
        optimizer.zero_grad();
        counters_[kSkippedSteps] = counter(kSkippedSteps) + 1;
        if (verdict == StepVerdict::kStop) {
          // The weights are those of the last good step: keep them, then stop.
          const std::string path =
              save(s, epoch, static_cast<int64_t>(b), kNaN, &optimizer, scheduler);
          throw Error(guard.message() + "; the last good state is in " + path);
        }
        spdlog::warn("{}", guard.message());
      }
      position_.step = step;
      position_.batch = static_cast<int64_t>(b) + 1;
      window_samples += batch.size() * world_.size;
      const double mean_loss = counter(kEpochLossSum) / std::max(1.0, counter(kEpochLossCount));
      progress.advance(1, fmt::format("loss {:.2f}{}", mean_loss,
                                      stage.loss == StageLoss::kMpjpe2d ? " px" : " mm"));
      if (logging && writes_run_folder()) {
        const double now = core::now_seconds();
        const double samples_per_s = window_samples / std::max(1e-9, now - window_start);
        std::vector<LogValue> row{step,           stage.name, epoch,        loss_value,
                                  scheduler.lr(), grad_norm,  samples_per_s};
        for (const auto& [group, norm] : group_norms) row.push_back(norm);
        const eval::JointStatistics stats = eval::joint_statistics(
            out.joints_2d, on_device.joints_2d, on_device.valid, out.confidence);
        append_joint_values(&stats, joint_names_.size(), &row);
        run_->log_step(row);
        window_start = now;
        window_samples = 0;
      }
      const bool epoch_ends = b + 1 == batches;
      if (!epoch_ends && options_.checkpoint_every > 0 && step % options_.checkpoint_every == 0)
        save(s, epoch, position_.batch, kNaN, &optimizer, scheduler);
    }
    progress.finish();
    end_epoch(s, epoch, optimizer, scheduler);
  }

  // The untrained model's errors, logged as epoch 0 of the first stage: where the curves start.
  void validate_untrained() {
    const Measurement m = measure();
    spdlog::info("untrained: validation 3D-MPJPE {:.2f} mm, 2D-MPJPE {:.2f} px",
                 m.val.mpjpe.overall.mean, m.val.mpjpe_2d.overall.mean);
    log_epoch_row(0, 0, kNaN, &m, stages_[0].optim.lr, 0.0);
  }

  // A validation pass, with the training-error subset when there is one.
  struct Measurement {
    eval::Results val;
    eval::JointStatistics val_statistics;
    double train_mpjpe = kNaN, train_mpjpe_2d = kNaN;
  };

  Measurement measure() {
    eval::EvaluatorOptions evaluator;
    evaluator.device = device_;
    evaluator.root = root_;
    evaluator.max_batches = core::read_options<ValidationOptions>(config_, "val").max_batches;
    evaluator.replicas = group_;
    Measurement m;
    m.val = eval::Evaluator(evaluator)
                .run(model_, *val_loader_, &m.val_statistics)
                .summarize("validation");
    if (train_eval_loader_) {
      evaluator.max_batches = train_eval_batches_;
      const eval::Results train =
          eval::Evaluator(evaluator).run(model_, *train_eval_loader_).summarize("train");
      m.train_mpjpe = train.mpjpe.overall.mean;
      m.train_mpjpe_2d = train.mpjpe_2d.overall.mean;
    }
    return m;
  }

  void log_epoch_row(size_t s, int64_t epoch, double train_loss, const Measurement* m, double lr,
                     double seconds) {
    std::vector<LogValue> row{position_.step,
                              stages_[s].name,
                              epoch,
                              train_loss,
                              m ? m->train_mpjpe : kNaN,
                              m ? m->train_mpjpe_2d : kNaN,
                              m ? m->val.mpjpe.overall.mean : kNaN,
                              m ? m->val.mpjpe_root_relative.overall.mean : kNaN,
                              m ? m->val.mpjpe_2d.overall.mean : kNaN,
                              lr,
                              static_cast<int64_t>(counter(kSkippedSteps)),
                              static_cast<int64_t>(counter(kSkippedSamples)),
                              seconds};
    append_joint_values(m ? &m->val_statistics : nullptr, joint_names_.size(), &row);
    if (writes_run_folder()) run_->log_epoch(row);
  }

  void end_epoch(size_t s, int64_t epoch, torch::optim::Optimizer& optimizer,
                 LrScheduler& scheduler) {
    const Stage& stage = stages_[s];
    const double train_loss =
        counter(kEpochLossCount) > 0 ? counter(kEpochLossSum) / counter(kEpochLossCount) : kNaN;
    counters_[kEpochLossSum] = 0.0;
    counters_[kEpochLossCount] = 0.0;
    const bool last_epoch = epoch + 1 == stage.epochs;
    const bool validating =
        val_loader_ &&
        (last_epoch || (options_.val_every > 0 && (epoch + 1) % options_.val_every == 0));
    Measurement m;
    const eval::Results& results = m.val;
    if (validating) {
      m = measure();
      counters_[kLastValMpjpe] = results.mpjpe.overall.mean;
      spdlog::info(
          "{} epoch {}: train loss {:.3f}, validation 3D-MPJPE {:.2f} mm (root-relative "
          "{:.2f}), 2D-MPJPE {:.2f} px over {} samples; training subset {:.2f} mm, "
          "{:.2f} px",
          stage.name, epoch + 1, train_loss, results.mpjpe.overall.mean,
          results.mpjpe_root_relative.overall.mean, results.mpjpe_2d.overall.mean, results.samples,
          m.train_mpjpe, m.train_mpjpe_2d);
    } else {
      spdlog::info("{} epoch {}: train loss {:.3f}", stage.name, epoch + 1, train_loss);
    }
    train_loader_->log_image_cache(fmt::format("{} epoch {}", stage.name, epoch + 1));
    counters_[kSeconds] = core::now_seconds() - seconds_at_start_;
    const double metric = validating ? best_checkpoint_metric(results.mpjpe.overall) : kNaN;
    count_skipped_samples();
    log_epoch_row(s, epoch + 1, train_loss, validating ? &m : nullptr, scheduler.lr(),
                  counter(kSeconds));
    // An epoch's end is recorded as "epoch + 1 epochs done, batch 0".
    save(s, epoch + 1, 0, metric, &optimizer, scheduler);
  }

  // Adds the samples the loader has left out since the last count to the run's total.
  void count_skipped_samples() {
    const size_t skipped = train_loader_->skipped();
    counters_[kSkippedSamples] =
        counter(kSkippedSamples) + static_cast<double>(skipped - loader_skips_counted_);
    loader_skips_counted_ = skipped;
  }

  std::string save(size_t s, int64_t epochs_done, int64_t batch, double metric,
                   torch::optim::Optimizer* optimizer, const LrScheduler& scheduler) {
    counters_[kSeconds] = core::now_seconds() - seconds_at_start_;
    count_skipped_samples();
    if (!writes_run_folder()) return "";
    Checkpoint checkpoint = capture_checkpoint(*model_, optimizer);
    checkpoint.scheduler = scheduler.state();
    checkpoint.stage = stages_[s].name;
    checkpoint.stage_index = static_cast<int64_t>(s);
    checkpoint.epoch = epochs_done;
    checkpoint.batch = batch;
    checkpoint.step = position_.step;
    checkpoint.config_yaml = config_.to_yaml(false);
    checkpoint.counters = counters_;
    checkpoint.metric = metric;
    last_checkpoint_ = store_->save(checkpoint);
    spdlog::debug("checkpoint {}", last_checkpoint_);
    return last_checkpoint_;
  }

  core::Config config_;
  TrainerOptions options_;
  std::vector<Stage> stages_;
  torch::Device device_ = torch::kCPU;
  models::MultiViewPose model_{nullptr};
  int64_t root_ = 0;
  std::unique_ptr<data::Loader> train_loader_;
  std::unique_ptr<data::Loader> val_loader_;
  std::unique_ptr<data::Loader> train_eval_loader_;
  int64_t train_eval_batches_ = 0;
  std::vector<std::string> joint_names_;
  std::vector<std::string> module_groups_;
  std::unique_ptr<RunFolder> run_;
  std::unique_ptr<CheckpointStore> store_;
  Position position_;
  std::map<std::string, double> counters_;
  // The optimiser of a resumed run's first stage, restored from its checkpoint.
  std::unique_ptr<torch::optim::Optimizer> resumed_optimizer_;
  std::string last_checkpoint_;
  double seconds_at_start_ = 0.0;
  World world_;
  std::shared_ptr<ProcessGroup> group_;
  std::unique_ptr<GradientSync> grad_sync_;
  double communication_seconds_ = 0.0;
  // data.batch_size: the samples of a step over all processes.
  // The training loader's skipped() already added to counters_[kSkippedSamples].
  size_t loader_skips_counted_ = 0;
};

}  // namespace

void TrainerOptions::check() const {
  if (threads < 0) throw Error("threads must be >= 0 (0: all cores)");
  if (init_seed < -1) throw Error("init_seed must be >= 0, or -1 (train.seed)");
  if (val_every < 0) throw Error("val_every must be >= 0");
  if (checkpoint_every < 0) throw Error("checkpoint_every must be >= 0");
  if (keep_last < 1) throw Error("keep_last must be >= 1");
  if (log_every < 0) throw Error("log_every must be >= 0");
  if (max_batches < 0) throw Error("max_batches must be >= 0");
  if (image_cache_mb < 0) throw Error("image_cache_mb must be >= 0 (0: no cache)");
  if (nonfinite.max_consecutive < 1) throw Error("max_nonfinite_steps must be >= 1");
  if (dist_timeout_s < 1) throw Error("dist_timeout_s must be >= 1");
}

void ValidationOptions::check() const {
  if (train_samples < 0) throw Error("train_samples must be >= 0");
  if (stride < 1) throw Error("stride must be >= 1");
  if (max_batches < 0) throw Error("max_batches must be >= 0");
  require_distinct(subjects, "subjects");
  require_distinct(cameras, "cameras");
}

models::ModelOptions model_options(const core::Config& config) {
  models::ModelOptions options;
  options.input_size = config.get_int("data.input_size");
  // ModelOptions::check tests the size again, for options built in code; a run's crop side is
  // data.input_size, and this check is the one that names that key.
  models::check_input_size(options.input_size, "data.input_size");
  return core::read_options<models::ModelOptions>(config, "model", options);
}

core::Schema run_schema() {
  core::Schema schema;
  core::declare_options<data::DatasetOptions>(schema, "data");
  core::declare_options<data::PipelineOptions>(schema, "data");
  core::declare_options<data::LoaderOptions>(schema, "data");
  core::declare_options<ValidationOptions>(schema, "val");
  models::ModelOptions model;
  model.fusion.views = 0;  // the training split's (resolve_views)
  core::declare_options(schema, "model", model);
  // One crop side for the pipeline and the model: model.input_size, its key before, must agree.
  schema.add_alias("model.input_size", "data.input_size");
  // Runs saved before the decoder had this key computed LibTorch's transposed convolutions:
  // resumed, forked or evaluated, they go on doing so, to the digit.
  schema.add_saved_default("model.decoder.upsampling", "transposed");
  declare_stages_options(schema, "train");
  core::declare_options<TrainerOptions>(schema, "train");
  return schema;
}

double best_checkpoint_metric(const eval::ErrorStat& validation_mpjpe) {
  return validation_mpjpe.count > 0 && validation_mpjpe.non_finite == 0 ? validation_mpjpe.mean
                                                                        : kNaN;
}

data::DatasetOptions validation_dataset_options(const core::Config& config) {
  const auto validation = core::read_options<ValidationOptions>(config, "val");
  auto options = core::read_options<data::DatasetOptions>(config, "data");
  options.subjects = validation.subjects;
  options.actions = validation.actions;
  if (!validation.cameras.empty()) options.cameras = validation.cameras;
  options.stride = static_cast<int>(validation.stride);
  return options;
}

data::LoaderOptions training_loader_options(const core::Config& config) {
  auto options = core::read_options<data::LoaderOptions>(config, "data");
  options.seed = core::read_options<TrainerOptions>(config, "train").seed;
  options.shuffle = true;
  options.drop_last = true;
  return options;
}

namespace {

// The overrides --resume accepts: they change where and how fast the run computes, not what.
const std::vector<std::string> kResumeOverrides = {"train.device", "train.threads", "data.workers",
                                                   "train.image_cache_mb"};

void refuse_result_changing_overrides(const std::vector<std::string>& overrides,
                                      const std::string& run) {
  for (const auto& override_text : overrides) {
    const std::string key = core::Override::parse(override_text).key;
    if (std::find(kResumeOverrides.begin(), kResumeOverrides.end(), key) != kResumeOverrides.end())
      continue;
    throw Error(fmt::format(
        "--resume {}: {} would change what the run computes; --resume accepts only {}. To go on "
        "under other settings, fork the run into a new folder: mvpose train --fork {} --out "
        "NEW_FOLDER {}",
        run, key, fmt::join(kResumeOverrides, ", "), run, override_text));
  }
}

// Runs `body`, and writes the error that ends it to the run's train.log as well: main reports it
// on the console once the run, and with it the log's sink, is gone.
// Only rank 0 of a data-parallel run writes the log; the others' errors reach the launcher's
// console.
template <class Body>
TrainSummary logging_fatal_errors(const std::string& run_dir, Body body) {
  const bool writes_log = world_from_environment().rank == 0;
  try {
    return body();
  } catch (const c10::Error& e) {
    if (writes_log)
      append_error_to_run_log(run_dir, std::string("LibTorch: ") + e.what_without_backtrace());
    throw;
  } catch (const std::exception& e) {
    if (writes_log) append_error_to_run_log(run_dir, e.what());
    throw;
  }
}

// The checkpoint a run continues from: the newest loadable one of a run folder, or a checkpoint
// file in a run folder's checkpoints/. Sets `run_dir` to the run folder.
LoadedCheckpoint load_continuation(const std::string& path, bool fall_back, std::string* run_dir) {
  LoadedCheckpoint loaded;
  if (fs::is_directory(path)) {
    *run_dir = path;
    loaded = load_latest_good((fs::path(path) / "checkpoints").string(), fall_back);
  } else if (fs::is_regular_file(path)) {
    loaded.path = path;
    loaded.checkpoint = load_checkpoint(path);
    *run_dir = fs::path(path).parent_path().parent_path().string();
  } else {
    throw Error(path + ": no such run folder or checkpoint file");
  }
  for (const auto& rejected : loaded.rejected) spdlog::warn("skipped {}", rejected);
  return loaded;
}

}  // namespace

TrainSummary train(const core::Config& config, const std::string& run_dir) {
  return logging_fatal_errors(run_dir, [&] {
    TrainingRun run(config, run_dir, nullptr);
    return run.run();
  });
}

TrainSummary resume_training(const std::string& path, bool fall_back,
                             const std::vector<std::string>& overrides) {
  refuse_result_changing_overrides(overrides, path);
  const auto config_file = fs::path(path) / "config.yaml";
  if (fs::is_directory(path) && fs::exists(config_file) &&
      list_checkpoints((fs::path(path) / "checkpoints").string()).empty()) {
    // Stopped before its first checkpoint (an error, a full disk, a kill): nothing to continue
    // from, so the run starts again from the config it was started with.
    spdlog::warn("{} holds no checkpoint yet: starting its run again from {}", path,
                 config_file.string());
    // Read as a saved config: one written before a key existed means what that version did.
    return train(
        core::Config::from_yaml_text(run_schema(), core::read_file(config_file.string(), "config"),
                                     config_file.string(), overrides),
        path);
  }
  std::string run_dir;
  LoadedCheckpoint loaded = load_continuation(path, fall_back, &run_dir);
  return logging_fatal_errors(run_dir, [&] {
    // The config the run was started with, as the checkpoint recorded it.
    const core::Config config = core::Config::from_yaml_text(
        run_schema(), loaded.checkpoint.config_yaml, loaded.path + " (saved config)", overrides);
    TrainingRun run(config, run_dir, &loaded);
    return run.run();
  });
}

TrainSummary fork_training(const std::string& from, const std::string& run_dir, bool fall_back,
                           const std::vector<std::string>& overrides) {
  if (world_from_environment().distributed())
    throw Error(
        "--fork runs in one process (it copies the run into a new folder): fork with one "
        "process, then continue the fork with --resume NEW_FOLDER --nproc N");
  if (fs::exists(run_dir) && !(fs::is_directory(run_dir) && fs::is_empty(run_dir)))
    throw Error("--fork: " + run_dir +
                " exists and is not an empty folder; a fork starts a "
                "new run folder");
  std::string from_dir;
  LoadedCheckpoint loaded = load_continuation(from, fall_back, &from_dir);
  const core::Config config = core::Config::from_yaml_text(
      run_schema(), loaded.checkpoint.config_yaml, loaded.path + " (saved config)", overrides);

  // The new folder starts as the old run up to the checkpoint: its logs (the rows after the
  // checkpoint's step are dropped when the run reopens them) and the checkpoint itself, which
  // records the config the fork goes on with, so that resuming an interrupted fork is exact.
  const fs::path to = run_dir;
  core::make_directories((to / "checkpoints").string());
  try {
    for (const char* file :
         {"metrics_steps.csv", "metrics_epochs.csv", "metrics.jsonl", "train.log"}) {
      const fs::path source = fs::path(from_dir) / file;
      if (fs::exists(source)) fs::copy_file(source, to / file);
    }
    config.save((to / "config.yaml").string());
    loaded.checkpoint.config_yaml = config.to_yaml(false);
    // Named as a step checkpoint whatever it was (best.ckpt, say): an interrupted fork resumes
    // from the newest step checkpoint of its folder.
    const std::string checkpoint =
        (to / "checkpoints" / step_checkpoint_name(loaded.checkpoint.step)).string();
    const std::string bytes = encode_checkpoint(loaded.checkpoint);
    core::write_string_atomic(checkpoint, bytes);
    // A checkpoint with a validation metric is the fork's best so far, as it was in its run.
    if (std::isfinite(loaded.checkpoint.metric))
      core::write_string_atomic((to / "checkpoints" / best_checkpoint_name()).string(), bytes);
    std::string overrides_text;
    for (const auto& item : overrides) overrides_text += " " + item;
    core::write_file_atomic((to / "FORKED_FROM").string(), [&](std::ostream& out) {
      out << "forked from " << loaded.path << " (step " << loaded.checkpoint.step
          << ") with:" << overrides_text << "\n";
    });
    spdlog::info("forked {} (step {}) into {} with:{}", loaded.path, loaded.checkpoint.step,
                 run_dir, overrides_text);
    loaded.path = checkpoint;
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(to, ignored);
    throw;
  }
  return logging_fatal_errors(run_dir, [&] {
    std::unique_ptr<TrainingRun> run;
    try {
      run = std::make_unique<TrainingRun>(config, run_dir, &loaded);
    } catch (...) {
      // The overrides do not fit the checkpoint (another architecture, say): no fork is left.
      std::error_code ignored;
      fs::remove_all(to, ignored);
      throw;
    }
    return run->run();
  });
}

}  // namespace mvpose::train
