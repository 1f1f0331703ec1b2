#pragma once

// eval::Evaluator: a model run over a loader's samples without gradients, its errors collected
// per sample with the sample's ids (results.h turns them into the paper's tables). Used by the
// validation pass of training and by `mvpose eval`.

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "core/replica_group.h"
#include "data/loader.h"
#include "data/sample.h"
#include "eval/diagnostics.h"
#include "eval/metrics.h"
#include "eval/results.h"
#include "models/multiview_pose.h"

namespace mvpose::eval {

/// The errors of one batch of predictions against its labels.
// joints_3d: [B, J, 3] predicted; joints_2d: [B, V, J, 2] predicted (any device); the labels and
// validity come from `batch`; `root`: root joint of the joint set.
BatchErrors batch_errors(const torch::Tensor& joints_3d, const torch::Tensor& joints_2d,
                         const data::Batch& batch, int64_t root);

struct EvaluatorOptions {
  /// Device the model is on; batches are copied there.
  torch::Device device = torch::kCPU;
  /// Root joint for root-relative errors.
  int64_t root = 0;
  /// Names of the joints, for the per-joint 2D errors ("joint <j>" when empty).
  std::vector<std::string> joint_names;
  /// Batches evaluated (0: the whole loader epoch).
  int64_t max_batches = 0;
  /// Show a progress bar / log lines.
  bool progress = false;
  /// The processes of a data-parallel run, which split the batches between them (batch b goes
  /// to rank b mod size) and share the predictions, so every process returns the errors of all
  /// the batches, equal to one process's; null: this process runs every batch.
  std::shared_ptr<const core::ReplicaGroup> replicas;
};

class Evaluator {
 public:
  explicit Evaluator(EvaluatorOptions options) : options_(options) {}

  /// Runs `model` in eval mode over one epoch of `loader` (epoch 0: its order is fixed) and
  /// returns the accumulated errors; the model's train/eval mode is restored afterwards. With
  /// `statistics`, also the per-joint confidence and spread over all the samples evaluated.
  ResultsAccumulator run(models::MultiViewPose& model, data::Loader& loader,
                         JointStatistics* statistics = nullptr) const;

 private:
  EvaluatorOptions options_;
};

/// Batch tensors on `device` (non-blocking copies from pinned memory when it is CUDA).
data::Batch batch_to(const data::Batch& batch, torch::Device device);

}  // namespace mvpose::eval
