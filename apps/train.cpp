// `mvpose train`: a training run from a YAML config, the continuation of one (--resume), or a
// continuation under other settings in a new folder (--fork); with --nproc, data-parallel in that
// many processes of this machine (and --nnodes machines).

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>

#include "command.h"
#include "commands.h"
#include "core/error.h"
#include "train/distributed.h"
#include "train/launcher.h"
#include "train/trainer.h"

namespace mvpose::apps {
namespace {

struct TrainArgs {
  ConfigArgs config;
  std::string out;
  std::string resume;
  std::string fork;
  bool fall_back = false;
  train::LaunchOptions launch;
};

// The command line each process of a data-parallel run gets: this one without the launch
// options.
std::vector<std::string> worker_arguments(const TrainArgs& args) {
  std::vector<std::string> out{"train"};
  if (!args.resume.empty()) {
    out.insert(out.end(), {"--resume", args.resume});
  } else {
    if (!args.config.file.empty()) out.insert(out.end(), {"--config", args.config.file});
    out.insert(out.end(), {"--out", args.out});
  }
  if (args.fall_back) out.push_back("--fall-back");
  out.insert(out.end(), args.config.overrides.begin(), args.config.overrides.end());
  return out;
}

// Starts the processes of a data-parallel run on this machine and waits for them.
void launch_data_parallel(const TrainArgs& args) {
  if (!train::distributed_available())
    throw Error(
        "--nproc: this mvpose was built without c10d's Gloo process group (install "
        "libgloo-dev and build again)");
  if (std::getenv("WORLD_SIZE"))
    throw Error(
        "--nproc starts the processes of a data-parallel run, but WORLD_SIZE is already set "
        "(this is one of them, or a launcher such as torchrun started it): drop --nproc");
  if (!args.fork.empty())
    throw Error(
        "--fork runs in one process (it copies the run into a new folder): fork without "
        "--nproc, then continue the fork with --resume NEW_FOLDER --nproc N");
  if (args.resume.empty() && args.out.empty())
    throw Error("--out RUN_FOLDER is required for a new run");
  if (args.config.print_config) throw Error("--print-config prints the config: drop --nproc");
  train::launch_processes(std::filesystem::read_symlink("/proc/self/exe").string(),
                          worker_arguments(args), args.launch);
}

// The combinations of --config, --out, --resume, --fork and --fall-back that mean nothing,
// refused before any process starts (a data-parallel launch would drop what its workers ignore).
void check_continuation_arguments(const TrainArgs& args) {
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
  if (!args.resume.empty() && !args.out.empty())
    throw Error("--resume continues the run in its own folder; drop --out " + args.out +
                " (to continue it in another folder, use --fork " + args.resume + " --out " +
                args.out + ")");
}

void run_train(const TrainArgs& args) {
  check_continuation_arguments(args);
  if (args.launch.nproc > 1 || args.launch.nnodes > 1) {
    launch_data_parallel(args);
    return;
  }
  if (!args.resume.empty()) {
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
  command
      ->add_option("--nproc", args->launch.nproc,
                   "data-parallel: processes on this machine (CPU: the cores shared among "
                   "them; CUDA: one GPU each); data.batch_size stays the global batch")
      ->check(CLI::PositiveNumber);
  command->add_option("--nnodes", args->launch.nnodes,
                      "data-parallel: machines, each running this command with its --node-rank");
  command->add_option("--node-rank", args->launch.node_rank, "data-parallel: this machine's index");
  command->add_option("--master", args->launch.master,
                      "data-parallel over machines: HOST:PORT of machine 0's rendezvous");
  command->add_option("--pid-file", args->launch.pid_file,
                      "data-parallel: write one line 'rank pid' per process started");
  command->callback([args] { run_train(*args); });
}

}  // namespace mvpose::apps
