// DLT-SII as one operator on CPU: a forward kernel over points and a reverse pass derived by
// hand (geometry/dlt_sii_kernel.h), instead of the two dozen tensor operations per iteration of
// the composite version and the graph autograd records for them.

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <atomic>

#include "core/error.h"
#include "geometry/dlt_sii_kernel.h"
#include "geometry/triangulation.h"

namespace mvpose::geometry {
namespace {

// Points per task at the least: a training batch (about a hundred points) is solved on the
// calling thread, where handing it to others costs more than it saves.
constexpr int64_t kMinPointsPerTask = 512;
// Tasks per thread: enough that a thread whose core is busier (the system's work, a virtual
// machine's neighbours) takes fewer of them instead of finishing last; few enough that the start
// of each task (a shared rig's cameras are prepared once per task) stays small.
constexpr int64_t kTasksPerThread = 8;
// Tasks hold whole multiples of the kernel's widest pack (32 floats), all but the last.
constexpr int64_t kPointsPerTaskMultiple = 64;

// Runs solve(begin, end) over [0, n) in tasks that the threads take in turn until none is left,
// rather than in at::parallel_for's one equal share per thread. Points are independent of each
// other, so the split changes no bits.
template <typename Solve>
void for_each_task(int64_t n, const Solve& solve) {
  const int64_t threads = at::get_num_threads();
  const auto round_up = [](int64_t x, int64_t step) { return (x + step - 1) / step * step; };
  const int64_t per_task = std::max(
      kMinPointsPerTask, round_up((n + threads * kTasksPerThread - 1) / (threads * kTasksPerThread),
                                  kPointsPerTaskMultiple));
  const int64_t tasks = (n + per_task - 1) / per_task;
  std::atomic<int64_t> next_task{0};
  const auto drain = [&](int64_t /*first_thread*/, int64_t /*last_thread*/) {
    for (int64_t task = next_task++; task < tasks; task = next_task++)
      solve(task * per_task, std::min(n, (task + 1) * per_task));
  };
  // One index per thread. Inside a parallel region at::parallel_for calls drain once, on this
  // thread, and that call solves every task.
  at::parallel_for(0, std::min(tasks, threads), 1, drain);
}

template <typename T>
kernel::DltProblem<T> problem_of(const torch::Tensor& points, const torch::Tensor& projections,
                                 const torch::Tensor& confidences, int64_t points_per_rig,
                                 int64_t iterations, double sigma, bool condition) {
  kernel::DltProblem<T> problem;
  problem.points = points.data_ptr<T>();
  problem.projections = projections.data_ptr<T>();
  problem.points_per_rig = points_per_rig;
  problem.confidences = confidences.defined() ? confidences.data_ptr<T>() : nullptr;
  problem.views = points.size(1);
  problem.iterations = iterations;
  problem.sigma = sigma;
  problem.condition = condition;
  return problem;
}

// points [N, V, 2], projections [N / points_per_rig, V, 3, 4], confidences [N, V] or undefined,
// contiguous and of one floating type -> world [N, 3].
class FusedDltSii : public torch::autograd::Function<FusedDltSii> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* context,
                               const torch::Tensor& points, const torch::Tensor& projections,
                               const c10::optional<torch::Tensor>& confidences,
                               int64_t points_per_rig, int64_t iterations, double sigma,
                               bool condition) {
    const auto weights = confidences.value_or(torch::Tensor());
    auto world = torch::empty({points.size(0), 3}, points.options());
    AT_DISPATCH_FLOATING_TYPES(points.scalar_type(), "dlt_sii_fused", [&] {
      const auto problem = problem_of<scalar_t>(points, projections, weights, points_per_rig,
                                                iterations, sigma, condition);
      auto* out = world.data_ptr<scalar_t>();
      for_each_task(points.size(0), [&](int64_t begin, int64_t end) {
        kernel::dlt_sii_forward(problem, begin, end, out);
      });
    });
    if (weights.defined())
      context->save_for_backward({points, projections, weights});
    else
      context->save_for_backward({points, projections});
    context->saved_data["points_per_rig"] = points_per_rig;
    context->saved_data["iterations"] = iterations;
    context->saved_data["sigma"] = sigma;
    context->saved_data["condition"] = condition;
    return world;
  }

