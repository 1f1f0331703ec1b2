#include "eval/diagnostics.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mvpose::eval {
namespace {

// points: [B, V, J, 2]; weight: [B, V, 1] 0/1 -> [J] spread, per view then averaged over views.
torch::Tensor spread_over_batch(const torch::Tensor& points, const torch::Tensor& weight) {
  const auto count = weight.sum(0);  // [V, 1]
  const auto mean = (points * weight.unsqueeze(-1)).sum(0) / count.clamp_min(1).unsqueeze(-1);
  const auto squared = (points - mean).pow(2).sum(-1) * weight;        // [B, V, J]
  const auto per_view = (squared.sum(0) / count.clamp_min(1)).sqrt();  // [V, J]
  const auto view_counts = (count >= 2).to(points.scalar_type());      // [V, 1]
  return (per_view * view_counts).sum(0) / view_counts.sum(0);         // [J]
}

}  // namespace

torch::Tensor JointStatistics::spread_ratio() const {
  return torch::where(target_spread > 0, predicted_spread / target_spread,
                      torch::full_like(target_spread, std::nan("")));
}

JointStatistics joint_statistics(const torch::Tensor& predicted, const torch::Tensor& target,
                                 const torch::Tensor& view_valid, const torch::Tensor& confidence) {
  if (predicted.dim() != 4 || predicted.size(-1) != 2 || target.sizes() != predicted.sizes())
    throw Error("joint_statistics: predicted and target must both be [B, V, J, 2], got " +
                c10::str(predicted.sizes()) + " and " + c10::str(target.sizes()));
  const int64_t b = predicted.size(0), v = predicted.size(1), j = predicted.size(2);
  if (view_valid.sizes() != torch::IntArrayRef({b, v}) ||
      confidence.sizes() != torch::IntArrayRef({b, v, j}))
    throw Error("joint_statistics: view_valid must be [B, V] and confidence [B, V, J], got " +
                c10::str(view_valid.sizes()) + " and " + c10::str(confidence.sizes()));
  torch::NoGradGuard no_grad;
  const auto p = predicted.detach().to(torch::kCPU, torch::kDouble);
  const auto t = target.detach().to(torch::kCPU, torch::kDouble);
  const auto w = view_valid.detach().to(torch::kCPU, torch::kDouble).unsqueeze(-1);  // [B, V, 1]
  // A masked view may hold NaN; it must not reach a sum.
  const auto keep = w.unsqueeze(-1) > 0;
  const auto p_clean = torch::where(keep, p, torch::zeros_like(p));
  const auto t_clean = torch::where(keep, t, torch::zeros_like(t));
  JointStatistics stats;
  const auto c = confidence.detach().to(torch::kCPU, torch::kDouble);
  stats.confidence = torch::where(w > 0, c, torch::zeros_like(c)).sum(0).sum(0) / w.sum(0).sum(0);
  stats.predicted_spread = spread_over_batch(p_clean, w);
  stats.target_spread = spread_over_batch(t_clean, w);
  return stats;
}

std::vector<std::pair<std::string, double>> gradient_norms_by_group(
    const std::vector<std::pair<std::string, torch::Tensor>>& named_parameters) {
  std::vector<std::pair<std::string, double>> groups;
  for (const auto& [name, parameter] : named_parameters) {
    const std::string group = name.substr(0, name.find('.'));
    auto found =
        std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == group; });
    if (found == groups.end()) found = groups.insert(groups.end(), {group, 0.0});
    const auto& grad = parameter.grad();
    if (grad.defined())
      found->second += grad.detach().to(torch::kDouble).pow(2).sum().item<double>();
  }
  for (auto& g : groups) g.second = std::sqrt(g.second);
  return groups;
}

}  // namespace mvpose::eval
