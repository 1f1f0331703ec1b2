#include "train/run_folder.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include "../test_support.h"
#include "core/config.h"
#include "core/error.h"
#include "core/io.h"

namespace mvpose::train {
namespace {

namespace fs = std::filesystem;

core::Config example_config() {
  core::Schema schema;
  schema.add_int("train.epochs", 3, "epochs").add_float("train.lr", 0.1, "learning rate");
  return core::Config::resolve(schema, "", {"train.lr=0.5"});
}

void log_steps(RunFolder& run, int64_t first, int64_t last) {
  for (int64_t step = first; step <= last; ++step)
    run.log_step({step, std::string("stage1"), int64_t{0}, 1.0 / step, 0.025, 2.0});
}

size_t count_lines(const std::string& path) {
  const auto text = testing::read_bytes(path);
  return std::count(text.begin(), text.end(), '\n');
}

TEST(RunFolder, CreatesTheLayoutAndWritesTheResolvedConfig) {
  const auto dir = testing::fresh_dir("run_layout") + "/run";
  const auto config = example_config();
  {
    auto run = RunFolder::create(dir, config);
    EXPECT_TRUE(fs::is_directory(run.checkpoints_dir()));
    EXPECT_EQ(testing::read_bytes(run.config_path()), config.to_yaml());
    log_steps(run, 1, 2);
    run.log_epoch({int64_t{2}, std::string("stage1"), int64_t{0}, 0.75, 41.5, 0.025});
  }
  const auto steps = core::CsvTable::read(dir + "/metrics_steps.csv", {"step", "loss", "lr"});
  ASSERT_EQ(steps.rows(), 2u);
  EXPECT_EQ(steps.integer(1, "step"), 2);
  EXPECT_DOUBLE_EQ(steps.number(1, "loss"), 0.5);
  EXPECT_EQ(steps.text(0, "stage"), "stage1");
  const auto epochs = core::CsvTable::read(dir + "/metrics_epochs.csv", {"val_mpjpe"});
  EXPECT_DOUBLE_EQ(epochs.number(0, "val_mpjpe"), 41.5);
  EXPECT_EQ(count_lines(dir + "/metrics.jsonl"), 3u);
  EXPECT_NE(testing::read_bytes(dir + "/metrics.jsonl").find(R"({"step":2,"kind":"epoch")"),
            std::string::npos);
  // A run with a checkpoint is refused (resume it); list_checkpoints goes by the file name.
  testing::write_bytes(dir + "/checkpoints/step_000000000002.ckpt", "a checkpoint");
  EXPECT_THROW(RunFolder::create(dir, config), Error);
}

// A run that stopped before its first checkpoint has nothing to resume from: creating it again
// starts it afresh, and its train.log, which says what stopped it, goes on.
TEST(RunFolder, ARunWithoutACheckpointStartsAgain) {
  const auto dir = testing::fresh_dir("run_restart") + "/run";
  {
    auto run = RunFolder::create(dir, example_config());
    log_steps(run, 1, 3);
    spdlog::info("first attempt");
  }
  append_error_to_run_log(dir, "disk full at the first checkpoint");
  {
    auto run = RunFolder::create(dir, example_config());
    EXPECT_EQ(count_lines(dir + "/metrics_steps.csv"), 1u);  // the header only
    EXPECT_EQ(count_lines(dir + "/metrics.jsonl"), 0u);
  }
  const auto log = testing::read_bytes(dir + "/train.log");
  EXPECT_NE(log.find("first attempt"), std::string::npos) << log;
  EXPECT_NE(log.find("[error] disk full at the first checkpoint"), std::string::npos) << log;
}

TEST(RunFolder, ResumeDropsRowsAfterTheCheckpointSoNoneIsDuplicated) {
  const auto dir = testing::fresh_dir("run_resume") + "/run";
  {
    auto run = RunFolder::create(dir, example_config());
    log_steps(run, 1, 2);
    run.log_epoch({int64_t{2}, std::string("stage1"), int64_t{0}, 0.5, 40.0, 0.025});
    log_steps(run, 3, 4);
    run.log_epoch({int64_t{4}, std::string("stage1"), int64_t{1}, 0.4, 39.0, 0.025});
    log_steps(run, 5, 5);
  }
  {
    // The last checkpoint was at step 3: steps 4 and 5 and the epoch ending at 4 are redone.
    auto run = RunFolder::resume(dir, 3);
    EXPECT_EQ(run.steps().last_step(), 3);
    EXPECT_EQ(run.epochs().last_step(), 2);
    log_steps(run, 4, 4);
    run.log_epoch({int64_t{4}, std::string("stage1"), int64_t{1}, 0.4, 39.0, 0.025});
    log_steps(run, 5, 5);
  }
  const auto steps = core::CsvTable::read(dir + "/metrics_steps.csv", {"step"});
  ASSERT_EQ(steps.rows(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(steps.integer(i, "step"), static_cast<int64_t>(i + 1));
  EXPECT_EQ(count_lines(dir + "/metrics_steps.csv"), 6u);  // one header
  EXPECT_EQ(core::CsvTable::read(dir + "/metrics_epochs.csv", {"step"}).rows(), 2u);
  EXPECT_EQ(count_lines(dir + "/metrics.jsonl"), 7u);
  EXPECT_THROW(RunFolder::resume(testing::fresh_dir("run_resume_none"), 0), Error);
}

TEST(RunFolder, PartialLastLineFromACrashIsDropped) {
  const auto dir = testing::fresh_dir("run_partial") + "/run";
  {
    auto run = RunFolder::create(dir, example_config());
    log_steps(run, 1, 2);
  }
  std::ofstream(dir + "/metrics_steps.csv", std::ios::app) << "3,stage1,0,0.3";
  std::ofstream(dir + "/metrics.jsonl", std::ios::app) << "{\"step\":3,\"kin";
  {
    auto run = RunFolder::resume(dir, 2);
    log_steps(run, 3, 3);
  }
  const auto steps = core::CsvTable::read(dir + "/metrics_steps.csv", {"step", "grad_norm"});
  ASSERT_EQ(steps.rows(), 3u);
  EXPECT_DOUBLE_EQ(steps.number(2, "grad_norm"), 2.0);
  EXPECT_EQ(count_lines(dir + "/metrics.jsonl"), 3u);
}

TEST(CsvLog, RejectsOutOfOrderStepsWrongRowsAndAnotherHeader) {
  const auto dir = testing::fresh_dir("csv_log");
  CsvLog log(dir + "/a.csv", {"step", "loss"});
  log.append({int64_t{5}, 1.0});
  EXPECT_THROW(log.append({int64_t{4}, 1.0}), Error);
  EXPECT_THROW(log.append({int64_t{6}}), Error);
  EXPECT_THROW(log.append({int64_t{6}, std::string("a,b")}), Error);
  EXPECT_THROW(log.append({1.5, 1.0}), Error);
  EXPECT_THROW(CsvLog(dir + "/a.csv", {"step", "other"}), Error);
  EXPECT_THROW(CsvLog(dir + "/b.csv", {"loss"}), Error);
}

TEST(RunLogSink, MessagesGoToTheRunLogWhileTheRunIsOpen) {
  const auto dir = testing::fresh_dir("run_log") + "/run";
  {
    auto run = RunFolder::create(dir, example_config());
    spdlog::info("inside the run {}", 17);
  }
  spdlog::info("after the run");
  const auto log = testing::read_bytes(dir + "/train.log");
  EXPECT_NE(log.find("inside the run 17"), std::string::npos);
  EXPECT_EQ(log.find("after the run"), std::string::npos);
}

TEST(JsonlLog, LinesAreReadByPython) {
  if (!testing::python_available()) GTEST_SKIP() << testing::kPython << " not found";
  const auto dir = testing::fresh_dir("jsonl_python");
  {
    JsonlLog log(dir + "/m.jsonl");
    log.append(1, {{"kind", std::string("step")}, {"loss", 0.25}});
    log.append(2, {{"name", std::string("quote \" and \\ slash")}, {"value", std::nan("")}});
  }
  const auto result = testing::run_command(
      std::string(testing::kPython) + " -c \"import json,sys; rows=[json.loads(l) for l in open('" +
      dir + "/m.jsonl')]; print(rows[0]['loss'], rows[1]['name'], rows[1]['value'])\"");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(result.output, "0.25 quote \" and \\ slash None\n");
}

}  // namespace
}  // namespace mvpose::train
