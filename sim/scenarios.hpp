#pragma once
// Scenarios: worlds that change over time, rendered into sweep directories with ground truth.
//   office-week   3 rooms x 21 observations over a simulated week (the meta-rooms paper's size):
//                 semi-dynamic things move, dynamic things come and go, a new cupboard appears
//                 and stays, a desk is moved once; planted anomalies (a shelf vanishes, a bicycle
//                 where none ever is, a chair of one room visits another).
//   corridor      the semi-dynamic paper's experiment (its section III-A): a plain, low-feature
//                 corridor with two doors; the robot drives 1.0 m per frame for 6 frames with
//                 noisy wheel odometry past two boxes and a person carrying a third.
//   corridor-rich the corridor of sessions 1-5: the same, with doors every 2.2-3.2 m on both
//                 walls, notice boards, a radiator, a fire extinguisher and a side opening.
//   before-after  the object-identification paper: pairs of scans of a room before and after
//                 small (pick up) and large (leave) objects were introduced.
// Each is a pure function of its options: the same seed gives byte-identical files.

#include "sim/scene.hpp"
#include "sim/sensor.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace metaroom::sim {

/// Invalid generator options (unknown scenario, bad sizes); what() says which.
class GenerateError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GenerateOptions {
  std::string scenario;  ///< "office-week", "corridor", "corridor-rich" or "before-after"
  std::uint64_t seed = 1;
  std::filesystem::path out;  ///< dataset root (created)
  SensorParams sensor;
  int rooms = 0;         ///< office-week rooms (0: 3)
  int observations = 0;  ///< office-week observations per room (0: 21); corridor(-rich) runs (0: 1)
  int pairs = 0;         ///< before-after scene pairs (0: 12)
  bool detections = true;  ///< write 2D detections into sweep.json
  /// corridor(-rich): the robot's true step per frame (1.0 m, frames 2 s apart) deviates by
  /// N(0, this), independently per step: its speed's variation about the commanded 0.5 m/s
  /// (0.01: nearly constant, the scenario as generated since session 2) [m]
  double corridor_step_sigma = 0.01;
  std::function<void(const std::string&)> progress;  ///< called after each sweep, may be empty
};

struct GenerateResult {
  int sweeps = 0;
  int frames = 0;
  double seconds = 0.0;
};

/// Parses "WxH" (e.g. 640x480); false when malformed or not positive.
bool parse_resolution(const std::string& s, int& width, int& height);

/// The scenario names generate() knows.
const std::vector<std::string>& scenario_names();

/// Generates a dataset into options.out (ROOT/<room>/<NNN>_<sweep_id>/ and ROOT/scenario.json).
/// Throws GenerateError for bad options and SweepDirError for IO failures.
GenerateResult generate(const GenerateOptions& options);

/// One sweep of a pan-tilt unit at T_map_base (true) that the robot believes is at
/// T_map_base_estimate: frames in the camera frame with estimated T_map_camera, plus the true
/// camera poses and the detections' object ids. Used by generate() and the benchmarks.
struct SimulatedSweep {
  Sweep sweep;
  std::vector<GtFrame> frames;
};
SimulatedSweep simulate_sweep(const std::vector<SceneObject>& present,
                              const Eigen::Isometry3d& T_map_base,
                              const Eigen::Isometry3d& T_map_base_estimate,
                              const SensorParams& sensor, std::uint64_t seed, bool detections,
                              std::int64_t start_ns);

/// A furnished room of office-week (structure, outside, furniture and things), all present, for
/// tests and benchmarks; the waypoint is at the room centre.
std::vector<SceneObject> example_room(std::uint64_t seed, Eigen::Isometry3d* T_map_base = nullptr);

}  // namespace metaroom::sim
