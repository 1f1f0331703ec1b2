#include "models/soft_argmax.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/enum_names.h"
#include "core/error.h"

namespace mvpose::models {
namespace {

TEST(SoftArgmax, APeakedHeatmapGivesItsCellCentreInCropPixels) {
  // 16 x 16 heatmap of a 64 x 64 crop: stride 4, cell (row 5, column 10) covers crop pixels
  // x in [39.5, 43.5], y in [19.5, 23.5]; its centre is x = 41.5, y = 21.5.
  auto heatmaps = torch::zeros({1, 2, 16, 16});
  heatmaps[0][0][5][10] = 1.0;
  heatmaps[0][1][0][0] = 1.0;  // top-left cell: centre (1.5, 1.5)
  SoftArgmaxOptions options;
  options.beta = 1e4;  // numerically an argmax
  const auto result = soft_argmax(heatmaps, 64, 64, options);
  EXPECT_NEAR(result.joints[0][0][0].item<double>(), 41.5, 1e-4);
  EXPECT_NEAR(result.joints[0][0][1].item<double>(), 21.5, 1e-4);
  EXPECT_NEAR(result.joints[0][1][0].item<double>(), 1.5, 1e-4);
  EXPECT_NEAR(result.joints[0][1][1].item<double>(), 1.5, 1e-4);
  EXPECT_NEAR(result.confidence[0][0].item<double>(), 1.0, 1e-4);

  options.normalisation = HeatmapNormalisation::kRelu;
  const auto relu = soft_argmax(heatmaps, 64, 64, options);
  EXPECT_NEAR(relu.joints[0][0][0].item<double>(), 41.5, 1e-4);
  EXPECT_NEAR(relu.joints[0][0][1].item<double>(), 21.5, 1e-4);
}

TEST(SoftArgmax, TwoEqualPeaksAverageAndNonSquareStridesAreHonoured) {
  // 4 x 8 heatmap of a 32 (high) x 128 (wide) crop: strides 8 (y) and 16 (x). Equal mass at
  // (row 1, col 2) and (row 3, col 6): centres (x, y) = (39.5, 11.5) and (103.5, 27.5).
  auto heatmaps = torch::zeros({1, 1, 4, 8});
  heatmaps[0][0][1][2] = 2.0;
  heatmaps[0][0][3][6] = 2.0;
  SoftArgmaxOptions options;
  options.normalisation = HeatmapNormalisation::kRelu;
  const auto result = soft_argmax(heatmaps, 32, 128, options);
  EXPECT_NEAR(result.joints[0][0][0].item<double>(), (39.5 + 103.5) / 2, 1e-4);
  EXPECT_NEAR(result.joints[0][0][1].item<double>(), (11.5 + 27.5) / 2, 1e-4);
  EXPECT_NEAR(result.confidence[0][0].item<double>(), 0.5, 1e-6);
}

TEST(SoftArgmax, AFlatHeatmapGivesTheCropCentreAndGradientsFlow) {
  // Uniform distribution: mean of the cell centres, (h s - 1) / 2 = 31.5 for a 64 px crop.
  const auto heatmaps = torch::zeros({2, 3, 16, 16}, torch::requires_grad());
  const auto result = soft_argmax(heatmaps, 64, 64);
  EXPECT_NEAR(result.joints.sub(31.5).abs().max().item<double>(), 0.0, 1e-4);
  result.joints.select(-1, 0).sum().backward();
  // d E[x] / d h_j = β p_j (x_j - E[x]): positive right of the centre, negative left.
  EXPECT_GT(heatmaps.grad()[0][0][3][15].item<double>(), 0.0);
  EXPECT_LT(heatmaps.grad()[0][0][3][0].item<double>(), 0.0);
}

TEST(SoftArgmax, InputNotAWholeMultipleOfTheHeatmapIsAnError) {
  EXPECT_THROW(soft_argmax(torch::zeros({1, 1, 16, 16}), 60, 64), Error);
  EXPECT_THROW(core::parse_enum<models::HeatmapNormalisation>("argmax", "heatmap_normalisation"),
               Error);
}

}  // namespace
}  // namespace mvpose::models
