#include "command.h"

#include <algorithm>
#include <iostream>

namespace mvpose::apps {
namespace {

std::vector<std::pair<int, CommandSetup>>& registry() {
  static std::vector<std::pair<int, CommandSetup>> commands;
  return commands;
}

}  // namespace

bool register_command(int order, CommandSetup setup) {
  registry().emplace_back(order, std::move(setup));
  return true;
}

void setup_commands(CLI::App& app) {
  auto& commands = registry();
  std::stable_sort(commands.begin(), commands.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& command : commands) command.second(app);
}

CLI::App* parent_command(CLI::App& app, const std::string& name, const std::string& description) {
  const auto existing =
      app.get_subcommands([&](CLI::App* command) { return command->get_name() == name; });
  if (!existing.empty()) return existing.front();
  auto* parent = app.add_subcommand(name, description);
  parent->require_subcommand(1);
  return parent;
}

void add_config_options(CLI::App* command, ConfigArgs& args) {
  command->add_option("--config,-c", args.file, "YAML config file (defaults in code otherwise)");
  command->add_flag("--print-config", args.print_config, "Print the resolved config and exit");
  command->add_option("overrides", args.overrides, "Config overrides, key.sub=value")
      ->type_name("KEY=VALUE");
}

bool resolve_config(const core::Schema& schema, const ConfigArgs& args, core::Config* config) {
  *config = core::Config::resolve(schema, args.file, args.overrides);
  if (args.print_config) {
    std::cout << config->to_yaml();
    return false;
  }
  return true;
}

}  // namespace mvpose::apps
