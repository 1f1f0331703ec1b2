#include "models/decoder.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/enum_names.h"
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

TEST(Decoder, InitialisationIsSmallOrLibTorchsOwn) {
  torch::manual_seed(0);
  DecoderOptions options{64, 32, 5, 4};
  options.init = DecoderInit::kSmall;
  Decoder small(options);
  EXPECT_NEAR(small->deconv1->weight.std().item<double>(), 1e-3, 1e-4);
  EXPECT_NEAR(small->final_layer->weight.std().item<double>(), 1e-3, 3e-4);
  options.init = DecoderInit::kStandard;
  Decoder standard(options);
  // LibTorch's default, Kaiming-uniform with a = sqrt(5): uniform in +-1/sqrt(fan_in), so the
  // standard deviation is 1/sqrt(3 fan_in); fan_in of a transposed conv weight [in, out, k, k] is
  // out·k² for the library.
  EXPECT_NEAR(standard->deconv1->weight.std().item<double>(), 1.0 / std::sqrt(3.0 * 32 * 16), 2e-3);
  EXPECT_NEAR(standard->final_layer->weight.std().item<double>(), 1.0 / std::sqrt(3.0 * 32), 0.02);
  EXPECT_EQ(standard->final_layer->bias.abs().max().item<double>(), 0.0);
  EXPECT_EQ(core::parse_enum<models::DecoderInit>("standard", "decoder_init"),
            DecoderInit::kStandard);
  EXPECT_THROW(core::parse_enum<models::DecoderInit>("xavier", "decoder_init"), Error);
}

TEST(Decoder, BadOptionsAreErrors) {
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 5, 5}}), Error);
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 0, 3}}), Error);
}

}  // namespace
}  // namespace mvpose::models
