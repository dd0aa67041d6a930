// metaroom-sim: the scene and RGB-D sensor simulator.
//   metaroom-sim generate --scenario NAME --seed S --out ROOT [--resolution WxH]
//   metaroom-sim picture --sweep DIR --out FILE.png
//   metaroom-sim patrol [--scenario NAME --seed S | --dataset ROOT] [--domain D] [--pace S]
// Subcommands live in commands.cpp (one add_*_command each); add new ones below.

#include "sim/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"metaroom-sim: simulated rooms, RGB-D sweeps and ground truth"};
  app.require_subcommand(1);
  int exit_code = 0;
  metaroom::sim::add_generate_command(app, exit_code);
  metaroom::sim::add_picture_command(app, exit_code);
  metaroom::sim::add_patrol_command(app, exit_code);
  CLI11_PARSE(app, argc, argv);
  return exit_code;
}
