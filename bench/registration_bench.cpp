// Registration methods side by side (issue 4, stage 3): NDT (the reference's configuration),
// GICP and point-to-plane ICP, on simulator sweeps with ground truth and on the real room scans.
// Plain harness: prints one line per case and method (error against the true pose, time,
// converged). Usage: registration_bench [seeds=3] [width=320] [height=240]
#include "core/observation.hpp"
#include "core/pcl_adapters.hpp"
#include "core/registration.hpp"
#include "sim/scenarios.hpp"
#include "sim/sensor.hpp"

#include <pcl/io/pcd_io.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

using namespace metaroom;

namespace {

struct Tally {
  double t_err = 0, r_err = 0, seconds = 0;
  int converged = 0, runs = 0;
};

void report(const char* what, const char* method, const RegistrationResult& r,
            const Eigen::Isometry3d* truth, Tally& tally) {
  double te = -1, re = -1;
  if (truth) {
    const Eigen::Isometry3d d = truth->inverse() * r.T_target_source;
    te = d.translation().norm();
    re = Eigen::AngleAxisd(d.linear()).angle();
    tally.t_err += te;
    tally.r_err += re;
  }
  tally.seconds += r.seconds;
  tally.converged += r.converged;
  ++tally.runs;
  std::printf(
      "%-22s %-10s converged %d  err %.4f m %.5f rad  %.3f s  %3d it  fitness %.6f  "
      "inliers %.3f  %s\n",
      what, method, r.converged, te, re, r.seconds, r.iterations, r.fitness, r.inlier_fraction,
      r.failure.c_str());
}

PointCloud load(const std::string& name) {
  pcl::PointCloud<pcl::PointXYZ> c;
  pcl::io::loadPCDFile(std::string(METAROOM_REAL_DATA_DIR) + "/" + name, c);
  return from_pcl(c);
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 3;
  sim::SensorParams sensor;
  sensor.width = argc > 2 ? std::atoi(argv[2]) : 320;
  sensor.height = argc > 3 ? std::atoi(argv[3]) : 240;
  const std::vector<std::string> methods = {"ndt", "gicp", "icp_plane"};
  std::map<std::string, Tally> sim_tally, real_tally;
  ObservationParams op;
  for (int s = 1; s <= seeds; ++s) {
    Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
    const auto room = sim::example_room(static_cast<std::uint64_t>(s), &T_map_base);
    // The meta-room stand-in: a sweep from the true pose. The new observation: a sweep whose
    // poses carry the simulator's localisation error (shared by all frames of the sweep).
    const auto a = sim::simulate_sweep(room, T_map_base, T_map_base, sensor, 100 + s, false, 0);
    const Eigen::Isometry3d T_est =
        T_map_base * sim::localisation_error(sensor, static_cast<std::uint64_t>(200 + s));
    const auto b = sim::simulate_sweep(room, T_map_base, T_est, sensor, 300 + s, false, 0);
    const ObservationResult oa = build_observation(a.sweep, op);
    const ObservationResult ob = build_observation(b.sweep, op);
    if (!oa.ok || !ob.ok) {
      std::printf("seed %d: observation failed: %s %s\n", s, oa.failure.c_str(),
                  ob.failure.c_str());
      continue;
    }
    // p_true = T_map_base * T_est^-1 * p_believed.
    const Eigen::Isometry3d truth = T_map_base * T_est.inverse();
    const std::string what = "sim seed " + std::to_string(s) + " (" +
                             std::to_string(ob.observation.cloud.size() / 1000) + "k)";
    std::printf("%s: localisation error %.4f m %.5f rad\n", what.c_str(),
                truth.translation().norm(), Eigen::AngleAxisd(truth.linear()).angle());
    for (const auto& m : methods) {
      RegistrationParams p;
      p.method = m;
      const RegistrationResult r = register_clouds(ob.observation.cloud, oa.observation.cloud,
                                                   Eigen::Isometry3d::Identity(), p);
      report(what.c_str(), m.c_str(), r, &truth, sim_tally[m]);
    }
  }
  // Real scans: no ground truth; the three methods' agreement is the evidence (real_data_test).
  ObservationParams lp;
  lp.max_range = 30.0;
  lp.outlier_mean_k = 0;
  const auto o1 = observation_from_cloud(load("room_scan1.pcd"), 1, lp);
  const auto o2 = observation_from_cloud(load("room_scan2.pcd"), 2, lp);
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.linear() = Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() = Eigen::Vector3d(1.79387, 0.720047, 0.0);
  for (const auto& m : methods) {
    RegistrationParams p;
    p.method = m;
    p.max_correspondence = 0.3;
    p.max_fitness = 0.03;
    p.max_translation = 1.0;
    const RegistrationResult r =
        register_clouds(o2.observation.cloud, o1.observation.cloud, guess, p);
    report("room_scan2->1", m.c_str(), r, nullptr, real_tally[m]);
  }
  std::printf("\nsummary (sim: mean over %d seeds)\n", seeds);
  for (const auto& m : methods) {
    const Tally& t = sim_tally[m];
    const double n = t.runs ? t.runs : 1;
    std::printf(
        "%-10s sim: converged %d/%d  mean err %.4f m %.5f rad  mean %.3f s | real: %.3f s\n",
        m.c_str(), t.converged, t.runs, t.t_err / n, t.r_err / n, t.seconds / n,
        real_tally[m].seconds);
  }
  return 0;
}
