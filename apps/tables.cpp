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
          "actions | split_actions (seen then unseen subjects) | splits | cameras | joints")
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
  command->callback([args] {
    eval::MarkdownOptions options;
    options.layout = core::parse_enum<eval::TableLayout>(args->layout, "--layout");
    options.metric = core::parse_enum<eval::TableMetric>(args->metric, "--metric");
    options.decimals = args->decimals;
    options.transpose = args->transpose;
    std::vector<eval::Results> results;
    for (const auto& file : args->files)
      for (auto& r : eval::read_results_json(file)) results.push_back(std::move(r));
    std::cout << eval::results_markdown(results, options);
  });
}

}  // namespace mvpose::apps
