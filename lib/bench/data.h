#pragma once

// Throughput of the whole data path (JPEG decode, undistortion, warp, resize, augmentation,
// batching) on a generated dataset, for `mvpose bench data`.

#include <string>
#include <vector>

namespace mvpose::bench {

struct DataBenchOptions {
  /// Folder for the generated dataset (created; reused when it already holds one of this size).
  std::string dir;
  /// Views per sample.
  int views = 4;
  /// Frames in the dataset (samples per measured epoch).
  int frames = 64;
  /// Source image side in pixels (square JPEGs).
  int image_size = 1000;
  /// Crop side in pixels.
  int input_size = 256;
  /// Samples per batch.
  int batch_size = 8;
  /// Worker counts to measure.
  std::vector<int> workers{1, 2};
};

struct DataBenchResult {
  int workers = 0;
  /// The images came from the loader's image cache (kept in the warm-up epoch), not the files.
  bool image_cache = false;
  size_t samples = 0;
  double seconds = 0.0;
  double samples_per_second = 0.0;
};

/// Generates the dataset, then per worker count, with the images read from the files and then
/// from the image cache, runs one warm-up epoch and one timed epoch with augmentation on.
std::vector<DataBenchResult> benchmark_data_pipeline(const DataBenchOptions& options);

}  // namespace mvpose::bench
