#include "models/ftl.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/error.h"
#include "test_cameras.h"

namespace mvpose::models {
namespace {

using testing::look_at_camera;

const auto kF64 = torch::kFloat64;

double max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

FtlOptions pseudo_inverse_options(FtlNormalisation normalisation, FtlLayout layout) {
  FtlOptions options;
  options.transform = FtlTransform::kPseudoInverse;
  options.normalisation = normalisation;
  options.layout = layout;
  return options;
}

TEST(DecomposeProjection, RecoversTheFactorsWhateverTheScaleAndSignOfP) {
  const auto camera = look_at_camera(0.7, 0.3, 4500.0, 64);
  for (double scale : {1.0, -2.5, 1e-4}) {
    const auto factors = decompose_projection((camera.proj() * scale).unsqueeze(0));
    EXPECT_LT(max_diff(factors.k[0], camera.k), 1e-9) << scale;
    EXPECT_LT(max_diff(factors.r[0], camera.r), 1e-12) << scale;
    EXPECT_LT(max_diff(factors.t[0], camera.t), 1e-8) << scale;
  }
}

TEST(Ftl, PseudoInverseLiftThenProjectIsTheIdentityOnAnyViewFeatures) {
  // P P⁺ = I₃ for a full-row-rank P, so FTL(FTL(z | P⁺) | P) = z for every 3-vector point.
  const auto proj = torch::stack(
      {look_at_camera(0.1, 0.2, 4000, 64).proj(), look_at_camera(2.0, 0.5, 5000, 64).proj()});
  const auto z = torch::randn({2, 12, 2, 3}, kF64);
  for (auto normalisation : {FtlNormalisation::kFrobenius, FtlNormalisation::kIntrinsics}) {
    for (auto layout : {FtlLayout::kPerPosition, FtlLayout::kFlattened}) {
      const auto options = pseudo_inverse_options(normalisation, layout);
      const auto world = ftl_to_world(z, proj, options);
      EXPECT_EQ(world.sizes(), torch::IntArrayRef({2, 16, 2, 3}));
      EXPECT_LT(max_diff(ftl_to_view(world, proj, options), z), 1e-10);
    }
  }
}

TEST(Ftl, PseudoInverseProjectThenLiftKeepsExactlyTheRowSpaceOfP) {
  // P⁺ P is the orthogonal projector onto the row space of P: world points w = Pᵀ y come back
  // unchanged, the camera centre (the null space, P C = 0) goes to zero.
  const auto camera = look_at_camera(0.4, 0.1, 4000, 64);
  const auto proj = camera.proj().unsqueeze(0);
  const auto options =
      pseudo_inverse_options(FtlNormalisation::kFrobenius, FtlLayout::kPerPosition);
  // The normalised P, computed here from its definition: world in metres, unit Frobenius norm.
  auto a = torch::cat({proj.slice(2, 0, 3), proj.slice(2, 3, 4) * 1e-3}, 2);
  a = a / a.norm();
  EXPECT_LT(max_diff(ftl_matrices(proj, options).view_from_world, a), 1e-12);
  EXPECT_LT(max_diff(ftl_matrices(proj, options).world_from_view, at::linalg_pinv(a)), 1e-9);

  const auto y = torch::randn({1, 3, 5}, kF64);
  const auto w = torch::matmul(a.transpose(1, 2), y);  // [1, 4, 5]: 5 points in the row space
  const auto w_map = w.transpose(1, 2).reshape({1, 20, 1, 1});  // per-position quadruplets
  const auto back = ftl_to_world(ftl_to_view(w_map, proj, options), proj, options);
  EXPECT_LT(max_diff(back, w_map), 1e-10);

  auto centre = torch::cat({-torch::matmul(camera.r.t(), camera.t) * 1e-3, torch::ones({1}, kF64)})
                    .view({1, 4, 1, 1});
  EXPECT_LT(ftl_to_view(centre, proj, options).abs().max().item<double>(), 1e-12);
}

TEST(Ftl, RotationPreservesEveryPointsNormAndIsInvertible) {
  const auto proj = torch::stack(
      {look_at_camera(0.3, 0.2, 4000, 64).proj(), look_at_camera(-1.0, 0.6, 3000, 64).proj()});
  const auto z = torch::randn({2, 9, 3, 2}, kF64);
  for (auto layout : {FtlLayout::kPerPosition, FtlLayout::kFlattened}) {
    FtlOptions options;
    options.layout = layout;
    const auto world = ftl_to_world(z, proj, options);
    ASSERT_EQ(world.sizes(), z.sizes());
    const auto points_norm = [&](const torch::Tensor& x) {
      return layout == FtlLayout::kPerPosition ? x.view({2, 3, 3, 3, 2}).norm(2, 2)
                                               : x.reshape({2, -1, 3}).norm(2, 2);
    };
    EXPECT_LT(max_diff(points_norm(world), points_norm(z)), 1e-12);
    EXPECT_LT(max_diff(ftl_to_view(world, proj, options), z), 1e-12);
  }
}

TEST(Ftl, RotationOfOneTripletIsRTransposedTimesIt) {
  const auto camera = look_at_camera(1.1, 0.4, 4000, 64);
  const auto z = torch::tensor({1.0, -2.0, 0.5}, kF64);
  const auto world = ftl_to_world(z.view({1, 3, 1, 1}), camera.proj().unsqueeze(0), FtlOptions{});
  EXPECT_LT(max_diff(world.view({3}), torch::matmul(camera.r.t(), z)), 1e-12);
}

TEST(Ftl, LayoutsCutPointsFromChannelsOrFromTheFlattenedMap) {
  // A map of C = 3 channels over 1 x 2 positions, value = 10 c + s; the matrix sums a point's
  // coordinates into its first one, so the output reveals which values formed each point.
  const auto x = torch::tensor({0.0, 1.0, 10.0, 11.0, 20.0, 21.0}, kF64).view({1, 3, 1, 2});
  const auto sum_first =
      torch::tensor({1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}, kF64).view({1, 3, 3});
  // Per position: points (0, 10, 20) and (1, 11, 21).
  const auto per_position = ftl_apply(x, sum_first, FtlLayout::kPerPosition);
  EXPECT_DOUBLE_EQ(per_position[0][0][0][0].item<double>(), 30.0);
  EXPECT_DOUBLE_EQ(per_position[0][0][0][1].item<double>(), 33.0);
  // Flattened (memory order 0, 1, 10, 11, 20, 21): points (0, 1, 10) and (11, 20, 21).
  const auto flattened = ftl_apply(x, sum_first, FtlLayout::kFlattened);
  EXPECT_DOUBLE_EQ(flattened.view({6})[0].item<double>(), 11.0);
  EXPECT_DOUBLE_EQ(flattened.view({6})[3].item<double>(), 52.0);
}

TEST(Ftl, DecodingInAnotherCameraAppliesTheRelativeRotation) {
  // A code made from camera a and decoded with camera b (which need not have been seen) is
  // R_b R_aᵀ z: the FTL carries the geometry between any two cameras.
  const auto a = look_at_camera(0.2, 0.1, 4000, 64), b = look_at_camera(2.5, 0.7, 2500, 128);
  const auto z = torch::randn({1, 6, 2, 2}, kF64);
  const auto code = ftl_to_world(z, a.proj().unsqueeze(0), FtlOptions{});
  const auto in_b = ftl_to_view(code, b.proj().unsqueeze(0), FtlOptions{});
  const auto relative = torch::matmul(b.r, a.r.t());
  const auto expected = torch::einsum("ij,pjhw->pihw", {relative, z.view({2, 3, 2, 2})});
  EXPECT_LT(max_diff(in_b, expected.reshape({1, 6, 2, 2})), 1e-12);
}

TEST(Ftl, GradientsMatchFiniteDifferences) {
  const auto proj = torch::stack({look_at_camera(0.5, 0.3, 4000, 64).proj()});
  for (auto transform : {FtlTransform::kRotation, FtlTransform::kPseudoInverse}) {
    FtlOptions options;
    options.transform = transform;
    const auto z = torch::randn({1, 6, 2, 2}, kF64).requires_grad_();
    const auto p = proj.clone().requires_grad_();
    const auto weights = torch::randn({1, ftl_world_channels(6, options), 2, 2}, kF64);
    auto loss = [&](const torch::Tensor& zz, const torch::Tensor& pp) {
      return (ftl_to_world(zz, pp, options) * weights).sum();
    };
    loss(z, p).backward();
    ASSERT_TRUE(z.grad().defined() && p.grad().defined());
    torch::NoGradGuard no_grad;
    const double eps = 1e-6;
    for (int64_t i : {0, 7, 23}) {  // features
      auto plus = z.detach().clone(), minus = z.detach().clone();
      plus.view({-1})[i] += eps;
      minus.view({-1})[i] -= eps;
      const double numeric =
          (loss(plus, p).item<double>() - loss(minus, p).item<double>()) / (2 * eps);
      EXPECT_NEAR(z.grad().view({-1})[i].item<double>(), numeric, 1e-6);
    }
    for (int64_t i : {0, 5, 11}) {  // camera entries, relative step (P spans 1 to 1e6)
      auto plus = p.detach().clone(), minus = p.detach().clone();
      const double h = eps * std::max(1.0, std::abs(p.view({-1})[i].item<double>()));
      plus.view({-1})[i] += h;
      minus.view({-1})[i] -= h;
      const double numeric =
          (loss(z, plus).item<double>() - loss(z, minus).item<double>()) / (2 * h);
      EXPECT_NEAR(p.grad().view({-1})[i].item<double>(), numeric,
                  1e-5 * std::max(1.0, std::abs(numeric)));
    }
  }
}

TEST(Ftl, ChannelCountsThatDoNotSplitIntoPointsAreErrors) {
  FtlOptions options;
  EXPECT_THROW(check_ftl_channels(10, 8, 8, options, "model.channels"), Error);
  options.layout = FtlLayout::kFlattened;
  EXPECT_NO_THROW(check_ftl_channels(10, 3, 1, options, "model.channels"));
  EXPECT_THROW(check_ftl_channels(10, 2, 2, options, "model.channels"), Error);
  options.transform = FtlTransform::kPseudoInverse;
  EXPECT_THROW(check_ftl_channels(10, 3, 1, options, "model.channels"), Error);
  EXPECT_THROW(
      ftl_apply(torch::zeros({1, 10, 2, 2}), torch::eye(3).unsqueeze(0), FtlLayout::kPerPosition),
      Error);
}

}  // namespace
}  // namespace mvpose::models
