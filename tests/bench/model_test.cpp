#include "bench/model.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::bench {
namespace {

TEST(BenchmarkModel, ReportsTheModelsSizeAndConvolutionCount) {
  models::ModelOptions options;
  options.backbone.depth = 18;
  options.fusion.channels = 12;
  options.fusion.views = 2;
  options.decoder.channels = 8;
  options.joints = 3;
  options.input_size = 64;
  const auto result = benchmark_model(options, torch::kCPU, ModelBenchOptions{2, 1, 1});
  models::MultiViewPose model(options);
  int64_t parameters = 0;
  for (const auto& p : model->parameters()) parameters += p.numel();
  EXPECT_EQ(result.parameters, parameters);
  EXPECT_DOUBLE_EQ(result.megabytes, parameters * 4.0 / (1 << 20));
  EXPECT_EQ(result.macs_per_frame, model->macs(2, 64));
  EXPECT_GT(result.frame_seconds, 0.0);
  EXPECT_GT(result.batch_seconds, 0.0);
  EXPECT_THROW(benchmark_model(options, torch::kCPU, ModelBenchOptions{1, 1, 1}), Error);
}

}  // namespace
}  // namespace mvpose::bench
