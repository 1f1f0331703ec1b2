#pragma once

#include <torch/types.h>

#include <string>

namespace mvpose::core {

/// Parses `auto|cpu|cuda|cuda:N`. `auto` is CUDA when torch::cuda::is_available(), else CPU.
/// Asking for CUDA on a machine without it is an error, not a silent fall-back.
torch::Device resolve_device(const std::string& spec);

/// Sets LibTorch's intra-op threads: `threads` > 0 as given, 0 for all cores. (LibTorch starts
/// with 1 thread in some builds, so every command sets it.)
void set_threads(int64_t threads);

}  // namespace mvpose::core
