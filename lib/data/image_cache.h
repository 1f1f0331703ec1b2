#pragma once

// data::ImageCache: decoded images kept in memory up to a budget, so that a training run decodes
// each of its images once instead of once an epoch. At the small crops of a CPU run, decoding the
// full frames is most of what the loader does per sample; the cache hands back the very pixels
// read_image would give, so every batch is the same, bit for bit, with or without it.

#include <cstdint>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>

namespace mvpose::data {

class ImageCache {
 public:
  /// Keeps decoded images while their pixels fit in `budget_bytes` (> 0).
  explicit ImageCache(int64_t budget_bytes);

  /// The image at `path` (read_image: BGR, 8-bit), decoded the first time and kept if it fits.
  /// What is kept stays until the cache goes: with the shuffled orders of training any choice of
  /// images to keep saves the same share of decoding, and this one never decodes an image twice
  /// to make room. The returned Mat shares the kept pixels: read it, do not write it. Safe to
  /// call from several threads; errors are read_image's, naming the file.
  cv::Mat get(const std::string& path);

  /// Images kept, their pixels' bytes, and the calls answered from memory or from the file.
  size_t images() const;
  int64_t bytes() const;
  int64_t budget_bytes() const { return budget_; }
  int64_t hits() const;
  int64_t misses() const;

 private:
  const int64_t budget_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, cv::Mat> images_;
  int64_t bytes_ = 0, hits_ = 0, misses_ = 0;
};

}  // namespace mvpose::data
