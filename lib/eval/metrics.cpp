#include "eval/metrics.h"

#include <torch/torch.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <limits>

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

namespace {

using PoseMatrix = Eigen::Matrix<double, 3, Eigen::Dynamic>;

// `per_pose(predicted, target)` of each sample, [B] float64 on the CPU; NaN where a pose is not
// finite (its error cannot be measured, and is reported as a failure).
PoseErrors per_pose(const torch::Tensor& predicted, const torch::Tensor& target, const char* what,
                    const std::function<double(const PoseMatrix&, const PoseMatrix&)>& metric) {
  check_same(predicted, target, 3, 3, what);
  const auto p = predicted.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const auto t = target.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const int64_t samples = p.size(0), joints = p.size(1);
  auto mean = torch::empty({samples}, torch::kDouble);
  for (int64_t b = 0; b < samples; ++b) {
    const Eigen::Map<const PoseMatrix> pose(p.data_ptr<double>() + b * joints * 3, 3, joints);
    const Eigen::Map<const PoseMatrix> truth(t.data_ptr<double>() + b * joints * 3, 3, joints);
    mean[b] = pose.allFinite() && truth.allFinite() && joints > 0
                  ? metric(pose, truth)
                  : std::numeric_limits<double>::quiet_NaN();
  }
  return {mean, torch::full({samples}, joints > 0, torch::kBool)};
}

double mean_distance(const PoseMatrix& a, const PoseMatrix& b) {
  return (a - b).colwise().norm().mean();
}

PoseMatrix relative_to(const PoseMatrix& pose, int64_t root) {
  return pose.colwise() - pose.col(root);
}

void check_root(const torch::Tensor& predicted, int64_t root, const char* what) {
  if (predicted.dim() == 3 && (root < 0 || root >= predicted.size(1)))
    throw Error(std::string(what) + ": root joint " + std::to_string(root) + " is not one of " +
                std::to_string(predicted.size(1)));
}

// The share of the joints other than `root` within `threshold` of the target, %. Root-relative
// poses put the root on the target whatever the prediction, so counting it would add a hit to
// every pose (MPI-INF-3DHP's joint groups leave the pelvis out too). NaN for a pose of the root
// alone.
double pck(const PoseMatrix& predicted, const PoseMatrix& target, int64_t root, double threshold) {
  const Eigen::ArrayXd distance = (predicted - target).colwise().norm().transpose().array();
  if (distance.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  int64_t hits = 0;
  for (Eigen::Index j = 0; j < distance.size(); ++j)
    if (j != root && distance(j) <= threshold) ++hits;
  return 100.0 * static_cast<double>(hits) / static_cast<double>(distance.size() - 1);
}

}  // namespace

PoseErrors mpjpe_procrustes_per_sample(const torch::Tensor& predicted,
                                       const torch::Tensor& target) {
  return per_pose(predicted, target, "P-MPJPE", [](const PoseMatrix& p, const PoseMatrix& t) {
    // Umeyama (1991): the rotation from the SVD of the centred cross-covariance, a reflection
    // turned into the nearest rotation, the scale from the singular values.
    const Eigen::Vector3d p_mean = p.rowwise().mean(), t_mean = t.rowwise().mean();
    const PoseMatrix pc = p.colwise() - p_mean, tc = t.colwise() - t_mean;
    const double spread = pc.squaredNorm();
    if (!(spread > 0)) return mean_distance(p.colwise() - p_mean + t_mean, t);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(tc * pc.transpose(),
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Vector3d sign(1, 1, 1);
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) sign.z() = -1;
    const Eigen::Matrix3d rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
    const double scale = svd.singularValues().dot(sign) / spread;
    const PoseMatrix aligned = ((scale * rotation) * pc).colwise() + t_mean;
    return mean_distance(aligned, t);
  });
}

PoseErrors mpjpe_scaled_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                                   int64_t root) {
  check_root(predicted, root, "N-MPJPE");
  return per_pose(predicted, target, "N-MPJPE", [root](const PoseMatrix& p, const PoseMatrix& t) {
    const PoseMatrix pr = relative_to(p, root), tr = relative_to(t, root);
    const double norm = pr.squaredNorm();
    const double scale = norm > 0 ? (pr.array() * tr.array()).sum() / norm : 1.0;
    return mean_distance(scale * pr, tr);
  });
}

PoseErrors pck3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                            int64_t root, double threshold_mm) {
  check_root(predicted, root, "PCK3D");
  return per_pose(predicted, target, "PCK3D", [=](const PoseMatrix& p, const PoseMatrix& t) {
    return pck(relative_to(p, root), relative_to(t, root), root, threshold_mm);
  });
}

PoseErrors auc3d_per_sample(const torch::Tensor& predicted, const torch::Tensor& target,
                            int64_t root, double max_mm, double step_mm) {
  check_root(predicted, root, "AUC");
  if (!(step_mm > 0) || !(max_mm >= 0)) throw Error("AUC: the thresholds must be 0 to max by step");
  return per_pose(predicted, target, "AUC", [=](const PoseMatrix& p, const PoseMatrix& t) {
    const PoseMatrix pr = relative_to(p, root), tr = relative_to(t, root);
    double sum = 0;
    int thresholds = 0;
    for (double threshold = 0; threshold <= max_mm + 1e-9; threshold += step_mm, ++thresholds)
      sum += pck(pr, tr, root, threshold);
    return sum / thresholds;
  });
}

}  // namespace mvpose::eval
