// `mvpose bench dlt`: the paper's Figure 3 (DLT-SII against SVD-based DLT), as CSVs and a table.

#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "bench/dlt.h"
#include "command.h"
#include "commands.h"
#include "core/device.h"

namespace mvpose::apps {
void setup_bench_dlt(CLI::App& bench) {
  auto options = std::make_shared<bench::DltBenchmarkOptions>();
  auto threads = std::make_shared<int64_t>(0);
  auto* command = bench.add_subcommand(
      "dlt", "Figure 3: smallest singular value, accuracy and speed of DLT-SII against SVD");
  command->add_option("--out", options->out, "Folder for the CSVs")->capture_default_str();
  command->add_option("--threads", *threads, "CPU threads (0 = all cores)")->capture_default_str();
  command
      ->add_option("--device", options->device,
                   "Timing devices: cpu, cuda (CPU and CUDA) or auto (CUDA when available)")
      ->capture_default_str();
  command->add_option("--repeats", options->repeats, "Timed runs per configuration (median)")
      ->capture_default_str();
  command->add_option("--warmup", options->warmup, "Untimed runs before them")
      ->capture_default_str();
  command->add_option("--max-batch", options->max_batch, "Largest batch, swept 1, 10, 100, ...")
      ->capture_default_str();
  command->add_option("--points", options->points, "Points per noise level (panels a and b)")
      ->capture_default_str();
  command->add_option("--max-noise", options->max_noise, "Largest 2D noise (px, std)")
      ->capture_default_str();
  command->add_option("--noise-step", options->noise_step, "Step of the noise sweep (px)")
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Seed of points and noise")->capture_default_str();
  command->callback([options, threads] {
    core::set_threads(*threads);
    const auto result = bench::run_dlt_benchmark(*options);
    std::cout << bench::format_dlt_benchmark(result) << std::flush;
    for (const auto& file : result.files) spdlog::info("wrote {}", file);
  });
}

}  // namespace mvpose::apps
