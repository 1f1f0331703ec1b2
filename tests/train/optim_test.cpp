#include "train/optim.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "../test_support.h"
#include "core/config.h"
#include "core/error.h"
#include "core/math.h"

namespace mvpose::train {
namespace {

double lr_of(const torch::optim::Optimizer& optimizer) {
  return optimizer.param_groups().front().options().get_lr();
}

// An SGD optimiser at `lr` over one parameter of two elements.
std::unique_ptr<torch::optim::Optimizer> optimizer_at(double lr) {
  OptimOptions options;
  options.lr = lr;
  return make_optimizer({torch::ones({2}, torch::requires_grad())}, options);
}

TEST(Schedule, StepMultipliesByGammaAtEachMilestone) {
  ScheduleOptions schedule;
  schedule.kind = ScheduleKind::kStep;
  schedule.milestones = {2, 4};
  schedule.gamma = 0.5;
  const double expected[] = {1.0, 1.0, 0.5, 0.5, 0.25, 0.25};
  for (int epoch = 0; epoch < 6; ++epoch)
    EXPECT_DOUBLE_EQ(scheduled_lr(schedule, 1.0, epoch, 6), expected[epoch]) << epoch;
}

TEST(Schedule, CosineFallsFromBaseToMinimum) {
  ScheduleOptions schedule;
  schedule.kind = ScheduleKind::kCosine;
  schedule.min_lr = 0.0;
  EXPECT_DOUBLE_EQ(scheduled_lr(schedule, 1.0, 0, 4), 1.0);
  EXPECT_NEAR(scheduled_lr(schedule, 1.0, 1, 4), (1.0 + std::sqrt(0.5)) / 2.0, 1e-15);
  EXPECT_NEAR(scheduled_lr(schedule, 1.0, 2, 4), 0.5, 1e-15);
  EXPECT_NEAR(scheduled_lr(schedule, 1.0, 4, 4), 0.0, 1e-15);
  schedule.min_lr = 0.1;
  EXPECT_NEAR(scheduled_lr(schedule, 1.0, 2, 4), 0.55, 1e-15);
}

TEST(Schedule, ConstantStaysAndBadOptionsAreErrors) {
  ScheduleOptions schedule;
  EXPECT_DOUBLE_EQ(scheduled_lr(schedule, 0.3, 7, 10), 0.3);
  schedule.kind = ScheduleKind::kStep;
  schedule.milestones = {4, 2};
  EXPECT_THROW(schedule.check(), Error);
}

TEST(LrScheduler, SetsEveryParameterGroupAndRestores) {
  auto optimizer = optimizer_at(0.8);
  ScheduleOptions schedule;
  schedule.kind = ScheduleKind::kStep;
  schedule.milestones = {1};
  schedule.gamma = 0.25;
  LrScheduler scheduler(*optimizer, schedule, 0.8, 3);
  EXPECT_DOUBLE_EQ(lr_of(*optimizer), 0.8);
  scheduler.set_epoch(2);
  EXPECT_DOUBLE_EQ(lr_of(*optimizer), 0.2);
  const auto saved = scheduler.state();
  scheduler.set_epoch(0);
  scheduler.restore(saved);
  EXPECT_DOUBLE_EQ(lr_of(*optimizer), 0.2);
  EXPECT_EQ(scheduler.state().epoch, 2);
}

TEST(LrScheduler, CosineDecaysWithinEpochsAfterALinearWarmUp) {
  auto optimizer = optimizer_at(1.0);
  ScheduleOptions schedule;
  schedule.kind = ScheduleKind::kCosine;
  schedule.min_lr = 0.0;
  schedule.warmup_steps = 4;
  const int64_t epochs = 2, batches = 10;
  LrScheduler scheduler(*optimizer, schedule, 1.0, epochs);
  for (int64_t epoch = 0; epoch < epochs; ++epoch)
    for (int64_t batch = 0; batch < batches; ++batch) {
      const int64_t step = epoch * batches + batch;
      // By hand: the fraction of the stage done, the cosine of it, the warm-up ramp.
      const double done = static_cast<double>(step) / (epochs * batches);
      const double cosine = 0.5 * (1.0 + std::cos(core::kPi * done));
      const double ramp = step < 4 ? (step + 1) / 4.0 : 1.0;
      EXPECT_NEAR(scheduler.set_step(epoch, batch, batches), cosine * ramp, 1e-12) << step;
      EXPECT_NEAR(lr_of(*optimizer), cosine * ramp, 1e-12) << step;
    }
  schedule.warmup_steps = -1;
  EXPECT_THROW(schedule.check(), Error);
}

TEST(Optimizer, SgdWithMomentumAndWeightDecayMatchesHandComputation) {
  // Loss w^2: gradient 2w. With weight decay d the gradient is 2w + d w; momentum buffer
  // b1 = g1, b2 = m b1 + g2; w <- w - lr b.
  auto w = torch::ones({1}, torch::TensorOptions().dtype(torch::kDouble).requires_grad(true));
  OptimOptions options;
  options.lr = 0.1;
  options.momentum = 0.9;
  options.weight_decay = 0.1;
  auto optimizer = make_optimizer({w}, options);
  double expected = 1.0, buffer = 0.0;
  for (int step = 0; step < 2; ++step) {
    optimizer->zero_grad();
    (w * w).sum().backward();
    optimizer->step();
    const double g = 2.0 * expected + 0.1 * expected;
    buffer = step == 0 ? g : 0.9 * buffer + g;
    expected -= 0.1 * buffer;
    EXPECT_NEAR(w.item<double>(), expected, 1e-12) << step;
  }
  EXPECT_NEAR(w.item<double>(), 0.4351, 1e-12);  // 0.79 - 0.1 (0.9 * 2.1 + 2.1 * 0.79)
}

TEST(Optimizer, AdamFirstStepMovesByTheLearningRate) {
  // Bias-corrected Adam's first step is lr * g / (|g| + eps): lr in the direction of -g.
  auto w =
      torch::tensor({1.0, -2.0}, torch::TensorOptions().dtype(torch::kDouble).requires_grad(true));
  OptimOptions options;
  options.algorithm = OptimAlgorithm::kAdam;
  options.lr = 0.01;
  options.weight_decay = 0.0;
  auto optimizer = make_optimizer({w}, options);
  (w * w).sum().backward();
  optimizer->step();
  EXPECT_NEAR(w[0].item<double>(), 0.99, 1e-9);
  EXPECT_NEAR(w[1].item<double>(), -1.99, 1e-9);
}

// What loading a saved optimiser does to its options in LibTorch 2.x (they become the saved
// ones), undone: the run's own options are back in every group.
TEST(Optimizer, ApplyingOptionsReplacesWhateverTheGroupsHeld) {
  auto w = torch::ones({2}, torch::requires_grad());
  OptimOptions adam;
  adam.algorithm = OptimAlgorithm::kAdam;
  adam.lr = 1e-3;
  adam.weight_decay = 0.0;
  auto optimizer = make_optimizer({w}, adam);
  auto& options = static_cast<torch::optim::AdamOptions&>(optimizer->param_groups()[0].options());
  options.weight_decay(0.5).eps(1e-3).betas({0.5, 0.5});
  apply_optim_options(*optimizer, adam);
  EXPECT_DOUBLE_EQ(options.weight_decay(), 0.0);
  EXPECT_DOUBLE_EQ(options.eps(), adam.adam_eps);
  EXPECT_DOUBLE_EQ(std::get<0>(options.betas()), adam.adam_beta1);
  EXPECT_DOUBLE_EQ(std::get<1>(options.betas()), adam.adam_beta2);
  EXPECT_DOUBLE_EQ(options.lr(), 1e-3);
  OptimOptions sgd;
  EXPECT_THROW(apply_optim_options(*optimizer, sgd), Error);
}

TEST(Optimizer, BadOptionsAreErrors) {
  auto w = torch::ones({1}, torch::requires_grad());
  OptimOptions options;
  options.lr = -1.0;
  EXPECT_THROW(make_optimizer({w}, options), Error);
}

TEST(ClipGradients, RescalesToTheMaximumNormAndReportsTheNorm) {
  auto a = torch::zeros({1}, torch::requires_grad());
  auto b = torch::zeros({1}, torch::requires_grad());
  a.mutable_grad() = torch::tensor({3.0f});
  b.mutable_grad() = torch::tensor({4.0f});
  EXPECT_NEAR(clip_gradients({a, b}, 0.0), 5.0, 1e-6);
  EXPECT_FLOAT_EQ(a.grad().item<float>(), 3.0f);
  EXPECT_NEAR(clip_gradients({a, b}, 1.0), 5.0, 1e-6);
  EXPECT_NEAR(a.grad().item<float>(), 0.6f, 1e-5);
  EXPECT_NEAR(b.grad().item<float>(), 0.8f, 1e-5);
}

core::Schema stage_schema() {
  core::Schema schema;
  declare_stages_options(schema, "train");
  return schema;
}

TEST(Stages, PaperDefaultsFromTheSchema) {
  const auto stages = stages_from(core::Config::resolve(stage_schema()), "train");
  ASSERT_EQ(stages.size(), 2u);
  EXPECT_EQ(stages[0].name, "stage1");
  EXPECT_EQ(stages[0].loss, StageLoss::kMpjpe2d);
  EXPECT_EQ(stages[0].epochs, 20);
  EXPECT_EQ(stages[1].loss, StageLoss::kMpjpe3d);
  EXPECT_EQ(stages[0].epochs + stages[1].epochs, 50);
  EXPECT_DOUBLE_EQ(stages[1].optim.lr, 2.5e-2);
  EXPECT_EQ(stages[1].optim.algorithm, OptimAlgorithm::kSgd);
}

TEST(Stages, OverridesDisableAndChangeStages) {
  const auto config = core::Config::resolve(
      stage_schema(), "",
      {"train.stage1.enabled=false", "train.stage2.optim.algorithm=adam",
       "train.stage2.schedule.kind=step", "train.stage2.schedule.milestones=[10, 20]"});
  const auto stages = stages_from(config, "train");
  ASSERT_EQ(stages.size(), 1u);
  EXPECT_EQ(stages[0].name, "stage2");
  EXPECT_EQ(stages[0].optim.algorithm, OptimAlgorithm::kAdam);
  EXPECT_EQ(stages[0].schedule.milestones, (std::vector<int64_t>{10, 20}));
}

TEST(Stages, InvalidValuesNameTheKey) {
  auto error_of = [](const std::vector<std::string>& overrides) -> std::string {
    try {
      stages_from(core::Config::resolve(stage_schema(), "", overrides), "train");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of({"train.stage2.optim.lr=-1"}).find("train.stage2.optim"), std::string::npos);
  EXPECT_NE(error_of({"train.stage1.epochs=0"}).find("train.stage1.epochs"), std::string::npos);
  EXPECT_NE(error_of({"train.stage1.enabled=false", "train.stage2.enabled=false"}).find("disabled"),
            std::string::npos);
  EXPECT_NE(error_of({"train.stage1.loss=l1"}).find("train.stage1.loss"), std::string::npos);
  // Names outside an enum's table are refused when the config resolves, with the choices.
  EXPECT_NE(error_of({"train.stage2.optim.algorithm=rmsprop"}).find("sgd|adam"), std::string::npos);
  EXPECT_NE(error_of({"train.stage2.schedule.kind=linear"}).find("constant|step|cosine"),
            std::string::npos);
}

TEST(Stages, ResolvedConfigRoundTripsThroughYaml) {
  const auto dir = testing::fresh_dir("stages_yaml");
  const auto config = core::Config::resolve(stage_schema(), "", {"train.stage2.epochs=7"});
  config.save(dir + "/config.yaml");
  const auto again = core::Config::resolve(stage_schema(), dir + "/config.yaml");
  EXPECT_EQ(stages_from(again, "train")[1].epochs, 7);
  EXPECT_EQ(again.to_yaml(), config.to_yaml());
}

}  // namespace
}  // namespace mvpose::train
