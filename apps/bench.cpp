#include "bench.h"

#include "command.h"

namespace mvpose::apps {

CLI::App* bench_command(CLI::App& app) {
  return parent_command(app, "bench", "Benchmarks: speed and accuracy, written as CSV");
}

}  // namespace mvpose::apps
