#pragma once

// BatchNorm for data-parallel training (Ioffe & Szegedy 2015 over the global batch). Each process
// of a data-parallel run holds a share of every batch; local BatchNorm normalises each share by
// its own statistics, so N processes train a different network than one process with the same
// global batch. Synchronised, the per-channel mean and variance are summed over the replicas
// (one all-reduce in the forward, one in the backward), so every share is normalised by the
// global batch's statistics and the running statistics follow the global batch: N processes
// compute what one process computes, to rounding.
//
// The modules that hold BatchNorm layers (ResNet's blocks and stem, the decoder) derive from
// ReplicaBatchNorm and call their BatchNorm through apply_batchnorm(), so synchronize_batchnorm()
// switches a whole network between local and synchronised BatchNorm without changing its
// modules (state dicts, pretrained weights and folding see torch::nn::BatchNorm2d as before).

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/types.h>

#include <memory>

#include "core/replica_group.h"

namespace mvpose::models {

class ReplicaBatchNorm {
 public:
  virtual ~ReplicaBatchNorm() = default;
  /// The group whose batch statistics training uses (null: this process's batch alone).
  std::shared_ptr<const core::ReplicaGroup> batchnorm_group;
};

/// `bn` applied to x [N, C, H, W]: in training with a group of more than one process,
/// normalised by the statistics of the whole group's batch (and its running statistics updated
/// with them); otherwise bn's own forward.
torch::Tensor apply_batchnorm(torch::nn::BatchNorm2dImpl& bn, const torch::Tensor& x,
                              const std::shared_ptr<const core::ReplicaGroup>& group);

/// Sets `group` on every ReplicaBatchNorm module of `module` (null: local BatchNorm again).
void synchronize_batchnorm(torch::nn::Module& module,
                           const std::shared_ptr<const core::ReplicaGroup>& group);

/// The sum of `x` over the group's processes, differentiable: each process's loss depends on
/// every process's term, so the gradient reaching a term is the sum over the group of the
/// gradients of the sum (with gradients summed across processes afterwards, as
/// train/distributed.h does, this is the gradient of the sum of the processes' losses).
torch::Tensor replica_sum(const torch::Tensor& x,
                          const std::shared_ptr<const core::ReplicaGroup>& group);

}  // namespace mvpose::models
