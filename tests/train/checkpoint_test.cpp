#include "train/checkpoint.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::train {
namespace {

using mvpose::testing::error_of;

// A small model with nested submodules, parameters and buffers (batch-norm statistics).
struct TinyNetImpl : torch::nn::Module {
  TinyNetImpl() {
    body = register_module(
        "body", torch::nn::Sequential(torch::nn::Linear(3, 4), torch::nn::BatchNorm1d(4)));
    head = register_module("head", torch::nn::Linear(4, 2));
  }
  torch::Tensor forward(const torch::Tensor& x) { return head->forward(body->forward(x)); }
  torch::nn::Sequential body{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(TinyNet);

std::unique_ptr<torch::optim::Optimizer> sgd(TinyNet& net) {
  OptimOptions options;
  options.lr = 0.05;
  return make_optimizer(net->parameters(), options);
}

void train_step(TinyNet& net, torch::optim::Optimizer& optimizer, const torch::Tensor& x) {
  optimizer.zero_grad();
  net->forward(x).pow(2).sum().backward();
  optimizer.step();
}

void expect_same_state(TinyNet& a, TinyNet& b) {
  const auto pa = a->named_parameters(), pb = b->named_parameters();
  for (const auto& item : pa) EXPECT_TRUE(torch::equal(item.value(), pb[item.key()])) << item.key();
  const auto ba = a->named_buffers(), bb = b->named_buffers();
  for (const auto& item : ba) EXPECT_TRUE(torch::equal(item.value(), bb[item.key()])) << item.key();
}

Checkpoint trained_checkpoint(TinyNet& net, torch::optim::Optimizer& optimizer, int64_t step,
                              double metric) {
  Checkpoint checkpoint = capture_checkpoint(*net, &optimizer);
  checkpoint.step = step;
  checkpoint.metric = metric;
  return checkpoint;
}

TEST(Checkpoint, RoundTripRestoresModelOptimiserCountersAndRandomState) {
  torch::manual_seed(1);
  TinyNet net;
  auto optimizer = sgd(net);
  const auto x = torch::randn({5, 3});
  for (int i = 0; i < 3; ++i) train_step(net, *optimizer, x);

  std::mt19937_64 rng(42);
  rng.discard(10);
  Checkpoint saved = capture_checkpoint(*net, optimizer.get());
  saved.stage = "stage2";
  saved.stage_index = 1;
  saved.epoch = 4;
  saved.batch = 7;
  saved.counters = {{"loss_sum", 12.25}, {"skipped", 2.0}};
  saved.step = 123;
  saved.scheduler = {4, 0.0125};
  saved.rng = rng_state(rng);
  saved.config_yaml = "train:\n  stage1:\n    epochs: 20\n";
  saved.metric = 31.5;
  const auto path = testing::fresh_dir("checkpoint_round_trip") + "/a.ckpt";
  save_checkpoint(path, saved);

  // What the generators give after the save is what they must give after the restore.
  const auto torch_draw = torch::rand({4});
  const uint64_t ours = rng();

  torch::manual_seed(7);
  TinyNet restored;
  auto restored_optimizer = sgd(restored);
  const Checkpoint loaded = load_checkpoint(path);
  restore_checkpoint(loaded, *restored, restored_optimizer.get(), path);
  std::mt19937_64 restored_rng;
  restore_rng(restored_rng, loaded.rng);

  EXPECT_TRUE(torch::equal(torch::rand({4}), torch_draw));
  EXPECT_EQ(restored_rng(), ours);
  expect_same_state(net, restored);
  EXPECT_EQ(loaded.stage, "stage2");
  EXPECT_EQ(loaded.stage_index, 1);
  EXPECT_EQ(loaded.epoch, 4);
  EXPECT_EQ(loaded.batch, 7);
  EXPECT_EQ(loaded.counters, saved.counters);
  EXPECT_EQ(loaded.step, 123);
  EXPECT_EQ(loaded.scheduler.epoch, 4);
  EXPECT_DOUBLE_EQ(loaded.scheduler.lr, 0.0125);
  EXPECT_DOUBLE_EQ(loaded.metric, 31.5);
  EXPECT_EQ(loaded.config_yaml, saved.config_yaml);

  // The momentum buffers came back: one more identical step keeps both models identical (a fresh
  // optimiser would not, its first step has no momentum).
  train_step(net, *optimizer, x);
  train_step(restored, *restored_optimizer, x);
  expect_same_state(net, restored);
}

TEST(Checkpoint, MissingMetricStaysMissing) {
  TinyNet net;
  const auto path = testing::fresh_dir("checkpoint_no_metric") + "/a.ckpt";
  save_checkpoint(path, capture_checkpoint(*net, nullptr));
  const auto loaded = load_checkpoint(path);
  EXPECT_TRUE(std::isnan(loaded.metric));
  EXPECT_TRUE(loaded.optimizer.empty());
}

TEST(Checkpoint, TruncationIsDetectedAndNamesTheFile) {
  TinyNet net;
  const auto path = testing::fresh_dir("checkpoint_truncated") + "/a.ckpt";
  save_checkpoint(path, capture_checkpoint(*net, nullptr));
  const auto bytes = testing::read_bytes(path);
  for (const size_t keep : {bytes.size() - 1, bytes.size() / 2, size_t{12}}) {
    testing::write_bytes(path, bytes.substr(0, keep));
    const auto message = error_of([&] { load_checkpoint(path); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("truncated"), std::string::npos) << message;
  }
}

TEST(Checkpoint, BitFlipIsDetected) {
  TinyNet net;
  const auto path = testing::fresh_dir("checkpoint_bit_flip") + "/a.ckpt";
  save_checkpoint(path, capture_checkpoint(*net, nullptr));
  const auto bytes = testing::read_bytes(path);
  for (const size_t at : {size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
    auto flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    testing::write_bytes(path, flipped);
    const auto message = error_of([&] { load_checkpoint(path); });
    EXPECT_NE(message.find("checksum"), std::string::npos) << at << ": " << message;
  }
  testing::write_bytes(path, "not a checkpoint at all, just text");
  EXPECT_NE(error_of([&] { load_checkpoint(path); }).find("not an mvpose checkpoint"),
            std::string::npos);
}

TEST(Checkpoint, ModelMismatchListsTheNames) {
  TinyNet net;
  Checkpoint checkpoint = capture_checkpoint(*net, nullptr);
  torch::nn::Linear other(3, 4);
  const auto message = error_of([&] { restore_checkpoint(checkpoint, *other, nullptr, "x.ckpt"); });
  EXPECT_NE(message.find("x.ckpt"), std::string::npos) << message;
  EXPECT_NE(message.find("missing 'weight'"), std::string::npos) << message;
  EXPECT_NE(message.find("unexpected 'body.0.weight'"), std::string::npos) << message;
  EXPECT_NE(message.find("and 3 more"), std::string::npos) << message;

  checkpoint.model["head.weight"] = torch::zeros({3, 4});
  const auto shape = error_of([&] { restore_checkpoint(checkpoint, *net, nullptr, "y.ckpt"); });
  EXPECT_NE(shape.find("'head.weight' is [3, 4]"), std::string::npos) << shape;
}

TEST(Checkpoint, OptimiserOfAnotherKindIsAnError) {
  TinyNet net;
  auto optimizer = sgd(net);
  train_step(net, *optimizer, torch::randn({4, 3}));
  const Checkpoint checkpoint = capture_checkpoint(*net, optimizer.get());
  OptimOptions adam;
  adam.algorithm = OptimAlgorithm::kAdam;
  auto other = make_optimizer(net->parameters(), adam);
  EXPECT_THROW(restore_checkpoint(checkpoint, *net, other.get(), "z.ckpt"), Error);
}

// A tiny model and its optimiser whose checkpoints go into a store that keeps 2 of them.
struct StoreFixture {
  Checkpoint at(int64_t step, double metric) {
    return trained_checkpoint(net, *optimizer, step, metric);
  }
  TinyNet net;
  std::unique_ptr<torch::optim::Optimizer> optimizer = sgd(net);
  CheckpointStoreOptions options{/*keep_last=*/2};
};

TEST(CheckpointStore, KeepsTheLastKAndTheBest) {
  const auto dir = testing::fresh_dir("checkpoint_store");
  StoreFixture f;
  CheckpointStore store(dir, f.options);
  const double metrics[] = {5.0, 3.0, 4.0, 6.0};
  for (int step = 1; step <= 4; ++step) store.save(f.at(step * 10, metrics[step - 1]));
  const auto kept = store.checkpoints();
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(std::filesystem::path(kept[0]).filename().string(), "step_000000000030.ckpt");
  EXPECT_EQ(std::filesystem::path(kept[1]).filename().string(), "step_000000000040.ckpt");
  const auto best = load_checkpoint(store.best_path());
  EXPECT_EQ(best.step, 20);
  EXPECT_DOUBLE_EQ(best.metric, 3.0);
  // A reopened store knows the best so far: a worse checkpoint does not replace it.
  CheckpointStore reopened(dir, f.options);
  EXPECT_DOUBLE_EQ(reopened.best_metric(), 3.0);
  reopened.save(f.at(50, 3.5));
  EXPECT_EQ(load_checkpoint(reopened.best_path()).step, 20);
  reopened.save(f.at(60, 2.5));
  EXPECT_EQ(load_checkpoint(reopened.best_path()).step, 60);
}

// The pid of a process that has exited (and been reaped), for temporary files of dead writers.
pid_t pid_of_a_finished_process() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return child;
}

// A run killed inside save(), after writing a better step checkpoint and before copying it to
// best.ckpt and pruning: reopening the store mends all three.
TEST(CheckpointStore, ReopeningMendsWhatAKillInsideSaveLeftBehind) {
  const auto dir = testing::fresh_dir("checkpoint_killed_in_save");
  StoreFixture f;
  {
    CheckpointStore store(dir, f.options);
    store.save(f.at(10, 5.0));
    store.save(f.at(20, 3.0));
  }
  save_checkpoint(dir + "/step_000000000030.ckpt", f.at(30, 2.0));
  const std::string stale = dir + "/best.ckpt.tmp." + std::to_string(pid_of_a_finished_process());
  testing::write_bytes(stale, "half a checkpoint");
  // The parent process is alive (this process's own pid names the store's own temporaries).
  const std::string live = dir + "/best.ckpt.tmp." + std::to_string(::getppid());
  testing::write_bytes(live, "a write in progress");
  ASSERT_EQ(list_checkpoints(dir).size(), 3u);
  ASSERT_EQ(load_checkpoint(dir + "/best.ckpt").step, 20);

  CheckpointStore reopened(dir, f.options);
  EXPECT_DOUBLE_EQ(reopened.best_metric(), 2.0);
  EXPECT_EQ(load_checkpoint(reopened.best_path()).step, 30);
  const auto kept = reopened.checkpoints();
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(std::filesystem::path(kept[0]).filename().string(), "step_000000000020.ckpt");
  EXPECT_FALSE(std::filesystem::exists(stale));
  EXPECT_TRUE(std::filesystem::exists(live));  // its writer is alive: not ours to remove
}

TEST(CheckpointStore, LatestGoodFallsBackPastACorruptFile) {
  const auto dir = testing::fresh_dir("checkpoint_fallback");
  TinyNet net;
  auto optimizer = sgd(net);
  CheckpointStore store(dir);
  store.save(trained_checkpoint(net, *optimizer, 1, 1.0));
  store.save(trained_checkpoint(net, *optimizer, 2, 1.0));
  const auto newest = store.save(trained_checkpoint(net, *optimizer, 3, 1.0));
  // An interrupted write leaves only a temporary file, which is not a checkpoint.
  testing::write_bytes(dir + "/step_000000000004.ckpt.tmp.99", "partial");
  EXPECT_EQ(load_latest_good(dir).checkpoint.step, 3);

  const auto bytes = testing::read_bytes(newest);
  testing::write_bytes(newest, bytes.substr(0, bytes.size() - 100));
  const auto loaded = load_latest_good(dir, true);
  EXPECT_EQ(loaded.checkpoint.step, 2);
  ASSERT_EQ(loaded.rejected.size(), 1u);
  EXPECT_NE(loaded.rejected[0].find(newest), std::string::npos);
  EXPECT_THROW(load_latest_good(dir, false), Error);

  for (const auto& path : store.checkpoints()) testing::write_bytes(path, "garbage");
  EXPECT_NE(error_of([&] { load_latest_good(dir); }).find("no loadable checkpoint"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              load_latest_good(testing::fresh_dir("checkpoint_empty"));
            }).find("no checkpoint"),
            std::string::npos);
}

}  // namespace
}  // namespace mvpose::train
