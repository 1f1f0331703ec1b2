#pragma once

// data::Loader: batches of Samples from a Dataset through a Pipeline, built by worker threads
// ahead of use. A batch depends only on (seed, epoch, its position): the epoch's order comes from
// (seed, epoch) and each sample's augmentation from (seed, epoch, dataset index), so results are
// the same for any number of workers and any thread timing.

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "data/dataset.h"
#include "data/pipeline.h"
#include "data/sample.h"

namespace mvpose::data {

struct LoaderOptions {
  /// Samples per batch.
  int batch_size = 8;
  /// Worker threads; 0 builds batches in the calling thread.
  int workers = 4;
  /// Batches built ahead of the one being consumed.
  int prefetch = 4;
  /// A new random order every epoch (from seed and epoch); dataset order otherwise.
  bool shuffle = true;
  /// Drop the last, smaller batch of an epoch.
  bool drop_last = false;
  /// Seed of the order and of the augmentation.
  uint64_t seed = 0;
  /// Skip samples whose images or labels are bad (counted and reported at the end of the epoch)
  /// instead of failing.
  bool skip_bad_samples = false;
  /// Copy finished batches into page-locked memory (in the worker threads), so that copies to a
  /// CUDA device can be asynchronous. Ignored when CUDA is not available.
  bool pin_memory = false;
  /// This process's share of every batch in a data-parallel run: of the batch_size samples at
  /// a batch's position in the epoch's order, the shard_index-th of shard_count equal parts (the
  /// global batches, and so the data order, are those of one process).
  int shard_index = 0;
  int shard_count = 1;
  /// The batches whose images this process loads in a data-parallel evaluation: those at
  /// positions b with b mod image_shard_count == image_shard_index. The others come with their
  /// labels and crop cameras only (zero images), as every process scores every batch but runs
  /// the network on its own.
  int image_shard_index = 0;
  int image_shard_count = 1;
  /// Decoded images kept in memory across epochs, in MiB (0: none; data::ImageCache): each image
  /// is then decoded once instead of once an epoch. The batches are the same.
  int64_t image_cache_mb = 0;

  /// batch_size, workers, prefetch and skip_bad_samples; shuffle, drop_last, seed, pin_memory,
  /// the shards and the image cache are not keys: the command sets them.
  template <typename Binder>
  void bind(Binder& b) {
    b("batch_size", batch_size, "samples per batch");
    b("workers", workers, "loader threads (0: the calling thread)");
    b("prefetch", prefetch, "batches built ahead");
    b("skip_bad_samples", skip_bad_samples,
      "skip (and count) samples with missing/corrupt images or bad labels");
  }
  void check() const;
};

/// The seed of one sample's augmentation.
uint64_t sample_seed(uint64_t seed, int epoch, size_t index);

class Loader {
 public:
  Loader(std::shared_ptr<const Dataset> dataset, Pipeline pipeline, LoaderOptions options);
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  /// Batches in one epoch.
  size_t batches_per_epoch() const;
  /// The options it was made with (batch_size: the whole batch, of which the shard is a part).
  const LoaderOptions& options() const { return options_; }
  /// Starts (or restarts) an epoch at batch `first_batch` (a resumed run continues mid-epoch);
  /// the workers begin building the batches from there.
  void start_epoch(int epoch, size_t first_batch = 0);
  /// The next batch of the epoch in order; false when the epoch is done. Rethrows a worker's
  /// mvpose::Error (a bad sample when skip_bad_samples is off).
  bool next(Batch* batch);

  /// With an image cache (LoaderOptions::image_cache_mb), logs "<what>: N% of the images from
  /// memory" for the reads since the epoch started and how full the cache is; nothing without.
  void log_image_cache(const std::string& what);

  /// Samples skipped as bad since construction, and the first such error message.
  size_t skipped() const;
  std::string first_skip_message() const;

 private:
  struct Result {
    Batch batch;
    std::exception_ptr error;
  };
  Result build(size_t batch_index);
  void stop_workers();
  void work();

  std::shared_ptr<const Dataset> dataset_;
  Pipeline pipeline_;
  LoaderOptions options_;

  int epoch_ = 0;
  std::vector<size_t> order_;
  size_t batches_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::thread> threads_;
  bool stop_ = false;
  size_t next_to_build_ = 0;
  size_t next_to_return_ = 0;
  std::map<size_t, Result> ready_;
  size_t skipped_ = 0;
  size_t skipped_at_epoch_start_ = 0;
  std::string first_skip_;
  // The epoch's first bad sample in its order (whichever worker met it first), for its warning.
  size_t epoch_first_skip_at_ = SIZE_MAX;
  std::string epoch_first_skip_;
  int64_t hits_at_epoch_start_ = 0, misses_at_epoch_start_ = 0;
};

}  // namespace mvpose::data
