#pragma once

// Data-parallel training on LibTorch's own distributed engine, c10d: one process per device (or
// per share of a CPU's cores), each with a replica of the network and its share of every global
// batch; gradients summed across the processes by Gloo all-reduces (ProcessGroupGloo), in
// buckets launched while the backward pass is still running.
//
// The processes find each other with the torchrun conventions: RANK, WORLD_SIZE, LOCAL_RANK,
// LOCAL_WORLD_SIZE, MASTER_ADDR and MASTER_PORT in the environment (launcher.h sets them for
// `mvpose train --nproc N`); rank 0 serves the rendezvous (c10d::TCPStore) at MASTER_ADDR:PORT.
//
// How the arithmetic stays that of one process: each rank's loss is its share's mean loss
// weighted by its share of the global batch, so the sum over ranks is the global batch's mean
// loss, and the summed gradients are its gradients. The same is true of the data order (a batch
// is a function of seed, epoch and position, data/loader.h) and, with synchronised BatchNorm
// (models/replica_batchnorm.h), of the BatchNorm statistics.

#include <torch/nn/module.h>
#include <torch/types.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "core/replica_group.h"

namespace mvpose::train {

/// Where this process stands in a data-parallel run.
struct World {
  int rank = 0;
  int size = 1;
  /// Rank among the processes of this machine, and their number.
  int local_rank = 0;
  int local_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 0;

  bool distributed() const { return size > 1; }
};

/// The world of the torchrun variables; one process (size 1) when WORLD_SIZE is unset. Throws
/// mvpose::Error naming the variable that is missing or wrong.
World world_from_environment();

/// Whether this build has c10d's Gloo process group (Debian's libgloo-dev at build time).
bool distributed_available();

/// A c10d Gloo process group over the world's processes.
class ProcessGroup final : public core::ReplicaGroup {
 public:
  /// Meets the other processes (rank 0 serves the rendezvous) and connects to every one. Throws
  /// mvpose::Error naming the ranks that did not arrive within `timeout`, which also bounds
  /// every collective afterwards (a peer that died or hangs is reported, not waited for).
  static std::shared_ptr<ProcessGroup> join(const World& world, std::chrono::seconds timeout);
  ~ProcessGroup() override;

  int rank() const override;
  int size() const override;
  void sum(std::vector<torch::Tensor>& tensors) const override;

  struct Pending;
  /// Starts summing `tensor` in place; finish it with wait().
  std::shared_ptr<Pending> start_sum(torch::Tensor tensor) const;
  static void wait(Pending& pending);
  /// Replaces each tensor by rank 0's.
  void broadcast(std::vector<torch::Tensor>& tensors) const;

  struct State;

 private:
  explicit ProcessGroup(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

/// Sums the gradients of `parameters` over the group after each backward pass. Parameters are
/// packed into buckets of about `bucket_bytes`, in the reverse of their order (the order in which
/// the backward pass produces their gradients); a bucket's all-reduce starts as soon as its last
/// gradient is ready, while the backward pass goes on with the earlier layers.
class GradientSync {
 public:
  GradientSync(std::vector<torch::Tensor> parameters, std::shared_ptr<const ProcessGroup> group,
               int64_t bucket_bytes = 25 << 20);
  ~GradientSync();
  GradientSync(const GradientSync&) = delete;
  GradientSync& operator=(const GradientSync&) = delete;

  /// After backward(): waits for every bucket (starting those whose gradients did not all
  /// arrive, with zeros for the missing ones), then sets each parameter's gradient to the sum.
  void finish();
  size_t buckets() const;
  /// Seconds finish() waited for the all-reduces since the last call to this (the share of a
  /// step that communication did not hide).
  double take_wait_seconds();

 private:
  struct Bucket;
  void gradient_ready(size_t parameter, const torch::Tensor& gradient);
  void start(Bucket& bucket);

  std::vector<torch::Tensor> parameters_;
  std::shared_ptr<const ProcessGroup> group_;
  std::vector<Bucket> buckets_;
  // Per parameter: its bucket and offset there.
  std::vector<size_t> bucket_of_;
  std::vector<int64_t> offset_of_;
  std::vector<bool> ready_;
  std::vector<unsigned> hooks_;
  double wait_seconds_ = 0.0;
};

/// Every parameter and buffer of the replicas set to rank 0's.
void broadcast_weights(torch::nn::Module& module, const ProcessGroup& group);

}  // namespace mvpose::train
