#include "core/device.h"

#include <ATen/Parallel.h>
#include <torch/cuda.h>

#include <cstdlib>
#include <cstring>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "core/error.h"

namespace mvpose::core {

torch::Device resolve_device(const std::string& spec) {
  if (spec == "auto")
    return torch::cuda::is_available() ? torch::Device(torch::kCUDA, 0) : torch::kCPU;
  if (spec == "cpu") return torch::kCPU;
  if (spec.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available())
      throw Error("device '" + spec +
                  "' requested but CUDA is not available (use device=cpu or auto)");
    int index = 0;
    if (spec.size() > 4) {
      if (spec[4] != ':') throw Error("unknown device '" + spec + "' (auto|cpu|cuda|cuda:N)");
      try {
        index = std::stoi(spec.substr(5));
      } catch (const std::exception&) {
        throw Error("unknown device '" + spec + "' (auto|cpu|cuda|cuda:N)");
      }
    }
    const int count = static_cast<int>(torch::cuda::device_count());
    if (index < 0 || index >= count)
      throw Error("device '" + spec + "': only " + std::to_string(count) + " CUDA device(s)");
    return torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
  }
  throw Error("unknown device '" + spec + "' (auto|cpu|cuda|cuda:N)");
}

void set_threads(int64_t threads) {
  if (threads < 0)
    throw Error("threads must be >= 0 (0 = all cores), got " + std::to_string(threads));
  const int n = threads > 0 ? static_cast<int>(threads)
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(n);
}

void reuse_freed_memory() {
#if defined(__GLIBC__)
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables && std::strstr(tunables, "glibc.malloc.")) return;
  // The largest mmap threshold glibc accepts on 64-bit (half its 64 MiB heap size): blocks up to
  // it come from the heap and are reused; the trim threshold keeps up to 1 GiB of freed heap.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

}  // namespace mvpose::core
