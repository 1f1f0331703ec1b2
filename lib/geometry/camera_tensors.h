#pragma once

// Bridges between geometry::Camera (Eigen, double) and the tensors the models and the DLT use.

#include <torch/types.h>

#include <Eigen/Core>
#include <vector>

#include "geometry/camera.h"

namespace mvpose::geometry {

/// P = K [R | t] of each camera (no distortion): [V, 3, 4] float64 on the CPU.
torch::Tensor projection_tensor(const std::vector<Camera>& cameras);

/// An Eigen matrix as a [rows, cols] float64 CPU tensor (a copy).
torch::Tensor to_tensor(const Eigen::MatrixXd& matrix);

/// A 2-D tensor (any dtype or device) as an Eigen matrix of the same shape (a copy).
Eigen::MatrixXd to_eigen(const torch::Tensor& tensor);

}  // namespace mvpose::geometry
