#include "train/optim.h"

#include <cmath>

#include "core/error.h"

namespace mvpose::train {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace

void OptimOptions::check() const {
  require(algorithm == "sgd" || algorithm == "adam",
          "optimiser: algorithm must be sgd or adam, got '" + algorithm + "'");
  require(lr > 0 && std::isfinite(lr), "optimiser: lr must be positive, got " + std::to_string(lr));
  require(momentum >= 0 && momentum < 1, "optimiser: momentum must be in [0, 1)");
  require(!nesterov || momentum > 0, "optimiser: nesterov needs a positive momentum");
  require(weight_decay >= 0, "optimiser: weight_decay must be >= 0");
  require(adam_beta1 >= 0 && adam_beta1 < 1 && adam_beta2 >= 0 && adam_beta2 < 1,
          "optimiser: adam_beta1 and adam_beta2 must be in [0, 1)");
  require(adam_eps > 0, "optimiser: adam_eps must be positive");
  require(clip_grad_norm >= 0, "optimiser: clip_grad_norm must be >= 0 (0 disables clipping)");
}

void ScheduleOptions::check() const {
  require(kind == "constant" || kind == "step" || kind == "cosine",
          "schedule: kind must be constant, step or cosine, got '" + kind + "'");
  for (size_t i = 0; i < milestones.size(); ++i)
    require(milestones[i] >= 0 && (i == 0 || milestones[i] > milestones[i - 1]),
            "schedule: milestones must be increasing epochs >= 0");
  require(gamma > 0, "schedule: gamma must be positive");
  require(min_lr >= 0, "schedule: min_lr must be >= 0");
  require(warmup_steps >= 0, "schedule: warmup_steps must be >= 0");
}

void declare_optim_options(core::Schema& schema, const std::string& prefix,
                           const OptimOptions& defaults) {
  schema.add_string(join(prefix, "algorithm"), defaults.algorithm, "optimiser", {"sgd", "adam"})
      .add_float(join(prefix, "lr"), defaults.lr, "base learning rate (paper: 2.5e-2, SGD)")
      .add_float(join(prefix, "momentum"), defaults.momentum, "SGD momentum")
      .add_bool(join(prefix, "nesterov"), defaults.nesterov, "SGD with Nesterov momentum")
      .add_float(join(prefix, "weight_decay"), defaults.weight_decay, "L2 weight decay")
      .add_float(join(prefix, "adam_beta1"), defaults.adam_beta1, "Adam beta1")
      .add_float(join(prefix, "adam_beta2"), defaults.adam_beta2, "Adam beta2")
      .add_float(join(prefix, "adam_eps"), defaults.adam_eps, "Adam epsilon")
      .add_float(join(prefix, "clip_grad_norm"), defaults.clip_grad_norm,
                 "clip gradients to this global L2 norm (0: off)");
}

OptimOptions optim_options_from(const core::Config& config, const std::string& prefix) {
  OptimOptions options;
  options.algorithm = config.get_string(join(prefix, "algorithm"));
  options.lr = config.get_float(join(prefix, "lr"));
  options.momentum = config.get_float(join(prefix, "momentum"));
  options.nesterov = config.get_bool(join(prefix, "nesterov"));
  options.weight_decay = config.get_float(join(prefix, "weight_decay"));
  options.adam_beta1 = config.get_float(join(prefix, "adam_beta1"));
  options.adam_beta2 = config.get_float(join(prefix, "adam_beta2"));
  options.adam_eps = config.get_float(join(prefix, "adam_eps"));
  options.clip_grad_norm = config.get_float(join(prefix, "clip_grad_norm"));
  try {
    options.check();
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (config section '" + prefix + "')");
  }
  return options;
}

void declare_schedule_options(core::Schema& schema, const std::string& prefix,
                              const ScheduleOptions& defaults) {
  schema
      .add_string(join(prefix, "kind"), defaults.kind, "learning-rate schedule",
                  {"constant", "step", "cosine"})
      .add_int_list(join(prefix, "milestones"), defaults.milestones,
                    "step: epochs of the stage at which the rate is multiplied by gamma")
      .add_float(join(prefix, "gamma"), defaults.gamma, "step: factor at each milestone")
      .add_float(join(prefix, "min_lr"), defaults.min_lr, "cosine: rate after the last epoch")
      .add_int(join(prefix, "warmup_steps"), defaults.warmup_steps,
               "linear warm-up over the first steps of the stage (0: none)");
}

ScheduleOptions schedule_options_from(const core::Config& config, const std::string& prefix) {
  ScheduleOptions options;
  options.kind = config.get_string(join(prefix, "kind"));
  options.milestones = config.get_int_list(join(prefix, "milestones"));
  options.gamma = config.get_float(join(prefix, "gamma"));
  options.min_lr = config.get_float(join(prefix, "min_lr"));
  options.warmup_steps = config.get_int(join(prefix, "warmup_steps"));
  try {
    options.check();
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (config section '" + prefix + "')");
  }
  return options;
}

std::unique_ptr<torch::optim::Optimizer> make_optimizer(std::vector<torch::Tensor> parameters,
                                                        const OptimOptions& options) {
  options.check();
  if (options.algorithm == "adam") {
    return std::make_unique<torch::optim::Adam>(std::move(parameters),
                                                torch::optim::AdamOptions(options.lr)
                                                    .betas({options.adam_beta1, options.adam_beta2})
                                                    .eps(options.adam_eps)
                                                    .weight_decay(options.weight_decay));
  }
  return std::make_unique<torch::optim::SGD>(std::move(parameters),
                                             torch::optim::SGDOptions(options.lr)
                                                 .momentum(options.momentum)
                                                 .nesterov(options.nesterov)
                                                 .weight_decay(options.weight_decay));
}

double scheduled_lr(const ScheduleOptions& schedule, double base_lr, double epoch,
                    int64_t epochs) {
  if (schedule.kind == "step") {
    double lr = base_lr;
    for (const int64_t milestone : schedule.milestones)
      if (epoch >= milestone) lr *= schedule.gamma;
    return lr;
  }
  if (schedule.kind == "cosine") {
    const double progress = epochs > 0 ? std::min(1.0, epoch / epochs) : 1.0;
    return schedule.min_lr + (base_lr - schedule.min_lr) * 0.5 * (1.0 + std::cos(kPi * progress));
  }
  if (schedule.kind == "constant") return base_lr;
  throw Error("schedule: unknown kind '" + schedule.kind + "'");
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
  state_.lr = scheduled_lr(schedule_, base_lr_, epoch + static_cast<double>(batch) / batches,
                           epochs_);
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

std::string to_string(StageLoss loss) {
  return loss == StageLoss::kMpjpe2d ? "mpjpe2d" : "mpjpe3d";
}

StageLoss stage_loss_from_string(const std::string& name) {
  if (name == "mpjpe2d") return StageLoss::kMpjpe2d;
  if (name == "mpjpe3d") return StageLoss::kMpjpe3d;
  throw Error("stage loss must be mpjpe2d or mpjpe3d, got '" + name + "'");
}

void Stage::check() const {
  require(epochs >= 1, "stage '" + name + "': epochs must be >= 1");
  optim.check();
  schedule.check();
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

void declare_stage_options(core::Schema& schema, const std::string& prefix, const Stage& defaults) {
  schema.add_bool(join(prefix, "enabled"), defaults.enabled, "run this stage")
      .add_string(join(prefix, "loss"), to_string(defaults.loss),
                  "mpjpe2d: 2D-MPJPE summed over views; mpjpe3d: 3D-MPJPE through the DLT",
                  {"mpjpe2d", "mpjpe3d"})
      .add_int(join(prefix, "epochs"), defaults.epochs, "epochs of this stage");
  declare_optim_options(schema, join(prefix, "optim"), defaults.optim);
  declare_schedule_options(schema, join(prefix, "schedule"), defaults.schedule);
}

Stage stage_from(const core::Config& config, const std::string& prefix, const std::string& name) {
  Stage stage;
  stage.name = name;
  stage.enabled = config.get_bool(join(prefix, "enabled"));
  stage.loss = stage_loss_from_string(config.get_string(join(prefix, "loss")));
  stage.epochs = config.get_int(join(prefix, "epochs"));
  stage.optim = optim_options_from(config, join(prefix, "optim"));
  stage.schedule = schedule_options_from(config, join(prefix, "schedule"));
  if (stage.epochs < 1)
    throw Error("config key '" + join(prefix, "epochs") +
                "' must be >= 1 (disable the stage with '" + join(prefix, "enabled") +
                "=false' instead)");
  return stage;
}

void declare_stages_options(core::Schema& schema, const std::string& prefix) {
  for (const auto& stage : paper_stages())
    declare_stage_options(schema, join(prefix, stage.name), stage);
}

std::vector<Stage> stages_from(const core::Config& config, const std::string& prefix) {
  std::vector<Stage> stages;
  for (const auto& defaults : paper_stages()) {
    Stage stage = stage_from(config, join(prefix, defaults.name), defaults.name);
    if (stage.enabled) stages.push_back(std::move(stage));
  }
  if (stages.empty())
    throw Error("config: every training stage is disabled (set '" + join(prefix, "stage1.enabled") +
                "=true' or '" + join(prefix, "stage2.enabled") + "=true')");
  return stages;
}

}  // namespace mvpose::train
