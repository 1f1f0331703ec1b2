// The Python peers behind README's speed comparisons (scripts/peers/) run as documented and
// print what scripts/peers/compare.sh keeps.

#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "../test_support.h"

namespace mvpose {
namespace {

using testing::kPython;
using testing::run_command;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(Peers, DltPeersPrintOneRowOfPositiveTimesPerBatch) {
  if (!testing::python_available()) GTEST_SKIP() << kPython << " not found";
  const auto result =
      run_command(std::string(kPython) + " " MVPOSE_SOURCE_DIR
                                         "/scripts/peers/dlt_peers.py --threads 1 --repeats 1 "
                                         "--max-batch 1000");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto lines = lines_of(result.output);
  ASSERT_EQ(lines.size(), 4u) << result.output;  // comment, header, 100, 1000
  EXPECT_EQ(lines[1],
            "batch,svd_forward_s,sii_forward_s,svd_forward_backward_s,"
            "sii_forward_backward_s");
  for (size_t i = 2; i < 4; ++i) {
    std::istringstream row(lines[i]);
    std::string field;
    std::getline(row, field, ',');
    EXPECT_EQ(field, i == 2 ? "100" : "1000");
    int count = 0;
    while (std::getline(row, field, ',')) {
      EXPECT_GT(std::stod(field), 0.0) << lines[i];
      ++count;
    }
    EXPECT_EQ(count, 4);
  }
}

TEST(Peers, TrainStepPeerTimesASmallNetwork) {
  if (!testing::python_available()) GTEST_SKIP() << kPython << " not found";
  const auto result =
      run_command(std::string(kPython) + " " MVPOSE_SOURCE_DIR
                                         "/scripts/peers/train_step_peer.py --size 64 --frames 1 "
                                         "--views 2 --threads 1 --decoder-channels 8 --repeats 1");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("python peer training step: ResNet-18, 64 px, 1 frames x 2 views"),
            std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find(" ms\n"), std::string::npos) << result.output;
}

TEST(Peers, EncoderPeerTimesTorchvisionsTrunk) {
  if (!testing::python_available()) GTEST_SKIP() << kPython << " not found";
  const auto result =
      run_command(std::string(kPython) + " " MVPOSE_SOURCE_DIR
                                         "/scripts/peers/encoder_peer.py --depth 18 "
                                         "--size 32 --views 2 --threads 1 "
                                         "--repeats 1");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("python peer encoder: torchvision ResNet-18, 2 x 32 px, eval, 1 "
                               "threads"),
            std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find(" ms\n"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace mvpose
