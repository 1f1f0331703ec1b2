// Data-parallel training (train/distributed.h, train/launcher.h) through the CLI, as users run
// it: N processes of `mvpose train --nproc N` on this machine, Gloo on the CPU.

#include "train/distributed.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "../test_support.h"
#include "train/launcher.h"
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

const std::string kCli = MVPOSE_CLI_PATH;

// SGD in both stages: two steps of each. Over many steps the rounding differences of any two
// summation orders grow (after 12 SGD steps one process on 1 and on 2 threads is 3e-3 apart, as
// far as 1 and 2 processes; Adam, whose update is about lr * sign(gradient), more so), so the
// comparison is over a few.
const std::vector<std::string> kShortSgdRun = {
    "train.stage1.epochs=1",      "train.stage2.epochs=1",
    "train.max_batches=2",        "train.stage1.optim.algorithm=sgd",
    "train.stage1.optim.lr=1e-3", "train.stage2.optim.algorithm=sgd",
    "train.stage2.optim.lr=1e-5", "train.checkpoint_every=1"};

std::string config_file(const std::string& dir, std::vector<std::string> extra = {}) {
  const std::string path = dir + "/tiny.yaml";
  tiny_training_config(extra).save(path);
  return path;
}

testing::CommandResult train(const std::string& config, const std::string& out,
                             const std::string& options = "") {
  return run_command(kCli + " train --config " + config + " --out " + out + " " + options);
}

// A column of metrics_steps.csv, by its name.
std::vector<double> step_column(const std::string& run, const std::string& name) {
  std::istringstream in(testing::read_bytes(run + "/metrics_steps.csv"));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::istringstream names(line);
  for (std::string cell; std::getline(names, cell, ',');) header.push_back(cell);
  const size_t column = std::find(header.begin(), header.end(), name) - header.begin();
  std::vector<double> values;
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::string cell;
    for (size_t c = 0; c <= column && std::getline(cells, cell, ','); ++c) {
    }
    values.push_back(std::stod(cell));
  }
  return values;
}

// The largest difference between tensors of the same name, over the weights (`statistics`
// false) or over BatchNorm's running statistics (true).
double largest_difference(const std::map<std::string, torch::Tensor>& a,
                          const std::map<std::string, torch::Tensor>& b, bool statistics = false) {
  double largest = 0.0;
  for (const auto& [name, tensor] : a) {
    EXPECT_TRUE(b.count(name)) << name;
    const bool is_statistic = name.find(".running_") != std::string::npos;
    if (!b.count(name) || !tensor.is_floating_point() || is_statistic != statistics) continue;
    largest = std::max(
        largest,
        (tensor.to(torch::kDouble) - b.at(name).to(torch::kDouble)).abs().max().item<double>());
  }
  return largest;
}

class DataParallel : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!distributed_available()) GTEST_SKIP() << "built without c10d's Gloo (libgloo-dev)";
  }
};

