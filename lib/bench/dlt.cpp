#include "bench/dlt.h"

#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>
#include <utility>
#include <vector>

#include "bench/measure.h"
#include "core/device.h"
#include "core/error.h"
#include "core/io.h"
#include "core/logging.h"
#include "core/math.h"
#include "geometry/camera.h"
#include "geometry/dlt_sii_kernel.h"
#include "geometry/triangulation.h"

namespace mvpose::bench {
namespace {

// Human3.6M-like rig: 4 cameras 4.6-5.5 m from a subject standing at the origin (world z up,
// millimetres), 1.2-1.9 m high, 1000x1000 images, f ≈ 1145 px. Returns [4, 3, 4] float64.
torch::Tensor h36m_like_projections() {
  auto proj = torch::empty({4, 3, 4}, torch::kDouble);
  for (int i = 0; i < 4; ++i) {
    const double azimuth = core::kPi / 4 + i * core::kPi / 2 + 0.12 * std::cos(2.0 * i);
    const double radius = 4600 + 280 * i;
    const Eigen::Vector3d centre(radius * std::cos(azimuth), radius * std::sin(azimuth),
                                 1200 + 220 * i);
    const Eigen::Vector3d target(30.0 * i, -20.0 * i, 900 + 40 * i);
    const geometry::Camera camera =
        geometry::look_at_camera("", centre, target, 0.0, 1145.0, 1000, 1000);
    Eigen::Matrix3d k;
    k << 1145.0 + 2 * i, 0, 512 - 3 * i, 0, 1144.0 + 2 * i, 515 + 2 * i, 0, 0, 1;
    Eigen::Matrix<double, 3, 4> rt;
    rt << camera.R, camera.t;
    const Eigen::Matrix<double, 3, 4> p = k * rt;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) proj[i][r][c] = p(r, c);
  }
  return proj;
}

// world [N, 3], proj [V, 3, 4] -> pixels [N, V, 2].
torch::Tensor project(const torch::Tensor& world, const torch::Tensor& proj) {
  const auto h = torch::cat({world, torch::ones({world.size(0), 1}, world.options())}, 1);
  const auto image = torch::einsum("vij,nj->nvi", {proj, h});
  return image.narrow(2, 0, 2) / image.narrow(2, 2, 1);
}

// N points uniform in a 2 m box around the subject, [N, 3] float64 millimetres.
torch::Tensor subject_points(int64_t n) {
  auto world = torch::rand({n, 3}, torch::kDouble) * 2000 - 1000;
  world.select(1, 2).add_(1000);
  return world;
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

std::vector<torch::Device> timing_devices(const std::string& spec) {
  std::vector<torch::Device> devices = {torch::kCPU};
  if (spec == "cpu") return devices;
  if (spec == "auto") {
    if (torch::cuda::is_available()) devices.emplace_back(torch::kCUDA, 0);
    return devices;
  }
  const auto device = core::resolve_device(spec);  // throws when CUDA is asked for and absent
  if (device.is_cuda()) devices.push_back(device);
  return devices;
}

void noise_panels(const DltBenchmarkOptions& options, DltBenchmarkResult* result) {
  const auto rig = h36m_like_projections();
  const int64_t n = options.points;
  const auto world = subject_points(n);
  const auto clean = project(world, rig);
  const auto proj = rig.unsqueeze(0).expand({n, 4, 3, 4}).contiguous();
  const auto proj32 = proj.to(torch::kFloat);
  const auto mean_error = [&](const torch::Tensor& estimate) {
    return (estimate.to(torch::kDouble) - world).norm(2, -1).mean().item<double>();
  };
  const int64_t levels =
      static_cast<int64_t>(std::floor(options.max_noise / options.noise_step + 1e-9)) + 1;
  core::Progress progress("dlt noise sweep", static_cast<size_t>(levels));
  for (int64_t level = 0; level < levels; ++level) {
    DltNoiseRow row;
    row.noise_px = level * options.noise_step;
    const auto noise = row.noise_px * torch::randn_like(clean);
    const auto uv = clean + noise;
    row.mpjpe_2d_px = noise.norm(2, -1).mean().item<double>();
    // (a) smallest singular value of A*, conditioned exactly as the solvers see it.
    const auto singular =
        at::linalg_svdvals(geometry::build_dlt_system(uv, proj, {}, true).a).select(1, 3);
    row.sigma_min_mean = singular.mean().item<double>();
    row.sigma_min_std = singular.std().item<double>();
    // (b) float64 SVD as the reference, SII in float32 as it runs in training.
    row.svd_mm = mean_error(geometry::dlt_svd(uv, proj));
    for (int64_t t = 1; t <= 3; ++t) {
      geometry::DltOptions dlt;
      dlt.iterations = t;
      row.sii_mm.push_back(mean_error(geometry::dlt_sii(uv.to(torch::kFloat), proj32, {}, dlt)));
    }
    result->noise.push_back(row);
    progress.advance();
  }
  progress.finish();

  // Least-squares line through panel (a).
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double count = static_cast<double>(result->noise.size());
  for (const auto& row : result->noise) {
    sx += row.noise_px;
    sy += row.sigma_min_mean;
    sxx += row.noise_px * row.noise_px;
    sxy += row.noise_px * row.sigma_min_mean;
  }
  const double denominator = count * sxx - sx * sx;
  result->fit_slope = denominator > 0 ? (count * sxy - sx * sy) / denominator : 0;
  result->fit_intercept = (sy - result->fit_slope * sx) / count;
  double residual = 0, total = 0;
  for (const auto& row : result->noise) {
    const double fit = result->fit_intercept + result->fit_slope * row.noise_px;
    residual += (row.sigma_min_mean - fit) * (row.sigma_min_mean - fit);
    total += (row.sigma_min_mean - sy / count) * (row.sigma_min_mean - sy / count);
  }
  result->fit_r2 = total > 0 ? 1 - residual / total : 0;
}

// Operations per second of the fused kernel's SIMD packs on every LibTorch thread at once (the
// best of three runs): multiply-adds, or divisions and square roots.
double cpu_operations_per_second(bool slow) {
  const int64_t threads = at::get_num_threads();
  const int64_t rounds = slow ? 400000 : 4000000;  // about 0.1 s
  double best = 0;
  std::vector<float> sink(threads);
  for (int run = 0; run < 3; ++run) {
    const double start = now_seconds();
    at::parallel_for(0, threads, 1, [&](int64_t begin, int64_t end) {
      for (int64_t task = begin; task < end; ++task)
        sink[task] = slow ? geometry::kernel::divide_root_probe(rounds)
                          : geometry::kernel::multiply_add_probe(rounds);
    });
    const double seconds = now_seconds() - start;
    best =
        std::max(best, threads * rounds * geometry::kernel::probe_operations_per_round() / seconds);
  }
  return best;
}

void timing_panel(const DltBenchmarkOptions& options, const std::vector<torch::Device>& devices,
                  DltBenchmarkResult* result) {
  // The timed calls: no confidences, gradients to the points alone.
  const int64_t iterations = geometry::DltOptions{}.iterations;
  result->flops = geometry::kernel::dlt_sii_flops(4, iterations, /*confidences=*/false,
                                                  /*camera_gradients=*/false,
                                                  /*shared_rig=*/true);
  result->own_cameras_flops = geometry::kernel::dlt_sii_flops(4, iterations, false, false, false);
  result->kernel_isa = geometry::kernel::isa_name(geometry::kernel::fastest_isa());
  // Seconds per point of `operations`, `slow` of them divisions and square roots, at a row's rates.
  const auto floor = [](const DltTimingRow& row, int64_t operations, int64_t slow) {
    return std::max(static_cast<double>(operations - slow) / row.cpu_operations_per_second,
                    static_cast<double>(slow) / row.cpu_slow_operations_per_second);
  };
  const auto& flops = result->flops;
  std::vector<int64_t> batches;
  for (int64_t b = 1; b <= options.max_batch; b *= 10) batches.push_back(b);
  const auto rig = h36m_like_projections();
  core::Progress progress("dlt timing", devices.size() * batches.size());
  for (const auto& device : devices) {
    const bool cuda = device.is_cuda();
    for (int64_t batch : batches) {
      const auto world = subject_points(batch);
      const auto options32 = torch::TensorOptions().dtype(torch::kFloat).device(device);
      // Contiguous, as a caller's points usually are: the sum takes project()'s permuted layout,
      // which every DLT call would otherwise copy before it starts.
      const auto uv = (project(world, rig) + 5 * torch::randn({batch, 4, 2}, torch::kDouble))
                          .to(options32)
                          .contiguous();
      const auto proj = rig.to(options32).unsqueeze(0).expand({batch, 4, 3, 4});
      const auto own_proj = proj.contiguous();
      const auto uv_grad = uv.clone().requires_grad_();
      const auto a = geometry::build_dlt_system(uv, proj, {}, true).a;
      const auto time = [&](const std::function<void()>& run) {
        return median_seconds(run, options.warmup, options.repeats, cuda);
      };
      const auto backward = [&](const torch::Tensor& out) {
        torch::autograd::grad({out.sum()}, {uv_grad});
      };
      DltTimingRow row;
      row.device = cuda ? "cuda" : "cpu";
      row.batch = batch;
      if (!cuda) {
        row.cpu_operations_per_second = cpu_operations_per_second(/*slow=*/false);
        row.cpu_slow_operations_per_second = cpu_operations_per_second(/*slow=*/true);
      }
      row.sii_forward = time([&] { geometry::dlt_sii(uv, proj); });
      row.sii_forward_backward = time([&] { backward(geometry::dlt_sii(uv_grad, proj)); });
      row.svd_forward = time([&] { geometry::dlt_svd(uv, proj); });
      row.svd_forward_backward = time([&] { backward(geometry::dlt_svd(uv_grad, proj)); });
      row.svd_only_forward = time([&] { at::linalg_svd(a, /*full_matrices=*/false); });
      row.sii_composite_forward = time([&] { geometry::dlt_sii_composite(uv, proj); });
      row.sii_composite_forward_backward =
          time([&] { backward(geometry::dlt_sii_composite(uv_grad, proj)); });
      row.sii_own_cameras_forward_backward =
          time([&] { backward(geometry::dlt_sii(uv_grad, own_proj)); });
      if (!cuda) {
        row.floor_forward = batch * floor(row, flops.forward, flops.forward_slow);
        row.floor_forward_backward = batch * floor(row, flops.forward + flops.backward,
                                                   flops.forward_slow + flops.backward_slow);
      }
      result->timing.push_back(row);
      progress.advance(1, row.device + " batch " + std::to_string(batch));
    }
  }
  progress.finish();
}

void write_csvs(const DltBenchmarkOptions& options, DltBenchmarkResult* result) {
  core::make_directories(options.out);
  const auto path = [&](const std::string& name) { return options.out + "/" + name; };
  result->files = {path("singular_values.csv"), path("accuracy.csv"), path("timing.csv")};
  core::write_file_atomic(result->files[0], [&](std::ostream& os) {
    os << "noise_px,mpjpe_2d_px,sigma_min_mean,sigma_min_std,fit\n";
    for (const auto& row : result->noise)
      os << number(row.noise_px) << ',' << number(row.mpjpe_2d_px) << ','
         << number(row.sigma_min_mean) << ',' << number(row.sigma_min_std) << ','
         << number(result->fit_intercept + result->fit_slope * row.noise_px) << '\n';
  });
  core::write_file_atomic(result->files[1], [&](std::ostream& os) {
    os << "noise_px,mpjpe_2d_px,svd_mm,sii_t1_mm,sii_t2_mm,sii_t3_mm\n";
    for (const auto& row : result->noise)
      os << number(row.noise_px) << ',' << number(row.mpjpe_2d_px) << ',' << number(row.svd_mm)
         << ',' << number(row.sii_mm[0]) << ',' << number(row.sii_mm[1]) << ','
         << number(row.sii_mm[2]) << '\n';
  });
  core::write_file_atomic(result->files[2], [&](std::ostream& os) {
    os << "device,batch,svd_forward_s,sii_forward_s,forward_ratio,svd_forward_backward_s,"
          "sii_forward_backward_s,forward_backward_ratio,svd_only_forward_s,"
          "sii_composite_forward_s,sii_composite_forward_backward_s,floor_forward_s,"
          "floor_forward_backward_s,sii_own_cameras_forward_backward_s,"
          "cpu_operations_per_s,cpu_slow_operations_per_s\n";
    for (const auto& row : result->timing)
      os << row.device << ',' << row.batch << ',' << number(row.svd_forward) << ','
         << number(row.sii_forward) << ',' << number(row.svd_forward / row.sii_forward) << ','
         << number(row.svd_forward_backward) << ',' << number(row.sii_forward_backward) << ','
         << number(row.svd_forward_backward / row.sii_forward_backward) << ','
         << number(row.svd_only_forward) << ',' << number(row.sii_composite_forward) << ','
         << number(row.sii_composite_forward_backward) << ',' << number(row.floor_forward) << ','
         << number(row.floor_forward_backward) << ','
         << number(row.sii_own_cameras_forward_backward) << ','
         << number(row.cpu_operations_per_second) << ','
         << number(row.cpu_slow_operations_per_second) << '\n';
  });
}

}  // namespace

void DltBenchmarkOptions::check() const {
  if (out.empty()) throw Error("bench dlt: --out must name a folder");
  if (repeats < 1) throw Error("bench dlt: --repeats must be >= 1");
  if (warmup < 0) throw Error("bench dlt: warm-up runs must be >= 0");
  if (max_batch < 1) throw Error("bench dlt: --max-batch must be >= 1");
  if (points < 2) throw Error("bench dlt: --points must be >= 2");
  if (!(noise_step > 0) || !(max_noise >= noise_step))
    throw Error("bench dlt: need 0 < noise step <= max noise (got step " + number(noise_step) +
                ", max " + number(max_noise) + ")");
}

DltBenchmarkResult run_dlt_benchmark(const DltBenchmarkOptions& options) {
  options.check();
  const auto devices = timing_devices(options.device);  // fails now, not after the sweeps
  torch::manual_seed(options.seed);
  DltBenchmarkResult result;
  noise_panels(options, &result);
  timing_panel(options, devices, &result);
  write_csvs(options, &result);
  return result;
}

std::string format_dlt_benchmark(const DltBenchmarkResult& result) {
  std::ostringstream os;
  char line[768];
  std::snprintf(line, sizeof line,
                "(a) E[sigma_min(A*)] = %.4g + %.4g * noise_px   R^2 = %.5f (Theorem 1: linear)\n",
                result.fit_intercept, result.fit_slope, result.fit_r2);
  os << line << "(b) mean 3D error (mm), SVD float64, SII float32\n"
     << "    noise_px  2d_mpjpe       svd    sii_T1    sii_T2    sii_T3\n";
  for (const auto& row : result.noise) {
    if (std::fmod(row.noise_px + 1e-9, 10.0) > 1e-6 && &row != &result.noise.back()) continue;
    std::snprintf(line, sizeof line, "    %8.1f  %8.2f  %8.3f  %8.3f  %8.3f  %8.3f\n", row.noise_px,
                  row.mpjpe_2d_px, row.svd_mm, row.sii_mm[0], row.sii_mm[1], row.sii_mm[2]);
    os << line;
  }
  os << "(c) median time per call (ms) and SVD/SII ratio, threads " << at::get_num_threads()
     << "; sii = fused on CPU, composite elsewhere (sii_comp); x_floor = sii_fb / floor_fb\n"
     << "    device     batch   svd_fwd   sii_fwd  ratio    svd_fb    sii_fb  ratio  svd_only"
        "  comp_fwd   comp_fb  floor_fb    own_fb  x_floor\n";
  for (const auto& row : result.timing) {
    std::snprintf(
        line, sizeof line,
        "    %-6s %9lld %9.3f %9.3f %6.1f %9.3f %9.3f %6.1f %9.3f %9.3f %9.3f %9.3f %9.3f %8.1f\n",
        row.device.c_str(), static_cast<long long>(row.batch), 1e3 * row.svd_forward,
        1e3 * row.sii_forward, row.svd_forward / row.sii_forward, 1e3 * row.svd_forward_backward,
        1e3 * row.sii_forward_backward, row.svd_forward_backward / row.sii_forward_backward,
        1e3 * row.svd_only_forward, 1e3 * row.sii_composite_forward,
        1e3 * row.sii_composite_forward_backward, 1e3 * row.floor_forward_backward,
        1e3 * row.sii_own_cameras_forward_backward,
        row.floor_forward_backward > 0 ? row.sii_forward_backward / row.floor_forward_backward
                                       : 0.0);
    os << line;
  }
  // The range of the rates the CPU rows' floors were computed at.
  std::vector<double> fast_rates, slow_rates;
  for (const auto& row : result.timing)
    if (row.cpu_operations_per_second > 0) {
      fast_rates.push_back(row.cpu_operations_per_second);
      slow_rates.push_back(row.cpu_slow_operations_per_second);
    }
  const auto range = [](const std::vector<double>& rates) {
    if (rates.empty()) return std::pair<double, double>{0.0, 0.0};
    const auto [low, high] = std::minmax_element(rates.begin(), rates.end());
    return std::pair<double, double>{*low, *high};
  };
  const auto [fast_low, fast_high] = range(fast_rates);
  const auto [slow_low, slow_high] = range(slow_rates);
  std::snprintf(
      line, sizeof line,
      "    floor: %lld operations forward (%lld divisions and square roots), %lld for the reverse "
      "pass with its solve (%lld) per point of a shared rig (own_fb, each point its own "
      "cameras: %lld and %lld; 4 views, T = 2), at the CPU's rates measured before each batch's "
      "fused timings (%.3g-%.3g multiply-adds/s, %.3g-%.3g divisions and square roots/s), the "
      "longer of the two; fused kernel: %s\n",
      static_cast<long long>(result.flops.forward),
      static_cast<long long>(result.flops.forward_slow),
      static_cast<long long>(result.flops.backward),
      static_cast<long long>(result.flops.backward_slow),
      static_cast<long long>(result.own_cameras_flops.forward),
      static_cast<long long>(result.own_cameras_flops.backward), fast_low, fast_high, slow_low,
      slow_high, result.kernel_isa.c_str());
  os << line;
  return os.str();
}

}  // namespace mvpose::bench
