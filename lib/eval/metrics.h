#pragma once

// Pose errors, used both as training losses and as evaluation metrics (Remelli et al. 2020, §4).
//   2D-MPJPE: mean Euclidean distance of predicted to true 2D joints, crop pixels (stage 1).
//   3D-MPJPE: mean Euclidean distance of predicted to true 3D joints, world millimetres, with no
//             rigid alignment (stage 2 and the paper's reported metric).
//   Root-relative 3D-MPJPE: both poses translated so that their root joints coincide.
// Masks say which views and joints count. A masked entry never influences a result, even when it
// holds NaN; a non-finite prediction at a counted entry makes the result non-finite, so that a
// failure is reported rather than averaged away.

#include <torch/types.h>

namespace mvpose::eval {

/// Errors with the entries they were computed from.
struct PoseErrors {
  /// Mean joint error per entry; 0 where `counted` is false.
  torch::Tensor mean;
  /// Whether the entry had at least one valid joint (bool, the shape of `mean`).
  torch::Tensor counted;
};

// predicted, target: [B, V, J, 2] crop pixels
// view_valid:        [B, V] bool or 0/1 (a missing view counts nowhere)
// joint_valid:       [B, V, J] bool or 0/1; undefined = every joint
// returns:           mean over the valid joints of each view, [B, V] pixels
PoseErrors mpjpe_2d_per_view(const torch::Tensor& predicted, const torch::Tensor& target,
                             const torch::Tensor& view_valid,
                             const torch::Tensor& joint_valid = {});

// predicted, target: [B, J, 3] world millimetres
// joint_valid:       [B, J] bool or 0/1; undefined = every joint
// returns:           mean over the valid joints of each sample, [B] millimetres
PoseErrors mpjpe_3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                               const torch::Tensor& joint_valid = {});

// As mpjpe_3d_per_sample after translating each pose so that joint `root` is at the origin.
// A sample whose root joint is invalid is not counted (there is no reference to align to).
PoseErrors mpjpe_3d_root_relative_per_sample(const torch::Tensor& predicted,
                                             const torch::Tensor& target, int64_t root,
                                             const torch::Tensor& joint_valid = {});

// The field's other 3D metrics, for evaluation (no gradient), computed per sample in float64
// over every joint; a sample with a non-finite prediction gets NaN. predicted, target: [B, J, 3]
// world millimetres; each returns [B].
//   P-MPJPE: MPJPE after aligning the prediction to the target by the similarity transform
//            (rotation, translation, uniform scale) that minimises the squared error (Procrustes,
//            reflections excluded), mm.
//   N-MPJPE: MPJPE of the root-relative poses after scaling the prediction by the factor that
//            minimises the squared error, <p, t> / <p, p> (Rhodin et al. 2018), mm.
//   PCK3D:   percentage of joints within `threshold_mm` of the target, root-relative (both poses
//            translated so that joint `root` is at the origin, as MPI-INF-3DHP's protocol), over
//            the joints other than the root (whose root-relative error is 0 by construction).
//   AUC:     mean of PCK3D over the thresholds 0, 5, ..., `max_mm` (31 of them for 150 mm), %.
PoseErrors mpjpe_procrustes_per_sample(const torch::Tensor& predicted, const torch::Tensor& target);
PoseErrors mpjpe_scaled_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                                   int64_t root);
PoseErrors pck3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                            int64_t root, double threshold_mm = 150.0);
PoseErrors auc3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                            int64_t root, double max_mm = 150.0, double step_mm = 5.0);

// Stage-1 loss, scalar. The paper sums the 2D-MPJPE over views: per view, the mean distance over
// its valid joints; summed over the valid views of a sample; averaged over the samples that have
// at least one valid view (0 when none has). Its scale grows with the number of views, as the
// paper's learning rate assumes (4 views on both datasets).
torch::Tensor mpjpe_2d_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& view_valid, const torch::Tensor& joint_valid = {});

// Stage-2 loss, scalar: mpjpe_3d_per_sample averaged over the counted samples (0 when none is).
torch::Tensor mpjpe_3d_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& joint_valid = {});

// poses: [..., J, D] -> [..., J, D] with joint `root` at the origin.
torch::Tensor root_relative(const torch::Tensor& poses, int64_t root);

// Mean of the counted entries of `errors.mean` (a sample weight of one each), scalar; 0 when
// nothing is counted.
torch::Tensor mean_of_counted(const PoseErrors& errors);

}  // namespace mvpose::eval
