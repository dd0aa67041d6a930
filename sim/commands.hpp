#pragma once
// metaroom-sim subcommands. Each adds itself to the CLI11 app and runs through a callback that
// sets the exit code, so a new subcommand (e.g. `patrol`, publishing over DDS) is one more
// add_*_command() in its own .cpp and one line in main.cpp.

#include <CLI/CLI.hpp>

#include <string>

namespace metaroom::sim {

void add_generate_command(CLI::App& app, int& exit_code);
void add_picture_command(CLI::App& app, int& exit_code);
/// patrol.cpp: publish a scenario's sweeps to metaroomd over DDS (issue 6).
void add_patrol_command(CLI::App& app, int& exit_code);

}  // namespace metaroom::sim
