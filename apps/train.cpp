// `mvpose train`: a training run from a YAML config, the continuation of one (--resume), or a
// continuation under other settings in a new folder (--fork).

#include <spdlog/spdlog.h>

#include "command.h"
#include "commands.h"
#include "core/error.h"
#include "train/trainer.h"

namespace mvpose::apps {
namespace {

struct TrainArgs {
  ConfigArgs config;
  std::string out;
  std::string resume;
  std::string fork;
  bool fall_back = false;
};

void run_train(const TrainArgs& args) {
  if (!args.resume.empty() && !args.fork.empty())
    throw Error(
        "--resume and --fork exclude each other: --resume continues a run in its folder, "
        "--fork continues it in a new one");
  const bool continues = !args.resume.empty() || !args.fork.empty();
  if (continues && !args.config.file.empty())
    throw Error(std::string(args.resume.empty() ? "--fork" : "--resume") +
                " continues with the run's own config; drop --config " + args.config.file +
                " (give key=value overrides instead)");
  if (args.fall_back && !continues) throw Error("--fall-back applies to --resume or --fork only");
  if (!args.resume.empty()) {
    if (!args.out.empty())
      throw Error("--resume continues the run in its own folder; drop --out " + args.out +
                  " (to continue it in another folder, use --fork " + args.resume + " --out " +
                  args.out + ")");
    train::resume_training(args.resume, args.fall_back, args.config.overrides);
    return;
  }
  if (!args.fork.empty()) {
    if (args.out.empty()) throw Error("--fork needs --out NEW_FOLDER for the forked run");
    train::fork_training(args.fork, args.out, args.fall_back, args.config.overrides);
    return;
  }
  const auto config = resolve_config(train::run_schema(), args.config);
  if (!config) return;
  if (args.out.empty()) throw Error("--out RUN_FOLDER is required for a new run");
  train::train(*config, args.out);
}

}  // namespace

void setup_train(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* command = app.add_subcommand(
      "train",
      "Train a model: stages (2D-MPJPE, then 3D-MPJPE through DLT-SII), validation, "
      "checkpoints, into a run folder");
  add_config_options(command, args->config);
  command->add_option("--out,-o", args->out, "run folder to create (must not hold a run)");
  command->add_option("--resume", args->resume,
                      "continue a run: its folder (newest checkpoint) or a checkpoint file; "
                      "overrides may set train.device, train.threads, data.workers only");
  command->add_option("--fork", args->fork,
                      "continue a run (folder or checkpoint file) in the new folder --out under "
                      "key=value overrides of any key (a second stage switched on or changed)");
  command->add_flag("--fall-back", args->fall_back,
                    "with --resume or --fork: use the previous checkpoint when the newest is "
                    "corrupt");
  command->callback([args] { run_train(*args); });
}

}  // namespace mvpose::apps
