#pragma once
// A top-down PNG of an observation: every return of every frame placed in the map frame and
// drawn from above (highest point per pixel, ceiling left out), coloured by ground-truth class:
// floor light grey, walls dark grey, static blue, semi-dynamic orange, dynamic red, outside
// green; without ground truth, coloured by height. The robot is a black dot with its heading.

#include "core/sweep.hpp"
#include "sim/ground_truth.hpp"

#include <filesystem>

namespace metaroom::sim {

struct PictureOptions {
  double pixel = 0.02;          ///< edge of one pixel [m]
  bool true_poses = true;       ///< place frames with gt poses (else the robot's estimates)
  bool object_outlines = true;  ///< draw the gt boxes of present non-structure objects
};

struct PictureResult {
  int width = 0;
  int height = 0;
  std::size_t points = 0;  ///< points drawn
};

/// Writes `png`; throws std::runtime_error when it cannot (or when there is nothing to draw).
PictureResult write_topdown_png(const Sweep& sweep, const GroundTruth* gt,
                                const std::filesystem::path& png, const PictureOptions& options);

}  // namespace metaroom::sim
