#include "eval/metrics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "core/error.h"

namespace mvpose::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One sample, two views, two joints. Offsets of prediction from target are Pythagorean triples:
// view 0: (3, 4) -> 5 and (0, 0) -> 0, mean 2.5; view 1: (6, 8) -> 10 and (5, 12) -> 13, mean 11.5.
struct TwoViews {
  torch::Tensor target =
      torch::tensor({10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0}, torch::kDouble)
          .reshape({1, 2, 2, 2});
  torch::Tensor offset = torch::tensor({3.0, 4.0, 0.0, 0.0, 6.0, 8.0, 5.0, 12.0}, torch::kDouble)
                             .reshape({1, 2, 2, 2});
  torch::Tensor predicted = target + offset;
  torch::Tensor both_views = torch::ones({1, 2}, torch::kBool);
};

TEST(Mpjpe2d, PerViewMeansOfPythagoreanOffsets) {
  TwoViews s;
  const auto errors = mpjpe_2d_per_view(s.predicted, s.target, s.both_views);
  EXPECT_NEAR(errors.mean[0][0].item<double>(), 2.5, 1e-12);
  EXPECT_NEAR(errors.mean[0][1].item<double>(), 11.5, 1e-12);
  EXPECT_TRUE(errors.counted.all().item<bool>());
}

TEST(Mpjpe2d, LossSumsOverViews) {
  TwoViews s;
  EXPECT_NEAR(mpjpe_2d_loss(s.predicted, s.target, s.both_views).item<double>(), 2.5 + 11.5, 1e-12);
}

TEST(Mpjpe2d, InvalidViewIsIgnoredEvenWhenNaN) {
  TwoViews s;
  auto predicted = s.predicted.clone();
  predicted[0][1].fill_(kNaN);
  predicted.requires_grad_(true);
  const auto valid = torch::tensor({true, false}).reshape({1, 2});
  const auto loss = mpjpe_2d_loss(predicted, s.target, valid);
  EXPECT_NEAR(loss.item<double>(), 2.5, 1e-12);
  loss.backward();
  EXPECT_TRUE(torch::isfinite(predicted.grad()).all().item<bool>());
  EXPECT_EQ(predicted.grad()[0][1].abs().sum().item<double>(), 0.0);
}

TEST(Mpjpe2d, JointMaskDropsJoints) {
  TwoViews s;
  const auto joints = torch::tensor({true, true, true, false}).reshape({1, 2, 2});
  const auto errors = mpjpe_2d_per_view(s.predicted, s.target, s.both_views, joints);
  EXPECT_NEAR(errors.mean[0][1].item<double>(), 10.0, 1e-12);
}

TEST(Mpjpe2d, SamplesWithoutValidViewsDoNotDiluteTheMean) {
  TwoViews s;
  const auto predicted = torch::cat({s.predicted, s.predicted + 100.0});
  const auto target = torch::cat({s.target, s.target});
  const auto valid = torch::tensor({true, true, false, false}).reshape({2, 2});
  EXPECT_NEAR(mpjpe_2d_loss(predicted, target, valid).item<double>(), 14.0, 1e-12);
  const auto none = torch::zeros({2, 2}, torch::kBool);
  EXPECT_EQ(mpjpe_2d_loss(predicted, target, none).item<double>(), 0.0);
}

