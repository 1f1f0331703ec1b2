#pragma once

// How subcommands plug into the `mvpose` binary: each apps/<name>.cpp registers a function that
// adds its CLI11 subcommand, and main() calls them all. Commands only parse arguments and call
// one library function each.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "core/config.h"

namespace mvpose::apps {

using CommandSetup = std::function<void(CLI::App& app)>;

/// Registers a subcommand; `order` sorts `mvpose help`. Used as a static initializer:
///   static const bool registered = register_command(10, setup_triangulate);
bool register_command(int order, CommandSetup setup);
void setup_commands(CLI::App& app);

/// The parent of a command group (`bench`, `viz`, `prepare`): created by the first command of the
/// group that registers, returned to the others. The first caller's description is kept.
CLI::App* parent_command(CLI::App& app, const std::string& name, const std::string& description);

/// The options every config-driven command takes: --config FILE, --print-config, key=value...
struct ConfigArgs {
  std::string file;
  bool print_config = false;
  std::vector<std::string> overrides;
};
void add_config_options(CLI::App* command, ConfigArgs& args);

/// Resolves the config; with --print-config it prints it and returns false (the command stops).
bool resolve_config(const core::Schema& schema, const ConfigArgs& args, core::Config* config);

}  // namespace mvpose::apps
