#pragma once

// Tensor files Python writes: a dict of name -> tensor saved by `torch.save` in the zip format
// (state dicts, scripts/export_torchvision_weights.py, mvpose's exports).

#include <torch/types.h>

#include <map>
#include <string>

namespace mvpose::core {

/// Reads a dict of name -> tensor saved by Python `torch.save` in the zip format. Throws
/// mvpose::Error naming the file when it is missing, not such a file, or corrupt.
std::map<std::string, torch::Tensor> read_tensor_dict(const std::string& path);

}  // namespace mvpose::core
