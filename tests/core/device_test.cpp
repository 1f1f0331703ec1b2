#include "core/device.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

#include "../sanitizers/address_sanitizer.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mvpose::core {
namespace {

#if defined(__GLIBC__)
// glibc's default serves a block of this size by mmap (its dynamic threshold starts at 128 KiB)
// and unmaps it on free, so the next one faults its pages in again; after reuse_freed_memory()
// it comes from the heap and stays there when freed.
TEST(ReuseFreedMemory, LargeBlocksComeFromTheHeapAndStayWhenFreed) {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables && std::strstr(tunables, "glibc.malloc."))
    GTEST_SKIP() << "GLIBC_TUNABLES sets malloc tunables: reuse_freed_memory() leaves them";
  if (mvpose::testing::kAddressSanitizer)
    GTEST_SKIP() << "AddressSanitizer's allocator replaces glibc's malloc in this build";
  reuse_freed_memory();
  constexpr size_t kBytes = 16 << 20;
  const struct mallinfo2 before = mallinfo2();
  void* block = std::malloc(kBytes);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBytes);
  const struct mallinfo2 holding = mallinfo2();
  EXPECT_EQ(holding.hblks, before.hblks) << "the block was mmapped";
  std::free(block);
  const struct mallinfo2 after = mallinfo2();
  EXPECT_GE(after.fordblks, kBytes) << "the freed block was returned to the system";
  EXPECT_GE(after.arena, holding.arena);
}
#endif

TEST(SetThreads, RefusesANegativeCount) { EXPECT_ANY_THROW(set_threads(-1)); }

// at::parallel_for is a template compiled into mvpose's own code: with LibTorch's OpenMP backend
// it runs its tasks on the threads set_threads asks for only where that code is compiled with
// OpenMP (CMakeLists.txt); without, on the calling thread alone.
TEST(SetThreads, ParallelLoopsInMvposeCodeRunOnThatManyThreads) {
  const int before = at::get_num_threads();
  set_threads(2);
  std::mutex mutex;
  std::set<std::thread::id> seen;
  at::parallel_for(0, 2, 1, [&](int64_t, int64_t) {
    const std::lock_guard<std::mutex> lock(mutex);
    seen.insert(std::this_thread::get_id());
  });
  at::set_num_threads(before);
  EXPECT_EQ(seen.size(), 2u) << "at::parallel_for ran its two tasks on one thread";
}

}  // namespace
}  // namespace mvpose::core
