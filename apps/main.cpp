// mvpose: multi-view 3D human pose (Remelli et al., CVPR 2020). A thin main: subcommands live in
// apps/<name>.cpp; the table below adds them in the order `mvpose help` lists them.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <vector>

#include "commands.h"
#include "core/device.h"
#include "core/error.h"
#include "core/logging.h"

namespace mvpose::apps {

// One row of the command table: commands at the top level, or a group of them under a parent
// that needs one of them.
struct CommandRow {
  const char* group;        // the parent's name, nullptr at the top level
  const char* description;  // the parent's
  std::vector<void (*)(CLI::App&)> setups;
};

void setup_commands(CLI::App& app) {
  const std::vector<CommandRow> table = {
      {nullptr, nullptr, {setup_triangulate}},
      {"rig", "Import other tools' calibrations as rig files, and show a rig", {setup_rig}},
      {nullptr, nullptr, {setup_synth}},
      {"prepare", "Prepare a dataset for mvpose's loaders", {setup_prepare_totalcapture}},
      {nullptr, nullptr, {setup_train, setup_eval, setup_tables, setup_export, setup_predict}},
      {"viz", "Draw samples, predictions and rigs to PNG", {setup_viz_sample, setup_viz_model}},
      {"bench",
       "Benchmarks: speed and accuracy, written as CSV",
       {setup_bench_model, setup_bench_train, setup_bench_dlt, setup_bench_data}},
  };
  for (const auto& row : table) {
    CLI::App* parent = &app;
    if (row.group != nullptr) {
      parent = app.add_subcommand(row.group, row.description);
      parent->require_subcommand(1);
    }
    for (const auto setup : row.setups) setup(*parent);
  }
}

}  // namespace mvpose::apps

int main(int argc, char** argv) {
  mvpose::core::reuse_freed_memory();
  spdlog::set_default_logger(spdlog::stderr_color_mt("mvpose"));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");

  CLI::App app{
      "mvpose: lightweight multi-view 3D human pose estimation (Remelli et al., CVPR 2020)",
      "mvpose"};
  app.set_version_flag("--version", std::string("mvpose ") + MVPOSE_VERSION);
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")
      ->capture_default_str();
  app.fallthrough();
  app.parse_complete_callback([&] { mvpose::core::set_log_level(log_level); });

  auto* help = app.add_subcommand("help", "Show help for mvpose or for one command");
  std::string help_topic;
  help->add_option("command", help_topic, "Command to describe");
  help->callback([&] {
    if (help_topic.empty()) {
      std::cout << app.get_formatter()->make_help(&app, "mvpose", CLI::AppFormatMode::Normal);
      return;
    }
    auto* topic = app.get_subcommand(help_topic);  // throws OptionNotFound if unknown
    std::cout << topic->help();
  });

  mvpose::apps::setup_commands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Error& e) {
    return app.exit(e);
  } catch (const mvpose::Error& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const c10::Error& e) {
    spdlog::error("LibTorch: {}", e.what_without_backtrace());
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
