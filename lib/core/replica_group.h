#pragma once

// core::ReplicaGroup: the processes of a data-parallel run, each holding a replica of the same
// network and its share of every batch. The layers that need to agree across replicas
// (synchronised BatchNorm in models/, the split validation pass in eval/) see only this
// interface; train/distributed.h implements it on c10d.

#include <torch/types.h>

#include <vector>

namespace mvpose::core {

class ReplicaGroup {
 public:
  virtual ~ReplicaGroup() = default;
  /// This process's index, 0 .. size() - 1.
  virtual int rank() const = 0;
  /// Processes in the group.
  virtual int size() const = 0;
  /// Replaces each tensor by its sum over the group (every process calls it, in the same order,
  /// with tensors of the same shapes). Throws mvpose::Error when a peer is gone or times out.
  virtual void sum(std::vector<torch::Tensor>& tensors) const = 0;
};

}  // namespace mvpose::core
