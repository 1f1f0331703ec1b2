#pragma once

// Every subcommand of `mvpose`, one setup function each (apps/<name>.cpp), called by main() in
// the order `mvpose help` lists them. A setup function adds its CLI11 subcommand under the app or
// under its group's parent (`rig`, `prepare`, `viz`, `bench`), which main() creates.

#include <CLI/CLI.hpp>

namespace mvpose::apps {

void setup_triangulate(CLI::App& app);
void setup_rig(CLI::App& rig);
void setup_synth(CLI::App& app);
void setup_prepare_totalcapture(CLI::App& prepare);
void setup_train(CLI::App& app);
void setup_eval(CLI::App& app);
void setup_tables(CLI::App& app);
void setup_export(CLI::App& app);
void setup_predict(CLI::App& app);
void setup_viz_sample(CLI::App& viz);
void setup_viz_model(CLI::App& viz);
void setup_bench_model(CLI::App& bench);
void setup_bench_dlt(CLI::App& bench);
void setup_bench_data(CLI::App& bench);
void setup_bench_train(CLI::App& bench);

/// Adds every command to `app`.
void setup_commands(CLI::App& app);

}  // namespace mvpose::apps
