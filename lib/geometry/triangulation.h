#pragma once

// Differentiable linear triangulation (DLT), batched over any leading dimensions.
//   dlt_sii: the paper's Algorithm 1, Shifted Inverse Iterations on AᵀA (Remelli et al. 2020,
//            §3.3), with the 4x4 shifted system solved in closed form. Two implementations of
//            the same arithmetic:
//              dlt_sii_fused      one operator on CPU: a kernel over points (SIMD packs, threads)
//                                 and a hand-derived backward (dlt_sii_kernel.h);
//              dlt_sii_composite  tensor operations (Cholesky on [N] slabs), any device; the
//                                 reference the fused one is tested against.
//            dlt_sii calls the fused one on CPU and the composite one elsewhere.
//   dlt_svd: the last right singular vector of A (at::linalg_svd).
// All solve the same conditioned system (see triangulation.cpp), are differentiable with respect
// to points, projection matrices and confidences, and deterministic.
//
// A point gets NaN (and contributes exactly zero to every gradient) when it cannot be
// triangulated: fewer than two views with a positive confidence, a used view whose camera is
// degenerate (left 3x3 block of P singular: no finite camera centre), all used camera centres
// coincident, or a solution at infinity. Views with confidence 0 (or NaN) are ignored entirely,
// whatever their points and projection matrices hold (NaN included).

#include <torch/types.h>

#include <string>

#include "core/enum_names.h"

namespace mvpose::geometry {

/// The two DLT solvers.
enum class DltMethod {
  kSii,  ///< Algorithm 1, shifted inverse iterations
  kSvd,  ///< the last right singular vector
};
constexpr core::EnumName<DltMethod> kDltMethodNames[] = {{DltMethod::kSii, "sii"},
                                                         {DltMethod::kSvd, "svd"}};
constexpr const auto& enum_names(DltMethod) { return kDltMethodNames; }

struct DltOptions {
  /// Number of shifted inverse iterations T (Algorithm 1).
  int64_t iterations = 2;
  /// Shift σ added to the diagonal of the conditioned AᵀA (Algorithm 1); see the .cpp for its
  /// scale.
  double sigma = 1e-3;
  /// Condition A (world normalised by the rig, unit rows, confidences normalised); see the .cpp.
  bool condition = true;

  template <typename Binder>
  void bind(Binder& b) {
    b("iterations", iterations, "shifted inverse iterations T (Algorithm 1)");
    b("sigma", sigma, "shift added to the conditioned AᵀA (Algorithm 1)");
    b("condition", condition, "normalise world by the rig, unit rows, normalised confidences");
  }
  /// Throws mvpose::Error if a field is out of range.
  void check() const;
};

// points:      [..., V, 2] pixel coordinates (undistorted) in the images that `projections` map to
// projections: [..., V, 3, 4] P = K [R | t] (cast to the dtype of points)
// confidences: [..., V] weight per view (0 removes a view); undefined tensor = all ones
// returns:     [..., 3] world points, NaN where the point cannot be triangulated (see above)
torch::Tensor dlt_sii(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences = {}, const DltOptions& options = {});
torch::Tensor dlt_sii_fused(const torch::Tensor& points, const torch::Tensor& projections,
                            const torch::Tensor& confidences = {}, const DltOptions& options = {});
torch::Tensor dlt_sii_composite(const torch::Tensor& points, const torch::Tensor& projections,
                                const torch::Tensor& confidences = {},
                                const DltOptions& options = {});
torch::Tensor dlt_svd(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences = {}, const DltOptions& options = {});
/// dlt_sii or dlt_svd.
torch::Tensor dlt(DltMethod method, const torch::Tensor& points, const torch::Tensor& projections,
                  const torch::Tensor& confidences = {}, const DltOptions& options = {});

/// Throws mvpose::Error unless the tensors have the shapes, dtypes and device above.
void check_dlt_inputs(const torch::Tensor& points, const torch::Tensor& projections,
                      const torch::Tensor& confidences);

/// The DLT design matrix, conditioned as dlt_sii and dlt_svd use it (N = all leading dims).
struct DltSystem {
  torch::Tensor a;             ///< [N, 2V, 4] conditioned design matrix (rows of unused views 0)
  torch::Tensor world_shift;   ///< [N, 3] centre of the normalised world frame
  torch::Tensor world_scale;   ///< [N] its scale: x_world = shift + scale * x_normalised
  torch::Tensor enough_views;  ///< [N] bool, at least two views with positive confidence
  torch::Tensor valid;         ///< [N] bool, enough views, no degenerate camera, distinct centres
};
DltSystem build_dlt_system(const torch::Tensor& points, const torch::Tensor& projections,
                           const torch::Tensor& confidences, bool condition);

/// Number of points (over all leading dimensions) that cannot be triangulated (< 2 views).
int64_t count_underdetermined(const torch::Tensor& confidences, int64_t views);

/// projections: [..., 3, 4] -> [...] bool, true where the left 3x3 block is singular to the
/// working precision (|det| of its row-normalised copy below √eps of the dtype): such a camera
/// has no finite centre and makes every point that uses it NaN.
torch::Tensor degenerate_cameras(const torch::Tensor& projections);

}  // namespace mvpose::geometry
