#pragma once

// CRC-32 (IEEE 802.3, the polynomial of zlib and PNG): the checksum of checkpoints and exports,
// which Python's zlib.crc32 reproduces.

#include <cstddef>
#include <cstdint>

namespace mvpose::core {

/// The CRC-32 of `size` bytes at `data`, continuing from `crc` (0 to start), as zlib.crc32(data,
/// crc) computes it.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

}  // namespace mvpose::core