TEST(Mpjpe2d, NonFinitePredictionAtAValidJointIsReported) {
  TwoViews s;
  auto predicted = s.predicted.clone();
  predicted[0][0][1][0] = kNaN;
  EXPECT_TRUE(std::isnan(mpjpe_2d_loss(predicted, s.target, s.both_views).item<double>()));
  predicted[0][0][1][0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(std::isfinite(mpjpe_2d_loss(predicted, s.target, s.both_views).item<double>()));
}

TEST(Mpjpe2d, GradientIsFiniteAtZeroError) {
  TwoViews s;
  auto predicted = s.target.clone().requires_grad_(true);
  mpjpe_2d_loss(predicted, s.target, s.both_views).backward();
  EXPECT_TRUE(torch::isfinite(predicted.grad()).all().item<bool>());
}

TEST(Mpjpe2d, GradientMatchesUnitDirection) {
  // d||p - t|| / dp = (p - t) / ||p - t||, times 1/J per view (J = 2).
  TwoViews s;
  auto predicted = s.predicted.clone().requires_grad_(true);
  mpjpe_2d_loss(predicted, s.target, s.both_views).backward();
  EXPECT_NEAR(predicted.grad()[0][0][0][0].item<double>(), 0.5 * 3.0 / 5.0, 1e-12);
  EXPECT_NEAR(predicted.grad()[0][1][1][1].item<double>(), 0.5 * 12.0 / 13.0, 1e-12);
}

TEST(Mpjpe2d, BadShapesAreErrors) {
  TwoViews s;
  EXPECT_THROW(mpjpe_2d_loss(s.predicted, s.target.slice(2, 0, 1), s.both_views), Error);
  EXPECT_THROW(mpjpe_2d_loss(s.predicted, s.target, torch::ones({1, 3})), Error);
}

// Three joints; the prediction is the target with offsets (1, 2, 2) -> 3, (2, 3, 6) -> 7 and
// (0, 0, 0) -> 0 mm, mean 10 / 3.
TEST(Mpjpe3d, MeanDistanceInMillimetres) {
  const auto target =
      torch::tensor({0.0, 0.0, 1000.0, 100.0, 0.0, 1000.0, 0.0, 100.0, 1000.0}, torch::kDouble)
          .reshape({1, 3, 3});
  const auto offset = torch::tensor({1.0, 2.0, 2.0, 2.0, 3.0, 6.0, 0.0, 0.0, 0.0}, torch::kDouble)
                          .reshape({1, 3, 3});
  const auto errors = mpjpe_3d_per_sample(target + offset, target);
  EXPECT_NEAR(errors.mean[0].item<double>(), 10.0 / 3.0, 1e-12);
  EXPECT_NEAR(mpjpe_3d_loss(target + offset, target).item<double>(), 10.0 / 3.0, 1e-12);
  const auto first_two = torch::tensor({true, true, false}).reshape({1, 3});
  EXPECT_NEAR(mpjpe_3d_loss(target + offset, target, first_two).item<double>(), 5.0, 1e-12);
}

TEST(Mpjpe3d, RootRelativeRemovesATranslation) {
  const auto target = torch::randn({2, 4, 3}, torch::kDouble) * 300.0;
  const auto shift = torch::tensor({3.0, 0.0, 4.0}, torch::kDouble);
  const auto absolute = mpjpe_3d_per_sample(target + shift, target);
  const auto relative = mpjpe_3d_root_relative_per_sample(target + shift, target, 0);
  EXPECT_NEAR(absolute.mean[1].item<double>(), 5.0, 1e-9);
  EXPECT_NEAR(relative.mean[1].item<double>(), 0.0, 1e-9);
}

TEST(Mpjpe3d, RootRelativeOfAMovedRoot) {
  // The root (joint 1) is 6 mm off, the others exact: absolute mean 6 / 3 = 2; relative to the
  // root the other two are each 6 mm off and the root 0: mean 4.
  const auto target = torch::zeros({1, 3, 3}, torch::kDouble);
  auto predicted = target.clone();
  predicted[0][1][2] = 6.0;
  EXPECT_NEAR(mpjpe_3d_per_sample(predicted, target).mean[0].item<double>(), 2.0, 1e-12);
  EXPECT_NEAR(mpjpe_3d_root_relative_per_sample(predicted, target, 1).mean[0].item<double>(), 4.0,
              1e-12);
}

TEST(Mpjpe3d, SampleWithInvalidRootIsNotCounted) {
  const auto target = torch::zeros({2, 3, 3}, torch::kDouble);
  const auto valid = torch::tensor({true, true, true, false, true, true}).reshape({2, 3});
  const auto errors = mpjpe_3d_root_relative_per_sample(target + 1.0, target, 0, valid);
  EXPECT_TRUE(errors.counted[0].item<bool>());
  EXPECT_FALSE(errors.counted[1].item<bool>());
  EXPECT_THROW(mpjpe_3d_root_relative_per_sample(target, target, 3), Error);
}

TEST(Mpjpe3d, NaNPredictionMakesTheSampleNonFinite) {
  const auto target = torch::zeros({2, 3, 3}, torch::kDouble);
  auto predicted = target.clone();
  predicted[1][2][0] = kNaN;
  const auto errors = mpjpe_3d_per_sample(predicted, target);
  EXPECT_EQ(errors.mean[0].item<double>(), 0.0);
  EXPECT_TRUE(std::isnan(errors.mean[1].item<double>()));
  EXPECT_TRUE(errors.counted[1].item<bool>());
  EXPECT_TRUE(std::isnan(mpjpe_3d_loss(predicted, target).item<double>()));
}

// The field's 3D metrics against an independent float64 numpy implementation, written here in
// the form VideoPose3D's evaluation uses (Procrustes with unit-normalised poses and the
// reflection fixed on V; N-MPJPE's least-squares scale; PCK and its AUC over 0, 5, ..., 150 mm):
// five samples of 17 joints, the prediction exact, moved by a similarity transform and noise,
// noisy, mirrored, and non-finite.
const char* kNumpyMetrics = R"PY(
import sys
import numpy as np
poses = np.loadtxt(sys.argv[1]).reshape(2, -1, 17, 3)
root = int(sys.argv[2])
for pred, target in zip(poses[0], poses[1]):
    if not (np.isfinite(pred).all() and np.isfinite(target).all()):
        print("nan nan nan nan")
        continue
    muX, muY = target.mean(0), pred.mean(0)
    X0, Y0 = target - muX, pred - muY
    normX, normY = np.sqrt((X0 ** 2).sum()), np.sqrt((Y0 ** 2).sum())
    X0, Y0 = X0 / normX, Y0 / normY
    U, s, Vt = np.linalg.svd(X0.T @ Y0)
    V = Vt.T
    R = V @ U.T
    if np.linalg.det(R) < 0:
        V[:, -1] *= -1
        s[-1] *= -1
        R = V @ U.T
    a = s.sum() * normX / normY
    aligned = a * pred @ R + (muX - a * muY @ R)
    p_mpjpe = np.linalg.norm(aligned - target, axis=1).mean()
    pr, tr = pred - pred[root], target - target[root]
    n_mpjpe = np.linalg.norm((pr * tr).sum() / (pr * pr).sum() * pr - tr, axis=1).mean()
    # The root is on its target in root-relative poses: PCK counts the other joints.
    d = np.delete(np.linalg.norm(pr - tr, axis=1), root)
    pck = 100.0 * (d <= 150).mean()
    auc = np.mean([100.0 * (d <= t).mean() for t in np.arange(0, 151, 5)])
    print(repr(p_mpjpe), repr(n_mpjpe), repr(pck), repr(auc))
)PY";

