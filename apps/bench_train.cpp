// mvpose bench train: time per training step of each fusion variant and stage, and its parts.

#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench/train_step.h"
#include "command.h"
#include "commands.h"
#include "core/device.h"
#include "core/enum_names.h"
#include "models/multiview_pose.h"
#include "train/trainer.h"

namespace mvpose::apps {
namespace {

struct BenchTrainArgs {
  ConfigArgs config;
  std::string device = "cpu";
  std::string variants = "all";
  std::string stages = "both";
  int64_t threads = 0;
  bench::TrainStepBenchOptions bench;
};

std::vector<std::string> variant_names(const std::string& variants) {
  if (variants == "all") return core::enum_choices<models::FusionKind>();
  core::parse_enum<models::FusionKind>(variants, "--variants");
  return {variants};
}

void run(const BenchTrainArgs& args) {
  // A training config's model (defaults: the paper's network at 256 px); key=value overrides
  // change it, e.g. model.backbone.depth=18 data.input_size=128.
  core::Schema schema = train::run_schema();
  auto resolved = resolve_config(schema, args.config);
  if (!resolved) return;
  core::Config& config = *resolved;
  config.set("model.views", std::to_string(args.bench.views), "--views");
  core::set_threads(args.threads);
  auto options = train::model_options(config);
  const auto device = core::resolve_device(args.device);
  std::vector<bool> stages;
  if (args.stages != "3d") stages.push_back(false);
  if (args.stages != "2d") stages.push_back(true);

  std::printf(
      "ResNet-%ld (width %ld) encoder, decoder %ld channels, %ld px crops, %ld frames x %ld views "
      "per step, Adam, median of %ld steps, device %s",
      static_cast<long>(options.backbone.depth), static_cast<long>(options.backbone.width),
      static_cast<long>(options.decoder.channels), static_cast<long>(options.input_size),
      static_cast<long>(args.bench.batch), static_cast<long>(args.bench.views),
      static_cast<long>(args.bench.repeats), device.str().c_str());
  if (device.is_cpu()) std::printf(" (%d threads)", at::get_num_threads());
  std::printf("\n\n%-10s %-6s %10s  %s\n", "variant", "stage", "step ms",
              "parts: ms (share of the parts' sum)");
  for (const auto& name : variant_names(args.variants)) {
    options.fusion.kind = core::parse_enum<models::FusionKind>(name, "--variants");
    for (bool dlt_stage : stages) {
      auto bench = args.bench;
      bench.dlt_stage = dlt_stage;
      const auto r = bench::benchmark_train_step(options, device, bench);
      std::printf("%-10s %-6s %10.1f ", name.c_str(), dlt_stage ? "3d" : "2d",
                  1e3 * r.step_seconds);
      const double sum = r.parts_seconds();
      for (const auto& [part, seconds] : r.parts)
        std::printf(" %s %.1f (%.0f%%)", part.c_str(), 1e3 * seconds, 100 * seconds / sum);
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  std::printf(
      "\nstage 2d: 2D-MPJPE loss (the DLT still runs forward, as in training); 3d: 3D-MPJPE "
      "through the DLT. Python peer: /usr/bin/python3 scripts/peers/train_step_peer.py\n");
}

}  // namespace

void setup_bench_train(CLI::App& bench) {
  auto args = std::make_shared<BenchTrainArgs>();
  auto* command = bench.add_subcommand(
      "train", "Time per training step (forward, loss, backward, Adam) and its parts");
  add_config_options(command, args->config);
  command->add_option("--device", args->device, "cpu|cuda|cuda:N|auto")->capture_default_str();
  command->add_option("--variants", args->variants, "all|baseline|fusion|canonical")
      ->capture_default_str();
  command->add_option("--stages", args->stages, "both|2d|3d")
      ->check(CLI::IsMember({"both", "2d", "3d"}))
      ->capture_default_str();
  command->add_option("--views", args->bench.views, "views per frame")->capture_default_str();
  command->add_option("--batch", args->bench.batch, "frames per step")->capture_default_str();
  command->add_option("--repeats", args->bench.repeats, "timed steps per measurement")
      ->capture_default_str();
  command->add_option("--lr", args->bench.lr, "Adam learning rate")->capture_default_str();
  command->add_option("--threads", args->threads, "CPU threads (0: all cores)")
      ->capture_default_str();
  command->callback([args] { run(*args); });
}

}  // namespace mvpose::apps
