#include "geometry/camera_tensors.h"

#include <torch/torch.h>

#include "core/error.h"

namespace mvpose::geometry {

torch::Tensor projection_tensor(const std::vector<Camera>& cameras) {
  auto out = torch::empty({static_cast<int64_t>(cameras.size()), 3, 4}, torch::kFloat64);
  auto a = out.accessor<double, 3>();
  for (size_t v = 0; v < cameras.size(); ++v) {
    const Eigen::Matrix<double, 3, 4> p = cameras[v].projection();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) a[v][r][c] = p(r, c);
  }
  return out;
}

torch::Tensor to_tensor(const Eigen::MatrixXd& matrix) {
  auto out = torch::empty({matrix.rows(), matrix.cols()}, torch::kFloat64);
  auto a = out.accessor<double, 2>();
  for (Eigen::Index r = 0; r < matrix.rows(); ++r)
    for (Eigen::Index c = 0; c < matrix.cols(); ++c) a[r][c] = matrix(r, c);
  return out;
}

Eigen::MatrixXd to_eigen(const torch::Tensor& tensor) {
  if (tensor.dim() != 2)
    throw Error("to_eigen: expected a 2-D tensor, got " + c10::str(tensor.sizes()));
  const auto cpu = tensor.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  auto a = cpu.accessor<double, 2>();
  Eigen::MatrixXd out(cpu.size(0), cpu.size(1));
  for (Eigen::Index r = 0; r < out.rows(); ++r)
    for (Eigen::Index c = 0; c < out.cols(); ++c) out(r, c) = a[r][c];
  return out;
}

}  // namespace mvpose::geometry
