// The fused DLT-SII against the composite one (tensor operations, autograd's own backward) and
// against finite differences. Point counts are chosen so that both the SIMD packs and the
// one-point tail of the kernel run.

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>
#include <stdexcept>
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
  // Every width of pack the kernel solves in (two registers, halving to 32 bytes) and a tail, with
  // AVX2 and with AVX-512.
  const int64_t n = 63;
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
  // A point's result and gradients depend on nothing but its own inputs: not on the thread
  // count, on where a task boundary falls, or on whether it is solved in a pack or alone.
  const int64_t n = 2051;
  const auto batch = mixed_batch(n, 4, 70);
  const auto uv = batch.uv.to(torch::kFloat), p = batch.projections.to(torch::kFloat);
  const auto w = batch.confidences.to(torch::kFloat);
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto one = dlt_sii_fused(uv, p, w);
  torch::manual_seed(71);
  const auto upstream = torch::randn({n, 3}, torch::kDouble);
  const auto one_with_gradients = solve(&dlt_sii_fused, batch, torch::kFloat, true, {}, upstream);
  at::set_num_threads(2);
  const auto two = dlt_sii_fused(uv, p, w);
  const auto two_with_gradients = solve(&dlt_sii_fused, batch, torch::kFloat, true, {}, upstream);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one.nan_to_num(0), two.nan_to_num(0)));
  for (size_t g = 0; g < one_with_gradients.grads.size(); ++g)
    EXPECT_TRUE(torch::equal(one_with_gradients.grads[g], two_with_gradients.grads[g]))
        << "gradient " << g;
  for (int64_t i : {0, 7, 2050}) {
    const auto alone = dlt_sii_fused(uv.narrow(0, i, 1), p.narrow(0, i, 1), w.narrow(0, i, 1));
    EXPECT_TRUE(torch::equal(alone[0].nan_to_num(0), one[i].nan_to_num(0))) << "point " << i;
  }
}

// Frames of joints as MultiViewPose triangulates them: each frame's own rig (the H36M-like one,
// moved a little), its cameras expanded over the frame's joints (stride 0). Views unused by some
// joints (confidence 0 and NaN coordinates, or a NaN confidence), one frame whose view 1 is off
// for every joint behind a NaN camera, and one frame with a degenerate camera in use (NaN).
struct Frames {
  torch::Tensor uv;           // [B, K, V, 2]
  torch::Tensor rigs;         // [B, V, 3, 4]
  torch::Tensor confidences;  // [B, K, V]
};

Frames frames(int64_t b, int64_t k, uint64_t seed) {
  const auto base = to_tensor(h36m_like_rig(4));
  torch::manual_seed(seed);
  Frames f;
  f.rigs = base.unsqueeze(0) * (1 + 1e-3 * torch::randn({b, 4, 3, 4}, torch::kDouble));
  const auto world = box_points(b * k, seed + 1).view({b, k, 3});
  const auto h = torch::einsum(
      "bvij,bkj->bkvi", {f.rigs, torch::cat({world, torch::ones({b, k, 1}, world.options())}, 2)});
  f.uv = h.narrow(3, 0, 2) / h.narrow(3, 2, 1) + 10 * torch::randn({b, k, 4, 2}, torch::kDouble);
  f.confidences = torch::rand({b, k, 4}, torch::kDouble) + 0.2;
  for (int64_t j = 0; j < k; j += 3) {
    f.confidences[0][j][j % 4] = 0.0;
    f.uv[0][j][j % 4].fill_(kNan);
  }
  f.confidences[3][5][2] = kNan;
  f.rigs[1][1].fill_(kNan);
  f.confidences[1].select(1, 1).zero_();
  f.uv[1].select(1, 1).fill_(kNan);
  f.rigs[2][0][2].narrow(0, 0, 3).copy_(f.rigs[2][0][0].narrow(0, 0, 3));
  return f;
}

