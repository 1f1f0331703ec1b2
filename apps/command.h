#pragma once

// What the config-driven subcommands share: --config, --print-config and key=value overrides.
// Commands only parse arguments and call one library function each (apps/commands.h lists them).

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/config.h"

namespace mvpose::apps {

/// The options every config-driven command takes: --config FILE, --print-config, key=value...
struct ConfigArgs {
  std::string file;
  bool print_config = false;
  std::vector<std::string> overrides;
};
void add_config_options(CLI::App* command, ConfigArgs& args);

/// The resolved config; with --print-config it is printed and nothing is returned (the command
/// stops).
std::optional<core::Config> resolve_config(const core::Schema& schema, const ConfigArgs& args);

}  // namespace mvpose::apps
