#pragma once
// The deterministic workload of the SIGKILL test, shared by the writer child
// (store_crash_writer) and the verifier (store_crash_test): observation i of the scenario is
// a pure function of i, so the verifier knows exactly what every committed row must hold.

#include "storage/records.hpp"

#include <cstdint>
#include <random>

namespace crash_scenario {

constexpr std::int64_t kT0 = 1780000000LL * 1000000000LL;
constexpr int kObjects = 3;
constexpr int kEvents = 2;

inline metaroom::PointCloud cloud(std::size_t n, std::uint32_t seed, float extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, extent);
  metaroom::PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), u(rng) * 0.5f);
    c.rgb.push_back(rng() & 0xffffffu);
  }
  return c;
}

/// The meta-room after observation i: a fixed room with about 10 % of it hidden depending on i,
/// plus 100 points of its own (so consecutive versions differ by a delta).
inline metaroom::PointCloud metaroom_after(std::int64_t i) {
  const metaroom::PointCloud base = cloud(4000, 1, 5.0f);
  metaroom::PointCloud out;
  for (std::size_t j = 0; j < base.size(); ++j) {
    if ((j * 2654435761u + static_cast<std::uint64_t>(i) * 40503u) % 10 != 0)
      out.push_from(base, j);
  }
  metaroom::append(out, cloud(100, 1000 + static_cast<std::uint32_t>(i), 5.0f));
  return out;
}

inline metaroom::storage::ObservationCommit commit(metaroom::storage::Id room, std::int64_t i) {
  using namespace metaroom::storage;
  ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = kT0 + i;
  c.observation.cloud = cloud(2000, 500000 + static_cast<std::uint32_t>(i), 5.0f);
  c.metaroom = MetaroomUpdate{metaroom_after(i), i > 10};
  for (int k = 0; k < kObjects; ++k) {
    ObjectRecord o;
    o.cloud = cloud(200, 900000 + static_cast<std::uint32_t>(i * kObjects + k), 0.4f);
    o.centroid = Eigen::Vector3d(static_cast<double>(i), k, 0.5);
    o.features = {static_cast<double>(i), static_cast<double>(k)};
    o.kind = "box";
    c.objects.push_back(o);
  }
  TrackUpdate t;
  t.track.first_seen_ns = kT0 + i;
  t.track.last_seen_ns = kT0 + i;
  t.track.times_seen = 1;
  t.object_indices = {0, 1};
  c.tracks.push_back(t);
  AnomalyRecord a;
  a.description = "crash test anomaly " + std::to_string(i);
  c.anomalies.push_back(a);
  c.anomaly_object_index = {2};
  for (int e = 0; e < kEvents; ++e) {
    c.events.push_back({0,
                        "ObservationProcessed",
                        {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(e)},
                        0,
                        0});
  }
  return c;
}

}  // namespace crash_scenario
