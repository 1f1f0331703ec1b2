#include "train/trainer.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>
#include <thread>

#include "../test_support.h"
#include "core/config.h"
#include "core/io.h"
#include "core/options.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "deploy/model_file.h"
#include "eval/evaluator.h"
#include "train/checkpoint.h"
#include "train/run_folder.h"
#include "training_fixture.h"

namespace mvpose::train {
namespace {

namespace fs = std::filesystem;
using testing::epoch_rows;
using testing::expect_same_weights;
using testing::final_weights;
using testing::fresh_dir;
using testing::run_command;
using testing::tiny_training_config;

// 3D-MPJPE of a model on the training split, without augmentation.
double training_split_mpjpe(const core::Config& config, models::MultiViewPose& model) {
  const auto dataset = std::shared_ptr<const data::Dataset>(
      data::make_dataset(core::read_options<data::DatasetOptions>(config, "data")));
  data::LoaderOptions loader_options = core::read_options<data::LoaderOptions>(config, "data");
  loader_options.shuffle = false;
  data::Loader loader(dataset,
                      data::Pipeline(core::read_options<data::PipelineOptions>(config, "data")),
                      loader_options);
  eval::EvaluatorOptions options;
  options.root = dataset->joints().root;
  return eval::Evaluator(options).run(model, loader).summarize("m").mpjpe.overall.mean;
}

TEST(Trainer, LossFallsAndATinyModelOverfitsItsTrainingSet) {
  const std::string run = fresh_dir("overfit");
  fs::remove_all(run);
  const core::Config config = tiny_training_config(
      {"train.stage1.epochs=12", "train.stage2.epochs=8", "train.val_every=0"});
  torch::manual_seed(0);
  models::MultiViewPose untrained(core::read_options<models::ModelOptions>(config, "model"));
  const double before = training_split_mpjpe(config, untrained);

  const TrainSummary summary = train(config, run);
  EXPECT_EQ(summary.steps, 20 * 4);
  EXPECT_EQ(summary.skipped_steps, 0);
  const auto trained = deploy::load_model(summary.last_checkpoint);
  auto model = trained.model;
  const double after = training_split_mpjpe(config, model);
  EXPECT_LT(after, before / 3.0) << "untrained " << before << " mm, trained " << after << " mm";

  // Each stage's training loss falls from its first epoch to its last.
  const auto epochs = core::CsvTable::read(run + "/metrics_epochs.csv", {"stage", "train_loss"});
  ASSERT_EQ(epochs.rows(), 21u);  // the untrained validation (epoch 0), 20 epochs
  auto train_loss = [&](size_t row) { return epochs.number(row, "train_loss"); };
  EXPECT_LT(train_loss(12), 0.5 * train_loss(1));
  EXPECT_LT(train_loss(20), train_loss(13));
  // The validation pass ran after each stage and best.ckpt holds one of them.
  EXPECT_TRUE(std::isfinite(summary.best_val_mpjpe));
  EXPECT_TRUE(fs::exists(run + "/checkpoints/best.ckpt"));
  fs::remove_all(run);
}

// A run told to skip bad samples says how many it left out: per epoch in metrics_epochs.csv, in
// summary.json and in its result.
TEST(Trainer, CountsTheBadSamplesItSkips) {
  const std::string dir = fresh_dir("skipped_samples");
  fs::remove_all(dir);
  testing::generate_tiny_dataset(
      dir + "/data", {"data.train_subjects=[A]", "data.test_subjects=[B]", "data.actions=[walking]",
                      "data.trials=1", "data.frames=8"});
  const core::Config config =
      tiny_training_config({"data.root=" + dir + "/data", "data.skip_bad_samples=true",
                            "train.stage1.epochs=2", "train.stage2.enabled=false"});
  const auto dataset = data::make_dataset(core::read_options<data::DatasetOptions>(config, "data"));
  ASSERT_EQ(dataset->size(), 8u);
  // Two frames of the training split made undecodable: each epoch leaves both out.
  for (size_t i : {1, 5}) testing::write_bytes(dataset->get(i).views[0].image_path, "not an image");
  const TrainSummary summary = train(config, dir + "/run");
  EXPECT_EQ(summary.skipped_samples, 4);
  const auto epochs = core::CsvTable::read(dir + "/run/metrics_epochs.csv", {"skipped_samples"});
  ASSERT_EQ(epochs.rows(), 3u);  // untrained, epoch 1, epoch 2
  EXPECT_EQ(epochs.number(0, "skipped_samples"), 0.0);
  EXPECT_EQ(epochs.number(1, "skipped_samples"), 2.0);
  EXPECT_EQ(epochs.number(2, "skipped_samples"), 4.0);
  EXPECT_NE(testing::read_bytes(dir + "/run/summary.json").find("\"skipped_samples\": 4"),
            std::string::npos);
  fs::remove_all(dir);
}

// A run started from pretrained weights says in its folder where every tensor of the file went.
TEST(Trainer, WritesWhereThePretrainedTensorsWentIntoTheRunFolder) {
  if (!testing::python_available()) GTEST_SKIP() << testing::kPython << " not found";
  const std::string dir = fresh_dir("pretrained_run");
  const std::string weights = dir + "/resnet18.pt";
  const auto exported = testing::run_command(std::string(testing::kPython) +
                                             " " MVPOSE_SOURCE_DIR
                                             "/scripts/export_torchvision_weights.py --arch "
                                             "resnet18 --out " +
                                             weights);
  if (exported.status != 0) GTEST_SKIP() << "torchvision unavailable: " << exported.output;
  const core::Config config = tiny_training_config(
      {"model.backbone.width=64", "model.backbone.weights=" + weights, "train.stage1.epochs=1",
       "train.max_batches=1", "train.stage2.enabled=false", "val.subjects=[]",
       "val.train_samples=0"});
  train(config, dir + "/run");
  const std::string listing = testing::read_bytes(dir + "/run/pretrained_weights.txt");
  EXPECT_NE(listing.find("torchvision weights, 120 tensors used (0 renamed), 0 left out"),
            std::string::npos)
      << listing.substr(0, 400);
  EXPECT_NE(listing.find("used      layer4.1.conv2.weight -> encoder.layer4.1.conv2.weight"),
            std::string::npos);
  EXPECT_NE(listing.find("missing   decoder.final_layer.weight"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Trainer, LogsTheTrainingSubsetErrorAndTheInstruments) {
  const std::string run = fresh_dir("instruments");
  fs::remove_all(run);
  const core::Config config =
      tiny_training_config({"train.stage1.epochs=2", "train.stage2.enabled=false",
                            "train.val_every=1", "val.train_samples=100", "model.views=0"});
  const TrainSummary summary = train(config, run);
  // model.views 0: the training split's 3 views, in the config the run saved.
  EXPECT_EQ(core::Config::resolve(run_schema(), run + "/config.yaml").get_int("model.views"), 3);

  // With more val.train_samples than the 16 training samples, the logged training error is the
  // evaluation of the final weights on the whole training split, computed here on its own.
  auto model = deploy::load_model(summary.last_checkpoint).model;
  const double expected = training_split_mpjpe(config, model);
  const auto epochs = core::CsvTable::read(run + "/metrics_epochs.csv",
                                           {"train_mpjpe", "val_mpjpe", "val_confidence",
                                            "val_spread_ratio_min", "val_spread_ratio_Pelvis"});
  ASSERT_EQ(epochs.rows(), 3u);
  EXPECT_NEAR(epochs.number(2, "train_mpjpe"), expected, 1e-3 * expected);
  for (const char* column : {"train_mpjpe", "val_mpjpe", "val_confidence"})
    EXPECT_TRUE(std::isfinite(epochs.number(2, column))) << column;
  const double confidence = epochs.number(2, "val_confidence");
  EXPECT_GT(confidence, 0.0);
  EXPECT_LE(confidence, 1.0);
  EXPECT_LE(epochs.number(2, "val_spread_ratio_min"), epochs.number(2, "val_spread_ratio_Pelvis"));

  // Every logged step has a gradient norm per module group and per-joint columns.
  const auto steps =
      core::CsvTable::read(run + "/metrics_steps.csv",
                           {"grad_norm", "grad_norm_encoder", "grad_norm_fusion",
                            "grad_norm_decoder", "confidence_RWrist", "spread_ratio_RWrist"});
  ASSERT_GT(steps.rows(), 0u);
  for (size_t row = 0; row < steps.rows(); ++row) {
    const double total = steps.number(row, "grad_norm");
    const double groups =
        std::hypot(steps.number(row, "grad_norm_encoder"), steps.number(row, "grad_norm_fusion"),
                   steps.number(row, "grad_norm_decoder"));
    EXPECT_NEAR(groups, total, 1e-4 * total) << "the groups' norms make up the whole";
    EXPECT_TRUE(std::isfinite(steps.number(row, "spread_ratio_RWrist")));
  }
  fs::remove_all(run);
}

// The decoded training images kept in memory change how fast a run trains, not what: the same
// weights, and from the second epoch on every image comes from memory.
TEST(Trainer, AnImageCacheTrainsTheSameWeights) {
  const std::string dir = fresh_dir("image_cache");
  const std::vector<std::string> two_epochs = {"train.stage1.epochs=2",
                                               "train.stage2.enabled=false", "val.subjects=[]",
                                               "val.train_samples=0", "train.val_at_start=false"};
  auto cached = two_epochs;
  cached.push_back("train.image_cache_mb=64");
  train(tiny_training_config(two_epochs), dir + "/files");
  train(tiny_training_config(cached), dir + "/cached");
  expect_same_weights(final_weights(dir + "/files"), final_weights(dir + "/cached"));
  const auto log = testing::read_bytes(dir + "/cached/train.log");
  EXPECT_NE(log.find(": 0% of the images from memory"), std::string::npos) << log;
  EXPECT_NE(log.find(": 100% of the images from memory"), std::string::npos) << log;
  EXPECT_EQ(testing::read_bytes(dir + "/files/train.log").find("from memory"), std::string::npos);
  EXPECT_THROW(train(tiny_training_config({"train.image_cache_mb=-1"}), dir + "/negative"), Error);
  fs::remove_all(dir);
}

// train.init_seed seeds the weights' initialisation in place of train.seed, and leaves the sample
// order and augmentation to train.seed: runs that share one and differ in the other tell which of
// the two a spread over seeds comes from.
TEST(Trainer, InitSeedSeedsTheInitialisationAloneAndDefaultsToSeed) {
  const std::string dir = fresh_dir("init_seed");
  fs::remove_all(dir);
  // One step at a learning rate so small that the parameters stay at their initial values to
  // within 1e-6 (Adam's first step moves each by about the learning rate).
  const auto one_step = [&](const std::string& name, const std::vector<std::string>& seeds) {
    std::vector<std::string> overrides = {"train.stage1.epochs=1",      "train.max_batches=1",
                                          "train.stage2.enabled=false", "val.subjects=[]",
                                          "val.train_samples=0",        "train.val_at_start=false",
                                          "train.stage1.optim.lr=1e-7"};
    overrides.insert(overrides.end(), seeds.begin(), seeds.end());
    train(tiny_training_config(overrides), dir + "/" + name);
    return final_weights(dir + "/" + name);
  };
  const auto seed1_init2 = one_step("seed1_init2", {"train.seed=1", "train.init_seed=2"});
  const auto seed2 = one_step("seed2", {"train.seed=2"});
  const auto seed1 = one_step("seed1", {"train.seed=1"});

  // The initial weights of seed 2, built here as the trainer builds its network.
  torch::manual_seed(2);
  models::MultiViewPose expected(model_options(tiny_training_config()));
  const auto largest_difference = [](const torch::Tensor& a, const torch::Tensor& b) {
    return (a - b).abs().max().item<double>();
  };
  double seed1_from_init2 = 0;
  for (const auto& [name, initial] : expected->named_parameters().pairs()) {
    ASSERT_TRUE(seed1_init2.count(name) && seed2.count(name) && seed1.count(name)) << name;
    EXPECT_LT(largest_difference(seed1_init2.at(name), initial), 1e-6) << name;
    EXPECT_LT(largest_difference(seed2.at(name), initial), 1e-6) << name << " (init_seed -1)";
    seed1_from_init2 = std::max(seed1_from_init2, largest_difference(seed1.at(name), initial));
  }
  EXPECT_GT(seed1_from_init2, 1e-2) << "seed 1's initialisation is another one";

  // The same initial weights took other batches under seed 1 than under seed 2: BatchNorm's
  // running statistics, which the step's batch sets, differ.
  double running_statistics = 0;
  for (const auto& [name, tensor] : seed2)
    if (name.find("running_mean") != std::string::npos)
      running_statistics =
          std::max(running_statistics, largest_difference(tensor, seed1_init2.at(name)));
  EXPECT_GT(running_statistics, 1e-4);
  fs::remove_all(dir);
}

// A validation pass whose mean leaves out failed predictions is no candidate for best.ckpt: its
// mean over the samples that worked could beat a model that works on all of them.
TEST(BestCheckpoint, APassWithANonFinitePredictionOrNoneIsNoCandidate) {
  eval::ErrorStat every_sample_finite;
  every_sample_finite.mean = 40.0;
  every_sample_finite.count = 600;
  EXPECT_DOUBLE_EQ(best_checkpoint_metric(every_sample_finite), 40.0);
  eval::ErrorStat some_failed = every_sample_finite;
  some_failed.mean = 30.0;
  some_failed.count = 599;
  some_failed.non_finite = 1;
  EXPECT_TRUE(std::isnan(best_checkpoint_metric(some_failed)));
  eval::ErrorStat none;
  none.mean = std::numeric_limits<double>::quiet_NaN();
  none.non_finite = 600;
  EXPECT_TRUE(std::isnan(best_checkpoint_metric(none)));
}

class TrainCommand : public ::testing::Test {
 protected:
  static std::string cli() { return MVPOSE_CLI_PATH; }
  // The tiny run's config as a file, with checkpoints every 2 steps.
  static std::string config_file(const std::string& dir) {
    const std::string path = dir + "/tiny.yaml";
    tiny_training_config({"train.checkpoint_every=2", "train.keep_last=2"}).save(path);
    return path;
  }
  // `mvpose train --config config --out out overrides`, which must succeed.
  static ::testing::AssertionResult trains(const std::string& config, const std::string& out,
                                           const std::string& overrides = "") {
    const auto result =
        run_command(cli() + " train --config " + config + " --out " + out + " " + overrides);
    if (result.status == 0) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << result.output;
  }
};

TEST_F(TrainCommand, AKilledRunResumesToTheSameWeightsAsAnUninterruptedOne) {
  const std::string dir = fresh_dir("resume");
  const std::string config = config_file(dir);
  ASSERT_TRUE(trains(config, dir + "/whole"));

  // The same run, killed with SIGKILL once a mid-epoch checkpoint exists.
  const std::string killed = dir + "/killed";
  const auto kill = testing::kill_after_first_checkpoint(
      testing::start_cli({"train", "--config", config, "--out", killed}), killed);
  ASSERT_TRUE(kill.checkpoint_seen);
  ASSERT_TRUE(kill.killed) << "the run ended before it could be killed";
  const auto steps_before = list_checkpoints(killed + "/checkpoints");
  ASSERT_FALSE(steps_before.empty());
  EXPECT_NE(fs::path(steps_before.back()).filename(),
            fs::path(list_checkpoints(dir + "/whole/checkpoints").back()).filename());

  const auto resumed = run_command(cli() + " train --resume " + killed);
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  expect_same_weights(final_weights(dir + "/whole"), final_weights(killed));
  EXPECT_EQ(epoch_rows(dir + "/whole"), epoch_rows(killed));
  fs::remove_all(dir);
}

// A finished first stage forks into second stages that differ (how the experiments compare
// fine-tuning variants from one 2D-trained model): forked into a new folder with the second stage
// switched on and the solver swapped, the run ends where the straight run with those settings
// ends, its config.yaml says what it computed, and the first run is left as it was.
TEST_F(TrainCommand, AFinishedStageForksIntoANewFolderWithASecondStageSwitchedOn) {
  const std::string dir = fresh_dir("fork");
  const std::string config = config_file(dir);
  ASSERT_TRUE(trains(config, dir + "/straight", "model.triangulation=svd"));
  ASSERT_TRUE(trains(config, dir + "/first", "train.stage2.enabled=false"));
  const auto first_rows = epoch_rows(dir + "/first");
  const auto second = run_command(cli() + " train --fork " + dir + "/first --out " + dir +
                                  "/fork train.stage2.enabled=true model.triangulation=svd");
  ASSERT_EQ(second.status, 0) << second.output;
  EXPECT_EQ(epoch_rows(dir + "/first"), first_rows);
  EXPECT_TRUE(fs::exists(dir + "/fork/FORKED_FROM"));
  expect_same_weights(final_weights(dir + "/straight"), final_weights(dir + "/fork"));
  // The second stage's rows; the first stage's 3D errors were triangulated by SII in the fork.
  const auto second_stage = [](std::vector<std::string> rows) {
    rows.erase(std::remove_if(rows.begin(), rows.end(),
                              [](const std::string& row) {
                                return row.find(",stage2,") == std::string::npos;
                              }),
               rows.end());
    return rows;
  };
  const auto straight_rows = second_stage(epoch_rows(dir + "/straight"));
  EXPECT_FALSE(straight_rows.empty());
  EXPECT_EQ(straight_rows, second_stage(epoch_rows(dir + "/fork")));
  const core::Config saved = core::Config::resolve(run_schema(), dir + "/fork/config.yaml");
  EXPECT_EQ(saved.get_string("model.triangulation"), "svd");
  EXPECT_TRUE(saved.get_bool("train.stage2.enabled"));
  fs::remove_all(dir);
}

// A fork of best.ckpt starts its folder with a step checkpoint, so a fork interrupted before it
// saved one of its own resumes from where it was forked.
TEST_F(TrainCommand, AForkOfBestCkptStartsFromAStepCheckpointThatResumeFinds) {
  const std::string dir = fresh_dir("fork_best");
  const std::string config = config_file(dir);
  ASSERT_TRUE(trains(config, dir + "/first", "train.stage2.enabled=false"));
  const std::string best = dir + "/first/checkpoints/best.ckpt";
  ASSERT_TRUE(fs::exists(best));
  const Checkpoint saved = load_checkpoint(best);
  // Forked to end where the best checkpoint stands: the fork trains nothing and its folder holds
  // only the checkpoint it copied, as an interrupted fork's would.
  const auto forked = run_command(cli() + " train --fork " + best + " --out " + dir +
                                  "/fork train.stage1.epochs=" + std::to_string(saved.epoch));
  ASSERT_EQ(forked.status, 0) << forked.output;
  std::ostringstream expected;
  expected << "step_" << std::setw(12) << std::setfill('0') << saved.step << ".ckpt";
  const auto steps = list_checkpoints(dir + "/fork/checkpoints");
  ASSERT_FALSE(steps.empty());
  EXPECT_EQ(fs::path(steps.front()).filename().string(), expected.str());
  expect_same_weights(saved.model, final_weights(dir + "/fork"));
  const auto resumed = run_command(cli() + " train --resume " + dir + "/fork");
  EXPECT_EQ(resumed.status, 0) << resumed.output;
  fs::remove_all(dir);
}

// A checkpoint goes on in the stage it names: switching the first stage on in a fork of a run of
// the second stage alone moves the second stage's index from 0 to 1, and the fork stays at its end
// (by index it would have gone back into the first stage and trained both again).
TEST_F(TrainCommand, AForkGoesOnInTheStageItsCheckpointNamesWhateverItsIndex) {
  const std::string dir = fresh_dir("fork_stage");
  const std::string config = config_file(dir);
  const std::string second_only = dir + "/second_only";
  ASSERT_TRUE(trains(config, second_only, "train.stage1.enabled=false"));
  const auto rows = epoch_rows(second_only);
  const auto forked = run_command(cli() + " train --fork " + second_only + " --out " + dir +
                                  "/fork train.stage1.enabled=true");
  ASSERT_EQ(forked.status, 0) << forked.output;
  expect_same_weights(final_weights(second_only), final_weights(dir + "/fork"));
  EXPECT_EQ(epoch_rows(dir + "/fork"), rows);
  // A fork into `name` with `overrides` is refused with `reason`, and leaves no folder behind.
  const auto expect_refused = [&](const std::string& name, const std::string& overrides,
                                  const std::string& reason) {
    const auto refused = run_command(cli() + " train --fork " + second_only + " --out " + dir +
                                     "/" + name + " " + overrides);
    EXPECT_NE(refused.status, 0);
    EXPECT_NE(refused.output.find(reason), std::string::npos) << refused.output;
    EXPECT_FALSE(fs::exists(dir + "/" + name));
  };
  // A checkpoint of a stage the config does not run, naming the stage.
  expect_refused("refused", "train.stage1.enabled=true train.stage2.enabled=false",
                 "saved in stage 'stage2', which this config does not run");
  // A checkpoint whose weights do not fit the overridden architecture.
  expect_refused("misfit", "model.decoder.channels=16", "the weights do not fit the model");
  fs::remove_all(dir);
}

TEST_F(TrainCommand, ACorruptCheckpointIsReportedAndThePreviousOneUsedWhenAsked) {
  const std::string dir = fresh_dir("corrupt");
  const std::string config = config_file(dir);
  const std::string run = dir + "/run";
  ASSERT_TRUE(trains(config, run, "train.stage2.enabled=false"));
  const auto checkpoints = list_checkpoints(run + "/checkpoints");
  ASSERT_GE(checkpoints.size(), 2u);
  // Truncate the newest checkpoint.
  fs::resize_file(checkpoints.back(), fs::file_size(checkpoints.back()) / 2);

  const auto refused = run_command(cli() + " train --resume " + run);
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.output.find(fs::path(checkpoints.back()).filename().string()),
            std::string::npos)
      << refused.output;
  EXPECT_NE(refused.output.find("truncated"), std::string::npos) << refused.output;

  const auto fell_back = run_command(cli() + " train --resume " + run + " --fall-back");
  EXPECT_EQ(fell_back.status, 0) << fell_back.output;
  EXPECT_NE(fell_back.output.find(checkpoints[checkpoints.size() - 2]), std::string::npos)
      << fell_back.output;
  fs::remove_all(dir);
}

// A run that stopped before its first checkpoint is not a dead end: --resume starts it again
// from its config.yaml and it ends where an uninterrupted run ends.
TEST_F(TrainCommand, ARunWithoutACheckpointIsStartedAgainByResume) {
  const std::string dir = fresh_dir("restart");
  const std::string config = config_file(dir);
  ASSERT_TRUE(trains(config, dir + "/whole", "train.stage2.enabled=false"));
  ASSERT_TRUE(trains(config, dir + "/stopped", "train.stage2.enabled=false"));
  // What a kill before the first checkpoint leaves: the config, logs, no checkpoint.
  fs::remove_all(dir + "/stopped/checkpoints");
  fs::remove(dir + "/stopped/summary.json");
  const auto restarted = run_command(cli() + " train --resume " + dir + "/stopped");
  ASSERT_EQ(restarted.status, 0) << restarted.output;
  EXPECT_NE(restarted.output.find("no checkpoint yet"), std::string::npos) << restarted.output;
  expect_same_weights(final_weights(dir + "/whole"), final_weights(dir + "/stopped"));
  EXPECT_EQ(epoch_rows(dir + "/whole"), epoch_rows(dir + "/stopped"));
  fs::remove_all(dir);
}

// An error that ends a run after its folder was made reaches train.log, not only the console.
TEST_F(TrainCommand, AFatalErrorIsWrittenToTrainLog) {
  const std::string dir = fresh_dir("fatal");
  const std::string config = config_file(dir);
  // A folder where best.ckpt goes: the first checkpoint cannot be copied to it.
  fs::create_directories(dir + "/run/checkpoints/best.ckpt");
  const auto failed = run_command(cli() + " train --config " + config + " --out " + dir + "/run");
  ASSERT_NE(failed.status, 0) << failed.output;
  const auto log = testing::read_bytes(dir + "/run/train.log");
  EXPECT_NE(log.find("[error] cannot write " + dir + "/run/checkpoints/best.ckpt: it is a folder"),
            std::string::npos)
      << log;
  fs::remove_all(dir);
}

TEST_F(TrainCommand, BadArgumentsAndConfigsExitNonZeroWithAMessage) {
  const std::string dir = fresh_dir("bad");
  const std::string config = config_file(dir);
  struct Case {
    std::string arguments;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"train --config " + config, "--out"},
      {"train --config " + dir + "/missing.yaml --out " + dir + "/r", "missing.yaml"},
      {"train --config " + config + " --out " + dir + "/r train.stage1.epoch=3", "epochs"},
      {"train --config " + config + " --out " + dir + "/r train.seed=-1", "train.seed"},
      {"train --config " + config + " --out " + dir + "/r train.init_seed=-2",
       "train.init_seed must be >= 0, or -1 (train.seed)"},
      {"train --config " + config + " --out " + dir + "/r data.root=" + dir + "/nowhere",
       "nowhere"},
      {"train --config " + config + " --out " + dir + "/r2 val.cameras=[1,1,1]",
       "val.cameras lists '1' twice"},
      {"train --config " + config + " --out " + dir + "/r3 data.cameras=[a,b,a]",
       "data.cameras lists 'a' twice"},
      {"train --config " + config + " --out " + dir + "/r5 model.views=4",
       "model.views is 4 but the training split has 3 views"},
      {"train --resume " + dir + "/no_run", "no_run"},
      // Refused before a data-parallel launch too, whose processes would drop them unread.
      {"train --resume " + dir + "/no_run --nproc 2 --config " + config,
       "--resume continues with the run's own config; drop --config"},
      {"train --resume " + dir + "/no_run --nproc 2 --out " + dir + "/r6",
       "--resume continues the run in its own folder; drop --out"},
      {"train --resume " + dir + " --config " + config, "--resume"},
      // --resume continues a run as it was: settings that change results need --fork.
      {"train --resume " + dir + "/run train.stage1.optim.lr=0.5",
       "train.stage1.optim.lr would change what the run computes"},
      {"train --resume " + dir + "/run data.batch_size=3", "--fork " + dir + "/run --out"},
      {"train --resume " + dir + "/run --out " + dir + "/other", "drop --out"},
      {"train --config " + config + " --out " + dir + "/r4 --fall-back", "--fall-back"},
      {"train --fork " + dir + "/run", "--fork needs --out"},
      {"train --fork " + dir + "/no_run --out " + dir + "/f", "no_run"},
      {"train --fork " + dir + "/run --resume " + dir + "/run --out " + dir + "/f", "exclude"},
  };
  for (const auto& c : cases) {
    const auto result = run_command(cli() + " " + c.arguments);
    EXPECT_NE(result.status, 0) << c.arguments;
    EXPECT_NE(result.output.find(c.message), std::string::npos) << c.arguments << "\n"
                                                                << result.output;
  }
  fs::remove_all(dir);
}

// Every training config shipped in configs/train and experiments/ (all but the data*.yaml synth
// configs) resolves against the run schema (no unknown key, no wrong type), and the
// paper-settings ones refuse, naming the file they miss, when their dataset is absent, before a
// run folder is made.
TEST_F(TrainCommand, ShippedConfigsResolveAndThePaperOnesRefuseWithoutTheirData) {
  const std::string dir = fresh_dir("shipped_configs");
  std::vector<std::string> configs;
  for (const char* folder : {"configs/train", "experiments"})
    for (auto it = fs::recursive_directory_iterator(std::string(MVPOSE_SOURCE_DIR) + "/" + folder);
         it != fs::recursive_directory_iterator(); ++it) {
      const std::string name = it->path().filename().string();
      // What experiments write (work/, runs/: ignored by git) is not shipped.
      if (it->is_directory() && (name == "work" || name == "runs")) {
        it.disable_recursion_pending();
        continue;
      }
      // The data*.yaml files of experiments/ are synth configs.
      if (it->path().extension() == ".yaml" && name.rfind("data", 0) != 0)
        configs.push_back(it->path().string());
    }
  EXPECT_GE(configs.size(), 10u);
  for (const auto& config : configs) {
    const auto result =
        run_command(cli() + " train --config " + config + " --out " + dir + "/r --print-config");
    EXPECT_EQ(result.status, 0) << config << "\n" << result.output;
  }
  const struct {
    std::string config, missing;
  } paper[] = {{"h36m_paper.yaml", "/labels/meta.yaml: missing"},
               {"totalcapture_paper.yaml", "/calibration.cal: cannot open"}};
  for (const auto& [config, missing] : paper) {
    const auto result =
        run_command(cli() + " train --config " + MVPOSE_SOURCE_DIR + "/configs/train/" + config +
                    " --out " + dir + "/paper train.device=cpu data.root=" + dir + "/absent");
    EXPECT_NE(result.status, 0) << config;
    EXPECT_NE(result.output.find(dir + "/absent" + missing), std::string::npos) << config << "\n"
                                                                                << result.output;
    EXPECT_FALSE(fs::exists(dir + "/paper")) << config;
  }
  fs::remove_all(dir);
}

// A run saved before model.decoder.upsampling existed computed LibTorch's transposed
// convolutions: resumed, forked, evaluated or exported it still does; a new run gets sub-pixel.
TEST(RunSchema, ARunSavedBeforeTheUpsamplingKeyKeepsTheTransposedConvolutions) {
  const core::Config fresh = core::Config::resolve(run_schema());
  EXPECT_EQ(fresh.get_string("model.decoder.upsampling"), "subpixel");
  YAML::Node tree = YAML::Load(fresh.to_yaml(false));
  ASSERT_TRUE(tree["model"]["decoder"].remove("upsampling"));
  std::stringstream old_text;
  old_text << tree;
  EXPECT_EQ(core::Config::from_yaml_text(run_schema(), old_text.str(), "old run")
                .get_string("model.decoder.upsampling"),
            "transposed");
  EXPECT_EQ(core::Config::from_yaml_text(run_schema(), fresh.to_yaml(false), "new run")
                .get_string("model.decoder.upsampling"),
            "subpixel");
}

}  // namespace
}  // namespace mvpose::train
