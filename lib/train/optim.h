#pragma once

// Optimisers, learning-rate schedules, gradient clipping and the training stages built from them.
// The paper (§4): stage 1 trains on 2D-MPJPE for 20 epochs, stage 2 on 3D-MPJPE back-propagated
// through the DLT, 50 epochs in total, SGD with learning rate 2.5e-2.

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "core/config_fwd.h"
#include "core/enum_names.h"

namespace mvpose::train {

enum class OptimAlgorithm { kSgd, kAdam };
constexpr core::EnumName<OptimAlgorithm> kOptimAlgorithmNames[] = {{OptimAlgorithm::kSgd, "sgd"},
                                                                   {OptimAlgorithm::kAdam, "adam"}};
constexpr const auto& enum_names(OptimAlgorithm) { return kOptimAlgorithmNames; }

/// constant: the base rate; step: multiplied by gamma at milestones; cosine: down to min_lr.
enum class ScheduleKind { kConstant, kStep, kCosine };
constexpr core::EnumName<ScheduleKind> kScheduleKindNames[] = {
    {ScheduleKind::kConstant, "constant"},
    {ScheduleKind::kStep, "step"},
    {ScheduleKind::kCosine, "cosine"}};
constexpr const auto& enum_names(ScheduleKind) { return kScheduleKindNames; }

struct OptimOptions {
  OptimAlgorithm algorithm = OptimAlgorithm::kSgd;
  /// Base learning rate (the paper's 2.5e-2).
  double lr = 2.5e-2;
  /// SGD momentum (not given by the paper; 0.9 is the usual choice for ResNets).
  double momentum = 0.9;
  /// Nesterov momentum for SGD.
  bool nesterov = false;
  /// L2 weight decay (not given by the paper; torchvision's ResNet recipe uses 1e-4).
  double weight_decay = 1e-4;
  /// Adam's beta1 and beta2.
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  /// Adam's epsilon.
  double adam_eps = 1e-8;
  /// Gradients are rescaled to at most this global L2 norm; 0 disables clipping.
  double clip_grad_norm = 0.0;

  template <typename Binder>
  void bind(Binder& b) {
    b("algorithm", algorithm, "optimiser");
    b("lr", lr, "base learning rate (paper: 2.5e-2, SGD)");
    b("momentum", momentum, "SGD momentum");
    b("nesterov", nesterov, "SGD with Nesterov momentum");
    b("weight_decay", weight_decay, "L2 weight decay");
    b("adam_beta1", adam_beta1, "Adam beta1");
    b("adam_beta2", adam_beta2, "Adam beta2");
    b("adam_eps", adam_eps, "Adam epsilon");
    b("clip_grad_norm", clip_grad_norm, "clip gradients to this global L2 norm (0: off)");
  }
  /// Throws mvpose::Error naming the field that is out of range.
  void check() const;
};

struct ScheduleOptions {
  ScheduleKind kind = ScheduleKind::kConstant;
  /// step: epochs of the stage (0-based) from which the rate is multiplied by `gamma` once more.
  std::vector<int64_t> milestones;
  /// step: the factor applied at each milestone.
  double gamma = 0.1;
  /// cosine: the rate reached after the last epoch.
  double min_lr = 0.0;
  /// Linear warm-up over the first steps of the stage (0: none): the rate is multiplied by
  /// (step + 1) / warmup_steps until it reaches 1. From random weights, a few dozen small steps
  /// keep Adam's first updates from driving BatchNorm and the heatmap logits to extremes.
  int64_t warmup_steps = 0;

  template <typename Binder>
  void bind(Binder& b) {
    b("kind", kind, "learning-rate schedule");
    b("milestones", milestones,
      "step: epochs of the stage at which the rate is multiplied by gamma");
    b("gamma", gamma, "step: factor at each milestone");
    b("min_lr", min_lr, "cosine: rate after the last epoch");
    b("warmup_steps", warmup_steps, "linear warm-up over the first steps of the stage (0: none)");
  }
  void check() const;
};

/// An optimiser over `parameters`; throws mvpose::Error on bad options.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(std::vector<torch::Tensor> parameters,
                                                        const OptimOptions& options);

