#pragma once
// The query service's in-memory read model (issue 8, bench/BENCHMARKS.md "Query API", session 5):
// every object row (without its points and features), every track row (without its model) and
// the room names, indexed per track, per room and per (room, class), so that the latency-critical
// kinds (a track's trajectory, object pages by track or by room [+ class]) are answered without
// SQLite. Why: in WAL mode a reader's next transaction after any commit resets its whole page
// cache (SQLite pagerBeginReadTransaction -> pager_reset), so with the daemon committing every
// few hundred ms each query read its pages again; that was the slow tail (session 4).
//
// What it holds is what the store held after the last refresh(): loaded whole at construction,
// then, after each commit of the daemon's pipeline, refresh() reads the rows committed since (one
// query, objects with id > the last seen: ids grow in commit order, SQLite serialises writers)
// and the tracks that commit touched. Rows only ever appear (nothing in the store deletes
// objects or tracks); a track row is replaced when re-read. A reader never sees uncommitted data
// (refresh reads committed rows) and may lag the store by at most one commit.
//
// Threading rule:
//   - Writers: refresh() is called by the thread that just committed (a pipeline worker, on its
//     own writable connection, right after commit_observation returns). Concurrent refreshes
//     are serialised by refresh_mutex_; the SQL reads happen under that mutex only, outside
//     the readers' lock. The new rows are then appended under the exclusive lock (microseconds:
//     appends to deques and index vectors, no SQL, no allocation of the whole).
//   - Readers (the query service thread, any number of threads): the const lookups take the
//     shared lock for the copy of the rows they return (a page of 100 rows: tens of us) and
//     never wait for the pipeline's processing, only for another thread's append.
//   - A lookup that the model cannot answer (an unknown room or track: possibly created after
//     the last refresh; a filter it does not index, e.g. by observation) returns false, and
//     the engine answers from SQL as before, so answers and error texts are those of the store.

#include "storage/records.hpp"
#include "storage/store.hpp"

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace metaroom::query {

struct ReadModelStats {
  std::size_t objects = 0, tracks = 0, rooms = 0;
  std::size_t bytes = 0;  ///< estimated heap held by rows and indices [bytes]
  storage::Id last_object_id = 0;
};

class ReadModel {
 public:
  /// Loads every object, track and room of `store` (any connection; read only).
  explicit ReadModel(storage::Store& store);
  ReadModel(const ReadModel&) = delete;
  ReadModel& operator=(const ReadModel&) = delete;

  /// Writer side (see the threading rule): reads the objects committed since the last refresh,
  /// and re-reads the tracks in `touched_tracks` (a commit's ObservationCommitResult::track_ids)
  /// plus every track those new objects belong to, and any room they are in that is not known.
  /// `store` should be the committing thread's own connection (its page cache is warm).
  void refresh(storage::Store& store, const std::vector<storage::Id>& touched_tracks = {});
  /// Re-reads every track row (after a write that changes tracks without naming them, e.g.
  /// Store::close_open_tracks).
  void refresh_all_tracks(storage::Store& store);

  // ---- readers: false = not answerable here, ask the store ----
  /// The room's id, false when the model does not know the waypoint.
  bool room_id(const std::string& waypoint, storage::Id& id) const;
  /// Objects as Store::objects(q) returns them (without points and features), when q names a
  /// known track or room and no observation, and does not ask for points.
  bool objects(const storage::ObjectQuery& q, std::vector<storage::ObjectRecord>& out) const;
  /// The track (without model), false when unknown.
  bool track(storage::Id id, storage::TrackRecord& out) const;
  /// The track and its trajectory as Store::track() and Store::trajectory() give them (points
  /// in stamp, object id order), read under one lock; false when the track is unknown.
  bool trajectory(storage::Id id, storage::TrackRecord& track,
                  std::vector<storage::TrajectoryPoint>& points) const;

  ReadModelStats stats() const;

 private:
  /// One object row, compact (the store's ObjectRecord carries points, features and a string).
  struct Row {
    storage::Id id = 0, observation_id = 0, room_id = 0, track_id = 0;
    std::int64_t stamp_ns = 0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    storage::OrientedBox box;
    double pickup_probability = -1.0, class_confidence = 0.0, match_score = 0.0;
    int point_count = 0;
    std::uint32_t kind = 0;  ///< index into kinds_
    storage::ObjectClass object_class = storage::ObjectClass::unknown;
  };
  using Index = std::vector<std::uint32_t>;  ///< positions in rows_, in id order

  void append_locked(std::vector<storage::ObjectRecord>& objects,
                     std::vector<storage::TrackRecord>& tracks,
                     std::vector<storage::RoomRecord>& rooms);
  storage::ObjectRecord record(const Row& r) const;
  std::vector<storage::ObjectRecord> read_objects_after(storage::Store& store, storage::Id after);

  mutable std::shared_mutex mutex_;  ///< readers shared, appends exclusive
  std::mutex refresh_mutex_;         ///< one refresh at a time (the SQL reads happen under it)
  storage::Id last_object_id_ = 0;   ///< under refresh_mutex_ (and written under mutex_)

  std::deque<Row> rows_;  ///< id order; a deque, so an append never moves the rows
  std::unordered_map<storage::Id, Index> by_track_, by_room_;
  std::map<std::pair<storage::Id, int>, Index> by_room_class_;
  std::unordered_map<storage::Id, storage::TrackRecord> tracks_;
  std::unordered_map<std::string, storage::Id> room_ids_;
  std::unordered_map<storage::Id, std::string> room_names_;
  std::vector<std::string> kinds_;
  std::unordered_map<std::string, std::uint32_t> kind_ids_;
};

}  // namespace metaroom::query
