#include "core/device.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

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

}  // namespace
}  // namespace mvpose::core
