#include "sim/commands.hpp"

#include "sim/picture.hpp"
#include "sim/scenarios.hpp"
#include "sim/sweep_dir.hpp"

#include <cstdio>
#include <iostream>
#include <memory>

namespace metaroom::sim {

void add_generate_command(CLI::App& app, int& exit_code) {
  struct Args {
    GenerateOptions opt;
    std::string resolution = "640x480";
    std::string out;
    bool no_noise = false, no_detections = false, quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("generate", "write a scenario's dataset of sweep directories");
  cmd->add_option("--scenario", args->opt.scenario,
                  "office-week, corridor, corridor-rich or before-after")
      ->required();
  cmd->add_option("--seed", args->opt.seed, "random seed (same seed: byte-identical output)")
      ->required();
  cmd->add_option("--out", args->out, "dataset root directory (created)")->required();
  cmd->add_option("--resolution", args->resolution, "image size WxH")->capture_default_str();
  cmd->add_option("--rooms", args->opt.rooms, "office-week: number of rooms (default 3)");
  cmd->add_option("--observations", args->opt.observations,
                  "office-week: observations per room (default 21); corridor: runs (default 1)");
  cmd->add_option("--pairs", args->opt.pairs, "before-after: scene pairs (default 12)");
  cmd->add_option("--step-sigma", args->opt.corridor_step_sigma,
                  "corridor(-rich): deviation of the robot's 1.0 m step per frame [m]")
      ->capture_default_str();
  cmd->add_option("--pan-steps", args->opt.sensor.pan_steps, "pan positions per sweep")
      ->capture_default_str();
  cmd->add_option("--tilts", args->opt.sensor.tilts_deg, "tilt positions [deg]")
      ->capture_default_str();
  cmd->add_flag("--no-noise", args->no_noise, "exact depth, no dropouts, no localisation error");
  cmd->add_flag("--no-detections", args->no_detections, "leave 2D detections out of sweep.json");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->callback([args, &exit_code]() {
    GenerateOptions opt = args->opt;
    if (!parse_resolution(args->resolution, opt.sensor.width, opt.sensor.height)) {
      std::cerr << "metaroom-sim generate: --resolution must look like 640x480, got \""
                << args->resolution << "\"\n";
      exit_code = 2;
      return;
    }
    opt.out = args->out;
    if (args->no_noise) {
      opt.sensor.noise = false;
      opt.sensor.loc_sigma_xy = 0.0;
      opt.sensor.loc_sigma_yaw_deg = 0.0;
    }
    opt.detections = !args->no_detections;
    if (!args->quiet) {
      opt.progress = [](const std::string& dir) { std::cerr << "wrote " << dir << "\n"; };
    }
    try {
      const GenerateResult r = generate(opt);
      std::printf("%s: %d sweeps, %d frames in %.1f s -> %s\n", opt.scenario.c_str(), r.sweeps,
                  r.frames, r.seconds, opt.out.string().c_str());
      exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "metaroom-sim generate: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

void add_picture_command(CLI::App& app, int& exit_code) {
  struct Args {
    std::string sweep, out;
    PictureOptions opt;
    bool estimated = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd =
      app.add_subcommand("picture", "write a top-down PNG of one sweep directory by class");
  cmd->add_option("--sweep", args->sweep, "sweep directory (with gt.json for class colours)")
      ->required();
  cmd->add_option("--out", args->out, "PNG file to write")->required();
  cmd->add_option("--pixel", args->opt.pixel, "pixel size [m]")->capture_default_str();
  cmd->add_flag("--estimated-poses", args->estimated,
                "place frames with the robot's poses instead of the true ones");
  cmd->callback([args, &exit_code]() {
    try {
      const Sweep sweep = read_sweep_dir(args->sweep);
      std::unique_ptr<GroundTruth> gt;
      if (has_ground_truth(args->sweep)) {
        gt = std::make_unique<GroundTruth>(read_ground_truth(args->sweep));
      }
      PictureOptions opt = args->opt;
      opt.true_poses = !args->estimated;
      const PictureResult r = write_topdown_png(sweep, gt.get(), args->out, opt);
      std::printf("%s: %dx%d px, %zu points\n", args->out.c_str(), r.width, r.height, r.points);
      exit_code = 0;
    } catch (const std::exception& e) {
      std::cerr << "metaroom-sim picture: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

}  // namespace metaroom::sim
