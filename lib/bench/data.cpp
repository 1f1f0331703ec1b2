#include "bench/data.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "core/error.h"
#include "data/fixture.h"
#include "data/loader.h"

namespace mvpose::bench {

std::vector<DataBenchResult> benchmark_data_pipeline(const DataBenchOptions& options) {
  if (options.dir.empty()) throw Error("bench data: no folder for the generated dataset");
  data::FixtureOptions fixture;
  fixture.views = options.views;
  fixture.frames = options.frames;
  fixture.width = fixture.height = options.image_size;
  fixture.texture = true;
  fixture.dot_sigma = 3.0;
  data::write_fixture_dataset(options.dir, fixture);

  data::DatasetOptions dataset_options;
  dataset_options.root = options.dir;
  auto dataset = std::shared_ptr<const data::Dataset>(data::make_dataset(dataset_options));
  data::PipelineOptions pipeline_options;
  pipeline_options.input_size = options.input_size;
  pipeline_options.augment = true;

  // Room for every decoded image of the dataset.
  const int64_t image_bytes = int64_t{options.image_size} * options.image_size * 3;
  const int64_t cache_mb = (int64_t{options.frames} * options.views * image_bytes >> 20) + 1;
  std::vector<DataBenchResult> results;
  for (const int workers : options.workers)
    for (const bool image_cache : {false, true}) {
      data::LoaderOptions loader_options;
      loader_options.batch_size = options.batch_size;
      loader_options.workers = workers;
      loader_options.prefetch = std::max(2, 2 * workers);
      loader_options.image_cache_mb = image_cache ? cache_mb : 0;
      data::Loader loader(dataset, data::Pipeline(pipeline_options), loader_options);
      data::Batch batch;
      loader.start_epoch(0);
      while (loader.next(&batch)) {
      }
      DataBenchResult result;
      result.workers = workers;
      result.image_cache = image_cache;
      const auto start = std::chrono::steady_clock::now();
      loader.start_epoch(1);
      while (loader.next(&batch)) result.samples += static_cast<size_t>(batch.size());
      result.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      result.samples_per_second = result.samples / result.seconds;
      results.push_back(result);
    }
  return results;
}

}  // namespace mvpose::bench
