#pragma once

// The arithmetic of the fused DLT-SII (dlt_sii_fused in triangulation.h), per point on raw
// arrays: the same conditioning, masking, start and iterations as the tensor-op version, in one
// pass over each point's views, and its hand-derived reverse pass. No LibTorch here: the caller
// splits the points between threads; the kernel only computes, so it can be compiled with the
// flags that let the compiler vectorise square roots (-fno-math-errno), once per instruction set
// (dlt_sii_kernel_impl.h).

#include <cstdint>
#include <vector>

namespace mvpose::geometry::kernel {

/// One batch of triangulation problems, contiguous, all in one floating type T.
template <typename T>
struct DltProblem {
  const T* points = nullptr;  ///< [N, V, 2] pixel coordinates
  /// [N / points_per_rig, V, 3, 4] P = K [R | t]: each run of points_per_rig consecutive
  /// points shares one rig of V cameras (whose centres and frame are then found once per pack).
  const T* projections = nullptr;
  int64_t points_per_rig = 1;      ///< divides N; 1 with camera gradients (they are per point)
  const T* confidences = nullptr;  ///< [N, V], or nullptr: every view used with weight 1
  int64_t views = 0;               ///< V
  int64_t iterations = 2;          ///< T of Algorithm 1
  double sigma = 1e-3;             ///< shift of the conditioned AᵀA
  bool condition = true;           ///< see triangulation.cpp
};

/// Where the reverse pass writes d loss / d input (same layouts as the inputs; every entry of
/// [begin, end) is written, zero for unused views and for points that are NaN). A nullptr
/// gradient is not computed (nor the adjoints only it needs).
template <typename T>
struct DltGradients {
  T* points = nullptr;
  T* projections = nullptr;
  T* confidences = nullptr;  ///< ignored when the problem has no confidences
};

/// The instruction sets the kernel is built for. Every one computes the same bits (the same IEEE
/// operations in the same order, no fused multiply-adds): only the speed differs.
enum class Isa { kBaseline, kAvx2, kAvx512 };
/// Those in this build that this CPU runs, the portable one first.
const std::vector<Isa>& supported_isas();
/// The last of supported_isas(): what runs unless a caller asks for another.
Isa fastest_isa();
const char* isa_name(Isa isa);

/// world[3 i + k] for points i in [begin, end): the triangulated point, NaN where it cannot be
/// triangulated (the rules of triangulation.h). Throws std::invalid_argument for an instruction
/// set not in supported_isas().
template <typename T>
void dlt_sii_forward(const DltProblem<T>& problem, int64_t begin, int64_t end, T* world,
                     Isa isa = fastest_isa());

/// Gradients of sum(grad_world * world) with respect to the inputs, for points [begin, end).
template <typename T>
void dlt_sii_backward(const DltProblem<T>& problem, const T* grad_world, int64_t begin, int64_t end,
                      const DltGradients<T>& gradients, Isa isa = fastest_isa());

/// Floating-point operations per point of one forward and one reverse pass (counted by running
/// the kernel's code on a counting number type), for the benchmark's arithmetic floor. The
/// reverse pass computes the points' gradient, and the cameras' and confidences' when
/// `camera_gradients` (never with a `shared_rig`: a point whose rig's camera centres and frame
/// the kernel has found already, as for all but the first points of a run that shares one).
struct DltFlops {
  int64_t forward = 0;
  int64_t backward = 0;       ///< the reverse pass, its forward solve included
  int64_t forward_slow = 0;   ///< of `forward`, the divisions and square roots
  int64_t backward_slow = 0;  ///< of `backward`, the divisions and square roots
};
DltFlops dlt_sii_flops(int64_t views, int64_t iterations, bool confidences,
                       bool camera_gradients = true, bool shared_rig = false);

/// Independent float operations per round of multiply_add_probe and of divide_root_probe (in
/// registers of the instruction set's width).
int64_t probe_operations_per_round(Isa isa = fastest_isa());
/// Runs `rounds` rounds of independent float multiplies and adds in the kernel's SIMD packs, on
/// the calling thread: the best rate this build's multiply-adds could reach. Returns a value that
/// depends on every operation, so that none is optimised away.
float multiply_add_probe(int64_t rounds, Isa isa = fastest_isa());
/// The same for divisions and square roots (x = c / √x on independent packs: the kernel's
/// reciprocal square roots), which the CPU runs on units of their own at a far lower rate.
float divide_root_probe(int64_t rounds, Isa isa = fastest_isa());

}  // namespace mvpose::geometry::kernel
