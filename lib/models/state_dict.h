#pragma once

// Strict loading of a state dict (name -> tensor) into a module: every parameter and buffer
// present with its shape and dtype, nothing else in the file. What checkpoints, model files and
// torchvision encoders are read with (pretrained.h is the lenient, reporting loader for the
// files the field starts from).

#include <torch/nn/module.h>
#include <torch/types.h>

#include <map>
#include <string>
#include <vector>

namespace mvpose::models {

/// Loads a state dict file (a dict of name -> tensor, saved by Python `torch.save` in the zip
/// format, as scripts/export_torchvision_weights.py writes it) into `module`. Every parameter and
/// buffer must be present with the same shape and dtype and the file must hold nothing else
/// (keys starting with one of `ignored_prefixes` excepted); otherwise throws mvpose::Error naming
/// the file and the first missing, unexpected or mismatched entry.
void load_state_dict(torch::nn::Module& module, const std::string& path,
                     const std::vector<std::string>& ignored_prefixes = {});

/// The same for a dict already in memory; errors name `origin` (the file it came from).
void load_state_dict(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& entries,
                     const std::string& origin,
                     const std::vector<std::string>& ignored_prefixes = {});

}  // namespace mvpose::models
