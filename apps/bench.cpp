#include "bench.h"

namespace mvpose::apps {

CLI::App* bench_command(CLI::App& app) {
  const auto existing =
      app.get_subcommands([](CLI::App* command) { return command->get_name() == "bench"; });
  if (!existing.empty()) return existing.front();
  auto* bench = app.add_subcommand("bench", "Benchmarks: speed and accuracy, written as CSV");
  bench->require_subcommand(1);
  return bench;
}

}  // namespace mvpose::apps
