#include "core/npy.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <numeric>
#include <regex>

#include "core/error.h"
#include "core/io.h"

namespace mvpose::core {
namespace {

size_t dtype_size(const std::string& dtype, const std::string& path) {
  static const std::vector<std::pair<std::string, size_t>> known = {
      {"<f4", 4}, {"<f8", 8}, {"<i2", 2}, {"<i4", 4},
      {"<i8", 8}, {"|u1", 1}, {"|b1", 1}, {"|i1", 1}};
  for (const auto& [name, size] : known)
    if (name == dtype) return size;
  throw Error(path + ": unsupported .npy dtype '" + dtype + "' (little-endian numeric only)");
}

template <typename T, typename S>
void convert(const std::vector<char>& bytes, std::vector<T>* out) {
  const size_t n = bytes.size() / sizeof(S);
  out->resize(n);
  for (size_t i = 0; i < n; ++i) {
    S value;
    std::memcpy(&value, bytes.data() + i * sizeof(S), sizeof(S));
    (*out)[i] = static_cast<T>(value);
  }
}

}  // namespace

int64_t NpyArray::elements() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

size_t NpyArray::item_size() const { return dtype_size(dtype, "array"); }

template <typename T>
std::vector<T> NpyArray::as() const {
  std::vector<T> out;
  if (dtype == "<f4")
    convert<T, float>(bytes, &out);
  else if (dtype == "<f8")
    convert<T, double>(bytes, &out);
  else if (dtype == "<i2")
    convert<T, int16_t>(bytes, &out);
  else if (dtype == "<i4")
    convert<T, int32_t>(bytes, &out);
  else if (dtype == "<i8")
    convert<T, int64_t>(bytes, &out);
  else if (dtype == "|u1" || dtype == "|b1")
    convert<T, uint8_t>(bytes, &out);
  else if (dtype == "|i1")
    convert<T, int8_t>(bytes, &out);
  else
    throw Error("unsupported .npy dtype '" + dtype + "'");
  return out;
}
template std::vector<float> NpyArray::as<float>() const;
template std::vector<double> NpyArray::as<double>() const;
template std::vector<int32_t> NpyArray::as<int32_t>() const;
template std::vector<int64_t> NpyArray::as<int64_t>() const;
template std::vector<uint8_t> NpyArray::as<uint8_t>() const;

NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path);
  char magic[8];
  if (!in.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0)
    throw Error(path + ": not a .npy file (bad magic)");
  uint32_t header_length = 0;
  if (magic[6] == 1) {
    uint16_t length16 = 0;
    in.read(reinterpret_cast<char*>(&length16), 2);
    header_length = length16;
  } else if (magic[6] == 2 || magic[6] == 3) {
    in.read(reinterpret_cast<char*>(&header_length), 4);
  } else {
    throw Error(path + ": unsupported .npy version " + std::to_string(int(magic[6])));
  }
  // A corrupt length must not become a huge allocation: the header lies within the file.
  const std::streamoff header_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff file_size = in.tellg();
  in.seekg(header_start);
  if (!in || header_start < 0 || header_length > static_cast<uint64_t>(file_size - header_start))
    throw Error(path + ": truncated .npy header (it says " + std::to_string(header_length) +
                " bytes, the file holds " + std::to_string(file_size - header_start) +
                " after the length)");
  std::string header(header_length, '\0');
  if (!in.read(header.data(), header_length)) throw Error(path + ": truncated .npy header");

  std::smatch match;
  NpyArray array;
  if (!std::regex_search(header, match, std::regex("'descr'\\s*:\\s*'([^']+)'")))
    throw Error(path + ": .npy header without 'descr'");
  array.dtype = match[1];
  if (array.dtype == "<u1" || array.dtype == "u1") array.dtype = "|u1";
  if (array.dtype == "<b1" || array.dtype == "b1") array.dtype = "|b1";
  if (std::regex_search(header, match, std::regex("'fortran_order'\\s*:\\s*True")))
    throw Error(path + ": Fortran-ordered .npy is not supported (save with np.ascontiguousarray)");
  if (!std::regex_search(header, match, std::regex("'shape'\\s*:\\s*\\(([^)]*)\\)")))
    throw Error(path + ": .npy header without 'shape'");
  const std::string dims = match[1];
  const std::regex digits("\\d+");
  // The bytes the header promises, checked against what the file holds before anything is
  // allocated (a corrupt shape must not become a huge allocation).
  const auto data_start = in.tellg();
  in.seekg(0, std::ios::end);
  const auto available = static_cast<uint64_t>(in.tellg() - data_start);
  in.seekg(data_start);
  uint64_t size = dtype_size(array.dtype, path);
  bool overflow = false;
  for (std::sregex_iterator it(dims.begin(), dims.end(), digits), end; it != end; ++it) {
    const std::string text = it->str();
    const uint64_t dim = text.size() > 18 ? UINT64_MAX : std::stoull(text);
    if (dim > static_cast<uint64_t>(INT64_MAX) || (dim != 0 && size > UINT64_MAX / dim))
      overflow = true;
    array.shape.push_back(static_cast<int64_t>(std::min<uint64_t>(dim, INT64_MAX)));
    if (!overflow) size *= dim;
  }
  if (overflow) throw Error(path + ": .npy shape (" + dims + ") is too large");
  if (size > available)
    throw Error(path + ": truncated .npy data (expected " + std::to_string(size) +
                " bytes, the file holds " + std::to_string(available) + ")");
  array.bytes.resize(size);
  if (!in.read(array.bytes.data(), static_cast<std::streamsize>(size)))
    throw Error(path + ": truncated .npy data (expected " + std::to_string(size) + " bytes)");
  return array;
}

