// mvpose bench model: size, FLOPs and speed of the three fusion variants (the paper's Table 4).

#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench/model.h"
#include "command.h"
#include "commands.h"
#include "core/device.h"
#include "core/error.h"
#include "models/multiview_pose.h"
#include "train/trainer.h"

namespace mvpose::apps {
namespace {

struct BenchModelArgs {
  ConfigArgs config;
  std::string device = "all";
  std::string variants = "all";
  int64_t depth = 0;
  int64_t size = 0;
  int64_t threads = 0;
  bench::ModelBenchOptions bench;
};

std::vector<std::string> variant_names(const std::string& variants) {
  if (variants == "all") return core::enum_choices<models::FusionKind>();
  core::parse_enum<models::FusionKind>(variants, "--variants");
  return {variants};
}

std::vector<torch::Device> devices_of(const std::string& spec) {
  if (spec != "all") return {core::resolve_device(spec)};
  std::vector<torch::Device> devices{torch::kCPU};
  if (torch::cuda::is_available()) devices.emplace_back(torch::kCUDA, 0);
  return devices;
}

void run(const BenchModelArgs& args) {
  // A training config's model, at the paper's 256 px unless the config or --size says otherwise.
  core::Schema schema = train::run_schema();
  auto resolved = resolve_config(schema, args.config);
  if (!resolved) return;
  core::Config& config = *resolved;
  if (args.depth > 0) config.set("model.backbone.depth", std::to_string(args.depth), "--depth");
  if (args.size > 0) config.set("data.input_size", std::to_string(args.size), "--size");
  config.set("model.views", std::to_string(args.bench.views), "--views");
  core::set_threads(args.threads);
  auto options = train::model_options(config);

  std::printf(
      "ResNet-%ld encoder, %ld px crops, %ld views per frame, throughput batch %ld, "
      "median of %ld\n",
      static_cast<long>(options.backbone.depth), static_cast<long>(options.input_size),
      static_cast<long>(args.bench.views), static_cast<long>(args.bench.batch),
      static_cast<long>(args.bench.repeats));
  for (const auto& device : devices_of(args.device)) {
    std::printf("\ndevice %s%s\n", device.str().c_str(),
                device.is_cpu()
                    ? (" (" + std::to_string(at::get_num_threads()) + " threads)").c_str()
                    : "");
    std::printf("%-10s %12s %9s %12s %12s %12s %10s %12s\n", "variant", "parameters", "MiB",
                "GFLOP/frame", "s/frame", "frames/s", "GFLOP/s", "encoder s");
    for (const auto& name : variant_names(args.variants)) {
      options.fusion.kind = core::parse_enum<models::FusionKind>(name, "--variants");
      const auto r = bench::benchmark_model(options, device, args.bench);
      std::printf("%-10s %12ld %9.1f %12.2f %12.4f %12.3f %10.1f %12.4f\n", name.c_str(),
                  static_cast<long>(r.parameters), r.megabytes, 2e-9 * r.macs_per_frame,
                  r.frame_seconds, r.frames_per_second(args.bench.batch),
                  1e-9 * r.flops_per_second(), r.encoder_seconds);
      std::fflush(stdout);  // rows appear as they are measured (a ResNet-152 row takes minutes)
    }
  }
  std::printf(
      "\npaper, Table 4 (ResNet-152, 256 px, Pascal TITAN X): baseline 244 MB, canonical "
      "251 MB, 0.04 s per 4-view frame\n"
      "(FLOPs = 2 x multiply-accumulates of every convolution; \"encoder s\" is the "
      "encoder alone on one frame's crops)\n");
}

}  // namespace

void setup_bench_model(CLI::App& bench) {
  auto args = std::make_shared<BenchModelArgs>();
  auto* command = bench.add_subcommand(
      "model", "Model size, FLOPs, latency and throughput per fusion variant (paper Table 4)");
  add_config_options(command, args->config);
  command->add_option("--device", args->device, "all (CPU, and CUDA if present)|cpu|cuda|cuda:N")
      ->capture_default_str();
  command->add_option("--variants", args->variants, "all|baseline|fusion|canonical")
      ->capture_default_str();
  command->add_option("--depth", args->depth, "override model.backbone.depth (e.g. 18)");
  command->add_option("--size", args->size, "override data.input_size, the crop side (e.g. 128)");
  command->add_option("--views", args->bench.views, "views per frame")->capture_default_str();
  command->add_option("--batch", args->bench.batch, "frames per batch for the throughput")
      ->capture_default_str();
  command->add_option("--repeats", args->bench.repeats, "timed passes per measurement")
      ->capture_default_str();
  command->add_flag("--fold-bn", args->bench.fold_batchnorm,
                    "fold BatchNorm into the convolutions first (as predict and eval run)");
  command->add_flag("--channels-last", args->bench.channels_last,
                    "run the encoder on channels-last activations (as predict and eval run on "
                    "CPUs)");
  command->add_option("--threads", args->threads, "CPU threads (0: all cores)")
      ->capture_default_str();
  command->callback([args] { run(*args); });
}

}  // namespace mvpose::apps
