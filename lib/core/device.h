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

/// Lets the C allocator keep freed tensor memory for the next allocation instead of returning it
/// to the system. glibc serves blocks above a (dynamic) threshold by mmap and trims the heap top
/// on free, so a training step that frees and reallocates its activations pays page faults and
/// the zeroing of fresh pages for each of them: a third of a small CPU training step here (1.46x
/// on the small experiment set's step, sys time 13.3 s -> 3.9 s in 80 steps). Called once by
/// `mvpose` at start; does nothing when GLIBC_TUNABLES sets malloc tunables (the user's choice
/// stands) or on other C libraries.
void reuse_freed_memory();

}  // namespace mvpose::core
