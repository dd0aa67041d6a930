// metaroomd ingest figures on loopback (issue 6), a plain harness around a real metaroomd process:
//   1. latency from the last frame of a 28-frame 640x480 depth+RGB sweep written to its `stored`
//      ack (target < 0.5 s), over several sweeps;
//   2. sweeps per minute sustained from 3 simulated robots publishing at once (each waits for
//      its `stored` ack before the next sweep), with no loss: every sweep acked and in the store;
//   3. the daemon's peak resident memory (VmHWM) over the whole run.
// Usage: ingest_bench METAROOMD [SWEEPS_PER_ROBOT] [LATENCY_SWEEPS] [ingest-only]
// "ingest-only" configures an empty range window ([observation] min_range 90 m, max_range
// 100 m: nothing in a room is that far), so every observation fails at once and the figures are
// those of ingest alone.
#include "../tests/daemon_test_support.hpp"
#include "daemon/dds_sweep_publisher.hpp"
#include "storage/store.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <thread>

namespace {

long vm_hwm_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s METAROOMD [SWEEPS_PER_ROBOT] [LATENCY_SWEEPS]\n", argv[0]);
    return 64;
  }
  const int per_robot = argc > 2 ? std::atoi(argv[2]) : 5;
  const int latency_sweeps = argc > 3 ? std::atoi(argv[3]) : 5;
  using metaroom::testing::Box;
  const int domain_id = metaroom::testing::private_domain(17);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ingest_bench_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  // Processing runs too (2 workers); ingest must keep its latency while they compute.
  const bool ingest_only = argc > 4 && std::string(argv[4]) == "ingest-only";
  std::string toml = "[log]\nlevel = \"warn\"\n";
  if (ingest_only) toml += "[observation]\nmin_range = 90.0\nmax_range = 100.0\n";
  std::printf("mode: %s\n",
              ingest_only ? "ingest only (observations fail at once)" : "ingest with processing");
  metaroom::testing::Daemon daemon(argv[1], dir, domain_id, toml);
  daemon.start();
  if (!daemon.wait_notify("READY=1", std::chrono::seconds(30))) {
    std::fprintf(stderr, "metaroomd did not become ready:\n%s\n", daemon.log_text().c_str());
    return 1;
  }
  metaroom::dds::Domain domain(domain_id, "");
  const std::vector<Box> objects = {{{1.0, 0.5, 0.0}, {1.5, 1.0, 0.8}}};
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::printf("rendering 28-frame 640x480 sweeps...\n");
  std::fflush(stdout);
  const metaroom::Sweep templ =
      metaroom::testing::render_sweep("r", "room", "t", 28, 640, 480, objects, 1797000000000000000);

  // 1. Latency, one robot, sweeps one after another.
  std::vector<double> lat;
  {
    metaroom::dds::SweepPublisher robot(domain, "robot-lat");
    if (!robot.wait_for_daemon(std::chrono::seconds(10))) return 1;
    for (int k = 0; k < latency_sweeps; ++k) {
      metaroom::Sweep s = templ;
      s.robot = "robot-lat";
      s.room = "lat-room";
      s.sweep_id = "lat-" + std::to_string(k);
      for (auto& f : s.frames) f.stamp_ns += std::int64_t{k} * 3600000000000;
      const auto r = robot.publish(s, {});
      if (!r.stored || r.attempts != 1) {
        std::fprintf(stderr, "latency sweep %d: stored=%d attempts=%d %s\n", k, r.stored,
                     r.attempts, r.reason.c_str());
        continue;
      }
      lat.push_back(r.seconds_last_frame_to_stored);
    }
  }
  std::sort(lat.begin(), lat.end());
  if (!lat.empty())
    std::printf(
        "last frame -> stored ack, 28 x 640x480 depth16+rgb: n=%zu min %.3f s median "
        "%.3f s max %.3f s\n",
        lat.size(), lat.front(), lat[lat.size() / 2], lat.back());

  // 2. Three robots at once.
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> stored(3, 0);
  std::vector<std::thread> robots;
  for (int r = 0; r < 3; ++r) {
    robots.emplace_back([&, r] {
      const std::string name = "robot-" + std::to_string(r);
      metaroom::dds::SweepPublisher robot(domain, name);
      if (!robot.wait_for_daemon(std::chrono::seconds(10))) return;
      for (int k = 0; k < per_robot; ++k) {
        metaroom::Sweep s = templ;
        s.robot = name;
        s.room = "room-" + std::to_string(r);
        s.sweep_id = name + "-" + std::to_string(k);
        for (auto& f : s.frames) f.stamp_ns += std::int64_t{k} * 3600000000000;
        metaroom::dds::PublishOptions o;
        o.ack_timeout = 60;
        if (robot.publish(s, o).stored) ++stored[static_cast<std::size_t>(r)];
      }
    });
  }
  for (auto& t : robots) t.join();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int total = stored[0] + stored[1] + stored[2];
  std::printf("3 robots x %d sweeps: %d stored acks in %.1f s = %.1f sweeps/min (%.0f frames/s)\n",
              per_robot, total, secs, total * 60.0 / secs, total * 28.0 / secs);
  std::int64_t in_store = 0;
  {
    auto store = metaroom::storage::Store::open_read_only(daemon.db().string());
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < per_robot; ++k) {
        const std::string name = "robot-" + std::to_string(r);
        if (store.find_sweep(name, name + "-" + std::to_string(k))) ++in_store;
      }
  }
  std::printf("in the store: %lld of %d sent (loss: %d)\n", static_cast<long long>(in_store),
              3 * per_robot, 3 * per_robot - static_cast<int>(in_store));
  std::printf("metaroomd peak RSS (VmHWM): %.0f MB\n", vm_hwm_kb(daemon.pid()) / 1024.0);
  daemon.signal(SIGTERM);
  const int rc = daemon.wait_exit(std::chrono::seconds(15));
  std::printf("metaroomd exit code after SIGTERM: %d\n", rc);
  std::filesystem::remove_all(dir);
  return total == 3 * per_robot && in_store == total ? 0 : 1;
}
