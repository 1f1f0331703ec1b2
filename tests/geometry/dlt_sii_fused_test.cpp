// The fused DLT-SII against the composite one (tensor operations, autograd's own backward) and
// against finite differences. Point counts are chosen so that both the SIMD packs and the
// one-point tail of the kernel run.

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>
#include <string>
#include <vector>

#include "dlt_test_support.h"
#include "geometry/dlt_sii_kernel.h"
#include "geometry/triangulation.h"

namespace mvpose::geometry {
namespace {

using namespace testing;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// A batch that touches every rule: noisy points, confidences in (0.2, 1.2], some views unused
// (confidence 0 with NaN coordinates and a NaN camera behind them, or a NaN confidence), points
// with one view (NaN), and one point whose rig has a degenerate camera in use (NaN).
struct Batch {
  torch::Tensor uv;           // [N, V, 2]
  torch::Tensor projections;  // [N, V, 3, 4]
  torch::Tensor confidences;  // [N, V]
};

Batch mixed_batch(int64_t n, int views, uint64_t seed) {
  const auto proj = to_tensor(h36m_like_rig(views));
  const auto world = box_points(n, seed);
  torch::manual_seed(seed + 1);
  Batch batch;
  batch.uv = project(world, proj) + 15 * torch::randn({n, views, 2}, torch::kDouble);
  batch.projections = expand_rig(proj, n);
  batch.confidences = torch::rand({n, views}, torch::kDouble) + 0.2;
  for (int64_t i = 0; i < n; i += 5) {  // an unused view holding garbage
    const int64_t v = i % views;
    batch.confidences[i][v] = 0.0;
    batch.uv[i][v].fill_(kNan);
    batch.projections[i][v].fill_(kNan);
  }
  for (int64_t i = 3; i < n; i += 11) batch.confidences[i][(i + 1) % views] = kNan;
  batch.confidences[1].narrow(0, 1, views - 1).zero_();  // one view left: NaN
  // Point 2 uses a camera whose third row repeats its first: no centre, NaN.
  batch.projections[2][0][2].narrow(0, 0, 3).copy_(batch.projections[2][0][0].narrow(0, 0, 3));
  return batch;
}

struct Solution {
  torch::Tensor world;
  std::vector<torch::Tensor> grads;  // points, projections, confidences
};

using Solver = torch::Tensor (*)(const torch::Tensor&, const torch::Tensor&, const torch::Tensor&,
                                 const DltOptions&);

// world and the gradients of sum(upstream * world over the finite points).
Solution solve(Solver solver, const Batch& batch, torch::ScalarType type, bool weighted,
               const DltOptions& options, const torch::Tensor& upstream) {
  auto uv = batch.uv.to(type).requires_grad_();
  auto projections = batch.projections.to(type).requires_grad_();
  auto confidences = batch.confidences.to(type).requires_grad_();
  Solution out;
  out.world = solver(uv, projections, weighted ? confidences : torch::Tensor(), options);
  const auto loss = (out.world.nan_to_num(0) * upstream.to(type)).sum();
  std::vector<torch::Tensor> inputs = {uv, projections};
  if (weighted) inputs.push_back(confidences);
  out.grads = torch::autograd::grad({loss}, inputs);
  return out;
}

void expect_close(const torch::Tensor& fused, const torch::Tensor& composite, double tolerance,
                  const std::string& what) {
  ASSERT_EQ(fused.sizes(), composite.sizes()) << what;
  // NaN exactly where the composite version has it; elsewhere close relative to the largest.
  EXPECT_TRUE(torch::equal(torch::isnan(fused), torch::isnan(composite))) << what;
  const auto a = fused.nan_to_num(0).to(torch::kDouble);
  const auto b = composite.nan_to_num(0).to(torch::kDouble);
  const double scale = std::max(b.abs().max().item<double>(), 1e-30);
  EXPECT_LE((a - b).abs().max().item<double>(), tolerance * scale) << what;
}

TEST(DltSiiFused, MatchesCompositeValuesAndGradients) {
  const int64_t n = 37;  // four packs of 8 floats (nine of 4 doubles) and a tail
  for (int views : {2, 4, 5}) {
    const auto batch = mixed_batch(n, views, 30 + views);
    torch::manual_seed(40);
    const auto upstream = torch::randn({n, 3}, torch::kDouble);
    for (auto type : {torch::kDouble, torch::kFloat})
      for (bool weighted : {true, false})
        for (bool condition : {true, false})
          for (int64_t iterations : {1, 2, 3}) {
            DltOptions options;
            options.iterations = iterations;
            options.condition = condition;
            // Without confidences every view is used: no garbage in those runs.
            Batch input = batch;
            if (!weighted) {
              input.uv = batch.uv.nan_to_num(0);
              input.projections = expand_rig(to_tensor(h36m_like_rig(views)), n);
            }
            const auto fused = solve(&dlt_sii_fused, input, type, weighted, options, upstream);
            const auto composite =
                solve(&dlt_sii_composite, input, type, weighted, options, upstream);
            const std::string tag =
                std::string(type == torch::kDouble ? "float64" : "float32") +
                " V=" + std::to_string(views) + (weighted ? " weighted" : " unweighted") +
                (condition ? " conditioned" : " raw") + " T=" + std::to_string(iterations);
            // float32 without conditioning is ill-posed (entries of A from 1 to 1e7, errors of
            // metres): two implementations agree there only as far as rounding lets them, so that
            // path is compared in float64 alone.
            if (type == torch::kFloat && !condition) continue;
            const double tolerance = type == torch::kDouble ? 1e-9 : 2e-4;
            expect_close(fused.world, composite.world, tolerance, "world " + tag);
            const char* names[] = {"points", "projections", "confidences"};
            // With two views the confidences barely move the point (their gradient is ~1e-6 of
            // the others'), and both versions' values there are rounding.
            const size_t compared = views == 2 ? 2 : fused.grads.size();
            for (size_t g = 0; g < compared; ++g)
              expect_close(fused.grads[g], composite.grads[g], tolerance,
                           std::string("d/d ") + names[g] + " " + tag);
          }
  }
}

TEST(DltSiiFused, GradientsMatchFiniteDifferences) {
  // Both implementations against central differences, in float64. Confidences are perturbed
  // only on points whose views are all used (a confidence of 0 switches its view off: not
  // differentiable there); points and cameras also on point 0, whose unused view holds garbage.
  for (int views : {3, 4}) {
    const auto batch = mixed_batch(11, views, 50);
    auto usable = (batch.confidences > 0).all(1);
    usable[2] = false;  // its degenerate camera makes it NaN
    const auto all_used = usable.nonzero().view(-1);
    const auto rows =
        views > 2 ? torch::cat({torch::zeros({1}, all_used.options()), all_used}) : all_used;
    ASSERT_GE(all_used.numel(), 4);
    const auto pick = [](const torch::Tensor& t, const torch::Tensor& rows) {
      return t.index_select(0, rows).nan_to_num(0);
    };
    const auto uv = pick(batch.uv, rows), projections = pick(batch.projections, rows);
    const auto confidences = pick(batch.confidences, rows);
    const auto uv_used = pick(batch.uv, all_used), p_used = pick(batch.projections, all_used);
    for (Solver solver : {&dlt_sii_fused, &dlt_sii_composite})
      for (bool condition : {true, false}) {
        DltOptions options;
        options.condition = condition;
        const std::string tag = std::string(solver == &dlt_sii_fused ? " fused" : " composite") +
                                (condition ? " conditioned" : " raw") +
                                " V=" + std::to_string(views);
        expect_gradient_matches(
            [&](const torch::Tensor& x) { return solver(x, projections, confidences, options); },
            uv, 1e-7, 1e-5, "points" + tag);
        expect_gradient_matches(
            [&](const torch::Tensor& x) { return solver(uv, x, confidences, options); },
            projections, 1e-7, 1e-5, "projections" + tag);
        expect_gradient_matches(
            [&](const torch::Tensor& x) { return solver(uv_used, p_used, x, options); },
            pick(batch.confidences, all_used), 1e-7, 1e-5, "confidences" + tag);
      }
  }
}

TEST(DltSiiFused, NanPointsAndUnusedViewsGetExactlyZeroGradient) {
  const auto batch = mixed_batch(16, 4, 60);
  const auto upstream = torch::ones({16, 3}, torch::kDouble);
  const auto fused = solve(&dlt_sii_fused, batch, torch::kDouble, true, {}, upstream);
  EXPECT_TRUE(torch::isnan(fused.world[1]).all().item<bool>());  // one view
  EXPECT_TRUE(torch::isnan(fused.world[2]).all().item<bool>());  // a degenerate camera
  for (const auto& grad : fused.grads) {
    EXPECT_TRUE(torch::isfinite(grad).all().item<bool>());
    EXPECT_EQ(grad.narrow(0, 1, 2).abs().sum().item<double>(), 0.0);
  }
  // Unused views: point 0's view 0 (confidence 0, NaN inputs), point 3's view 0 (NaN confidence).
  EXPECT_EQ(fused.grads[0][0][0].abs().sum().item<double>(), 0.0);
  EXPECT_EQ(fused.grads[1][0][0].abs().sum().item<double>(), 0.0);
  EXPECT_EQ(fused.grads[2][3][0].item<double>(), 0.0);
  EXPECT_GT(fused.grads[0][0][1].abs().sum().item<double>(), 0.0);
}

TEST(DltSiiFused, PointsGradientAloneEqualsTheOneWithEverything) {
  // With only the points requiring a gradient the kernel skips the cameras' and confidences'
  // adjoints; the points' must not change by a bit.
  const auto batch = mixed_batch(21, 4, 65);
  const auto upstream = torch::randn({21, 3}, torch::kDouble);
  const auto everything = solve(&dlt_sii_fused, batch, torch::kFloat, true, {}, upstream);
  auto uv = batch.uv.to(torch::kFloat).requires_grad_();
  const auto world =
      dlt_sii_fused(uv, batch.projections.to(torch::kFloat), batch.confidences.to(torch::kFloat));
  const auto alone =
      torch::autograd::grad({(world.nan_to_num(0) * upstream.to(torch::kFloat)).sum()}, {uv})[0];
  EXPECT_TRUE(torch::equal(alone, everything.grads[0]));
}

TEST(DltSiiFused, SameBitsWhateverTheThreadsAndBatchShape) {
  // A point's result depends on nothing but its own inputs: not on the thread count, on where
  // a task boundary falls, or on whether it is solved in a pack or alone.
  const int64_t n = 2051;
  const auto batch = mixed_batch(n, 4, 70);
  const auto uv = batch.uv.to(torch::kFloat), p = batch.projections.to(torch::kFloat);
  const auto w = batch.confidences.to(torch::kFloat);
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto one = dlt_sii_fused(uv, p, w);
  at::set_num_threads(2);
  const auto two = dlt_sii_fused(uv, p, w);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one.nan_to_num(0), two.nan_to_num(0)));
  for (int64_t i : {0, 7, 2050}) {
    const auto alone = dlt_sii_fused(uv.narrow(0, i, 1), p.narrow(0, i, 1), w.narrow(0, i, 1));
    EXPECT_TRUE(torch::equal(alone[0].nan_to_num(0), one[i].nan_to_num(0))) << "point " << i;
  }
}

