#pragma once

// Instruments that tell a model that learns from one that does not. A network whose joints have
// collapsed predicts nearly the same 2D position whatever the image: its predictions spread far
// less across a batch than the targets do, and its heatmap distributions are often one-hot (a
// largest cell probability near 1) from the first steps on. Gradient norms per module group show
// which part of the network is being trained at all. The trainer logs all three
// (metrics_steps.csv for training batches, metrics_epochs.csv for validation passes);
// scripts/plot_metrics.py draws them.

#include <torch/types.h>

#include <string>
#include <utility>
#include <vector>

namespace mvpose::eval {

/// Per joint statistics of one batch.
struct JointStatistics {
  /// [J] mean over the valid views of the largest heatmap cell probability.
  torch::Tensor confidence;
  /// [J] spread of the predicted 2D positions across the batch, crop pixels: per view, the root
  /// mean squared distance of the samples' positions to their mean, then averaged over views.
  torch::Tensor predicted_spread;
  /// [J] the same spread of the target positions.
  torch::Tensor target_spread;
  /// [J] predicted_spread / target_spread (NaN where the targets do not spread).
  torch::Tensor spread_ratio() const;
};

// predicted, target: [B, V, J, 2] crop pixels; view_valid: [B, V] bool or 0/1;
// confidence: [B, V, J] largest heatmap probability. Views that are valid in fewer than two
// samples give no spread (they count with weight 0); a joint none of whose views does is NaN.
JointStatistics joint_statistics(const torch::Tensor& predicted, const torch::Tensor& target,
                                 const torch::Tensor& view_valid, const torch::Tensor& confidence);

/// The L2 norm of the gradients of each module group, the first component of the parameter name
/// ("encoder", "fusion", "decoder"), in the order the groups first appear. Parameters without a
/// gradient count as zero.
std::vector<std::pair<std::string, double>> gradient_norms_by_group(
    const std::vector<std::pair<std::string, torch::Tensor>>& named_parameters);

}  // namespace mvpose::eval
