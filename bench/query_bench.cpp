// Query latency over DDS loopback (issue 8): a store of 2,000 observations and 100,000 objects
// (20 rooms x 100 observations x 50 objects, 1,000 tracks of 100 sightings, synthetic rows
// written through the Store API), the query service on a private domain, and a client asking
// for trajectories and object pages while a writer thread keeps committing observations (the
// daemon ingesting). Prints p50 / p99 / max per query kind.
//
//   query_bench [--store PATH] [--queries N] [--keep]
// A plain harness (not Google Benchmark): the figures are latency percentiles.

#include "client/query_client.hpp"
#include "daemon/query_service.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace metaroom;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kRooms = 20, kObsPerRoom = 100, kObjectsPerObs = 50;
constexpr std::int64_t kT0 = 1796112000LL * 1000000000LL, kMinute = 60LL * 1000000000LL;

PointCloud small_cloud(std::mt19937& rng, int n, double cx, double cy) {
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud c;
  for (int i = 0; i < n; ++i)
    c.xyz.emplace_back(static_cast<float>(cx) + u(rng), static_cast<float>(cy) + u(rng),
                       0.3f + u(rng));
  return c;
}

storage::ObservationCommit make_commit(std::mt19937& rng, storage::Id room, std::int64_t t,
                                       const std::vector<storage::Id>& track_ids, bool metaroom) {
  storage::ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = t;
  c.observation.cloud = small_cloud(rng, 200, 2, 2);
  if (metaroom) c.metaroom = storage::MetaroomUpdate{small_cloud(rng, 2000, 2, 2), false};
  std::uniform_real_distribution<double> u(0.0, 5.0);
  for (int k = 0; k < kObjectsPerObs; ++k) {
    storage::ObjectRecord o;
    o.stamp_ns = t;
    const double x = u(rng), y = u(rng);
    o.cloud = small_cloud(rng, 20, x, y);
    o.centroid = {x, y, 0.3};
    o.box.center = o.centroid;
    o.box.extents = {0.4, 0.4, 0.4};
    o.object_class = static_cast<storage::ObjectClass>(1 + k % 3);
    o.kind = k % 2 ? "chair" : "box";
    o.point_count = 20;
    c.objects.push_back(o);
    storage::TrackUpdate tu;
    tu.track.id = track_ids.empty() ? 0 : track_ids[static_cast<std::size_t>(k)];
    tu.track.room_id = room;
    tu.track.object_class = o.object_class;
    tu.track.kind = o.kind;
    tu.track.first_seen_ns = kT0;
    tu.track.last_seen_ns = t;
    tu.object_indices = {static_cast<std::size_t>(k)};
    c.tracks.push_back(tu);
  }
  return c;
}

