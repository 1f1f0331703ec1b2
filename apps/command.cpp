#include "command.h"

#include <iostream>

namespace mvpose::apps {

void add_config_options(CLI::App* command, ConfigArgs& args) {
  command->add_option("--config,-c", args.file, "YAML config file (defaults in code otherwise)");
  command->add_flag("--print-config", args.print_config, "Print the resolved config and exit");
  command->add_option("overrides", args.overrides, "Config overrides, key.sub=value")
      ->type_name("KEY=VALUE");
}

std::optional<core::Config> resolve_config(const core::Schema& schema, const ConfigArgs& args) {
  core::Config config = core::Config::resolve(schema, args.file, args.overrides);
  if (!args.print_config) return config;
  std::cout << config.to_yaml();
  return std::nullopt;
}

}  // namespace mvpose::apps
