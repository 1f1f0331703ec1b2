#include "eval/metrics.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::eval {
namespace {

torch::Tensor as_mask(const torch::Tensor& mask, at::IntArrayRef shape, const torch::Tensor& like,
                      const char* what) {
  if (!mask.defined()) return torch::ones(shape, like.options().dtype(torch::kBool));
  if (mask.sizes() != shape)
    throw Error(std::string(what) + " must be " + c10::str(shape) + ", got " +
                c10::str(mask.sizes()));
  return mask.dtype() == torch::kBool ? mask : mask != 0;
}

void check_same(const torch::Tensor& predicted, const torch::Tensor& target, int64_t dims,
                int64_t coordinates, const char* what) {
  if (predicted.dim() != dims || predicted.size(-1) != coordinates ||
      predicted.sizes() != target.sizes())
    throw Error(std::string(what) + ": predicted and target must both be " +
                (dims == 4 ? "[B, V, J, 2]" : "[B, J, 3]") + ", got " +
                c10::str(predicted.sizes()) + " and " + c10::str(target.sizes()));
}

// errors: [..., J], valid: [..., J] -> mean over valid joints [...]
PoseErrors masked_joint_mean(const torch::Tensor& predicted, const torch::Tensor& target,
                             const torch::Tensor& valid) {
  // Masked differences are set to zero before the norm, so NaN in a masked entry reaches neither
  // the value nor the gradient (the norm's gradient at zero is defined as zero).
  const auto difference =
      torch::where(valid.unsqueeze(-1), predicted - target, torch::zeros_like(predicted));
  const auto distance = difference.norm(2, {-1});
  const auto count = valid.sum(-1);
  const auto counted = count > 0;
  const auto mean = distance.sum(-1) / count.clamp_min(1).to(distance.dtype());
  return {mean, counted};
}

}  // namespace

PoseErrors mpjpe_2d_per_view(const torch::Tensor& predicted, const torch::Tensor& target,
                             const torch::Tensor& view_valid, const torch::Tensor& joint_valid) {
  check_same(predicted, target, 4, 2, "mpjpe_2d");
  const auto views = as_mask(view_valid, predicted.sizes().slice(0, 2), predicted, "view_valid");
  const auto joints = as_mask(joint_valid, predicted.sizes().slice(0, 3), predicted, "joint_valid");
  return masked_joint_mean(predicted, target, joints & views.unsqueeze(-1));
}

PoseErrors mpjpe_3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                               const torch::Tensor& joint_valid) {
  check_same(predicted, target, 3, 3, "mpjpe_3d");
  const auto joints = as_mask(joint_valid, predicted.sizes().slice(0, 2), predicted, "joint_valid");
  return masked_joint_mean(predicted, target, joints);
}

PoseErrors mpjpe_3d_root_relative_per_sample(const torch::Tensor& predicted,
                                             const torch::Tensor& target, int64_t root,
                                             const torch::Tensor& joint_valid) {
  check_same(predicted, target, 3, 3, "mpjpe_3d_root_relative");
  const auto predicted_relative = root_relative(predicted, root);
  const auto joints = as_mask(joint_valid, predicted.sizes().slice(0, 2), predicted, "joint_valid");
  const auto root_valid = joints.select(1, root).unsqueeze(1);
  return masked_joint_mean(predicted_relative, root_relative(target, root), joints & root_valid);
}

torch::Tensor root_relative(const torch::Tensor& poses, int64_t root) {
  if (poses.dim() < 2 || root < 0 || root >= poses.size(-2))
    throw Error("root joint index " + std::to_string(root) + " is out of range for poses " +
                c10::str(poses.sizes()) + " (expected [..., J, D] with 0 <= root < J)");
  return poses - poses.narrow(-2, root, 1);
}

torch::Tensor mean_of_counted(const PoseErrors& errors) {
  const auto values = torch::where(errors.counted, errors.mean, torch::zeros_like(errors.mean));
  return values.sum() / errors.counted.sum().clamp_min(1).to(values.dtype());
}

torch::Tensor mpjpe_2d_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& view_valid, const torch::Tensor& joint_valid) {
  const auto per_view = mpjpe_2d_per_view(predicted, target, view_valid, joint_valid);
  const auto summed =
      torch::where(per_view.counted, per_view.mean, torch::zeros_like(per_view.mean)).sum(1);
  return mean_of_counted({summed, per_view.counted.any(1)});
}

torch::Tensor mpjpe_3d_loss(const torch::Tensor& predicted, const torch::Tensor& target,
                            const torch::Tensor& joint_valid) {
  return mean_of_counted(mpjpe_3d_per_sample(predicted, target, joint_valid));
}

}  // namespace mvpose::eval