struct Percentiles {
  double p50, p99, max;
};
Percentiles percentiles(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  auto at = [&](double q) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(q * ms.size()))];
  };
  return {at(0.50), at(0.99), ms.back()};
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = (std::filesystem::temp_directory_path() / "query_bench.db").string();
  int queries = 2000;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--store") && i + 1 < argc)
      path = argv[++i];
    else if (!std::strcmp(argv[i], "--queries") && i + 1 < argc)
      queries = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--keep"))
      keep = true;
    else {
      std::fprintf(stderr, "usage: query_bench [--store PATH] [--queries N] [--keep]\n");
      return 64;
    }
  }
  std::mt19937 rng(8);
  std::vector<storage::Id> rooms;
  if (!std::filesystem::exists(path)) {
    const auto t0 = Clock::now();
    storage::StoreOptions bulk;
    bulk.bulk_load = true;
    bulk.zstd_level = 1;
    auto store = storage::Store::open(path, bulk);
    for (int r = 0; r < kRooms; ++r) {
      const auto room = store.ensure_room("room" + std::to_string(r), "", kT0);
      std::vector<storage::Id> tracks;
      for (int o = 0; o < kObsPerRoom; ++o) {
        const auto res = store.commit_observation(
            make_commit(rng, room, kT0 + (r * kObsPerRoom + o) * kMinute, tracks, o == 0));
        if (o == 0) tracks = res.track_ids;
      }
    }
    const auto s = store.stats();
    std::printf("built %s: %lld observations, %lld objects, %lld tracks, %.1f MB in %.1f s\n",
                path.c_str(), static_cast<long long>(s.observations),
                static_cast<long long>(s.objects), static_cast<long long>(s.tracks),
                s.file_bytes / 1e6, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  for (const auto& r : storage::Store::open_read_only(path).rooms()) rooms.push_back(r.id);
  const auto stats = storage::Store::open_read_only(path).stats();

  dds::Domain domain(213, "");
  daemon::QueryService service(domain, storage::Store::open_read_only(path));
  service.start();
  client::QueryClient client(domain);
  if (!client.wait_for_service(std::chrono::seconds(10))) {
    std::fprintf(stderr, "query service not matched\n");
    return 1;
  }

  // The daemon ingesting meanwhile: one observation with 50 objects every 100 ms.
  std::atomic<bool> stop{false};
  std::atomic<int> ingested{0};
  std::thread writer([&] {
    auto w = storage::Store::open(path);
    std::mt19937 wrng(9);
    std::int64_t t = kT0 + 10 * 24 * 60 * kMinute;
    while (!stop) {
      w.commit_observation(
          make_commit(wrng, rooms[static_cast<std::size_t>(ingested % kRooms)], t, {}, false));
      t += kMinute;
      ++ingested;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });

  std::uniform_int_distribution<std::int64_t> pick_track(1, stats.tracks);
  std::uniform_int_distribution<std::size_t> pick_room(0, rooms.size() - 1);
  const char* classes[] = {"static", "semi_dynamic", "dynamic"};
  std::vector<double> traj_ms, obj_ms, obj_track_ms;
  std::size_t traj_points = 0, obj_rows = 0;
  auto timed = [&](const char* kind, const nlohmann::json& p, std::vector<double>& out) {
    const auto a = Clock::now();
    const auto r = client.query(kind, p, std::chrono::seconds(10));
    out.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
    if (r.status != query::Status::ok)
      std::fprintf(stderr, "%s failed: %s\n", kind, r.error.c_str());
    return r;
  };
  for (int i = 0; i < 20; ++i)
    client.query("rooms", nlohmann::json::object(), std::chrono::seconds(10));  // warm-up
  for (int i = 0; i < queries; ++i) {
    traj_points +=
        timed("trajectory", {{"track", pick_track(rng)}}, traj_ms).results["points"].size();
    const std::string room = "room" + std::to_string(pick_room(rng));
    obj_rows +=
        timed("objects", {{"room", room}, {"class", classes[i % 3]}, {"limit", 100}}, obj_ms)
            .results["objects"]
            .size();
    timed("objects", {{"track", pick_track(rng)}, {"limit", 100}}, obj_track_ms);
  }
  stop = true;
  writer.join();
  service.stop();

  std::printf(
      "store: %lld observations, %lld objects, %lld tracks; %d observations ingested during the "
      "run\n",
      static_cast<long long>(stats.observations), static_cast<long long>(stats.objects),
      static_cast<long long>(stats.tracks), ingested.load());
  const auto t = percentiles(traj_ms), o = percentiles(obj_ms), ot = percentiles(obj_track_ms);
  std::printf("trajectory (avg %.0f points)          n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              static_cast<double>(traj_points) / queries, traj_ms.size(), t.p50, t.p99, t.max);
  std::printf("objects by room+class (avg %.0f rows) n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              static_cast<double>(obj_rows) / queries, obj_ms.size(), o.p50, o.p99, o.max);
  std::printf("objects by track (limit 100)         n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              obj_track_ms.size(), ot.p50, ot.p99, ot.max);
  if (!keep) {
    std::filesystem::remove(path);
    std::filesystem::remove(path + "-wal");
    std::filesystem::remove(path + "-shm");
  }
  return 0;
}
