#pragma once

// NumPy .npy files (format version 1.0/2.0, little-endian, C order): the plain array format of
// mvpose's dataset labels, written by numpy.save from any tool and read here without Python.

#include <cstdint>
#include <string>
#include <vector>

namespace mvpose::core {

struct NpyArray {
  /// NumPy dtype string: "<f4", "<f8", "<i2", "<i4", "<i8", "|u1", "|b1".
  std::string dtype;
  std::vector<int64_t> shape;
  std::vector<char> bytes;

  int64_t elements() const;
  size_t item_size() const;
  /// The values converted to T (any numeric dtype above); throws mvpose::Error for others.
  template <typename T>
  std::vector<T> as() const;
};

/// Reads `path`; errors name the file and what is wrong (bad magic, Fortran order, big-endian,
/// truncated data).
NpyArray read_npy(const std::string& path);
/// Writes atomically.
void write_npy(const std::string& path, const NpyArray& array);
NpyArray make_npy(const std::vector<float>& values, std::vector<int64_t> shape);
NpyArray make_npy(const std::vector<int32_t>& values, std::vector<int64_t> shape);
NpyArray make_npy(const std::vector<uint8_t>& values, std::vector<int64_t> shape);

}  // namespace mvpose::core
