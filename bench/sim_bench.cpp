// Simulator speed: one 28-frame pan-tilt sweep of a furnished room (issue 3: at most 3 s on one
// core at 640 x 480), with the accelerated cast and, for scale, the brute-force cast; and the
// cost of writing the sweep directory. Single-threaded throughout.
//   build-sim/bench/sim_bench --benchmark_min_time=1

#include "sim/raycast.hpp"
#include "sim/rng.hpp"
#include "sim/scenarios.hpp"
#include "sim/sensor.hpp"
#include "sim/sweep_dir.hpp"

#include <benchmark/benchmark.h>

#include <filesystem>

namespace {

using namespace metaroom;
using namespace metaroom::sim;

void sweep_at(benchmark::State& state, int w, int h) {
  Eigen::Isometry3d T_map_base;
  const std::vector<SceneObject> room = example_room(1, &T_map_base);
  SensorParams s;
  s.width = w;
  s.height = h;
  std::size_t points = 0;
  for (auto _ : state) {
    SimulatedSweep sw = simulate_sweep(room, T_map_base, T_map_base, s, 7, true, 0);
    points = 0;
    for (const Frame& f : sw.sweep.frames) points += f.cloud_camera.size();
    benchmark::DoNotOptimize(sw);
  }
  state.counters["rays"] = static_cast<double>(points);
  state.counters["frames"] = static_cast<double>(pan_tilt_poses(s).size());
}

void BM_Sweep28_640x480(benchmark::State& state) { sweep_at(state, 640, 480); }
void BM_Sweep28_320x240(benchmark::State& state) { sweep_at(state, 320, 240); }

// The cast alone, accelerated vs brute force, on one frame per pan-tilt position (28 frames).
void cast_all(benchmark::State& state, bool accelerate) {
  Eigen::Isometry3d T_map_base;
  const std::vector<SceneObject> room = example_room(1, &T_map_base);
  const RayCaster rc(room);
  SensorParams s;
  s.width = 320;
  s.height = 240;
  const Intrinsics k = make_intrinsics(s);
  const auto poses = pan_tilt_poses(s);
  std::vector<Hit> hits;
  for (auto _ : state) {
    for (const auto& T : poses) {
      rc.cast_image(k, T_map_base * T, 4.6f, hits, accelerate);
      benchmark::DoNotOptimize(hits.data());
    }
  }
  state.counters["primitives"] = static_cast<double>(rc.primitives().size());
}
void BM_Cast28_320x240_Accelerated(benchmark::State& state) { cast_all(state, true); }
void BM_Cast28_320x240_BruteForce(benchmark::State& state) { cast_all(state, false); }

void BM_WriteSweepDir_640x480(benchmark::State& state) {
  Eigen::Isometry3d T_map_base;
  const std::vector<SceneObject> room = example_room(1, &T_map_base);
  SensorParams s;
  SimulatedSweep sw = simulate_sweep(room, T_map_base, T_map_base, s, 7, true, 0);
  sw.sweep.room = "r";
  sw.sweep.robot = "b";
  sw.sweep.sweep_id = "s";
  const auto dir = std::filesystem::temp_directory_path() / "metaroom_sim_bench_sweep";
  for (auto _ : state) write_sweep_dir(dir, sw.sweep);
  std::filesystem::remove_all(dir);
}

void BM_ReadSweepDir_640x480(benchmark::State& state) {
  Eigen::Isometry3d T_map_base;
  const std::vector<SceneObject> room = example_room(1, &T_map_base);
  SensorParams s;
  SimulatedSweep sw = simulate_sweep(room, T_map_base, T_map_base, s, 7, true, 0);
  sw.sweep.room = "r";
  sw.sweep.robot = "b";
  sw.sweep.sweep_id = "s";
  const auto dir = std::filesystem::temp_directory_path() / "metaroom_sim_bench_read";
  write_sweep_dir(dir, sw.sweep);
  for (auto _ : state) benchmark::DoNotOptimize(read_sweep_dir(dir));
  std::filesystem::remove_all(dir);
}

}  // namespace

BENCHMARK(BM_Sweep28_640x480)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_Sweep28_320x240)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_Cast28_320x240_Accelerated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Cast28_320x240_BruteForce)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_WriteSweepDir_640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadSweepDir_640x480)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
