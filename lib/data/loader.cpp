#include "data/loader.h"

#include <spdlog/spdlog.h>
#include <torch/cuda.h>

#include <numeric>

#include "core/error.h"
#include "core/random.h"
#include "data/image_cache.h"

namespace mvpose::data {
namespace {

// A fixed, portable mixing function, so orders and seeds are the same on every platform
// (std::shuffle's algorithm is implementation-defined).
uint64_t mix(uint64_t x) { return core::splitmix64(x); }

std::vector<size_t> epoch_order(size_t n, uint64_t seed, int epoch, bool shuffle) {
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  if (!shuffle) return order;
  core::shuffle(order, mix(seed ^ mix(static_cast<uint64_t>(epoch) + 0x5151ull)));
  return order;
}

void pin(Batch* batch) {
  for (torch::Tensor* tensor :
       {&batch->images, &batch->K, &batch->R, &batch->t, &batch->proj, &batch->joints_2d,
        &batch->joints_3d, &batch->valid, &batch->joints_visible})
    *tensor = tensor->pin_memory();
}

}  // namespace

void LoaderOptions::check() const {
  if (batch_size < 1) throw Error("batch_size must be >= 1");
  if (workers < 0) throw Error("workers must be >= 0");
  if (prefetch < 1) throw Error("prefetch must be >= 1");
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count)
    throw Error("shard_index must be in [0, shard_count)");
  if (image_shard_count < 1 || image_shard_index < 0 || image_shard_index >= image_shard_count)
    throw Error("image_shard_index must be in [0, image_shard_count)");
  if (image_cache_mb < 0) throw Error("image_cache_mb must be >= 0");
}

uint64_t sample_seed(uint64_t seed, int epoch, size_t index) {
  return mix(mix(mix(seed) ^ static_cast<uint64_t>(epoch)) ^ static_cast<uint64_t>(index));
}

Loader::Loader(std::shared_ptr<const Dataset> dataset, Pipeline pipeline, LoaderOptions options)
    : dataset_(std::move(dataset)), pipeline_(std::move(pipeline)), options_(options) {
  options_.check();
  if (!dataset_ || dataset_->size() == 0) throw Error("loader: the dataset selection is empty");
  if (options_.image_cache_mb > 0)
    pipeline_.use_image_cache(std::make_shared<ImageCache>(options_.image_cache_mb << 20));
}

Loader::~Loader() { stop_workers(); }

size_t Loader::batches_per_epoch() const {
  const size_t n = dataset_->size(), b = static_cast<size_t>(options_.batch_size);
  return options_.drop_last ? n / b : (n + b - 1) / b;
}

void Loader::stop_workers() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  for (auto& thread : threads_) thread.join();
  threads_.clear();
}

void Loader::start_epoch(int epoch, size_t first_batch) {
  stop_workers();
  epoch_ = epoch;
  order_ = epoch_order(dataset_->size(), options_.seed, epoch, options_.shuffle);
  batches_ = batches_per_epoch();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = false;
    next_to_build_ = std::min(first_batch, batches_);
    next_to_return_ = next_to_build_;
    ready_.clear();
    skipped_at_epoch_start_ = skipped_;
    epoch_first_skip_at_ = SIZE_MAX;
    epoch_first_skip_.clear();
  }
  if (const auto& cache = pipeline_.image_cache()) {
    hits_at_epoch_start_ = cache->hits();
    misses_at_epoch_start_ = cache->misses();
  }
  for (int w = 0; w < options_.workers; ++w) threads_.emplace_back([this] { work(); });
}

Loader::Result Loader::build(size_t batch_index) {
  Result result;
  try {
    const size_t b = static_cast<size_t>(options_.batch_size);
    const size_t batch_begin = batch_index * b,
                 batch_end = std::min(order_.size(), batch_begin + b);
    const size_t shards = static_cast<size_t>(options_.shard_count),
                 shard = static_cast<size_t>(options_.shard_index);
    const size_t begin = batch_begin + (batch_end - batch_begin) * shard / shards,
                 end = batch_begin + (batch_end - batch_begin) * (shard + 1) / shards;
    const bool images =
        static_cast<int>(batch_index % static_cast<size_t>(options_.image_shard_count)) ==
        options_.image_shard_index;
    std::vector<Sample> samples;
    for (size_t i = begin; i < end; ++i) {
      const size_t index = order_[i];
      try {
        samples.push_back(pipeline_.process(dataset_->get(index),
                                            sample_seed(options_.seed, epoch_, index), images));
      } catch (const Error& e) {
        if (!options_.skip_bad_samples) throw;
        std::lock_guard<std::mutex> lock(mutex_);
        if (skipped_++ == 0) first_skip_ = e.what();
        if (i < epoch_first_skip_at_) {
          epoch_first_skip_at_ = i;
          epoch_first_skip_ = e.what();
        }
        spdlog::debug("skipping sample {}: {}", index, e.what());
      }
    }
    if (!samples.empty()) result.batch = collate(samples);
    if (options_.pin_memory && !samples.empty() && torch::cuda::is_available()) pin(&result.batch);
  } catch (...) {
    result.error = std::current_exception();
  }
  return result;
}

void Loader::work() {
  while (true) {
    size_t k;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [this] {
        return stop_ || (next_to_build_ < batches_ &&
                         next_to_build_ < next_to_return_ + static_cast<size_t>(options_.prefetch));
      });
      if (stop_) return;
      k = next_to_build_++;
    }
    Result result = build(k);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(k, std::move(result));
    }
    changed_.notify_all();
  }
}

bool Loader::next(Batch* batch) {
  while (true) {
    Result result;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (next_to_return_ >= batches_) {
        const size_t skipped_now = skipped_ - skipped_at_epoch_start_;
        if (skipped_now > 0) {
          spdlog::warn("epoch {}: skipped {} bad sample(s); first: {}", epoch_, skipped_now,
                       epoch_first_skip_);
          skipped_at_epoch_start_ = skipped_;
        }
        return false;
      }
      if (threads_.empty()) {
        lock.unlock();
        result = build(next_to_return_);
        lock.lock();
      } else {
        changed_.wait(lock, [this] { return ready_.count(next_to_return_) > 0; });
        result = std::move(ready_.at(next_to_return_));
        ready_.erase(next_to_return_);
      }
      ++next_to_return_;
    }
    changed_.notify_all();
    if (result.error) std::rethrow_exception(result.error);
    // A batch whose samples were all skipped is no batch: go on to the next one.
    if (result.batch.size() == 0) continue;
    *batch = std::move(result.batch);
    return true;
  }
}

void Loader::log_image_cache(const std::string& what) {
  const auto& cache = pipeline_.image_cache();
  if (!cache) return;
  const int64_t hits = cache->hits(), misses = cache->misses();
  const int64_t reads = (hits - hits_at_epoch_start_) + (misses - misses_at_epoch_start_);
  if (reads == 0) return;
  spdlog::info("{}: {:.0f}% of the images from memory; image cache {} images, {} of {} MiB", what,
               100.0 * double(hits - hits_at_epoch_start_) / double(reads), cache->images(),
               cache->bytes() >> 20, cache->budget_bytes() >> 20);
  hits_at_epoch_start_ = hits;
  misses_at_epoch_start_ = misses;
}

size_t Loader::skipped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return skipped_;
}

std::string Loader::first_skip_message() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return first_skip_;
}

}  // namespace mvpose::data
