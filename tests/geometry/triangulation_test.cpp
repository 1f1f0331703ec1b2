#include "geometry/triangulation.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/config.h"
#include "core/error.h"
#include "core/options.h"
#include "dlt_test_support.h"

namespace mvpose::geometry {
namespace {

using namespace testing;

// The conditioned DLT of triangulation.cpp, rebuilt per point with Eigen and solved by
// JacobiSVD: centroid c and mean distance s of the used camera centres, rows of A in the frame
// x = c + s x', scaled to unit length, times the confidence.
Eigen::Vector3d reference_dlt(const std::vector<Projection>& rig,
                              const std::vector<Eigen::Vector2d>& uv,
                              const std::vector<double>& weight, bool condition) {
  std::vector<int> used;
  for (size_t v = 0; v < rig.size(); ++v)
    if (weight[v] > 0) used.push_back(static_cast<int>(v));
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double s = 1;
  if (condition) {
    std::vector<Eigen::Vector3d> centres;
    for (int v : used) centres.push_back(-rig[v].leftCols<3>().inverse() * rig[v].col(3));
    for (const auto& centre : centres) c += centre / centres.size();
    s = 0;
    for (const auto& centre : centres) s += (centre - c).norm() / centres.size();
  }
  Eigen::Matrix4d normalise = Eigen::Matrix4d::Identity();
  normalise.topLeftCorner<3, 3>() *= s;
  normalise.topRightCorner<3, 1>() = c;
  Eigen::MatrixXd a(2 * used.size(), 4);
  for (size_t k = 0; k < used.size(); ++k) {
    const int v = used[k];
    const Projection p = rig[v] * normalise;
    for (int j = 0; j < 2; ++j) {
      Eigen::RowVector4d row = uv[v](j) * p.row(2) - p.row(j);
      if (condition) row.normalize();
      a.row(2 * k + j) = weight[v] * row;
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  return c + s * x.head<3>() / x(3);
}

TEST(DltSii, ExactWithoutNoiseInFloat32AndFloat64) {
  // Without noise both methods give the point back to 1e-3 mm, median and worst case of 500
  // points, in float32 and float64. Exceptions, both limits of the methods rather than of the
  // conditioning: float64 SVD is exact to 1e-6 mm (SII with T = 2 stops at its convergence,
  // ~1e-4 mm), and LAPACK's float32 SVD has a worst case of a few 1e-3 mm.
  const auto proj = to_tensor(h36m_like_rig());
  const auto world = box_points(500, 1);
  const auto uv = project(world, proj);
  const auto p = expand_rig(proj, world.size(0));
  for (auto type : {torch::kDouble, torch::kFloat}) {
    for (int method = 0; method < 2; ++method) {
      const auto estimate =
          method == 0 ? dlt_sii(uv.to(type), p.to(type)) : dlt_svd(uv.to(type), p.to(type));
      const auto error = errors(estimate, world);
      const std::string what = std::string(method == 0 ? "sii " : "svd ") + c10::toString(type);
      const bool float64 = type == torch::kDouble;
      const double worst = method == 0 ? 1e-3 : float64 ? 1e-6 : 5e-3;
      EXPECT_LT(median_of(error), std::min(worst, 1e-3)) << what;
      EXPECT_LT(error.max().item<double>(), worst) << what;
    }
  }
}

// N box points seen by the H36M-like rig with Gaussian pixel noise of `noise_px`.
struct NoisyViews {
  torch::Tensor proj;   // [4, 3, 4]
  torch::Tensor world;  // [N, 3]
  torch::Tensor uv;     // [N, 4, 2]
  torch::Tensor p;      // [N, 4, 3, 4]
};
NoisyViews noisy_views(int64_t n, uint64_t point_seed, double noise_px, uint64_t noise_seed) {
  NoisyViews views;
  views.proj = to_tensor(h36m_like_rig());
  views.world = box_points(n, point_seed);
  torch::manual_seed(noise_seed);
  views.uv = project(views.world, views.proj) + noise_px * torch::randn({n, 4, 2}, torch::kDouble);
  views.p = expand_rig(views.proj, n);
  return views;
}

TEST(DltSii, MatchesFloat64SvdUnderNoiseInFloat32) {
  // The criterion: T = 2 in float32 is within 1% of the 3D error the float64 SVD itself makes.
  const auto proj = to_tensor(h36m_like_rig());
  const int64_t n = 500;
  const auto world = box_points(n, 2);
  const auto p = expand_rig(proj, n);
  const auto clean = project(world, proj);
  for (double noise : {0.0, 5.0, 10.0, 30.0, 50.0, 70.0}) {
    torch::manual_seed(static_cast<uint64_t>(100 + noise));
    const auto uv = clean + noise * torch::randn_like(clean);
    const auto svd = dlt_svd(uv, p);
    const auto sii = dlt_sii(uv.to(torch::kFloat), p.to(torch::kFloat));
    const double svd_error = median_of(errors(svd, world));
    const double sii_error = median_of(errors(sii, world));
    const double gap = median_of(errors(sii, svd));
    if (noise == 0) {
      EXPECT_LT(gap, 1e-3) << "zero noise";
    } else {
      EXPECT_LT(gap, 0.01 * svd_error) << noise << " px: SVD error " << svd_error;
      EXPECT_NEAR(sii_error / svd_error, 1.0, 0.01) << noise << " px";
    }
  }
}

TEST(DltSii, OneIterationIsWorseThanTwoAtHighNoise) {
  // Algorithm 1 converges geometrically: T = 1 leaves a visible gap at 70 px, T = 3 closes it.
  const auto [proj, world, uv, p] = noisy_views(300, 3, 70.0, 4);
  const auto svd = dlt_svd(uv, p);
  DltOptions options;
  double previous = std::numeric_limits<double>::infinity();
  for (int64_t t = 1; t <= 3; ++t) {
    options.iterations = t;
    const double gap = median_of(errors(dlt_sii(uv, p, {}, options), svd));
    EXPECT_LT(gap, previous) << "T = " << t;
    previous = gap;
  }
  EXPECT_LT(previous, 1e-3);
}

TEST(DltSvd, MatchesEigenJacobiSvdPerPoint) {
  const auto rig = h36m_like_rig();
  const auto proj = to_tensor(rig);
  const int64_t n = 40;
  const auto world = box_points(n, 5);
  torch::manual_seed(6);
  const auto uv = project(world, proj) + 20 * torch::randn({n, 4, 2}, torch::kDouble);
  auto conf = torch::rand({n, 4}, torch::kDouble) + 0.2;
  conf.index_put_({torch::arange(0, n, 3), torch::arange(0, n, 3) % 4}, 0.0);
  for (bool condition : {true, false}) {
    DltOptions options;
    options.condition = condition;
    const auto estimate = dlt_svd(uv, expand_rig(proj, n), conf, options);
    auto e = estimate.accessor<double, 2>();
    auto u = uv.accessor<double, 3>();
    auto w = conf.accessor<double, 2>();
    for (int64_t i = 0; i < n; ++i) {
      std::vector<Eigen::Vector2d> points;
      std::vector<double> weights;
      for (int v = 0; v < 4; ++v) {
        points.emplace_back(u[i][v][0], u[i][v][1]);
        weights.push_back(w[i][v]);
      }
      const auto expected = reference_dlt(rig, points, weights, condition);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(e[i][k], expected(k), 1e-6) << "point " << i << " condition " << condition;
    }
  }
}

TEST(DltSii, BatchedOverLeadingDimsEqualsFlat) {
  const auto proj = to_tensor(h36m_like_rig());
  const auto world = box_points(30, 7);
  torch::manual_seed(8);
  const auto uv = project(world, proj) + 5 * torch::randn({30, 4, 2}, torch::kDouble);
  const auto p = expand_rig(proj, 30);
  const auto conf = torch::rand({30, 4}, torch::kDouble) + 0.5;
  for (int method = 0; method < 2; ++method) {
    const auto solve = [&](const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c) {
      return method == 0 ? dlt_sii(a, b, c) : dlt_svd(a, b, c);
    };
    const auto flat = solve(uv, p, conf);
    const auto batched = solve(uv.reshape({2, 3, 5, 4, 2}), p.reshape({2, 3, 5, 4, 3, 4}),
                               conf.reshape({2, 3, 5, 4}));
    ASSERT_EQ(batched.sizes(), (std::vector<int64_t>{2, 3, 5, 3}));
    EXPECT_TRUE(torch::allclose(batched.reshape({30, 3}), flat, 0, 1e-9));
    const auto single = solve(uv[4], p[4], conf[4]);  // no leading dims: [V, 2] -> [3]
    ASSERT_EQ(single.sizes(), (std::vector<int64_t>{3}));
    EXPECT_TRUE(torch::allclose(single, flat[4], 0, 1e-9));
  }
}

TEST(DltSii, ZeroConfidenceEqualsDroppingTheView) {
  const int64_t n = 40;
  auto [proj, world, uv, p] = noisy_views(n, 9, 15.0, 10);
  auto conf = torch::rand({n, 4}, torch::kDouble) + 0.5;
  // Point i drops view i % 4; the dropped view holds garbage that must not matter.
  const auto index = torch::arange(n);
  auto garbage_uv = uv.clone();
  garbage_uv.index_put_({index, index % 4}, std::numeric_limits<double>::quiet_NaN());
  p.index_put_({index, index % 4}, 1e9);
  conf.index_put_({index, index % 4}, 0.0);
  for (int method = 0; method < 2; ++method) {
    const auto solve = [&](const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c) {
      return method == 0 ? dlt_sii(a, b, c) : dlt_svd(a, b, c);
    };
    const auto masked = solve(garbage_uv, p, conf);
    for (int64_t drop = 0; drop < 4; ++drop) {
      std::vector<int64_t> keep;
      for (int64_t v = 0; v < 4; ++v)
        if (v != drop) keep.push_back(v);
      const auto rows = torch::arange(drop, n, 4);
      const auto views = torch::tensor(keep);
      const auto dropped = solve(uv.index({rows}).index_select(1, views),
                                 expand_rig(proj.index_select(0, views), rows.size(0)),
                                 conf.index({rows}).index_select(1, views));
      EXPECT_TRUE(torch::allclose(masked.index({rows}), dropped, 0, 1e-8))
          << "method " << method << " drop " << drop;
    }
  }
}

TEST(DltSii, ConfidencesScaleInvariantPerPoint) {
  // A common factor on one point's confidences does not change its solution (null vector).
  const auto [proj, world, uv, p] = noisy_views(20, 11, 10.0, 12);
  const auto conf = torch::rand({20, 4}, torch::kDouble) + 0.1;
  const auto a = dlt_svd(uv, p, conf);
  const auto b = dlt_svd(uv, p, conf * 0.01);
  EXPECT_TRUE(torch::allclose(a, b, 0, 1e-8));
  DltOptions converged;
  converged.iterations = 4;
  EXPECT_TRUE(torch::allclose(dlt_sii(uv, p, conf * 0.01, converged), a, 0, 1e-6));
}

TEST(DltSii, NanForUnderdeterminedPointsAndFiniteGradientsElsewhere) {
  const auto proj = to_tensor(h36m_like_rig());
  const int64_t n = 6;
  const auto world = box_points(n, 13);
  const auto uv = (project(world, proj) + 1.0).requires_grad_();
  // One rig shared by all points through expand: its gradient sums over points, so any NaN in
  // the backward of an underdetermined point would show up here.
  const auto rig = proj.clone().requires_grad_();
  const auto p = rig.unsqueeze(0).expand({n, 4, 3, 4});
  auto conf = torch::ones({n, 4}, torch::kDouble);
  conf[0].zero_();                                        // no view
  conf[1].narrow(0, 1, 3).zero_();                        // one view
  conf[2][3] = std::numeric_limits<double>::quiet_NaN();  // NaN confidence = unused, 3 views left
  for (int method = 0; method < 2; ++method) {
    const auto estimate = method == 0 ? dlt_sii(uv, p, conf) : dlt_svd(uv, p, conf);
    EXPECT_TRUE(torch::isnan(estimate[0]).all().item<bool>());
    EXPECT_TRUE(torch::isnan(estimate[1]).all().item<bool>());
    EXPECT_TRUE(torch::isfinite(estimate.narrow(0, 2, n - 2)).all().item<bool>());
    const auto loss = estimate.narrow(0, 2, n - 2).sum() + estimate.nan_to_num(0).sum();
    const auto grads = torch::autograd::grad({loss}, {uv, rig});
    EXPECT_TRUE(torch::isfinite(grads[0]).all().item<bool>()) << "method " << method;
    EXPECT_TRUE(torch::isfinite(grads[1]).all().item<bool>()) << "method " << method;
    EXPECT_EQ(grads[0].narrow(0, 0, 2).abs().sum().item<double>(), 0.0);
    EXPECT_GT(grads[0][3].abs().sum().item<double>(), 0.0);
  }
  EXPECT_EQ(count_underdetermined(conf, 4), 2);
}

TEST(DltSii, DegenerateCameraGivesNanOnlyWhereUsed) {
  // A camera whose left 3x3 block is singular (here: its third row copies the first, as a
  // broken calibration might) has no centre. Points that use it are NaN, with finite gradients
  // for the rest; points that give it confidence 0 are unaffected.
  auto rig_values = to_tensor(h36m_like_rig());
  rig_values[2][2].narrow(0, 0, 3).copy_(rig_values[2][0].narrow(0, 0, 3));
  const auto degenerate = degenerate_cameras(rig_values);
  EXPECT_TRUE(torch::equal(degenerate, torch::tensor({false, false, true, false})));
  const int64_t n = 4;
  const auto world = box_points(n, 14);
  const auto rig = rig_values.clone().requires_grad_();
  const auto p = rig.unsqueeze(0).expand({n, 4, 3, 4});
  const auto uv = project(world, to_tensor(h36m_like_rig())).requires_grad_();
  auto conf = torch::ones({n, 4}, torch::kDouble);
  conf.narrow(0, 2, 2).select(1, 2).zero_();  // points 2 and 3 leave the bad camera out
  for (int method = 0; method < 2; ++method) {
    const auto estimate = method == 0 ? dlt_sii(uv, p, conf) : dlt_svd(uv, p, conf);
    EXPECT_TRUE(torch::isnan(estimate.narrow(0, 0, 2)).all().item<bool>());
    EXPECT_LT(errors(estimate.narrow(0, 2, 2), world.narrow(0, 2, 2)).max().item<double>(), 1e-2);
    const auto grads = torch::autograd::grad({estimate.nan_to_num(0).sum()}, {uv, rig});
    EXPECT_TRUE(torch::isfinite(grads[0]).all().item<bool>());
    EXPECT_TRUE(torch::isfinite(grads[1]).all().item<bool>());
  }
  EXPECT_FALSE(degenerate_cameras(to_tensor(h36m_like_rig()).to(torch::kFloat)).any().item<bool>());
}

TEST(DltSii, CoincidentCentresGiveNan) {
  // Two views from one centre constrain a ray, not a point.
  const Eigen::Vector3d centre(4000, 3000, 1500);
  const std::vector<Projection> same_centre = {
      look_at(centre, Eigen::Vector3d(0, 0, 1000), 1145, 512, 512),
      look_at(centre, Eigen::Vector3d(300, -200, 900), 1100, 500, 520)};
  const auto proj = to_tensor(same_centre);
  const auto world = box_points(3, 15);
  const auto estimate = dlt_sii(project(world, proj), expand_rig(proj, 3));
  EXPECT_TRUE(torch::isnan(estimate).all().item<bool>());
}

TEST(DltSii, DeterministicBitForBit) {
  const auto proj = to_tensor(h36m_like_rig()).to(torch::kFloat);
  const auto world = box_points(257, 16);
  torch::manual_seed(17);
  const auto uv =
      (project(world, proj.to(torch::kDouble)) + 30 * torch::randn({257, 4, 2}, torch::kDouble))
          .to(torch::kFloat);
  const auto p = expand_rig(proj, 257);
  EXPECT_TRUE(torch::equal(dlt_sii(uv, p), dlt_sii(uv, p)));
  EXPECT_TRUE(torch::equal(dlt_svd(uv, p), dlt_svd(uv, p)));
}

TEST(DltSii, GradientsMatchFiniteDifferences) {
  const auto proj = to_tensor(h36m_like_rig(3));
  const int64_t n = 3;
  const auto world = box_points(n, 19);
  torch::manual_seed(20);
  const auto uv = project(world, proj) + 8 * torch::randn({n, 3, 2}, torch::kDouble);
  const auto p = expand_rig(proj, n);
  const auto conf = torch::rand({n, 3}, torch::kDouble) + 0.5;
  for (int64_t t : {1, 2}) {
    DltOptions options;
    options.iterations = t;
    const std::string tag = "T=" + std::to_string(t);
    expect_gradient_matches([&](const torch::Tensor& x) { return dlt_sii(x, p, conf, options); },
                            uv, 1e-7, 1e-5, "points " + tag);
    expect_gradient_matches([&](const torch::Tensor& x) { return dlt_sii(uv, x, conf, options); },
                            p, 1e-7, 1e-5, "projections " + tag);
    expect_gradient_matches([&](const torch::Tensor& x) { return dlt_sii(uv, p, x, options); },
                            conf, 1e-7, 1e-5, "confidences " + tag);
  }
  expect_gradient_matches([&](const torch::Tensor& x) { return dlt_svd(x, p, conf); }, uv, 1e-7,
                          1e-5, "svd points");
}

TEST(DltSii, SameResultOnCuda) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "CUDA not available";
  const auto proj = to_tensor(h36m_like_rig());
  const auto world = box_points(100, 21);
  torch::manual_seed(22);
  const auto uv = project(world, proj) + 20 * torch::randn({100, 4, 2}, torch::kDouble);
  const auto p = expand_rig(proj, 100);
  const auto cpu = dlt_sii(uv, p);
  const auto gpu_uv = uv.to(torch::kCUDA).requires_grad_();
  const auto gpu = dlt_sii(gpu_uv, p.to(torch::kCUDA));
  EXPECT_TRUE(torch::allclose(gpu.cpu(), cpu, 0, 1e-8));
  gpu.sum().backward();
  EXPECT_TRUE(torch::isfinite(gpu_uv.grad()).all().item<bool>());
}

TEST(DltSii, BadInputIsAnErrorNamingTheShape) {
  const auto p = torch::zeros({5, 4, 3, 4});
  EXPECT_THROW(dlt_sii(torch::zeros({5, 4, 3}), p), Error);
  EXPECT_THROW(dlt_sii(torch::zeros({5, 3, 2}), p), Error);
  EXPECT_THROW(dlt_sii(torch::zeros({5, 4, 2}), p, torch::ones({5, 3})), Error);
  EXPECT_THROW(dlt_sii(torch::zeros({5, 4, 2}, torch::kInt), p), Error);
  DltOptions options;
  options.iterations = 0;
  EXPECT_THROW(dlt_sii(torch::zeros({5, 4, 2}), p, {}, options), Error);
  try {
    dlt_svd(torch::zeros({5, 4, 3}), p);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("[5, 4, 3]"), std::string::npos) << e.what();
  }
}

TEST(DltOptions, DeclaredInSchemaAndReadBack) {
  core::Schema schema;
  core::declare_options<geometry::DltOptions>(schema, "dlt");
  const auto defaults =
      core::read_options<geometry::DltOptions>(core::Config::resolve(schema), "dlt");
  EXPECT_EQ(defaults.iterations, DltOptions{}.iterations);
  EXPECT_DOUBLE_EQ(defaults.sigma, DltOptions{}.sigma);
  const auto set = core::read_options<geometry::DltOptions>(
      core::Config::resolve(schema, "", {"dlt.iterations=3", "dlt.sigma=0.01"}), "dlt");
  EXPECT_EQ(set.iterations, 3);
  EXPECT_DOUBLE_EQ(set.sigma, 0.01);
  EXPECT_THROW(core::read_options<geometry::DltOptions>(
                   core::Config::resolve(schema, "", {"dlt.sigma=-1"}), "dlt"),
               Error);
}

}  // namespace
}  // namespace mvpose::geometry