void write_npy(const std::string& path, const NpyArray& array) {
  std::string shape = "(";
  for (size_t i = 0; i < array.shape.size(); ++i)
    shape += std::to_string(array.shape[i]) +
             (array.shape.size() == 1 ? "," : (i + 1 < array.shape.size() ? ", " : ""));
  shape += ")";
  std::string header =
      "{'descr': '" + array.dtype + "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Pad so that the data starts on a 64-byte boundary, as numpy does.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  if (array.bytes.size() != dtype_size(array.dtype, path) * static_cast<size_t>(array.elements()))
    throw Error(path + ": array bytes do not match its shape and dtype");
  write_file_atomic(path, [&](std::ostream& out) {
    out.write("\x93NUMPY\x01\x00", 8);
    const uint16_t length = static_cast<uint16_t>(header.size());
    out.write(reinterpret_cast<const char*>(&length), 2);
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    out.write(array.bytes.data(), static_cast<std::streamsize>(array.bytes.size()));
  });
}

namespace {
template <typename T>
NpyArray make(const std::vector<T>& values, std::vector<int64_t> shape, const char* dtype) {
  NpyArray array;
  array.dtype = dtype;
  array.shape = std::move(shape);
  if (array.elements() != static_cast<int64_t>(values.size()))
    throw Error("make_npy: " + std::to_string(values.size()) + " values do not fill the shape");
  array.bytes.resize(values.size() * sizeof(T));
  std::memcpy(array.bytes.data(), values.data(), array.bytes.size());
  return array;
}
}  // namespace

NpyArray make_npy(const std::vector<float>& values, std::vector<int64_t> shape) {
  return make(values, std::move(shape), "<f4");
}
NpyArray make_npy(const std::vector<int32_t>& values, std::vector<int64_t> shape) {
  return make(values, std::move(shape), "<i4");
}
NpyArray make_npy(const std::vector<uint8_t>& values, std::vector<int64_t> shape) {
  return make(values, std::move(shape), "|u1");
}

}  // namespace mvpose::core
