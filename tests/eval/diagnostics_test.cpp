#include "eval/diagnostics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

namespace mvpose::eval {
namespace {

// The spread of one joint as the header defines it, by plain loops: per view the RMS distance
// of the valid samples to their mean, averaged over the views with at least two of them.
double spread_by_loops(const torch::Tensor& points, const torch::Tensor& valid, int64_t joint) {
  const auto p = points.accessor<double, 4>();
  const auto w = valid.accessor<bool, 2>();
  double total = 0.0;
  int views = 0;
  for (int64_t v = 0; v < points.size(1); ++v) {
    double mx = 0, my = 0;
    int n = 0;
    for (int64_t b = 0; b < points.size(0); ++b)
      if (w[b][v]) {
        mx += p[b][v][joint][0];
        my += p[b][v][joint][1];
        ++n;
      }
    if (n < 2) continue;
    mx /= n;
    my /= n;
    double squared = 0;
    for (int64_t b = 0; b < points.size(0); ++b)
      if (w[b][v])
        squared += std::pow(p[b][v][joint][0] - mx, 2) + std::pow(p[b][v][joint][1] - my, 2);
    total += std::sqrt(squared / n);
    ++views;
  }
  return views ? total / views : std::nan("");
}

TEST(JointStatistics, SpreadAndConfidenceMatchPlainLoops) {
  torch::manual_seed(3);
  const int64_t b = 6, v = 3, j = 4;
  const auto target = torch::rand({b, v, j, 2}, torch::kDouble) * 64;
  // Joint 0 collapsed (the same position whatever the sample), the others noisy copies.
  auto predicted = target + torch::randn({b, v, j, 2}, torch::kDouble);
  predicted.select(2, 0).fill_(30.0);
  auto valid = torch::ones({b, v}, torch::kBool);
  valid[1][2] = false;
  valid[4][0] = false;
  // A missing view may hold NaN: it must not reach the statistics.
  predicted[1][2] = std::nan("");
  const auto confidence = torch::rand({b, v, j}, torch::kDouble);

  const JointStatistics stats = joint_statistics(predicted, target, valid, confidence);
  const auto c = confidence.accessor<double, 3>();
  for (int64_t k = 0; k < j; ++k) {
    EXPECT_NEAR(stats.predicted_spread[k].item<double>(), spread_by_loops(predicted, valid, k),
                1e-12);
    EXPECT_NEAR(stats.target_spread[k].item<double>(), spread_by_loops(target, valid, k), 1e-12);
    double sum = 0;
    int n = 0;
    for (int64_t s = 0; s < b; ++s)
      for (int64_t w = 0; w < v; ++w)
        if (valid[s][w].item<bool>()) {
          sum += c[s][w][k];
          ++n;
        }
    EXPECT_NEAR(stats.confidence[k].item<double>(), sum / n, 1e-12);
  }
  const auto ratio = stats.spread_ratio();
  EXPECT_EQ(ratio[0].item<double>(), 0.0) << "a collapsed joint does not spread at all";
  for (int64_t k = 1; k < j; ++k) EXPECT_NEAR(ratio[k].item<double>(), 1.0, 0.15);
}

TEST(JointStatistics, NoSpreadWithFewerThanTwoValidSamplesPerView) {
  const auto points = torch::rand({1, 2, 3, 2}, torch::kDouble);
  const auto stats = joint_statistics(points, points, torch::ones({1, 2}, torch::kBool),
                                      torch::ones({1, 2, 3}, torch::kDouble));
  EXPECT_TRUE(torch::isnan(stats.predicted_spread).all().item<bool>());
  EXPECT_TRUE(torch::isnan(stats.spread_ratio()).all().item<bool>());
}

TEST(JointStatistics, RejectsMismatchedShapes) {
  const auto points = torch::zeros({2, 3, 4, 2});
  EXPECT_THROW(joint_statistics(points, torch::zeros({2, 3, 5, 2}), torch::ones({2, 3}),
                                torch::ones({2, 3, 4})),
               std::exception);
  EXPECT_THROW(joint_statistics(points, points, torch::ones({2, 2}), torch::ones({2, 3, 4})),
               std::exception);
}

TEST(GradientNorms, OneNormPerModuleGroup) {
  const auto a = torch::tensor({3.0, 4.0}, torch::kDouble).requires_grad_();
  const auto b = torch::tensor({1.0}, torch::kDouble).requires_grad_();
  const auto c = torch::tensor({2.0, 2.0}, torch::kDouble).requires_grad_();
  const auto unused = torch::tensor({5.0}, torch::kDouble).requires_grad_();
  ((a * a).sum() / 2 + (b * b).sum() / 2 + (c * c).sum() / 2).backward();  // grad = value
  const auto norms = gradient_norms_by_group({{"encoder.conv1.weight", a},
                                              {"decoder.bn1.weight", c},
                                              {"encoder.layer1.0.bn1.bias", b},
                                              {"fusion.up.weight", unused}});
  ASSERT_EQ(norms.size(), 3u);
  EXPECT_EQ(norms[0].first, "encoder");
  EXPECT_NEAR(norms[0].second, std::sqrt(9.0 + 16.0 + 1.0), 1e-12);
  EXPECT_EQ(norms[1].first, "decoder");
  EXPECT_NEAR(norms[1].second, std::sqrt(8.0), 1e-12);
  EXPECT_EQ(norms[2].first, "fusion");
  EXPECT_EQ(norms[2].second, 0.0) << "no gradient counts as zero";
}

}  // namespace
}  // namespace mvpose::eval
