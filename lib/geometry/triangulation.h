#pragma once

// Differentiable linear triangulation (DLT), batched over any leading dimensions.
//   dlt_sii: the paper's Algorithm 1, Shifted Inverse Iterations on AᵀA (Remelli et al. 2020, §3.3).
//   dlt_svd: the reference, the last right singular vector of A.
// Both are autograd-friendly with respect to points and projection matrices, on CPU and CUDA.

#include <torch/types.h>

namespace mvpose::geometry {

struct DltOptions {
  /// Number of shifted inverse iterations T (Algorithm 1).
  int64_t iterations = 2;
  /// Shift σ added to the diagonal of the conditioned AᵀA (Algorithm 1).
  double sigma = 1e-3;
  /// Precondition A (world normalised by the rig, rows scaled to unit length); see the .cpp.
  bool condition = true;
};

// points:      [..., V, 2] pixel coordinates (undistorted) in the images that `projections` map to
// projections: [..., V, 3, 4] P = K [R | t]
// confidences: [..., V] weight per view (0 removes a view); undefined tensor = all ones
// returns:     [..., 3] world points; NaN where fewer than two views have a positive confidence
torch::Tensor dlt_sii(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences = {}, const DltOptions& options = {});
torch::Tensor dlt_svd(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences = {}, const DltOptions& options = {});

/// The DLT design matrix, conditioned as dlt_sii and dlt_svd use it.
struct DltSystem {
  torch::Tensor a;             ///< [N, 2V, 4] conditioned design matrix
  torch::Tensor world_shift;   ///< [N, 3] centre of the normalised world frame
  torch::Tensor world_scale;   ///< [N] its scale: x_world = shift + scale * x_normalised
  torch::Tensor enough_views;  ///< [N] bool, at least two views with positive confidence
};
DltSystem build_dlt_system(const torch::Tensor& points, const torch::Tensor& projections,
                           const torch::Tensor& confidences, bool condition);

/// Number of points (over all leading dimensions) that cannot be triangulated (< 2 views).
int64_t count_underdetermined(const torch::Tensor& confidences, int64_t views);

}  // namespace mvpose::geometry
