#include "train/optim.h"

#include <cmath>

#include "core/error.h"
#include "core/math.h"
#include "core/options.h"

namespace mvpose::train {
namespace {

void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace

void OptimOptions::check() const {
  require(lr > 0 && std::isfinite(lr), "lr must be positive, got " + std::to_string(lr));
  require(momentum >= 0 && momentum < 1, "momentum must be in [0, 1)");
  require(!nesterov || momentum > 0, "nesterov needs a positive momentum");
  require(weight_decay >= 0, "weight_decay must be >= 0");
  require(adam_beta1 >= 0 && adam_beta1 < 1 && adam_beta2 >= 0 && adam_beta2 < 1,
          "adam_beta1 and adam_beta2 must be in [0, 1)");
  require(adam_eps > 0, "adam_eps must be positive");
  require(clip_grad_norm >= 0, "clip_grad_norm must be >= 0 (0 disables clipping)");
}

void ScheduleOptions::check() const {
  for (size_t i = 0; i < milestones.size(); ++i)
    require(milestones[i] >= 0 && (i == 0 || milestones[i] > milestones[i - 1]),
            "milestones must be increasing epochs >= 0");
  require(gamma > 0, "gamma must be positive");
  require(min_lr >= 0, "min_lr must be >= 0");
  require(warmup_steps >= 0, "warmup_steps must be >= 0");
}

namespace {

torch::optim::AdamOptions adam_options(const OptimOptions& options) {
  return torch::optim::AdamOptions(options.lr)
      .betas({options.adam_beta1, options.adam_beta2})
      .eps(options.adam_eps)
      .weight_decay(options.weight_decay);
}

torch::optim::SGDOptions sgd_options(const OptimOptions& options) {
  return torch::optim::SGDOptions(options.lr)
      .momentum(options.momentum)
      .nesterov(options.nesterov)
      .weight_decay(options.weight_decay);
}

}  // namespace

std::unique_ptr<torch::optim::Optimizer> make_optimizer(std::vector<torch::Tensor> parameters,
                                                        const OptimOptions& options) {
  options.check();
  if (options.algorithm == OptimAlgorithm::kAdam)
    return std::make_unique<torch::optim::Adam>(std::move(parameters), adam_options(options));
  return std::make_unique<torch::optim::SGD>(std::move(parameters), sgd_options(options));
}

void apply_optim_options(torch::optim::Optimizer& optimizer, const OptimOptions& options) {
  options.check();
  for (auto& group : optimizer.param_groups()) {
    if (options.algorithm == OptimAlgorithm::kAdam) {
      auto* adam = dynamic_cast<torch::optim::AdamOptions*>(&group.options());
      if (!adam) throw Error("apply_optim_options: the optimiser is not Adam");
      *adam = adam_options(options);
    } else {
      auto* sgd = dynamic_cast<torch::optim::SGDOptions*>(&group.options());
      if (!sgd) throw Error("apply_optim_options: the optimiser is not SGD");
      *sgd = sgd_options(options);
    }
  }
}

double scheduled_lr(const ScheduleOptions& schedule, double base_lr, double epoch, int64_t epochs) {
  switch (schedule.kind) {
    case ScheduleKind::kStep: {
      double lr = base_lr;
      for (const int64_t milestone : schedule.milestones)
        if (epoch >= milestone) lr *= schedule.gamma;
      return lr;
    }
    case ScheduleKind::kCosine: {
      const double progress = epochs > 0 ? std::min(1.0, epoch / epochs) : 1.0;
      return schedule.min_lr +
             (base_lr - schedule.min_lr) * 0.5 * (1.0 + std::cos(core::kPi * progress));
    }
    case ScheduleKind::kConstant:
      break;
  }
  return base_lr;
}

LrScheduler::LrScheduler(torch::optim::Optimizer& optimizer, ScheduleOptions schedule,
                         double base_lr, int64_t epochs)
    : optimizer_(optimizer), schedule_(std::move(schedule)), base_lr_(base_lr), epochs_(epochs) {
  schedule_.check();
  set_epoch(0);
}

double LrScheduler::set_step(int64_t epoch, int64_t batch, int64_t batches) {
  state_.epoch = epoch;
  batches = std::max<int64_t>(1, batches);
  state_.lr =
      scheduled_lr(schedule_, base_lr_, epoch + static_cast<double>(batch) / batches, epochs_);
  const int64_t stage_step = epoch * batches + batch;
  if (schedule_.warmup_steps > 0 && stage_step < schedule_.warmup_steps)
    state_.lr *= static_cast<double>(stage_step + 1) / schedule_.warmup_steps;
  for (auto& group : optimizer_.param_groups()) group.options().set_lr(state_.lr);
  return state_.lr;
}

double clip_gradients(const std::vector<torch::Tensor>& parameters, double max_norm) {
  std::vector<torch::Tensor> with_grad;
  for (const auto& p : parameters)
    if (p.grad().defined()) with_grad.push_back(p);
  if (with_grad.empty()) return 0.0;
  if (max_norm <= 0) {
    std::vector<torch::Tensor> norms;
    for (const auto& p : with_grad) norms.push_back(p.grad().norm(2).to(torch::kDouble));
    return torch::stack(norms).norm(2).item<double>();
  }
  return torch::nn::utils::clip_grad_norm_(with_grad, max_norm);
}

void Stage::check() const {
  require(epochs >= 1, "epochs must be >= 1 (to skip the stage, set its enabled=false)");
  core::check_options(optim, "optim");
  core::check_options(schedule, "schedule");
}

std::vector<Stage> paper_stages() {
  Stage first;
  first.name = "stage1";
  first.loss = StageLoss::kMpjpe2d;
  first.epochs = 20;
  Stage second;
  second.name = "stage2";
  second.loss = StageLoss::kMpjpe3d;
  second.epochs = 30;
  return {first, second};
}

void declare_stages_options(core::Schema& schema, const std::string& prefix) {
  for (const auto& stage : paper_stages())
    core::declare_options(schema, core::option_path(prefix, stage.name), stage);
}

std::vector<Stage> stages_from(const core::Config& config, const std::string& prefix) {
  std::vector<Stage> stages;
  for (const auto& defaults : paper_stages()) {
    Stage stage = core::read_options(config, core::option_path(prefix, defaults.name), defaults);
    if (stage.enabled) stages.push_back(std::move(stage));
  }
  if (stages.empty())
    throw Error("config: every training stage is disabled (set '" +
                core::option_path(prefix, "stage1.enabled") + "=true' or '" +
                core::option_path(prefix, "stage2.enabled") + "=true')");
  return stages;
}

}  // namespace mvpose::train
