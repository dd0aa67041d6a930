#include "client/read_model.hpp"

#include <algorithm>
#include <set>

namespace metaroom::query {

using storage::Id;

namespace {

constexpr int kLoadBatch = 10000;  // object rows per SELECT while loading

}  // namespace

ReadModel::ReadModel(storage::Store& store) {
  std::lock_guard<std::mutex> refresh(refresh_mutex_);
  // One read transaction: rooms, tracks and objects of the same commit.
  store.database().exec("BEGIN");
  std::vector<storage::RoomRecord> rooms;
  std::vector<storage::TrackRecord> tracks;
  std::vector<storage::ObjectRecord> objects;
  try {
    rooms = store.rooms();
    tracks = store.tracks(0, false);
    objects = read_objects_after(store, 0);
  } catch (...) {
    store.database().exec("ROLLBACK");
    throw;
  }
  store.database().exec("COMMIT");
  std::unique_lock<std::shared_mutex> lock(mutex_);
  append_locked(objects, tracks, rooms);
}

std::vector<storage::ObjectRecord> ReadModel::read_objects_after(storage::Store& store, Id after) {
  std::vector<storage::ObjectRecord> out;
  for (;;) {
    storage::ObjectQuery q;
    q.after_id = after;
    q.limit = kLoadBatch;
    auto batch = store.objects(q);
    if (batch.empty()) break;
    after = batch.back().id;
    const bool full = batch.size() == static_cast<std::size_t>(kLoadBatch);
    for (auto& o : batch) out.push_back(std::move(o));
    if (!full) break;
  }
  return out;
}

void ReadModel::refresh(storage::Store& store, const std::vector<Id>& touched_tracks) {
  std::lock_guard<std::mutex> refresh(refresh_mutex_);
  auto objects = read_objects_after(store, last_object_id_);
  std::set<Id> track_ids(touched_tracks.begin(), touched_tracks.end());
  std::set<Id> room_ids;
  {
    std::shared_lock<std::shared_mutex> lock(mutex_);  // room_names_ is written under mutex_
    for (const auto& o : objects) {
      if (o.track_id != 0) track_ids.insert(o.track_id);
      if (!room_names_.count(o.room_id)) room_ids.insert(o.room_id);
    }
  }
  std::vector<storage::TrackRecord> tracks;
  for (const Id id : track_ids)
    if (auto t = store.track(id, false)) tracks.push_back(std::move(*t));
  std::vector<storage::RoomRecord> rooms;
  for (const Id id : room_ids)
    if (auto r = store.room(id)) rooms.push_back(std::move(*r));
  if (objects.empty() && tracks.empty() && rooms.empty()) return;
  std::unique_lock<std::shared_mutex> lock(mutex_);
  append_locked(objects, tracks, rooms);
}

void ReadModel::refresh_all_tracks(storage::Store& store) {
  std::lock_guard<std::mutex> refresh(refresh_mutex_);
  auto tracks = store.tracks(0, false);
  std::vector<storage::ObjectRecord> none;
  std::vector<storage::RoomRecord> no_rooms;
  std::unique_lock<std::shared_mutex> lock(mutex_);
  append_locked(none, tracks, no_rooms);
}

void ReadModel::append_locked(std::vector<storage::ObjectRecord>& objects,
                              std::vector<storage::TrackRecord>& tracks,
                              std::vector<storage::RoomRecord>& rooms) {
  for (auto& r : rooms) {
    room_ids_[r.waypoint] = r.id;
    room_names_[r.id] = r.waypoint;
  }
  for (auto& t : tracks) {
    t.model = {};
    tracks_[t.id] = std::move(t);
  }
  for (const auto& o : objects) {
    if (o.id <= last_object_id_) continue;  // already held (a refresh racing the load)
    Row r;
    r.id = o.id;
    r.observation_id = o.observation_id;
    r.room_id = o.room_id;
    r.track_id = o.track_id;
    r.stamp_ns = o.stamp_ns;
    r.centroid = o.centroid;
    r.box = o.box;
    r.pickup_probability = o.pickup_probability;
    r.class_confidence = o.class_confidence;
    r.match_score = o.match_score;
    r.point_count = o.point_count;
    r.object_class = o.object_class;
    auto k = kind_ids_.find(o.kind);
    if (k == kind_ids_.end()) {
      k = kind_ids_.emplace(o.kind, static_cast<std::uint32_t>(kinds_.size())).first;
      kinds_.push_back(o.kind);
    }
    r.kind = k->second;
    const auto pos = static_cast<std::uint32_t>(rows_.size());
    rows_.push_back(r);
    if (r.track_id != 0) by_track_[r.track_id].push_back(pos);
    by_room_[r.room_id].push_back(pos);
    by_room_class_[{r.room_id, static_cast<int>(r.object_class)}].push_back(pos);
    last_object_id_ = o.id;
  }
}

storage::ObjectRecord ReadModel::record(const Row& r) const {
  storage::ObjectRecord o;
  o.id = r.id;
  o.observation_id = r.observation_id;
  o.room_id = r.room_id;
  o.track_id = r.track_id;
  o.stamp_ns = r.stamp_ns;
  o.centroid = r.centroid;
  o.box = r.box;
  o.object_class = r.object_class;
  o.kind = kinds_[r.kind];
  o.pickup_probability = r.pickup_probability;
  o.class_confidence = r.class_confidence;
  o.match_score = r.match_score;
  o.point_count = r.point_count;
  return o;
}

bool ReadModel::room_id(const std::string& waypoint, Id& id) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  const auto it = room_ids_.find(waypoint);
  if (it == room_ids_.end()) return false;
  id = it->second;
  return true;
}

