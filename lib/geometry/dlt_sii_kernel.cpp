// The portable build of the kernel, the choice of the fastest build this CPU runs, and the count
// of the kernel's arithmetic.

#define MVPOSE_KERNEL_ENTRIES kBaselineKernel
#include <algorithm>
#include <stdexcept>
#include <string>

#include "geometry/dlt_sii_kernel_impl.h"

namespace mvpose::geometry::kernel {

#if defined(MVPOSE_KERNEL_AVX2)
extern const KernelEntries kAvx2Kernel;  // dlt_sii_kernel_avx2.cpp
#endif
#if defined(MVPOSE_KERNEL_AVX512)
extern const KernelEntries kAvx512Kernel;  // dlt_sii_kernel_avx512.cpp
#endif

const std::vector<Isa>& supported_isas() {
  static const std::vector<Isa> isas = [] {
    std::vector<Isa> found = {Isa::kBaseline};
#if defined(MVPOSE_KERNEL_AVX2)
    if (__builtin_cpu_supports("avx2")) found.push_back(Isa::kAvx2);
#endif
#if defined(MVPOSE_KERNEL_AVX512)
    // The extensions CMakeLists.txt builds the AVX-512 kernel with.
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw"))
      found.push_back(Isa::kAvx512);
#endif
    return found;
  }();
  return isas;
}

Isa fastest_isa() { return supported_isas().back(); }

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::kBaseline:
      return "baseline";
    case Isa::kAvx2:
      return "avx2";
    case Isa::kAvx512:
      return "avx512";
  }
  return "unknown";
}

namespace {

const KernelEntries& entries(Isa isa) {
  const auto& supported = supported_isas();
  if (std::find(supported.begin(), supported.end(), isa) == supported.end())
    throw std::invalid_argument(std::string("dlt_sii kernel: instruction set ") + isa_name(isa) +
                                " is not in this build or not run by this CPU");
#if defined(MVPOSE_KERNEL_AVX2)
  if (isa == Isa::kAvx2) return kAvx2Kernel;
#endif
#if defined(MVPOSE_KERNEL_AVX512)
  if (isa == Isa::kAvx512) return kAvx512Kernel;
#endif
  return kBaselineKernel;
}

}  // namespace

template <typename T>
void dlt_sii_forward(const DltProblem<T>& problem, int64_t begin, int64_t end, T* world, Isa isa) {
  const auto& kernel = entries(isa);
  if constexpr (std::is_same_v<T, float>)
    kernel.forward_float(problem, begin, end, world);
  else
    kernel.forward_double(problem, begin, end, world);
}

template <typename T>
void dlt_sii_backward(const DltProblem<T>& problem, const T* grad_world, int64_t begin, int64_t end,
                      const DltGradients<T>& gradients, Isa isa) {
  if (gradients.projections != nullptr && problem.points_per_rig != 1)
    throw std::invalid_argument(
        "dlt_sii kernel: camera gradients are per point, so they need points_per_rig 1");
  const auto& kernel = entries(isa);
  if constexpr (std::is_same_v<T, float>)
    kernel.backward_float(problem, grad_world, begin, end, gradients);
  else
    kernel.backward_double(problem, grad_world, begin, end, gradients);
}

template void dlt_sii_forward<float>(const DltProblem<float>&, int64_t, int64_t, float*, Isa);
template void dlt_sii_forward<double>(const DltProblem<double>&, int64_t, int64_t, double*, Isa);
template void dlt_sii_backward<float>(const DltProblem<float>&, const float*, int64_t, int64_t,
                                      const DltGradients<float>&, Isa);
template void dlt_sii_backward<double>(const DltProblem<double>&, const double*, int64_t, int64_t,
                                       const DltGradients<double>&, Isa);

float multiply_add_probe(int64_t rounds, Isa isa) { return entries(isa).probe(rounds); }
float divide_root_probe(int64_t rounds, Isa isa) { return entries(isa).slow_probe(rounds); }
int64_t probe_operations_per_round(Isa isa) { return entries(isa).probe_operations_per_round; }

namespace {

// A number that counts the arithmetic done on it: one point solved in it gives the kernel's
// operations per point (every branch of the kernel is a select, so the count does not depend on
// the values), and how many of them are divisions and square roots.
struct Counted {
  double value = 0;
  static inline int64_t operations = 0;
  static inline int64_t slow_operations = 0;
  Counted() = default;
  Counted(double x) : value(x) {}  // NOLINT: constants of the kernel
  Counted& operator+=(Counted b) {
    ++operations;
    value += b.value;
    return *this;
  }
  Counted& operator-=(Counted b) {
    ++operations;
    value -= b.value;
    return *this;
  }
  Counted& operator*=(Counted b) {
    ++operations;
    value *= b.value;
    return *this;
  }
  Counted& operator/=(Counted b) {
    ++operations;
    ++slow_operations;
    value /= b.value;
    return *this;
  }
  friend Counted operator/(Counted a, Counted b) { return a /= b; }
  friend Counted operator-(Counted a) { return -a.value; }
  friend bool operator>(Counted a, Counted b) { return a.value > b.value; }
  friend bool operator<(Counted a, Counted b) { return a.value < b.value; }
  friend Counted sqrt(Counted a) {
    ++operations;
    ++slow_operations;
    return std::sqrt(a.value);
  }
  friend Counted abs(Counted a) { return std::abs(a.value); }
};

}  // namespace
}  // namespace mvpose::geometry::kernel

template <>
struct std::numeric_limits<mvpose::geometry::kernel::Counted> : std::numeric_limits<double> {};

namespace mvpose::geometry::kernel {

DltFlops dlt_sii_flops(int64_t views, int64_t iterations, bool confidences, bool camera_gradients,
                       bool shared_rig) {
  // Any values do: the count does not depend on them. Two points, of one rig when `shared_rig`:
  // the second one's count leaves out what the first found for the rig.
  std::vector<Counted> points(2 * views * 2, 1.0), projections(2 * views * 12, 1.0),
      weights(2 * views, 1.0), world(2 * 3), grad_world(2 * 3, 1.0);
  std::vector<Counted> grad_points(points.size()), grad_projections(projections.size()),
      grad_weights(weights.size());
  DltProblem<Counted> problem;
  problem.points = points.data();
  problem.projections = projections.data();
  problem.points_per_rig = shared_rig ? 2 : 1;
  problem.confidences = confidences ? weights.data() : nullptr;
  problem.views = views;
  problem.iterations = iterations;
  const bool all_gradients = camera_gradients && !shared_rig;
  const DltGradients<Counted> gradients{
      grad_points.data(), all_gradients ? grad_projections.data() : nullptr,
      confidences && all_gradients ? grad_weights.data() : nullptr};
  DltFlops flops;
  PackSolver<Counted, 1> forward(problem), backward(problem);  // each as a range starts
  forward.solve<false>(0);
  backward.solve<true>(0);
  backward.backward(grad_world.data(), 0, gradients);
  Counted::operations = Counted::slow_operations = 0;
  forward.solve<false>(1);
  forward.write_world(world.data() + 3);
  flops.forward = Counted::operations;
  flops.forward_slow = Counted::slow_operations;
  Counted::operations = Counted::slow_operations = 0;
  backward.solve<true>(1);
  backward.backward(grad_world.data() + 3, 1, gradients);
  flops.backward = Counted::operations;
  flops.backward_slow = Counted::slow_operations;
  return flops;
}

}  // namespace mvpose::geometry::kernel
