#pragma once
// A small, fully deterministic store for the Query API tests (metaroomctl_test,
// query_service_test): two rooms; "kitchen" with three processed observations, three meta-room
// versions (a floor and two walls, then a table top added, then part of a wall removed), objects
// in each observation (a chair that moves, a person who leaves, a box that appears), their
// tracks and one anomaly. Everything goes through the Store API, as the daemon writes it.

#include "storage/store.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <string>

namespace metaroom::qtest {

inline constexpr std::int64_t kQueryT0 = 1796112000LL * 1000000000LL;  // 2026-12-01T08:00:00Z
inline constexpr std::int64_t kHour = 3600LL * 1000000000LL;

inline PointCloud grid(double x0, double x1, double y0, double y1, double z0, double z1,
                       double step, std::uint32_t rgb) {
  PointCloud c;
  for (double x = x0; x <= x1 + 1e-9; x += step)
    for (double y = y0; y <= y1 + 1e-9; y += step)
      for (double z = z0; z <= z1 + 1e-9; z += step) {
        c.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
        c.rgb.push_back(rgb);
      }
  return c;
}

inline void append_cloud(PointCloud& a, const PointCloud& b) {
  for (std::size_t i = 0; i < b.size(); ++i) a.push_from(b, i);
}

inline storage::ObjectRecord make_object(double x, double y, double size, storage::ObjectClass c,
                                         const std::string& kind, std::int64_t stamp) {
  storage::ObjectRecord o;
  o.stamp_ns = stamp;
  o.cloud = grid(x - size / 2, x + size / 2, y - size / 2, y + size / 2, 0.05, 0.05 + size, 0.05,
                 0xAA3311u);
  o.centroid = {x, y, 0.05 + size / 2};
  o.box.center = o.centroid;
  o.box.extents = {size, size, size};
  o.box.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  o.object_class = c;
  o.kind = kind;
  o.pickup_probability = 0.25;
  o.class_confidence = 0.75;
  o.point_count = static_cast<int>(o.cloud.size());
  return o;
}

/// Builds the store at `path` (must not exist).
inline void build_query_fixture(const std::string& path) {
  using namespace storage;
  Store s = Store::open(path);
  const Id kitchen = s.ensure_room("kitchen", "Kitchen", kQueryT0);
  s.ensure_room("office", "", kQueryT0);

  PointCloud room = grid(0, 4, 0, 3, 0, 0, 0.05, 0x808080u);            // floor
  append_cloud(room, grid(0, 4, 0, 0, 0.05, 2.0, 0.05, 0xC0C0C0u));     // wall y = 0
  PointCloud wall_x = grid(0, 0, 0.05, 3, 0.05, 2.0, 0.05, 0xC0C0C0u);  // wall x = 0
  append_cloud(room, wall_x);
  PointCloud v2 = room;
  append_cloud(v2, grid(2.0, 3.0, 2.0, 2.5, 0.75, 0.75, 0.05, 0x8B5A2Bu));  // table top
  PointCloud v3 = grid(0, 4, 0, 3, 0, 0, 0.05, 0x808080u);
  append_cloud(v3, grid(0, 4, 0, 0, 0.05, 2.0, 0.05, 0xC0C0C0u));
  append_cloud(v3, grid(0, 0, 0.05, 1.5, 0.05, 2.0, 0.05, 0xC0C0C0u));  // half the x = 0 wall gone
  append_cloud(v3, grid(2.0, 3.0, 2.0, 2.5, 0.75, 0.75, 0.05, 0x8B5A2Bu));

  const PointCloud versions[3] = {room, v2, v3};
  Id chair_track = 0;
  for (int i = 0; i < 3; ++i) {
    const std::int64_t t = kQueryT0 + (i + 1) * kHour;
    ObservationCommit c;
    c.observation.room_id = kitchen;
    c.observation.stamp_ns = t;
    c.observation.cloud = versions[i];
    c.observation.sensor_origin = {2.0f, 1.5f, 1.2f};
    c.observation.registration.converged = true;
    c.observation.registration.fitness = 0.001 * (i + 1);
    c.observation.registration.iterations = 10 + i;
    c.metaroom = MetaroomUpdate{versions[i], i == 2};
    // chair: (1.0, 1.0) -> (1.5, 1.2) -> (1.5, 1.2)
    const double cx = i == 0 ? 1.0 : 1.5, cy = i == 0 ? 1.0 : 1.2;
    c.objects.push_back(make_object(cx, cy, 0.4, ObjectClass::semi_dynamic, "chair", t));
    TrackUpdate chair;
    chair.track.id = chair_track;
    chair.track.room_id = kitchen;
    chair.track.object_class = ObjectClass::semi_dynamic;
    chair.track.kind = "chair";
    chair.track.first_seen_ns = kQueryT0 + kHour;
    chair.track.last_seen_ns = t;
    chair.track.times_seen = i + 1;
    chair.track.times_moved = i == 0 ? 0 : 1;
    chair.object_indices = {0};
    c.tracks.push_back(chair);
    if (i == 0) {  // a person, seen once
      c.objects.push_back(make_object(3.0, 1.0, 0.5, ObjectClass::dynamic, "person", t));
      TrackUpdate person;
      person.track.room_id = kitchen;
      person.track.object_class = ObjectClass::dynamic;
      person.track.kind = "person";
      person.track.first_seen_ns = person.track.last_seen_ns = t;
      person.track.times_seen = 1;
      person.object_indices = {1};
      c.tracks.push_back(person);
    }
    if (i == 2) {  // a box appears, and is an anomaly
      c.objects.push_back(make_object(3.2, 0.6, 0.3, ObjectClass::dynamic, "box", t));
      TrackUpdate box;
      box.track.room_id = kitchen;
      box.track.object_class = ObjectClass::dynamic;
      box.track.kind = "box";
      box.track.first_seen_ns = box.track.last_seen_ns = t;
      box.track.times_seen = 1;
      box.object_indices = {1};
      c.tracks.push_back(box);
      AnomalyRecord a;
      a.room_id = kitchen;
      a.kind = AnomalyKind::unexpected_object;
      a.stamp_ns = t;
      a.score = 0.9;
      a.description = "box never seen in kitchen";
      a.evidence = R"({"likelihood":0.1})";
      c.anomalies.push_back(a);
      c.anomaly_object_index.push_back(1);
    }
    const auto r = s.commit_observation(c);
    if (i == 0) chair_track = r.track_ids.at(0);
  }
}

}  // namespace metaroom::qtest
