#include "bench/train_step.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "core/error.h"

namespace mvpose::bench {
namespace {

models::ModelOptions tiny_model(models::FusionKind kind) {
  models::ModelOptions options;
  options.backbone.depth = 18;
  options.backbone.width = 8;
  options.fusion.kind = kind;
  options.fusion.channels = 12;
  options.fusion.views = 2;
  options.decoder.channels = 8;
  options.joints = 3;
  options.input_size = 64;
  return options;
}

TEST(BenchmarkTrainStep, TimesEveryPartOfBothStages) {
  const std::vector<std::string> expected = {"encoder", "fusion", "decoder",  "soft_argmax",
                                             "dlt",     "loss",   "backward", "optimiser"};
  for (auto kind : {models::FusionKind::kBaseline, models::FusionKind::kCanonical})
    for (bool dlt_stage : {false, true}) {
      TrainStepBenchOptions bench;
      bench.views = 2;
      bench.batch = 1;
      bench.repeats = 1;
      bench.warmup = 0;
      bench.dlt_stage = dlt_stage;
      const auto result = benchmark_train_step(tiny_model(kind), torch::kCPU, bench);
      EXPECT_GT(result.step_seconds, 0.0);
      ASSERT_EQ(result.parts.size(), expected.size());
      for (size_t i = 0; i < expected.size(); ++i) {
        EXPECT_EQ(result.parts[i].first, expected[i]);
        EXPECT_GT(result.parts[i].second, 0.0) << expected[i];
      }
    }
}

TEST(BenchmarkTrainStep, RefusesOneView) {
  TrainStepBenchOptions bench;
  bench.views = 1;
  EXPECT_THROW(benchmark_train_step(tiny_model(models::FusionKind::kBaseline), torch::kCPU, bench),
               Error);
}

}  // namespace
}  // namespace mvpose::bench
