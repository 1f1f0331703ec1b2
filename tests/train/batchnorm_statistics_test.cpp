#include "train/batchnorm_statistics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <map>
#include <string>

#include "core/error.h"
#include "core/options.h"
#include "data/dataset.h"
#include "data/pipeline.h"
#include "training_fixture.h"

namespace mvpose::train {
namespace {

using testing::tiny_training_config;

// The tiny run's training split in order, unaugmented, `batch_size` frames a batch.
data::Loader training_loader(const core::Config& config) {
  const auto dataset = std::shared_ptr<const data::Dataset>(
      data::make_dataset(core::read_options<data::DatasetOptions>(config, "data")));
  data::LoaderOptions options = core::read_options<data::LoaderOptions>(config, "data");
  options.shuffle = false;
  options.drop_last = true;
  return data::Loader(
      dataset, data::Pipeline(core::read_options<data::PipelineOptions>(config, "data")), options);
}

models::MultiViewPose untrained_model(const core::Config& config) {
  torch::manual_seed(0);
  return models::MultiViewPose(core::read_options<models::ModelOptions>(config, "model"));
}

TEST(BatchNormStatistics, RunningStatisticsBecomeThePlainAverageOfTheBatches) {
  const core::Config config = tiny_training_config();
  auto model = untrained_model(config);
  data::Loader loader = training_loader(config);
  const int64_t batches = 3;
  ASSERT_GE(loader.batches_per_epoch(), static_cast<size_t>(batches));

  // Computed apart: the encoder's first BatchNorm normalises conv1 of every view's crop; its
  // statistics over each batch are the per-channel mean and unbiased variance of that output.
  torch::Tensor mean_sum, variance_sum;
  {
    torch::NoGradGuard no_grad;
    loader.start_epoch(0);
    data::Batch batch;
    for (int64_t b = 0; b < batches; ++b) {
      ASSERT_TRUE(loader.next(&batch));
      const auto& images = batch.images;
      const auto stem = model->encoder->conv1(images.reshape(
          {images.size(0) * images.size(1), images.size(2), images.size(3), images.size(4)}));
      const auto mean = stem.to(torch::kDouble).mean({0, 2, 3});
      const auto variance = stem.to(torch::kDouble).var({0, 2, 3}, /*unbiased=*/true);
      mean_sum = b == 0 ? mean : mean_sum + mean;
      variance_sum = b == 0 ? variance : variance_sum + variance;
    }
  }
  const auto weights_before = model->named_parameters();
  std::map<std::string, torch::Tensor> copies;
  for (const auto& item : weights_before) copies[item.key()] = item.value().detach().clone();
  const double momentum = *model->encoder->bn1->options.momentum();
  model->eval();

  const BatchNormEstimate estimate = reestimate_batchnorm(model, loader, 0, batches, torch::kCPU);
  EXPECT_EQ(estimate.batches, batches);
  int64_t layers = 0;
  for (const auto& module : model->modules(false))
    if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(module.get())) ++layers;
  EXPECT_EQ(estimate.layers, layers);
  EXPECT_GT(layers, 10);

  const auto& bn = *model->encoder->bn1;
  EXPECT_TRUE(torch::allclose(bn.running_mean.to(torch::kDouble), mean_sum / batches, 1e-4, 1e-5))
      << bn.running_mean << (mean_sum / batches);
  EXPECT_TRUE(
      torch::allclose(bn.running_var.to(torch::kDouble), variance_sum / batches, 1e-4, 1e-5))
      << bn.running_var << (variance_sum / batches);
  // The weights, the momentum and the mode are as they were.
  for (const auto& item : model->named_parameters())
    EXPECT_TRUE(torch::equal(item.value(), copies.at(item.key()))) << item.key();
  EXPECT_EQ(*bn.options.momentum(), momentum);
  EXPECT_FALSE(model->is_training());
  EXPECT_FALSE(bn.is_training());
}

TEST(BatchNormStatistics, FrozenLayersKeepTheirStatistics) {
  const core::Config config = tiny_training_config({"model.backbone.frozen_bn=true"});
  auto model = untrained_model(config);
  data::Loader loader = training_loader(config);
  // Statistics no reset would give: re-estimating must leave the frozen encoder's alone.
  model->encoder->bn1->running_mean.fill_(0.25);
  model->encoder->bn1->running_var.fill_(4.0);
  torch::Tensor decoder_mean;
  for (const auto& module : model->decoder->modules(false))
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(module.get())) {
      decoder_mean = bn->running_mean.clone();
      break;
    }
  ASSERT_TRUE(decoder_mean.defined());
  model->train();

  const BatchNormEstimate estimate = reestimate_batchnorm(model, loader, 0, 2, torch::kCPU);
  EXPECT_EQ(estimate.batches, 2);
  EXPECT_GT(estimate.layers, 0);
  EXPECT_TRUE(torch::all(model->encoder->bn1->running_mean == 0.25).item<bool>());
  EXPECT_TRUE(torch::all(model->encoder->bn1->running_var == 4.0).item<bool>());
  for (const auto& module : model->decoder->modules(false))
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(module.get())) {
      EXPECT_FALSE(torch::equal(bn->running_mean, decoder_mean))
          << "the decoder's are re-estimated";
      break;
    }
  EXPECT_TRUE(model->is_training());
}

TEST(BatchNormStatistics, NoBatchesIsAnErrorAndMoreThanTheEpochHoldsAreCapped) {
  const core::Config config = tiny_training_config();
  auto model = untrained_model(config);
  data::Loader loader = training_loader(config);
  EXPECT_THROW(reestimate_batchnorm(model, loader, 0, 0, torch::kCPU), Error);
  // Batches beyond the epoch's are not invented: the estimate says how many there were.
  const auto all = static_cast<int64_t>(loader.batches_per_epoch());
  EXPECT_EQ(reestimate_batchnorm(model, loader, 0, all + 5, torch::kCPU).batches, all);
}

TEST(BatchNormStatistics, AFailedEstimateLeavesTheStatisticsAsTheyWere) {
  // Batches larger than the training split: with whole batches only, the epoch holds none.
  const core::Config config = tiny_training_config({"data.batch_size=64"});
  auto model = untrained_model(config);
  data::Loader loader = training_loader(config);
  ASSERT_EQ(loader.batches_per_epoch(), 0u);
  auto& bn = *model->encoder->bn1;
  bn.running_mean.fill_(0.25);
  bn.running_var.fill_(4.0);
  const double momentum = *bn.options.momentum();
  model->eval();
  EXPECT_THROW(reestimate_batchnorm(model, loader, 0, 3, torch::kCPU), Error);
  EXPECT_TRUE(torch::all(bn.running_mean == 0.25).item<bool>());
  EXPECT_TRUE(torch::all(bn.running_var == 4.0).item<bool>());
  EXPECT_EQ(*bn.options.momentum(), momentum);
  EXPECT_FALSE(model->is_training());
}

}  // namespace
}  // namespace mvpose::train
