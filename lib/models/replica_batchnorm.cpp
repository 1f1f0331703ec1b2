#include "models/replica_batchnorm.h"

#include <torch/torch.h>

#include <cstdint>

namespace mvpose::models {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// The forward sums over the group; the backward sums the incoming gradients over the group.
// The group outlives every graph built while it is set (the trainer holds it for the whole run),
// so its address is what the graph keeps.
struct ReplicaSumFunction : public torch::autograd::Function<ReplicaSumFunction> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x,
                               const core::ReplicaGroup* group) {
    ctx->saved_data["group"] = static_cast<int64_t>(reinterpret_cast<intptr_t>(group));
    std::vector<torch::Tensor> total{x.clone()};
    group->sum(total);
    return total[0];
  }
  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto* group =
        reinterpret_cast<const core::ReplicaGroup*>(ctx->saved_data["group"].toInt());
    std::vector<torch::Tensor> total{grads[0].contiguous().clone()};
    group->sum(total);
    return {total[0], torch::Tensor()};
  }
};

}  // namespace

torch::Tensor replica_sum(const torch::Tensor& x,
                          const std::shared_ptr<const core::ReplicaGroup>& group) {
  return ReplicaSumFunction::apply(x.contiguous(), group.get());
}

torch::Tensor apply_batchnorm(torch::nn::BatchNorm2dImpl& bn, const torch::Tensor& x,
                              const std::shared_ptr<const core::ReplicaGroup>& group) {
  if (!bn.is_training() || !group || group->size() <= 1) return bn.forward(x);
  TORCH_CHECK(x.dim() == 4, "BatchNorm2d expects [N, C, H, W], got ", x.sizes());
  const auto& options = bn.options;
  const int64_t channels = x.size(1);
  const std::vector<int64_t> reduced{0, 2, 3};
  const std::vector<int64_t> per_channel{1, channels, 1, 1};
  // One all-reduce of the first two moments about a shift that every process shares (the
  // running mean, close to the batch mean, so E[d^2] - E[d]^2 loses little to cancellation).
  const torch::Tensor shift =
      (options.track_running_stats() ? bn.running_mean : torch::zeros({channels}, x.options()))
          .detach()
          .clone()
          .view(per_channel);
  const torch::Tensor d = x - shift;
  const torch::Tensor local_count =
      torch::full({1}, static_cast<double>(x.numel() / channels), x.options());
  const torch::Tensor sums =
      replica_sum(torch::cat({d.sum(reduced), (d * d).sum(reduced), local_count}), group);
  const torch::Tensor count = sums.narrow(0, 2 * channels, 1).detach();
  const torch::Tensor first = sums.narrow(0, 0, channels) / count;
  const torch::Tensor second = sums.narrow(0, channels, channels) / count;
  const torch::Tensor mean = shift.view({channels}) + first;
  const torch::Tensor variance = (second - first * first).clamp_min(0.0);
  const torch::Tensor centred = x - mean.view(per_channel);
  torch::Tensor y = centred * torch::rsqrt(variance + options.eps()).view(per_channel);
  if (options.affine()) y = y * bn.weight.view(per_channel) + bn.bias.view(per_channel);
  if (options.track_running_stats()) {
    torch::NoGradGuard no_grad;
    bn.num_batches_tracked += 1;
    const double n = count.item<double>();
    const double momentum = options.momentum().has_value()
                                ? *options.momentum()
                                : 1.0 / static_cast<double>(bn.num_batches_tracked.item<int64_t>());
    bn.running_mean.mul_(1.0 - momentum).add_(mean.detach(), momentum);
    // The running variance is the unbiased one, as BatchNorm keeps it.
    bn.running_var.mul_(1.0 - momentum)
        .add_(variance.detach() * (n / std::max(1.0, n - 1.0)), momentum);
  }
  return y;
}

void synchronize_batchnorm(torch::nn::Module& module,
                           const std::shared_ptr<const core::ReplicaGroup>& group) {
  for (const auto& child : module.modules(/*include_self=*/true))
    if (auto* holder = dynamic_cast<ReplicaBatchNorm*>(child.get()))
      holder->batchnorm_group = group;
}

}  // namespace mvpose::models
