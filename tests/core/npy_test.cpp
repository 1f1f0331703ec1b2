#include "core/npy.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "../test_support.h"
#include "core/error.h"

namespace mvpose::core {
namespace {

namespace fs = std::filesystem;
using mvpose::testing::error_of;

// A version-1 .npy whose header claims `shape` over 48 bytes of float32 data.
std::string npy_claiming(const std::string& name, const std::string& shape) {
  const auto path = (fs::temp_directory_path() / ("mvpose_npy_" + name + ".npy")).string();
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  header.resize(118, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t length = static_cast<uint16_t>(header.size());
  out.write(reinterpret_cast<const char*>(&length), 2);
  out << header << std::string(48, '\0');
  return path;
}

TEST(Npy, TheDataIsReadWhenTheShapeFitsTheFile) {
  const auto array = read_npy(npy_claiming("fits", "(3, 4)"));
  EXPECT_EQ(array.shape, (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(array.as<float>().size(), 12u);
}

// A corrupt shape is an error naming the file before anything is allocated for it (it was a
// std::bad_alloc, or std::stoll's out_of_range, that named nothing).
TEST(Npy, AShapeLargerThanTheFileIsAnErrorNotAnAllocation) {
  const auto larger = npy_claiming("larger", "(3, 4294967296)");
  EXPECT_NE(error_of([&] { read_npy(larger); })
                .find(larger + ": truncated .npy data (expected 51539607552 bytes, the file "
                               "holds 48)"),
            std::string::npos)
      << error_of([&] { read_npy(larger); });
  const auto overflowing = npy_claiming("overflowing", "(999999999999999999993, 4)");
  EXPECT_NE(error_of([&] { read_npy(overflowing); }).find(overflowing + ": .npy shape"),
            std::string::npos)
      << error_of([&] { read_npy(overflowing); });
}

}  // namespace
}  // namespace mvpose::core
