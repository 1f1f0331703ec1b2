#pragma once

// Checkpoints of untrained tiny models on the tiny synthetic dataset (../train/training_fixture.h):
// what export, predict and eval need is a model file, not a good model.

#include <filesystem>
#include <string>
#include <vector>

#include "../train/training_fixture.h"
#include "core/options.h"
#include "models/multiview_pose.h"
#include "train/checkpoint.h"

namespace mvpose::testing {

/// Writes a checkpoint of a freshly initialised model of `config` (seeded) to `path`.
inline void write_untrained_checkpoint(const core::Config& config, const std::string& path) {
  torch::manual_seed(3);
  models::MultiViewPose model(train::model_options(config));
  train::Checkpoint checkpoint = train::capture_checkpoint(*model, nullptr);
  checkpoint.config_yaml = config.to_yaml(false);
  checkpoint.step = 7;
  train::save_checkpoint(path, checkpoint);
}

}  // namespace mvpose::testing
