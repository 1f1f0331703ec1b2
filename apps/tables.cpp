// `mvpose tables`: one markdown table of several `mvpose eval --json` files, a row per method
// (how scripts/run_experiments.sh draws the paper's tables from models evaluated apart).

#include <iostream>

#include "command.h"
#include "commands.h"
#include "core/enum_names.h"
#include "eval/results_reader.h"

namespace mvpose::apps {
namespace {

struct TablesArgs {
  std::vector<std::string> files;
  std::string layout = "actions";
  std::string metric = "mpjpe";
  int decimals = 1;
  bool transpose = false;
  double interval = 0.0;
  int64_t resamples = 2000;
  uint64_t seed = 1;
};

}  // namespace

void setup_tables(CLI::App& app) {
  auto args = std::make_shared<TablesArgs>();
  auto* command = app.add_subcommand(
      "tables", "One markdown table of several `mvpose eval --json` files, a row per method");
  command->add_option("files", args->files, "eval JSON files, in row order")->required();
  command
      ->add_option(
          "--layout", args->layout,
          "actions | split_actions (seen then unseen subjects) | splits | cameras | joints | "
          "paper_h36m (the paper's Table 3: its 15 actions, abbreviated, in its order) | "
          "paper_totalcapture (Tables 1-2: Walking, Freestyle, Acting of seen, then unseen "
          "subjects)")
      ->capture_default_str();
  command
      ->add_option("--metric", args->metric,
                   "the metric: a key of the results files' metrics (README, \"Training, "
                   "evaluation\")")
      ->check(CLI::IsMember(core::enum_choices<eval::TableMetric>()))
      ->capture_default_str();
  command->add_option("--decimals", args->decimals, "digits after the decimal point")
      ->capture_default_str();
  command->add_flag("--transpose", args->transpose, "methods as columns, groups as rows");
  command
      ->add_option("--interval", args->interval,
                   "after each mean, its bootstrap interval over sequences (subject x action) at "
                   "this level in percent, e.g. 95; 0: none")
      ->check(CLI::Range(0.0, 99.9))
      ->capture_default_str();
  command->add_option("--resamples", args->resamples, "bootstrap resamples of each interval")
      ->check(CLI::Range(int64_t{10}, int64_t{1000000}))
      ->capture_default_str();
  command->add_option("--seed", args->seed, "seed of the bootstrap draws")->capture_default_str();
  command->callback([args] {
    eval::MarkdownOptions options;
    options.layout = core::parse_enum<eval::TableLayout>(args->layout, "--layout");
    options.metric = core::parse_enum<eval::TableMetric>(args->metric, "--metric");
    options.decimals = args->decimals;
    options.transpose = args->transpose;
    options.interval = args->interval / 100.0;
    options.resamples = args->resamples;
    options.seed = args->seed;
    std::vector<eval::Results> results;
    for (const auto& file : args->files)
      for (auto& r : eval::read_results_json(file)) results.push_back(std::move(r));
    std::cout << eval::results_markdown(results, options);
  });
}

}  // namespace mvpose::apps