TEST(DltSiiFused, CamerasSharedByJointsGiveTheSameBitsAsCopies) {
  // Expanded cameras are passed to the kernel once per frame (their centres and frame found once
  // per pack); copied ones once per point. A point's result must not depend on which.
  const int64_t b = 6, k = 17;  // packs that straddle frames, and some that do not
  const auto f = frames(b, k, 90);
  torch::manual_seed(91);
  const auto upstream = torch::randn({b, k, 3}, torch::kDouble);
  for (auto type : {torch::kDouble, torch::kFloat})
    for (bool weighted : {true, false}) {
      // Without confidences every view is used: frames 0 and 1 get finite inputs there.
      const auto uv = (weighted ? f.uv : f.uv.nan_to_num(0)).to(type);
      auto rigs = f.rigs.to(type);
      if (!weighted) rigs[1][1].copy_(rigs[0][1]);
      const auto confidences = weighted ? f.confidences.to(type) : torch::Tensor();
      const auto shared = rigs.unsqueeze(1).expand({b, k, 4, 3, 4});
      const std::string tag = std::string(type == torch::kDouble ? "float64" : "float32") +
                              (weighted ? " weighted" : " unweighted");
      const auto solve_with = [&](const torch::Tensor& cameras) {
        auto x = uv.clone().requires_grad_();
        auto w = weighted ? confidences.clone().requires_grad_() : torch::Tensor();
        const auto world = dlt_sii_fused(x, cameras, w);
        std::vector<torch::Tensor> inputs = {x};
        if (weighted) inputs.push_back(w);
        auto grads =
            torch::autograd::grad({(world.nan_to_num(0) * upstream.to(type)).sum()}, inputs);
        grads.insert(grads.begin(), world.detach());
        return grads;
      };
      const auto by_frame = solve_with(shared);
      const auto by_point = solve_with(shared.contiguous());
      ASSERT_EQ(by_frame.size(), by_point.size());
      for (size_t i = 0; i < by_frame.size(); ++i)
        EXPECT_TRUE(torch::equal(by_frame[i].nan_to_num(0), by_point[i].nan_to_num(0)))
            << tag << " output " << i;
      EXPECT_TRUE(torch::isnan(by_frame[0][2]).all().item<bool>()) << tag;  // degenerate camera
      EXPECT_TRUE(torch::isfinite(by_frame[0][1]).all().item<bool>()) << tag;
      // One rig for every point of the batch.
      const auto one_rig = rigs[3].expand({b, k, 4, 3, 4});
      EXPECT_TRUE(torch::equal(solve_with(one_rig)[0], solve_with(one_rig.contiguous())[0]))
          << tag << " one rig";
    }
  // Cameras that need a gradient go per point; autograd sums it over the expanded joints.
  auto rigs = f.rigs.narrow(0, 3, 3).clone().requires_grad_();
  const auto uv = f.uv.narrow(0, 3, 3), w = f.confidences.narrow(0, 3, 3);
  const auto gradient = [&](Solver solver) {
    const auto world = solver(uv, rigs.unsqueeze(1).expand({3, k, 4, 3, 4}), w, DltOptions{});
    return torch::autograd::grad({(world * upstream.narrow(0, 3, 3)).sum()}, {rigs})[0];
  };
  expect_close(gradient(&dlt_sii_fused), gradient(&dlt_sii_composite), 1e-9, "d/d shared cameras");
}

template <typename T>
std::vector<torch::Tensor> kernel_run(const Batch& batch, bool weighted, bool shared,
                                      kernel::Isa isa) {
  const torch::ScalarType type = c10::CppTypeToScalarType<T>::value;
  const torch::Tensor uv = batch.uv.to(type).contiguous();
  // Shared: point 4's cameras (no garbage there) for every point.
  const torch::Tensor p =
      (shared ? batch.projections.narrow(0, 4, 1) : batch.projections).to(type).contiguous();
  const torch::Tensor w = batch.confidences.to(type).contiguous();
  const int64_t n = uv.size(0), views = uv.size(1);
  kernel::DltProblem<T> problem;
  problem.points = uv.data_ptr<T>();
  problem.projections = p.data_ptr<T>();
  problem.points_per_rig = shared ? n : 1;
  problem.confidences = weighted ? w.data_ptr<T>() : nullptr;
  problem.views = views;
  torch::Tensor world = torch::empty({n, 3}, uv.options());
  kernel::dlt_sii_forward(problem, 0, n, world.data_ptr<T>(), isa);
  torch::manual_seed(96);
  const torch::Tensor upstream = torch::randn({n, 3}, uv.options());
  torch::Tensor grad_points = torch::empty_like(uv), grad_projections = torch::empty_like(p),
                grad_weights = torch::empty_like(w);
  // Camera gradients are per point: not of shared cameras.
  kernel::DltGradients<T> gradients{grad_points.data_ptr<T>(),
                                    shared ? nullptr : grad_projections.data_ptr<T>(),
                                    weighted ? grad_weights.data_ptr<T>() : nullptr};
  kernel::dlt_sii_backward(problem, upstream.data_ptr<T>(), 0, n, gradients, isa);
  std::vector<torch::Tensor> out = {world, grad_points};
  if (!shared) out.push_back(grad_projections);
  if (weighted) out.push_back(grad_weights);
  return out;
}

