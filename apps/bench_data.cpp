// `mvpose bench data`: samples per second of the full data path on a generated dataset.

#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <thread>

#include "bench/data.h"
#include "command.h"
#include "commands.h"

namespace mvpose::apps {
void setup_bench_data(CLI::App& bench) {
  auto options = std::make_shared<bench::DataBenchOptions>();
  options->dir = (std::filesystem::temp_directory_path() / "mvpose_bench_data").string();
  auto workers =
      std::make_shared<int>(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  auto* command = bench.add_subcommand(
      "data",
      "Samples/s of decode + undistort + warp + resize + augment + batch, 1 and N workers, with "
      "the images from the files and from the image cache");
  command->add_option("--dir", options->dir, "folder for the generated dataset")
      ->capture_default_str();
  command->add_option("--views", options->views, "views per sample")->capture_default_str();
  command->add_option("--frames", options->frames, "samples per timed epoch")
      ->capture_default_str();
  command->add_option("--image-size", options->image_size, "source JPEG side")
      ->capture_default_str();
  command->add_option("--input-size", options->input_size, "crop side")->capture_default_str();
  command->add_option("--batch-size", options->batch_size, "batch size")->capture_default_str();
  command->add_option("--workers", *workers, "the larger worker count (default: all cores)")
      ->capture_default_str();
  command->callback([options, workers] {
    options->workers = {1};
    if (*workers > 1) options->workers.push_back(*workers);
    const auto results = bench::benchmark_data_pipeline(*options);
    std::cout << "views,image_size,input_size,batch_size,workers,image_cache,samples,seconds,"
                 "samples_per_s\n";
    for (const auto& r : results)
      std::cout << options->views << "," << options->image_size << "," << options->input_size << ","
                << options->batch_size << "," << r.workers << "," << r.image_cache << ","
                << r.samples << "," << r.seconds << "," << r.samples_per_second << "\n";
  });
}

}  // namespace mvpose::apps