  // The reverse pass solves each point again (cheaper than keeping its intermediates) and
  // applies the hand-derived adjoints; nothing of it is recorded, so it is differentiable once.
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* context,
                                               torch::autograd::tensor_list grad_outputs) {
    const auto saved = context->get_saved_variables();
    const auto& points = saved[0];
    const auto& projections = saved[1];
    const auto weights = saved.size() > 2 ? saved[2] : torch::Tensor();
    const auto grad_world = grad_outputs[0].contiguous().to(points.scalar_type());
    // Only the gradients autograd will use (a training step's cameras and masks need none).
    auto grad_points = context->needs_input_grad(0) ? torch::empty_like(points) : torch::Tensor();
    auto grad_projections =
        context->needs_input_grad(1) ? torch::empty_like(projections) : torch::Tensor();
    auto grad_weights = weights.defined() && context->needs_input_grad(2)
                            ? torch::empty_like(weights)
                            : torch::Tensor();
    const auto points_per_rig = context->saved_data["points_per_rig"].toInt();
    // Shared cameras are passed only when they need no gradient (dlt_sii_fused below).
    TORCH_INTERNAL_ASSERT(points_per_rig == 1 || !grad_projections.defined());
    const auto iterations = context->saved_data["iterations"].toInt();
    const auto sigma = context->saved_data["sigma"].toDouble();
    const auto condition = context->saved_data["condition"].toBool();
    AT_DISPATCH_FLOATING_TYPES(points.scalar_type(), "dlt_sii_fused_backward", [&] {
      const auto problem = problem_of<scalar_t>(points, projections, weights, points_per_rig,
                                                iterations, sigma, condition);
      const auto pointer = [](torch::Tensor& t) {
        return t.defined() ? t.data_ptr<scalar_t>() : nullptr;
      };
      const kernel::DltGradients<scalar_t> gradients{
          pointer(grad_points), pointer(grad_projections), pointer(grad_weights)};
      const auto* upstream = grad_world.data_ptr<scalar_t>();
      for_each_task(points.size(0), [&](int64_t begin, int64_t end) {
        kernel::dlt_sii_backward(problem, upstream, begin, end, gradients);
      });
    });
    return {grad_points,     grad_projections, grad_weights,   torch::Tensor(),
            torch::Tensor(), torch::Tensor(),  torch::Tensor()};
  }
};

}  // namespace

torch::Tensor dlt_sii_fused(const torch::Tensor& points, const torch::Tensor& projections,
                            const torch::Tensor& confidences, const DltOptions& options) {
  options.check();
  check_dlt_inputs(points, projections, confidences);
  if (!points.device().is_cpu())
    throw Error("dlt_sii_fused: runs on CPU only, got points on " + points.device().str() +
                " (dlt_sii uses the composite version there)");
  const auto type = points.scalar_type();
  const int64_t views = points.size(-2);
  const int64_t n = points.numel() / (2 * views);
  // The casts and reshapes are ordinary tensor operations: autograd takes the gradients back
  // through them to the caller's dtypes and shapes.
  const auto flat_points = points.reshape({n, views, 2}).contiguous();
  // Cameras the points share (a frame's joints, expanded as MultiViewPose does) are passed once
  // per rig: the trailing batch dimensions they do not vary along (stride 0 or size 1) make runs
  // of consecutive points with one rig. Not where the cameras need a gradient, which is per point.
  int64_t points_per_rig = 1;
  auto rigs = projections;
  if (n > 0 && !(projections.requires_grad() && torch::GradMode::is_enabled()))
    for (int64_t d = points.dim() - 3; d >= 0; --d) {
      if (projections.stride(d) != 0 && projections.size(d) != 1) break;
      points_per_rig *= projections.size(d);
      rigs = rigs.narrow(d, 0, 1);
    }
  const auto flat_projections =
      rigs.to(type).reshape({n / points_per_rig, views, 3, 4}).contiguous();
  c10::optional<torch::Tensor> flat_confidences;
  if (confidences.defined())
    flat_confidences = confidences.to(type).reshape({n, views}).contiguous();
  const auto world =
      FusedDltSii::apply(flat_points, flat_projections, flat_confidences, points_per_rig,
                         options.iterations, options.sigma, options.condition);
  std::vector<int64_t> shape(points.sizes().begin(), points.sizes().end() - 2);
  shape.push_back(3);
  return world.reshape(shape);
}

}  // namespace mvpose::geometry