TEST(DltSiiFused, IsWhatDltSiiRunsOnCpu) {
  const auto batch = mixed_batch(9, 4, 80);
  EXPECT_TRUE(
      torch::equal(dlt_sii(batch.uv, batch.projections, batch.confidences).nan_to_num(0),
                   dlt_sii_fused(batch.uv, batch.projections, batch.confidences).nan_to_num(0)));
  // Leading dimensions and mixed dtypes behave as in the composite version.
  const auto uv = batch.uv.to(torch::kFloat).view({3, 3, 4, 2});
  const auto p = batch.projections.view({3, 3, 4, 3, 4});
  const auto w = batch.confidences.view({3, 3, 4});
  const auto fused = dlt_sii_fused(uv, p, w);
  EXPECT_EQ(fused.sizes(), (std::vector<int64_t>{3, 3, 3}));
  EXPECT_EQ(fused.scalar_type(), torch::kFloat);
  expect_close(fused, dlt_sii_composite(uv, p, w), 2e-4, "leading dims");
}

TEST(DltSiiFused, RefusesOtherDevicesAndBadShapes) {
  const auto p = torch::zeros({5, 4, 3, 4});
  EXPECT_THROW(dlt_sii_fused(torch::zeros({5, 3, 2}), p), Error);
  EXPECT_THROW(dlt_sii_fused(torch::zeros({5, 4, 2}, torch::kInt), p), Error);
  DltOptions bad;
  bad.iterations = 0;
  EXPECT_THROW(dlt_sii_fused(torch::zeros({5, 4, 2}), p, {}, bad), Error);
}

TEST(DltSiiFused, CountsItsArithmetic) {
  // The benchmark's floor divides these counts by the machine's rate: they must grow with the
  // views and iterations as the algorithm does (per view: the camera centre, two rows and
  // their products; per iteration: two triangular solves and a normalisation).
  const auto four = kernel::dlt_sii_flops(4, 2, true);
  const auto five = kernel::dlt_sii_flops(5, 2, true);
  const auto three_iterations = kernel::dlt_sii_flops(4, 3, true);
  EXPECT_GT(four.forward, 300);
  EXPECT_GT(four.backward, four.forward);
  EXPECT_GT(five.forward - four.forward, 50);
  const int64_t per_iteration = three_iterations.forward - four.forward;
  // L y = x (10 multiply-adds and 4 multiplies ≈ 16), Lᵀ z = y (16), |z| and the scaling (12).
  EXPECT_GE(per_iteration, 30);
  EXPECT_LE(per_iteration, 60);
  EXPECT_GT(kernel::dlt_sii_flops(4, 2, false).forward, 0);
}

}  // namespace
}  // namespace mvpose::geometry