// The equivalence users rely on: data.batch_size is the global batch, each process takes its
// share, gradients are summed and BatchNorm is synchronised, so two processes train the network
// one process trains, through both stages (the second through the DLT), to rounding.
TEST_F(DataParallel, TwoProcessesTrainBothStagesAsOneProcessDoes) {
  const std::string dir = fresh_dir("dp_equivalence");
  const std::string config = config_file(dir, kShortSgdRun);
  const auto one = train(config, dir + "/one");
  ASSERT_EQ(one.status, 0) << one.output;
  const auto two = train(config, dir + "/two", "--nproc 2");
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_NE(two.output.find("synchronised BatchNorm"), std::string::npos) << two.output;

  const auto loss_one = step_column(dir + "/one", "loss");
  const auto loss_two = step_column(dir + "/two", "loss");
  ASSERT_EQ(loss_one.size(), 4u);
  ASSERT_EQ(loss_two.size(), loss_one.size());
  // Stage 1 (steps 1-2) agrees to float rounding. Stage 2 trains through the DLT, which on an
  // untrained model's 2D joints is ill-conditioned and magnifies the rounding: measured on a
  // 2-core Xeon 4e-7 on the final weights and 7e-7 on the running statistics (variances about
  // 1), on a 2-core EPYC 3.6e-5 and 4.4e-4 (stage 1 there: 3.9e-6 and 3.6e-7), where local
  // BatchNorm, another computation, is 3e-3 and 0.19 off on both.
  for (size_t s = 0; s < loss_one.size(); ++s)
    EXPECT_NEAR(loss_two[s], loss_one[s], (s < 2 ? 1e-5 : 1e-4) * std::abs(loss_one[s]))
        << "step " << s + 1;
  const auto stage1_weights = [&](const std::string& run) {
    return load_checkpoint(list_checkpoints(run + "/checkpoints").front()).model;
  };
  EXPECT_LT(largest_difference(stage1_weights(dir + "/one"), stage1_weights(dir + "/two")), 1e-5);
  EXPECT_LT(largest_difference(stage1_weights(dir + "/one"), stage1_weights(dir + "/two"), true),
            1e-5);
  const auto one_weights = final_weights(dir + "/one");
  const auto two_weights = final_weights(dir + "/two");
  EXPECT_LT(largest_difference(one_weights, two_weights), 1e-4);
  EXPECT_LT(largest_difference(one_weights, two_weights, /*statistics=*/true), 5e-3);
  const auto local = train(config, dir + "/local", "--nproc 2 train.sync_bn=false");
  ASSERT_EQ(local.status, 0) << local.output;
  const auto local_weights = final_weights(dir + "/local");
  EXPECT_GT(largest_difference(one_weights, local_weights), 1e-3);
  EXPECT_GT(largest_difference(one_weights, local_weights, /*statistics=*/true), 1e-2);
  // Only rank 0 wrote the run folder: one row per step (above), one summary.
  EXPECT_TRUE(fs::exists(dir + "/two/summary.json"));

  // The checkpoint holds no per-process state: the two-process run, resumed by one process from
  // its second step (the end of stage 1), ends where the two processes ended.
  fs::copy(dir + "/two", dir + "/two_then_one", fs::copy_options::recursive);
  const auto after_stage1 = list_checkpoints(dir + "/two_then_one/checkpoints").front();
  ASSERT_NE(after_stage1.find("step_000000000002"), std::string::npos) << after_stage1;
  const auto resumed = run_command(kCli + " train --resume " + after_stage1);
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_LT(largest_difference(final_weights(dir + "/two"), final_weights(dir + "/two_then_one")),
            1e-6);
  fs::remove_all(dir);
}

// Validation passes are split between the processes (batch b on rank b mod N) and their
// predictions shared: the untrained model's validation row equals one process's digit for digit,
// and the trained one's to rounding.
TEST_F(DataParallel, SplitValidationGivesTheNumbersOfOneProcess) {
  const std::string dir = fresh_dir("dp_validation");
  // 8 validation samples in batches of 4: one batch per process.
  const std::string config = config_file(dir, kShortSgdRun);
  ASSERT_EQ(train(config, dir + "/one", "train.stage2.enabled=false").status, 0);
  const auto two = train(config, dir + "/two", "--nproc 2 train.stage2.enabled=false");
  ASSERT_EQ(two.status, 0) << two.output;
  const auto rows_one = epoch_rows(dir + "/one"), rows_two = epoch_rows(dir + "/two");
  ASSERT_EQ(rows_one.size(), 3u);  // header, untrained, after the epoch
  ASSERT_EQ(rows_two.size(), rows_one.size());
  EXPECT_EQ(rows_two[1], rows_one[1]);
  const auto val_mpjpe = [](const std::string& row) {
    std::istringstream cells(row);
    std::string cell;
    for (int c = 0; c <= 6; ++c) std::getline(cells, cell, ',');  // step .. val_mpjpe
    return std::stod(cell);
  };
  EXPECT_NEAR(val_mpjpe(rows_two[2]), val_mpjpe(rows_one[2]), 1e-3);
  fs::remove_all(dir);
}

