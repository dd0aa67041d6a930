#include "daemon/track_cache.hpp"

#include "core/reidentification.hpp"
#include "daemon/room_state.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace metaroom::daemon {

using storage::from_store_box;

namespace {

constexpr std::size_t kLastPoints = 300;  // as core/reidentification.cpp keeps per track

std::vector<Eigen::Vector3f> subsample(const PointCloud& cloud, std::size_t at_most) {
  std::vector<Eigen::Vector3f> finite;
  for (const auto& p : cloud.xyz)
    if (p.allFinite()) finite.push_back(p);
  const std::size_t n = finite.size(), k = std::min(n, at_most);
  std::vector<Eigen::Vector3f> out;
  out.reserve(k);
  for (std::size_t i = 0; i < k; ++i) out.push_back(finite[i * n / k]);
  return out;
}

}  // namespace

TrackSet load_tracks(storage::Store& store, const CoreParams& params) {
  TrackSet set;
  std::map<storage::Id, std::string> waypoint;
  std::map<storage::Id, double> floor_z;
  std::map<storage::Id, std::vector<std::int64_t>> observation_stamps;  // processed, per room
  for (const storage::RoomRecord& r : store.rooms()) {
    waypoint[r.id] = r.waypoint;
    std::string error;
    const auto bounds = room_bounds_from_json(r.bounds, &error);
    floor_z[r.id] = bounds ? bounds->floor_z : 0.0;
    for (const auto& o : store.observations(r.id, 0, 0, 1000000, false))
      if (o.status == storage::ObservationStatus::processed)
        observation_stamps[r.id].push_back(o.stamp_ns);
  }
  const bool with_vfh = params.reid.weight_vfh > 0.0;
  for (const storage::TrackRecord& rec : store.tracks(0, false)) {
    set.next_id = std::max<std::int64_t>(set.next_id, rec.id + 1);
    if (rec.state != storage::TrackState::open) continue;
    Track t;
    t.id = rec.id;
    t.open = true;
    t.kind = rec.kind;
    t.first_ns = rec.first_seen_ns;
    t.last_ns = rec.last_seen_ns;
    const std::vector<storage::TrajectoryPoint> traj = store.trajectory(rec.id);
    storage::Id last_room = rec.room_id;
    for (const storage::TrajectoryPoint& p : traj) {
      TrajectoryPoint tp;
      tp.stamp_ns = p.stamp_ns;
      tp.room = waypoint[p.room_id];
      tp.centroid = p.centroid;
      tp.box = from_store_box(p.box);
      t.trajectory.push_back(tp);
      last_room = p.room_id;
    }
    t.room = waypoint[last_room];
    // The model: the last model_views sightings, described again from their stored clouds.
    const std::size_t first = traj.size() > static_cast<std::size_t>(params.reid.model_views)
                                  ? traj.size() - params.reid.model_views
                                  : 0;
    for (std::size_t i = first; i < traj.size(); ++i) {
      const auto obj = store.object(traj[i].object_id, true);
      if (!obj || obj->cloud.empty()) continue;
      t.views.push_back(describe_view(obj->cloud, floor_z[traj[i].room_id], with_vfh));
      t.trajectory[i].points = obj->cloud.size();
      if (!obj->kind.empty()) ++t.kind_votes[obj->kind];
      if (i + 1 == traj.size()) t.last_points = subsample(obj->cloud, kLastPoints);
    }
    for (std::int64_t s : observation_stamps[rec.room_id])
      if (s >= t.first_ns) ++t.visits;
    for (std::int64_t s : observation_stamps[last_room])
      if (s > t.last_ns) ++t.misses;
    set.tracks.push_back(std::move(t));
  }
  return set;
}

const TrackSet& TrackCache::tracks(storage::Store& store, const CoreParams& params) {
  if (!loaded_) {
    tracks_ = load_tracks(store, params);
    loaded_ = true;
  }
  return tracks_;
}

}  // namespace metaroom::daemon
