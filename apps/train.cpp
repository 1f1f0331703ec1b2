// `mvpose train`: a training run from a YAML config, or the continuation of one (--resume).

#include <spdlog/spdlog.h>

#include "command.h"
#include "core/error.h"
#include "train/trainer.h"

namespace mvpose::apps {
namespace {

struct TrainArgs {
  ConfigArgs config;
  std::string out;
  std::string resume;
  bool fall_back = false;
};

void run_train(const TrainArgs& args) {
  if (!args.resume.empty()) {
    if (!args.config.file.empty())
      throw Error("--resume continues with the run's own config; drop --config " +
                  args.config.file + " (key=value overrides of train.device, train.threads or "
                  "data.workers are allowed)");
    train::resume_training(args.resume, args.fall_back, args.config.overrides);
    return;
  }
  core::Config config = core::Config::resolve(train::run_schema());
  if (!resolve_config(train::run_schema(), args.config, &config)) return;
  if (args.out.empty()) throw Error("--out RUN_FOLDER is required for a new run");
  train::train(config, args.out);
}

void setup_train(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* command = app.add_subcommand(
      "train", "Train a model: stages (2D-MPJPE, then 3D-MPJPE through DLT-SII), validation, "
               "checkpoints, into a run folder");
  add_config_options(command, args->config);
  command->add_option("--out,-o", args->out, "run folder to create (must not hold a run)");
  command->add_option("--resume", args->resume,
                      "continue a run: its folder (newest checkpoint) or a checkpoint file");
  command->add_flag("--fall-back", args->fall_back,
                    "with --resume: use the previous checkpoint when the newest is corrupt");
  command->callback([args] { run_train(*args); });
}

const bool registered = register_command(40, setup_train);

}  // namespace
}  // namespace mvpose::apps
