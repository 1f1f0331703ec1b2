#include "core/crc32.h"

#include <gtest/gtest.h>

namespace mvpose::core {
namespace {

TEST(Crc32, MatchesTheStandardCheckValue) {
  // The CRC-32 check value of the ASCII digits 1-9 (zlib.crc32(b"123456789") == 0xCBF43926).
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
}

TEST(Crc32, ContinuesAcrossPiecesAsZlibDoes) {
  // zlib.crc32(b"6789", zlib.crc32(b"12345")) == zlib.crc32(b"123456789").
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0, 0xCBF43926u), 0xCBF43926u);
}

}  // namespace
}  // namespace mvpose::core