// Local BatchNorm (train.sync_bn: false) differs as documented, and only so: each process
// normalises its share by the share's statistics. With a learning rate too small to move any
// weight, the two-process step loss is the mean of one process's losses on the two shares
// (batches of 2: the same samples, as a batch is a slice of the epoch's order).
TEST_F(DataParallel, LocalBatchNormNormalisesEachShareByItsOwnStatistics) {
  const std::string dir = fresh_dir("dp_local_bn");
  const std::string config =
      config_file(dir, {"train.stage1.epochs=1", "train.stage2.enabled=false",
                        "train.stage1.optim.algorithm=sgd", "train.stage1.optim.lr=1e-30",
                        "train.val_at_start=false"});
  ASSERT_EQ(train(config, dir + "/shares", "train.max_batches=2 data.batch_size=2").status, 0);
  ASSERT_EQ(train(config, dir + "/whole", "train.max_batches=1").status, 0);
  const auto two = train(config, dir + "/two", "--nproc 2 train.max_batches=1 train.sync_bn=false");
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_NE(two.output.find("local BatchNorm"), std::string::npos) << two.output;
  const auto shares = step_column(dir + "/shares", "loss");
  const double whole = step_column(dir + "/whole", "loss").at(0);
  const double local = step_column(dir + "/two", "loss").at(0);
  ASSERT_EQ(shares.size(), 2u);
  EXPECT_NEAR(local, 0.5 * (shares[0] + shares[1]), 1e-6 * local);
  EXPECT_GT(std::abs(local - whole), 1e-5 * whole) << "local and global statistics coincide";
  fs::remove_all(dir);
}

// A data-parallel run killed (the launcher, and with it its processes) resumes to exactly the
// weights and validation rows of the uninterrupted run.
TEST_F(DataParallel, AKilledRunResumesToTheWeightsOfAnUninterruptedOne) {
  const std::string dir = fresh_dir("dp_resume");
  const std::string config = config_file(
      dir, {"train.checkpoint_every=2", "train.keep_last=2", "train.stage1.optim.algorithm=sgd",
            "train.stage2.optim.algorithm=sgd", "train.stage2.optim.lr=1e-5"});
  const auto whole = train(config, dir + "/whole", "--nproc 2");
  ASSERT_EQ(whole.status, 0) << whole.output;

  const std::string killed = dir + "/killed";
  const auto kill = testing::kill_after_first_checkpoint(
      testing::start_cli({"train", "--config", config, "--out", killed, "--nproc", "2"}), killed);
  ASSERT_TRUE(kill.checkpoint_seen);
  ASSERT_TRUE(kill.killed) << "the run ended before it could be killed";
  // Its processes follow the launcher (they get SIGTERM when it dies); give them a moment.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_FALSE(fs::exists(killed + "/summary.json"));

  const auto resumed = run_command(kCli + " train --resume " + killed + " --nproc 2");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  expect_same_weights(final_weights(dir + "/whole"), final_weights(killed));
  EXPECT_EQ(epoch_rows(dir + "/whole"), epoch_rows(killed));
  fs::remove_all(dir);
}