template <typename T>
void expect_same_bits_on_every_isa(const Batch& batch) {
  const auto& isas = kernel::supported_isas();
  for (bool weighted : {true, false})
    for (bool shared : {true, false}) {
      const auto reference = kernel_run<T>(batch, weighted, shared, isas.front());
      for (auto isa : isas) {
        const auto other = kernel_run<T>(batch, weighted, shared, isa);
        for (size_t i = 0; i < reference.size(); ++i)
          EXPECT_TRUE(torch::equal(other[i].nan_to_num(0), reference[i].nan_to_num(0)))
              << kernel::isa_name(isa) << (weighted ? " weighted" : "") << (shared ? " shared" : "")
              << " output " << i << " " << sizeof(T) * 8 << " bit";
      }
    }
}

TEST(DltSiiFused, EveryInstructionSetGivesTheSameBits) {
  const auto& isas = kernel::supported_isas();
  ASSERT_EQ(isas.front(), kernel::Isa::kBaseline);
  EXPECT_EQ(kernel::fastest_isa(), isas.back());
  if (isas.size() < 2) GTEST_SKIP() << "this build or CPU runs the portable kernel only";
  // 2, 4 and 5 views: rows of points and cameras that are whole registers, half registers
  // (moved as blocks of them) or neither (moved entry by entry), in float and double.
  for (const int64_t views : {2, 5}) {
    const auto other_views = mixed_batch(63, views, 95);
    expect_same_bits_on_every_isa<float>(other_views);
    expect_same_bits_on_every_isa<double>(other_views);
  }
  auto batch = mixed_batch(63, 4, 95);
  expect_same_bits_on_every_isa<float>(batch);
  expect_same_bits_on_every_isa<double>(batch);
  // Every view used (no garbage to ignore), as without confidences.
  batch.uv = batch.uv.nan_to_num(0);
  batch.projections = expand_rig(to_tensor(h36m_like_rig(4)), 63);
  expect_same_bits_on_every_isa<float>(batch);
}

TEST(DltSiiFused, KernelRefusesCameraGradientsOfSharedCameras) {
  std::vector<float> uv(2 * 4 * 2, 1), p(4 * 12, 1), upstream(6, 1), grad_uv(16), grad_p(96);
  kernel::DltProblem<float> problem;
  problem.points = uv.data();
  problem.projections = p.data();
  problem.points_per_rig = 2;
  problem.views = 4;
  EXPECT_THROW(kernel::dlt_sii_backward(problem, upstream.data(), 0, 2,
                                        kernel::DltGradients<float>{grad_uv.data(), grad_p.data()}),
               std::invalid_argument);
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
  // A point of a shared rig skips its cameras' centres and frame; of the divisions and square
  // roots (counted apart, the floor takes them at their own rate) it keeps the rows', the
  // factorisation's and the iterations'.
  const auto own = kernel::dlt_sii_flops(4, 2, false, false, false);
  const auto shared = kernel::dlt_sii_flops(4, 2, false, false, true);
  EXPECT_LT(shared.forward, own.forward - 4 * 30);
  EXPECT_LT(shared.forward_slow, own.forward_slow);
  // Reciprocal roots (a root and a division each): two rows per view, four in the
  // factorisation, one per iteration; and the final division: 2·2·4 + 2·4 + 2·2 + 1 = 29.
  EXPECT_EQ(shared.forward_slow, 29);
  EXPECT_GT(shared.backward_slow, shared.forward_slow);
  EXPECT_LT(shared.backward_slow, shared.backward / 10);
}

}  // namespace
}  // namespace mvpose::geometry
