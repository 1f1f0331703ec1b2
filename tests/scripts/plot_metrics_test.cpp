// Runs scripts/plot_metrics.py on a run folder's CSVs written here.

#include <gtest/gtest.h>

#include <filesystem>

#include "../test_support.h"

namespace mvpose::train {
namespace {

bool has_matplotlib() {
  return testing::python_available() &&
         testing::run_command(std::string(testing::kPython) + " -c 'import matplotlib'").status ==
             0;
}

// Writes a run folder's two CSVs into `dir` and runs the script on it with `arguments`.
testing::CommandResult plot(const std::string& dir, const std::string& steps_csv,
                            const std::string& epochs_csv, const std::string& arguments = "") {
  if (!steps_csv.empty()) testing::write_bytes(dir + "/metrics_steps.csv", steps_csv);
  if (!epochs_csv.empty()) testing::write_bytes(dir + "/metrics_epochs.csv", epochs_csv);
  return testing::run_command(std::string(testing::kPython) + " " +
                              MVPOSE_SOURCE_DIR "/scripts/plot_metrics.py " + dir + arguments);
}

bool is_png(const std::string& path) {
  return testing::read_bytes(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0;
}

TEST(PlotMetrics, WritesTheDiagnosticPlots) {
  if (!has_matplotlib()) GTEST_SKIP() << "matplotlib is not available to " << testing::kPython;
  const auto dir = testing::fresh_dir("plot_metrics_diagnostics");
  const auto result =
      plot(dir,
           "step,stage,epoch,loss,grad_norm_encoder,grad_norm_decoder,confidence,"
           "spread_ratio_min,confidence_Pelvis,spread_ratio_Pelvis\n"
           "1,stage1,0,9,0.5,2,0.1,0.2,0.1,0.2\n2,stage1,0,8,0.4,1,0.2,0.5,0.2,0.5\n",
           "step,stage,epoch,train_mpjpe,val_mpjpe,val_mpjpe_2d,val_confidence_Pelvis,"
           "val_spread_ratio_Pelvis\n2,stage1,1,50,60,3,0.3,0.9\n");
  ASSERT_EQ(result.status, 0) << result.output;
  for (const char* png : {"loss", "mpjpe", "mpjpe_2d", "grad_norms", "spread", "confidence"})
    EXPECT_TRUE(is_png(dir + "/" + png + ".png")) << png << "\n" << result.output;
}

TEST(PlotMetrics, WritesLossAndMpjpePngs) {
  if (!has_matplotlib()) GTEST_SKIP() << "matplotlib is not available to " << testing::kPython;
  const auto dir = testing::fresh_dir("plot_metrics");
  const auto result =
      plot(dir,
           "step,stage,epoch,loss,lr,grad_norm\n1,stage1,0,9.5,0.025,3\n"
           "2,stage1,0,7.25,0.025,2\n3,stage1,1,nan,0.025,1\n4,stage1,1,5,0.025,1\n",
           "step,stage,epoch,train_loss,val_mpjpe,lr\n2,stage1,0,8.4,60.5,0.025\n"
           "4,stage1,1,6,48.25,0.025\n",
           " --out " + dir + "/plots");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_TRUE(is_png(dir + "/plots/loss.png")) << result.output;
  EXPECT_TRUE(is_png(dir + "/plots/mpjpe.png")) << result.output;
}

TEST(PlotMetrics, FailsWhenThereIsNothingToPlot) {
  if (!has_matplotlib()) GTEST_SKIP() << "matplotlib is not available to " << testing::kPython;
  const auto dir = testing::fresh_dir("plot_metrics_empty");
  const auto result = plot(dir, "", "");
  EXPECT_NE(result.status, 0) << result.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/loss.png"));
}

}  // namespace
}  // namespace mvpose::train
