#pragma once

// `mvpose bench <what>`: measurements (speed, accuracy) that assert nothing. Each benchmark lives
// in apps/bench_<what>.cpp and adds itself under the shared parent:
//   static const bool registered = register_command(90, [](CLI::App& app) {
//     auto* command = bench_command(app)->add_subcommand("what", "...");
//     ...
//   });

#include <CLI/CLI.hpp>

namespace mvpose::apps {

/// The `bench` parent command of `app`: created by the first benchmark that asks, returned to
/// the others.
CLI::App* bench_command(CLI::App& app);

}  // namespace mvpose::apps
