#include "models/macs.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace mvpose::models {
namespace {

TEST(Macs, ConvCountIsOutputPositionsTimesWeightsAndSizesMatchForward) {
  // 3x3 conv, 4 -> 6 channels, stride 2, padding 1 on 9 x 10: output 5 x 5,
  // MACs = 25 positions x 6 x 4 x 9 = 5400.
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(4, 6, 3).stride(2).padding(1));
  int64_t oh = 0, ow = 0;
  EXPECT_EQ(conv2d_macs(conv, 9, 10, &oh, &ow), 5400);
  const auto y = conv->forward(torch::zeros({1, 4, 9, 10}));
  EXPECT_EQ(oh, y.size(2));
  EXPECT_EQ(ow, y.size(3));
}

TEST(Macs, TransposedConvCountIsInputPositionsTimesWeights) {
  // 4x4 transposed conv, 3 -> 2 channels, stride 2, padding 1 on 5 x 6: output 10 x 12,
  // MACs = 30 input positions x 3 x 2 x 16 = 2880.
  torch::nn::ConvTranspose2d deconv(
      torch::nn::ConvTranspose2dOptions(3, 2, 4).stride(2).padding(1));
  int64_t oh = 0, ow = 0;
  EXPECT_EQ(conv_transpose2d_macs(deconv, 5, 6, &oh, &ow), 2880);
  const auto y = deconv->forward(torch::zeros({1, 3, 5, 6}));
  EXPECT_EQ(oh, y.size(2));
  EXPECT_EQ(ow, y.size(3));
}

}  // namespace
}  // namespace mvpose::models
