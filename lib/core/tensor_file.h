#pragma once

// Tensor files Python writes: a dict of name -> tensor saved by `torch.save` in the zip format
// (state dicts, scripts/export_torchvision_weights.py, mvpose's exports).

#include <torch/types.h>

#include <map>
#include <string>
#include <vector>

namespace mvpose::core {

/// Reads a dict of name -> tensor saved by Python `torch.save` in the zip format. Throws
/// mvpose::Error naming the file when it is missing, not such a file, or corrupt.
std::map<std::string, torch::Tensor> read_tensor_dict(const std::string& path);
/// The first `shown` of `problems` joined by "; ", then "and N more": one error message for a
/// weights file with many faults (a file of another network) that stays readable.
std::string first_problems(const std::vector<std::string>& problems, size_t shown = 8);

/// The same, with `hint` (what the file should be and how to make one) after any error.
std::map<std::string, torch::Tensor> read_tensor_dict(const std::string& path,
                                                      const std::string& hint);

}  // namespace mvpose::core
