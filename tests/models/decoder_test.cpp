#include "models/decoder.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::models {
namespace {

TEST(Decoder, ThreeStrideTwoLayersTakeEightByEightToSixtyFourBySixtyFour) {
  for (int64_t kernel : {3, 4}) {
    Decoder decoder(DecoderOptions{32, 8, 5, kernel});
    const auto heatmaps = decoder->forward(torch::randn({2, 32, 8, 8}));
    EXPECT_EQ(heatmaps.sizes(), torch::IntArrayRef({2, 5, 64, 64})) << kernel;
  }
}

TEST(Decoder, ParameterCountIsThePapersLayerList) {
  // Hand count: three bias-free transposed convs (in·out·k²), BatchNorm (2 per channel), and the
  // final 1x1 conv with bias.
  Decoder decoder(DecoderOptions{2048, 256, 17, 3});
  int64_t count = 0;
  for (const auto& p : decoder->parameters()) count += p.numel();
  const int64_t expected = 2048 * 256 * 9 + 2 * 256 * 256 * 9 + 3 * 2 * 256 + 256 * 17 + 17;
  EXPECT_EQ(count, expected);
}

TEST(Decoder, BadOptionsAreErrors) {
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 5, 5}}), Error);
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 0, 3}}), Error);
}

}  // namespace
}  // namespace mvpose::models
