#include "data/image_cache.h"

#include "core/error.h"
#include "data/transforms.h"

namespace mvpose::data {

ImageCache::ImageCache(int64_t budget_bytes) : budget_(budget_bytes) {
  if (budget_bytes <= 0)
    throw Error("image cache: the budget must be > 0 bytes, got " + std::to_string(budget_bytes));
}

cv::Mat ImageCache::get(const std::string& path) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto kept = images_.find(path);
    if (kept != images_.end()) {
      ++hits_;
      return kept->second;
    }
    ++misses_;
  }
  // Decoded outside the lock, so that workers decode side by side. Two that miss the same image
  // both decode it; the first to finish keeps it.
  cv::Mat image = read_image(path);
  const auto size = static_cast<int64_t>(image.total() * image.elemSize());
  std::lock_guard<std::mutex> lock(mutex_);
  if (bytes_ + size <= budget_ && images_.emplace(path, image).second) bytes_ += size;
  return image;
}

size_t ImageCache::images() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return images_.size();
}

int64_t ImageCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

int64_t ImageCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

int64_t ImageCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

}  // namespace mvpose::data
