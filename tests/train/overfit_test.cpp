// The property a training set-up must have before any benchmark means anything: a small network
// with the default model options fits one fixed batch of rendered views (bodies with clothes,
// occluders and a cluttered room, not dots) to well under the error the benchmarks report, and
// every joint's predictions follow the input rather than collapsing to one place.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>

#include "core/options.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "eval/diagnostics.h"
#include "eval/metrics.h"
#include "models/multiview_pose.h"
#include "training_fixture.h"

namespace mvpose::train {
namespace {

// Eight views sets of different people in different poses (4 subjects x 4 actions, one frame
// each), so that every joint's target moves across the batch.
data::Batch fixed_batch(int size) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("mvpose_overfit_data_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  testing::generate_tiny_dataset(
      dir.string(),
      {"data.train_subjects=[A, B, C, D]", "data.test_subjects=[]",
       "data.actions=[walking, crouching, reaching, waving]", "data.trials=1", "data.frames=1"});
  const core::Config config =
      testing::tiny_training_config({"data.root=" + dir.string(), "data.subjects=[A, B, C, D]"});
  const auto dataset = std::shared_ptr<const data::Dataset>(
      data::make_dataset(core::read_options<data::DatasetOptions>(config, "data")));
  data::LoaderOptions loader_options = core::read_options<data::LoaderOptions>(config, "data");
  loader_options.batch_size = size;
  loader_options.shuffle = true;  // a fixed order (epoch 0 of seed 0) that mixes subjects
  loader_options.workers = 0;
  data::Loader loader(dataset,
                      data::Pipeline(core::read_options<data::PipelineOptions>(config, "data")),
                      loader_options);
  loader.start_epoch(0);
  data::Batch batch;
  EXPECT_TRUE(loader.next(&batch));
  std::filesystem::remove_all(dir);
  return batch;
}

// The model options of the tiny test runs; everything that decides whether training works
// (soft-argmax, decoder, initialisation) is left at its default.
models::ModelOptions tiny_model(models::FusionKind fusion) {
  models::ModelOptions options;
  options.backbone.depth = 18;
  options.backbone.width = 16;
  options.input_size = 64;
  options.fusion.kind = fusion;
  options.fusion.views = 3;
  options.fusion.channels = 48;
  options.decoder.channels = 32;
  return options;
}

void expect_overfits(models::FusionKind fusion) {
  torch::manual_seed(0);
  at::set_num_threads(1);
  const data::Batch batch = fixed_batch(8);
  models::MultiViewPose model(tiny_model(fusion));
  torch::optim::Adam optimiser(model->parameters(), torch::optim::AdamOptions(1e-3));
  constexpr int kSteps = 150;
  for (int step = 0; step < kSteps; ++step) {
    const auto out = model->forward(batch.images, batch.proj, batch.valid);
    const auto loss = eval::mpjpe_2d_loss(out.joints_2d, batch.joints_2d, batch.valid);
    optimiser.zero_grad();
    loss.backward();
    optimiser.step();
  }
  // Evaluation mode: BatchNorm's running statistics must match what the weights were fit with.
  model->eval();
  torch::NoGradGuard no_grad;
  const auto out = model->forward(batch.images, batch.proj, batch.valid);
  const double error =
      eval::mean_of_counted(eval::mpjpe_2d_per_view(out.joints_2d, batch.joints_2d, batch.valid))
          .item<double>();
  EXPECT_LT(error, 1.0) << "2D error on the batch it was trained on, 64 px crops";
  const eval::JointStatistics stats =
      eval::joint_statistics(out.joints_2d, batch.joints_2d, batch.valid, out.confidence);
  const auto ratio = stats.spread_ratio();
  for (int64_t j = 0; j < ratio.size(0); ++j)
    EXPECT_GT(ratio[j].item<double>(), 0.7)
        << "joint " << j << ": predictions spread " << stats.predicted_spread[j].item<double>()
        << " px across the batch, targets " << stats.target_spread[j].item<double>() << " px";
}

TEST(Overfit, BaselineFitsOneBatchAndFollowsTheInput) {
  expect_overfits(models::FusionKind::kBaseline);
}

TEST(Overfit, CanonicalFusionFitsOneBatchAndFollowsTheInput) {
  expect_overfits(models::FusionKind::kCanonical);
}

}  // namespace
}  // namespace mvpose::train