// One process killed mid-run: the launcher stops the others and fails within the grace period,
// naming the process and how it ended; it never hangs.
TEST_F(DataParallel, AKilledProcessStopsTheRunNamingIt) {
  const std::string dir = fresh_dir("dp_failure");
  const std::string config = config_file(dir, {"train.stage1.epochs=50"});
  const std::string pids = dir + "/pids.txt", log = dir + "/launcher.log";
  const pid_t launcher = testing::start_cli(
      {"train", "--config", config, "--out", dir + "/run", "--nproc", "2", "--pid-file", pids},
      log);
  // Wait for training steps, then kill rank 1.
  pid_t rank1 = 0;
  for (int i = 0; i < 1200 && rank1 == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(dir + "/run/metrics_steps.csv") ||
        step_column(dir + "/run", "loss").size() < 2 || !fs::exists(pids))
      continue;
    std::ifstream in(pids);
    for (int rank = 0, pid = 0; in >> rank >> pid;)
      if (rank == 1) rank1 = pid;
  }
  ASSERT_GT(rank1, 0) << testing::read_bytes(log);
  const auto killed_at = std::chrono::steady_clock::now();
  ::kill(rank1, SIGKILL);
  int status = 0;
  pid_t ended = 0;
  for (int i = 0; i < 600 && ended == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ended = ::waitpid(launcher, &status, WNOHANG);
  }
  if (ended == 0) {
    ::kill(launcher, SIGKILL);
    ::waitpid(launcher, &status, 0);
    FAIL() << "the launcher did not end within 30 s of a process's death";
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed_at).count();
  EXPECT_LT(seconds, 15.0) << "the grace period is 10 s";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 0);
  const std::string output = testing::read_bytes(log);
  EXPECT_NE(output.find("rank 1 (pid " + std::to_string(rank1) + ") was killed by signal 9"),
            std::string::npos)
      << output;
  EXPECT_NE(output.find("--resume"), std::string::npos) << output;
  fs::remove_all(dir);
}

// Two machines, played by two launchers on this one (each --nproc 1 --nnodes 2, machine 0
// serving the rendezvous): the same processes as --nproc 2, so exactly its weights.
TEST_F(DataParallel, TwoMachinesMeetAtMachineZerosRendezvous) {
  const std::string dir = fresh_dir("dp_nodes");
  const std::string config = config_file(dir, kShortSgdRun);
  const auto local = train(config, dir + "/local", "--nproc 2");
  ASSERT_EQ(local.status, 0) << local.output;
  const std::string master = "127.0.0.1:" + std::to_string(free_local_port());
  const std::string nodes = dir + "/nodes";
  const pid_t second = testing::start_cli({"train", "--config", config, "--out", nodes, "--nnodes",
                                           "2", "--node-rank", "1", "--master", master});
  const auto first = train(config, nodes, "--nnodes 2 --node-rank 0 --master " + master);
  int status = 0;
  ::waitpid(second, &status, 0);
  ASSERT_EQ(first.status, 0) << first.output;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  expect_same_weights(final_weights(dir + "/local"), final_weights(nodes));
  fs::remove_all(dir);
}

// A process started by hand (the torchrun variables) whose peers never come: the rendezvous
// times out and says which ranks are missing.
TEST_F(DataParallel, ARendezvousThatTimesOutNamesTheMissingRanks) {
  const std::string dir = fresh_dir("dp_rendezvous");
  const std::string config = config_file(dir);
  const auto result = run_command(
      "WORLD_SIZE=3 RANK=0 LOCAL_RANK=0 LOCAL_WORLD_SIZE=1 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
      std::to_string(free_local_port()) + " " + kCli + " train --config " + config + " --out " +
      dir + "/run train.dist_timeout_s=2");
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("timed out after 2 s: 2 of 3 process(es) never arrived: rank(s) "
                               "1, 2"),
            std::string::npos)
      << result.output;
  fs::remove_all(dir);
}

TEST_F(DataParallel, RefusesAGlobalBatchThatDoesNotSplitEvenly) {
  const std::string dir = fresh_dir("dp_batch");
  const auto result = train(config_file(dir), dir + "/run", "--nproc 3");
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("data.batch_size = 4 is the global batch of the 3 processes: it "
                               "must be a multiple of 3"),
            std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("data-parallel run failed: rank"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvpose::train
