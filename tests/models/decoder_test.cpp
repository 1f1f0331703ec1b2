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

// The sub-pixel convolution against LibTorch's transposed convolution of the same weights:
// outputs and every gradient, for both kernels, in training mode and with BatchNorm folded.
TEST(Decoder, SubpixelAndTransposedConvolutionsAreOneFunctionOfTheSameWeights) {
  const auto expect_close = [](const torch::Tensor& a, const torch::Tensor& b,
                               const std::string& what) {
    ASSERT_EQ(a.sizes(), b.sizes()) << what;
    const double scale = b.abs().max().item<double>();
    EXPECT_GT(scale, 0.0) << what;
    EXPECT_LE((a - b).abs().max().item<double>(), 1e-5 * scale) << what;
  };
  for (int64_t kernel : {3, 4}) {
    torch::manual_seed(kernel);
    DecoderOptions options{12, 8, 5, kernel};
    Decoder subpixel(options);
    options.upsampling = DecoderUpsampling::kTransposed;
    Decoder transposed(options);
    {
      torch::NoGradGuard no_grad;
      for (const auto& p : transposed->named_parameters())
        p.value().copy_(subpixel->named_parameters()[p.key()]);
    }
    // Odd, unequal sides: every border and both parities of each axis.
    const auto features = torch::randn({3, 12, 5, 7});
    const auto upstream = torch::randn({3, 5, 40, 56});
    std::vector<torch::Tensor> grads[2];
    torch::Tensor outputs[2];
    for (int which = 0; which < 2; ++which) {
      auto& decoder = which == 0 ? subpixel : transposed;
      const auto input = features.clone().requires_grad_();
      outputs[which] = decoder->forward(input);
      auto inputs = decoder->parameters();
      inputs.push_back(input);
      grads[which] = torch::autograd::grad({outputs[which]}, inputs, {upstream});
    }
    const std::string name = "kernel " + std::to_string(kernel);
    expect_close(outputs[0], outputs[1], name + " output");
    for (size_t i = 0; i < grads[0].size(); ++i)
      expect_close(grads[0][i], grads[1][i], name + " gradient " + std::to_string(i));
    // The running statistics the training pass left are the same in both: folded, they agree.
    subpixel->fold_batchnorm();
    transposed->fold_batchnorm();
    torch::NoGradGuard no_grad;
    expect_close(subpixel->forward(features), transposed->forward(features), name + " folded");
  }
  EXPECT_EQ(core::parse_enum<DecoderUpsampling>("transposed", "decoder.upsampling"),
            DecoderUpsampling::kTransposed);
}

TEST(Decoder, BadOptionsAreErrors) {
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 5, 5}}), Error);
  EXPECT_THROW((Decoder{DecoderOptions{32, 8, 0, 3}}), Error);
}

}  // namespace
}  // namespace mvpose::models