TEST(Mpjpe3d, ProcrustesScaledPckAndAucMatchANumpyImplementation) {
  if (std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 with numpy not found";
  torch::manual_seed(7);
  const int64_t samples = 5, joints = 17, root = 6;
  const auto target = torch::rand({samples, joints, 3}, torch::kDouble) * 1000.0 - 500.0 +
                      torch::tensor({1000.0, 2000.0, 900.0}, torch::kDouble);
  auto predicted = target.clone();
  // 1: rotated 30 degrees about an oblique axis, scaled by 1.1, moved, plus 10 mm of noise.
  const double c = std::cos(0.5236), s = std::sin(0.5236);
  const auto rotation =
      torch::tensor({c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0}, torch::kDouble).reshape({3, 3});
  predicted[1] = 1.1 * torch::matmul(target[1], rotation.t()) + 300.0 +
                 10.0 * torch::randn({joints, 3}, torch::kDouble);
  predicted[2] = target[2] + 80.0 * torch::randn({joints, 3}, torch::kDouble);
  // 3: mirrored through x (Procrustes must not undo a reflection), plus noise.
  predicted[3] = target[3] * torch::tensor({-1.0, 1.0, 1.0}, torch::kDouble) +
                 5.0 * torch::randn({joints, 3}, torch::kDouble);
  predicted[4][3][1] = kNaN;

  const auto dir = std::filesystem::temp_directory_path() / "mvpose_metrics_numpy";
  std::filesystem::create_directories(dir);
  {
    std::ofstream poses(dir / "poses.txt");
    poses.precision(17);
    for (const auto& tensor : {predicted, target}) {
      const auto flat = tensor.contiguous();
      for (int64_t i = 0; i < flat.numel(); ++i) poses << flat.data_ptr<double>()[i] << "\n";
    }
    std::ofstream(dir / "metrics.py") << kNumpyMetrics;
  }
  const std::string command = "/usr/bin/python3 " + (dir / "metrics.py").string() + " " +
                              (dir / "poses.txt").string() + " " + std::to_string(root) + " > " +
                              (dir / "expected.txt").string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::ifstream expected_file(dir / "expected.txt");
  const PoseErrors computed[] = {mpjpe_procrustes_per_sample(predicted, target),
                                 mpjpe_scaled_per_sample(predicted, target, root),
                                 pck3d_per_sample(predicted, target, root),
                                 auc3d_per_sample(predicted, target, root)};
  const char* names[] = {"P-MPJPE", "N-MPJPE", "PCK3D", "AUC"};
  for (int64_t b = 0; b < samples; ++b)
    for (int m = 0; m < 4; ++m) {
      std::string text;
      ASSERT_TRUE(expected_file >> text) << "numpy gave fewer values";
      const double expected = std::stod(text);
      const double value = computed[m].mean[b].item<double>();
      SCOPED_TRACE(std::string(names[m]) + ", sample " + std::to_string(b));
      if (std::isnan(expected)) {
        EXPECT_TRUE(std::isnan(value)) << value;
      } else {
        EXPECT_NEAR(value, expected, 1e-9 * std::max(1.0, std::abs(expected)));
      }
    }
  // What the cases mean: exact and similarity-moved predictions are aligned away, a reflection
  // is not.
  EXPECT_LT(computed[0].mean[0].item<double>(), 1e-9);
  EXPECT_LT(computed[0].mean[1].item<double>(), 20.0);
  EXPECT_GT(computed[0].mean[3].item<double>(), 100.0);
  EXPECT_DOUBLE_EQ(computed[2].mean[0].item<double>(), 100.0);
  EXPECT_DOUBLE_EQ(computed[3].mean[0].item<double>(), 100.0);
}

}  // namespace
}  // namespace mvpose::eval