bool ReadModel::objects(const storage::ObjectQuery& q,
                        std::vector<storage::ObjectRecord>& out) const {
  if (q.observation_id != 0 || q.with_points || (q.room_id == 0 && q.track_id == 0)) return false;
  std::shared_lock<std::shared_mutex> lock(mutex_);
  if (q.room_id != 0 && !room_names_.count(q.room_id)) return false;
  if (q.track_id != 0 && !tracks_.count(q.track_id)) return false;
  out.clear();
  // The narrowest index that the filters allow; the others are checked per row.
  static const Index kEmpty;
  const Index* index = &kEmpty;
  if (q.track_id != 0) {
    if (const auto it = by_track_.find(q.track_id); it != by_track_.end()) index = &it->second;
  } else if (q.object_class) {
    const auto it = by_room_class_.find({q.room_id, static_cast<int>(*q.object_class)});
    if (it != by_room_class_.end()) index = &it->second;
  } else if (const auto it = by_room_.find(q.room_id); it != by_room_.end()) {
    index = &it->second;
  }
  std::uint32_t kind = 0;
  if (!q.kind.empty()) {
    const auto k = kind_ids_.find(q.kind);
    if (k == kind_ids_.end()) return true;  // no object of that kind
    kind = k->second;
  }
  // Ids grow with the position in rows_, so the index is sorted by id: seek after_id.
  auto it = std::upper_bound(index->begin(), index->end(), q.after_id,
                             [this](Id id, std::uint32_t pos) { return id < rows_[pos].id; });
  for (; it != index->end() && static_cast<int>(out.size()) < q.limit; ++it) {
    const Row& r = rows_[*it];
    if (q.room_id != 0 && r.room_id != q.room_id) continue;
    if (q.track_id != 0 && r.track_id != q.track_id) continue;
    if (q.object_class && r.object_class != *q.object_class) continue;
    if (!q.kind.empty() && r.kind != kind) continue;
    if (q.from_ns != 0 && r.stamp_ns < q.from_ns) continue;
    if (q.to_ns != 0 && r.stamp_ns >= q.to_ns) continue;
    out.push_back(record(r));
  }
  return true;
}

bool ReadModel::track(Id id, storage::TrackRecord& out) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  const auto it = tracks_.find(id);
  if (it == tracks_.end()) return false;
  out = it->second;
  return true;
}

bool ReadModel::trajectory(Id id, storage::TrackRecord& track,
                           std::vector<storage::TrajectoryPoint>& points) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  const auto t = tracks_.find(id);
  if (t == tracks_.end()) return false;
  track = t->second;
  points.clear();
  if (const auto it = by_track_.find(id); it != by_track_.end()) {
    points.reserve(it->second.size());
    // The store writes one trajectory point per object of a track, with the object's room,
    // stamp, centroid and box (Store::commit_observation).
    for (const std::uint32_t pos : it->second) {
      const Row& r = rows_[pos];
      storage::TrajectoryPoint p;
      p.track_id = id;
      p.object_id = r.id;
      p.room_id = r.room_id;
      p.stamp_ns = r.stamp_ns;
      p.centroid = r.centroid;
      p.box = r.box;
      points.push_back(p);
    }
  }
  lock.unlock();
  // Store::trajectory's order: stamp, then object id.
  std::stable_sort(points.begin(), points.end(), [](const auto& a, const auto& b) {
    return a.stamp_ns != b.stamp_ns ? a.stamp_ns < b.stamp_ns : a.object_id < b.object_id;
  });
  return true;
}

ReadModelStats ReadModel::stats() const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  ReadModelStats s;
  s.objects = rows_.size();
  s.tracks = tracks_.size();
  s.rooms = room_names_.size();
  s.last_object_id = last_object_id_;
  // Rows, three index entries per row (track, room, room + class), hash nodes of the maps.
  s.bytes = rows_.size() * (sizeof(Row) + 3 * sizeof(std::uint32_t));
  s.bytes += tracks_.size() * (sizeof(storage::TrackRecord) + 2 * sizeof(void*) + sizeof(Id));
  s.bytes += by_track_.size() * (sizeof(Index) + 2 * sizeof(void*) + sizeof(Id));
  s.bytes += (by_room_.size() + by_room_class_.size()) * (sizeof(Index) + 4 * sizeof(void*));
  return s;
}

}  // namespace metaroom::query
