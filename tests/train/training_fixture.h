#pragma once

// A tiny synthetic dataset, generated once per test process, and a tiny training run on it:
// ResNet-18 at 64 px, three cameras of 160x120, 16 training and 4 validation samples, so a whole
// two-stage run takes seconds on one core.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../test_support.h"
#include "core/config.h"
#include "core/options.h"
#include "synth/generator.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace mvpose::testing {

/// Generates a synthetic dataset at the tiny runs' size (three cameras of 160x120 on a random
/// rig) into `dir`; `extra` overrides (subjects, actions, frames) come last.
inline void generate_tiny_dataset(const std::string& dir, const std::vector<std::string>& extra) {
  core::Schema schema;
  core::declare_options<synth::SynthOptions>(schema);
  std::vector<std::string> overrides = {
      "threads=1",         "rig.preset=random", "rig.width=160",     "rig.height=120",
      "rig.min_focal=150", "rig.max_focal=200", "rig.min_cameras=3", "rig.max_cameras=3"};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  const core::Config config = core::Config::resolve(schema, "", overrides);
  synth::generate_dataset(core::read_options<synth::SynthOptions>(config), dir);
}

inline const std::string& tiny_dataset_root() {
  static const std::string root = [] {
    const auto dir = std::filesystem::temp_directory_path() /
                     ("mvpose_tiny_training_data_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    generate_tiny_dataset(dir.string(), {"data.train_subjects=[A]", "data.test_subjects=[B]",
                                         "data.actions=[walking, crouching]", "data.trials=1",
                                         "data.frames=8", "data.test_frame_step=2"});
    static const std::string removed_at_exit = dir.string();
    std::atexit([] { std::filesystem::remove_all(removed_at_exit); });
    return dir.string();
  }();
  return root;
}

/// The tiny run's config; `extra` overrides come last.
inline core::Config tiny_training_config(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> overrides = {
      "data.root=" + tiny_dataset_root(),
      "data.subjects=[A]",
      "val.subjects=[B]",
      "data.input_size=64",
      "data.batch_size=4",
      "data.workers=1",
      "data.prefetch=2",
      "model.backbone.depth=18",
      "model.backbone.width=16",
      "model.views=3",
      "model.channels=48",
      "model.decoder.channels=32",
      "train.device=cpu",
      "train.threads=1",
      "train.log_every=1",
      "train.stage1.epochs=3",
      "train.stage1.optim.algorithm=adam",
      "train.stage1.optim.lr=1e-3",
      "train.stage2.epochs=2",
      "train.stage2.optim.algorithm=adam",
      "train.stage2.optim.lr=5e-4",
  };
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  return core::Config::resolve(train::run_schema(), "", overrides);
}

/// The weights of a run's newest step checkpoint.
inline std::map<std::string, torch::Tensor> final_weights(const std::string& run) {
  const auto checkpoints = train::list_checkpoints(run + "/checkpoints");
  EXPECT_FALSE(checkpoints.empty()) << run;
  return train::load_checkpoint(checkpoints.back()).model;
}

/// Every tensor of `a` equal to the one of the same name in `b`.
inline void expect_same_weights(const std::map<std::string, torch::Tensor>& a,
                                const std::map<std::string, torch::Tensor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, tensor] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(torch::equal(tensor, b.at(name))) << name;
  }
}

// The epoch rows without the wall-clock column ("seconds").
inline std::vector<std::string> epoch_rows(const std::string& run) {
  std::vector<std::string> rows;
  std::istringstream in(read_bytes(run + "/metrics_epochs.csv"));
  size_t seconds_column = std::string::npos;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream fields(line);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    if (seconds_column == std::string::npos)
      seconds_column = std::find(cells.begin(), cells.end(), "seconds") - cells.begin();
    if (seconds_column < cells.size()) cells.erase(cells.begin() + seconds_column);
    std::string row;
    for (const auto& cell : cells) row += cell + ",";
    rows.push_back(row);
  }
  return rows;
}

/// Runs `mvpose <arguments>` in a child process, its stdout and stderr to `log`; returns its pid.
inline pid_t start_cli(const std::vector<std::string>& arguments,
                       const std::string& log = "/dev/null") {
  const pid_t child = ::fork();
  if (child != 0) return child;
  ::freopen(log.c_str(), "w", stderr);
  ::freopen(log.c_str(), "a", stdout);
  std::vector<std::string> text{MVPOSE_CLI_PATH};
  text.insert(text.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (auto& item : text) argv.push_back(item.data());
  argv.push_back(nullptr);
  ::execv(MVPOSE_CLI_PATH, argv.data());
  ::_exit(127);
}

struct KilledRun {
  bool checkpoint_seen = false;
  bool killed = false;  ///< false: it ended before the kill
};

/// Kills `child` (SIGKILL), the run writing into `run_dir`, once its first checkpoint is there
/// (or after two minutes), and reaps it.
inline KilledRun kill_after_first_checkpoint(pid_t child, const std::string& run_dir) {
  KilledRun result;
  const std::string checkpoints = run_dir + "/checkpoints";
  for (int i = 0; i < 120000 && !result.checkpoint_seen; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    result.checkpoint_seen =
        std::filesystem::exists(checkpoints) && !train::list_checkpoints(checkpoints).empty();
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  result.killed = WIFSIGNALED(status);
  return result;
}

}  // namespace mvpose::testing
