#pragma once

// The arithmetic of the fused DLT-SII (dlt_sii_fused in triangulation.h), per point on raw
// arrays: the same conditioning, masking, start and iterations as the tensor-op version, in one
// pass over each point's views, and its hand-derived reverse pass. No LibTorch here: the caller
// splits the points between threads; this file only computes, so it can be compiled with the
// flags that let the compiler vectorise square roots (-fno-math-errno).

#include <cstdint>

namespace mvpose::geometry::kernel {

/// One batch of triangulation problems, contiguous, all in one floating type T.
template <typename T>
struct DltProblem {
  const T* points = nullptr;       ///< [N, V, 2] pixel coordinates
  const T* projections = nullptr;  ///< [N, V, 3, 4] P = K [R | t]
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

/// world[3 i + k] for points i in [begin, end): the triangulated point, NaN where it cannot be
/// triangulated (the rules of triangulation.h).
template <typename T>
void dlt_sii_forward(const DltProblem<T>& problem, int64_t begin, int64_t end, T* world);

/// Gradients of sum(grad_world * world) with respect to the inputs, for points [begin, end).
template <typename T>
void dlt_sii_backward(const DltProblem<T>& problem, const T* grad_world, int64_t begin, int64_t end,
                      const DltGradients<T>& gradients);

/// Floating-point operations per point of one forward and one reverse pass (counted by running
/// the kernel's code on a counting number type), for the benchmark's arithmetic floor. The
/// reverse pass computes the points' gradient, and the cameras' and confidences' when
/// `camera_gradients`.
struct DltFlops {
  int64_t forward = 0;
  int64_t backward = 0;  ///< the reverse pass, its forward solve included
};
DltFlops dlt_sii_flops(int64_t views, int64_t iterations, bool confidences,
                       bool camera_gradients = true);

/// Independent float multiply-adds per round of multiply_add_probe.
constexpr int64_t kProbeOperationsPerRound = 256;
/// Runs `rounds` rounds of independent float multiplies and adds in the kernel's SIMD packs, on
/// the calling thread: the best rate this build's kernel arithmetic could reach (every operation
/// of the kernel, square roots and divisions included, counted as one of these). Returns a value
/// that depends on every operation, so that none is optimised away.
float multiply_add_probe(int64_t rounds);

}  // namespace mvpose::geometry::kernel