/// Sets every parameter group of `optimizer` (made by make_optimizer with the same algorithm) to
/// `options`. Loading a saved optimiser restores the options it was saved with in LibTorch 2.x
/// (1.13 keeps the new ones): this puts back the ones the run goes on with, a fork's overrides
/// included.
void apply_optim_options(torch::optim::Optimizer& optimizer, const OptimOptions& options);

/// The learning rate at `epoch` (0-based, fractional within an epoch) of a stage of `epochs`
/// epochs, before warm-up.
///   constant: base; step: base * gamma^(milestones <= epoch);
///   cosine: min + (base - min) (1 + cos(pi epoch / epochs)) / 2 (base at epoch 0).
double scheduled_lr(const ScheduleOptions& schedule, double base_lr, double epoch, int64_t epochs);

/// What a checkpoint keeps of a scheduler.
struct SchedulerState {
  int64_t epoch = 0;
  double lr = 0.0;
};

/// Sets the learning rate of every parameter group of an optimiser, epoch by epoch.
class LrScheduler {
 public:
  LrScheduler(torch::optim::Optimizer& optimizer, ScheduleOptions schedule, double base_lr,
              int64_t epochs);
  /// Applies the rate of the start of `epoch` to the optimiser and returns it.
  double set_epoch(int64_t epoch) { return set_step(epoch, 0, 1); }
  /// Applies the rate of batch `batch` of `batches` in `epoch` (warm-up included) and returns it:
  /// the rate changes at every step.
  double set_step(int64_t epoch, int64_t batch, int64_t batches);
  double lr() const { return state_.lr; }
  SchedulerState state() const { return state_; }
  /// Restores a saved state and applies its epoch's rate.
  void restore(const SchedulerState& state) { set_epoch(state.epoch); }

 private:
  torch::optim::Optimizer& optimizer_;
  ScheduleOptions schedule_;
  double base_lr_;
  int64_t epochs_;
  SchedulerState state_;
};

/// Rescales the gradients of `parameters` so that their global L2 norm is at most `max_norm`
/// (no change when `max_norm` <= 0). Returns the norm before clipping.
double clip_gradients(const std::vector<torch::Tensor>& parameters, double max_norm);

enum class StageLoss { kMpjpe2d, kMpjpe3d };
constexpr core::EnumName<StageLoss> kStageLossNames[] = {{StageLoss::kMpjpe2d, "mpjpe2d"},
                                                         {StageLoss::kMpjpe3d, "mpjpe3d"}};
constexpr const auto& enum_names(StageLoss) { return kStageLossNames; }

/// One training stage: a loss trained for some epochs with its own optimiser and schedule.
struct Stage {
  /// Name used in logs, metric rows and checkpoints ("stage1").
  std::string name;
  /// Disabled stages are skipped (and counted in no epoch total).
  bool enabled = true;
  /// mpjpe2d: per-view 2D loss; mpjpe3d: 3D loss through the DLT.
  StageLoss loss = StageLoss::kMpjpe2d;
  /// Epochs of this stage.
  int64_t epochs = 1;
  OptimOptions optim;
  ScheduleOptions schedule;

  /// The keys of train.<name>.*; `name` is not one (it is the section).
  template <typename Binder>
  void bind(Binder& b) {
    b("enabled", enabled, "run this stage");
    b("loss", loss, "mpjpe2d: 2D-MPJPE summed over views; mpjpe3d: 3D-MPJPE through the DLT");
    b("epochs", epochs, "epochs of this stage");
    b.section("optim", optim);
    b.section("schedule", schedule);
  }
  void check() const;
};

/// The paper's two stages: 20 epochs of 2D-MPJPE, then 30 of 3D-MPJPE (50 in total).
std::vector<Stage> paper_stages();

/// Declares `<prefix>.stage1.*` and `<prefix>.stage2.*` with paper_stages() as defaults.
void declare_stages_options(core::Schema& schema, const std::string& prefix = "train");
/// The enabled stages in order; throws mvpose::Error when none is enabled.
std::vector<Stage> stages_from(const core::Config& config, const std::string& prefix = "train");

}  // namespace mvpose::train
