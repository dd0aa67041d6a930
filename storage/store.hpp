#pragma once
// The observation store: one SQLite file (WAL) holding rooms, robots, raw sweeps, observations,
// meta-room versions (deltas against periodic snapshots), dynamic objects, tracks and their
// trajectories, anomalies, labels, classifier models and the event outbox.
//
// Connections: `Store::open` gives the single writer (the daemon); `Store::open_read_only` gives a
// reader (query service, `metaroomctl --db`) that never writes and, in WAL mode, never blocks the
// writer. Threading: a Store is used by one thread at a time; give each thread its own Store.
// Durability: every write method commits before it returns, with synchronous=FULL (fsync of the
// WAL), so a caller may ack what a write returned.

#include "storage/point_set.hpp"
#include "storage/records.hpp"
#include "storage/schema.hpp"
#include "storage/sqlite.hpp"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace metaroom::storage {

struct StoreOptions {
  double quantum = 0.001;          ///< meta-room, observation and object cloud quantum [m]
  int zstd_level = 9;              ///< cloud blobs
  int snapshot_every = 100;        ///< a full snapshot at least every this many versions [count]
  double snapshot_fraction = 0.5;  ///< ... or when points changed since the last snapshot exceed
                                   ///< this fraction of the version's size [ratio]
  int busy_timeout_ms = 5000;      ///< [ms]
  bool bulk_load = false;          ///< synchronous=OFF: synthetic benchmark stores only
};

struct StoreStats {
  std::int64_t rooms = 0, sweeps = 0, observations = 0, versions = 0, objects = 0, tracks = 0,
               anomalies = 0, pending_events = 0;
  std::int64_t file_bytes = 0;  ///< main file + WAL [bytes]
};

class Store {
 public:
  /// Opens (creating if missing) as the writer and migrates the schema forward.
  static Store open(const std::string& path, const StoreOptions& options = {});
  /// Opens read-only. The schema must be current (see require_current_schema).
  static Store open_read_only(const std::string& path, int busy_timeout_ms = 5000);

  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  ~Store();

  // ---- writes (each commits before returning) ----
  Id ensure_robot(const std::string& name, std::int64_t now_ns);
  /// The room with this waypoint id, created when new (name may be empty).
  Id ensure_room(const std::string& waypoint, const std::string& name, std::int64_t now_ns);
  void set_room_bounds(Id room_id, const std::string& bounds, std::int64_t now_ns);
  /// Stores a raw sweep as received. Dedup by (robot, sweep_id): an existing sweep returns its
  /// id with inserted = false and nothing is written. Throws StoreError for malformed sweeps.
  StoreSweepResult store_sweep(const Sweep& sweep, std::int64_t received_ns);
  /// Observation + new meta-room version + objects + track updates + anomalies + outbox events
  /// in one transaction: all or nothing. Throws StoreError/SqliteError (nothing written then).
  ObservationCommitResult commit_observation(const ObservationCommit& commit);
  Id add_label(const LabelRecord& label);
  /// Closes every open track whose home room is `room_id` (0: every room); returns how many.
  /// `rebuild` supersedes them: its new generation re-identifies from scratch, and a restart
  /// must not match against two generations' tracks of the same objects.
  int close_open_tracks(Id room_id = 0);
  /// Stores a model as the next version of its name; returns the row id (version is assigned).
  Id store_model(const ModelRecord& model);
  void mark_published(const std::vector<Id>& event_ids, std::int64_t now_ns);
  /// Applies the retention policy in short batches (ingest interleaves between them).
  RetentionResult apply_retention(const RetentionPolicy& policy, std::int64_t now_ns);

  // ---- maintenance ----
  std::vector<std::string> integrity_check();
  std::pair<int, int> checkpoint(bool truncate = false);
  void backup_to(const std::string& dest_path);
  void vacuum();
  int schema_version();
  StoreStats stats();

  // ---- reads ----
  std::vector<RoomRecord> rooms();
  std::optional<RoomRecord> room(const std::string& waypoint);
  std::optional<RoomRecord> room(Id room_id);
  std::vector<RobotRecord> robots();

  std::optional<SweepRecord> load_sweep(Id sweep_id);
  std::optional<Id> find_sweep(const std::string& robot, const std::string& sweep_uid);
  /// Stored sweeps without an observation of `generation` (to process after a restart), oldest
  /// first.
  std::vector<SweepInfo> pending_sweeps(int generation = 0, int limit = 1000);

  std::optional<ObservationRecord> observation(Id id, bool with_cloud = true);
  /// A room's observations with stamp in [from_ns, to_ns) (to_ns 0: no bound), oldest first.
  std::vector<ObservationRecord> observations(Id room_id, std::int64_t from_ns = 0,
                                              std::int64_t to_ns = 0, int limit = 1000,
                                              bool with_cloud = false);

  /// A room's version history, oldest first; versions > after_version, at most `limit`.
  std::vector<MetaroomVersionInfo> history(Id room_id, int after_version = 0, int limit = 100000);
  std::optional<MetaroomVersionInfo> version_info(Id room_id, int version);
  std::optional<MetaroomVersionInfo> latest_version(Id room_id);
  /// The version in force at time t: the last one created at or before t.
  std::optional<MetaroomVersionInfo> version_at(Id room_id, std::int64_t t_ns);
  /// The meta-room cloud of one version, exactly as written (a set at the quantum, key order).
  PointCloud read_version(Id room_id, int version);
  PointSet read_version_set(Id room_id, int version);
  /// The room's shell layer as last written with a version (none when never written).
  std::optional<ShellLayerRecord> read_layer(Id room_id);
  /// The room's raw core as last written with a version: none when no version was written since
  /// schema 5 (an older database: the version is the core). Throws StoreError when the row is
  /// damaged (its blob does not decode or holds another count than the row says).
  std::optional<MetaroomCoreRecord> read_core(Id room_id);

  std::vector<ObjectRecord> objects(const ObjectQuery& query);
  std::optional<ObjectRecord> object(Id id, bool with_points = true);
  std::vector<TrackRecord> tracks(Id room_id = 0, bool with_model = false);
  std::optional<TrackRecord> track(Id id, bool with_model = true);
  std::vector<TrajectoryPoint> trajectory(Id track_id);
  std::vector<AnomalyRecord> anomalies(Id room_id = 0, std::int64_t from_ns = 0,
                                       std::int64_t to_ns = 0, int limit = 1000);
  std::vector<LabelRecord> labels(Id object_id = 0);
  std::optional<ModelRecord> latest_model(const std::string& name);
  std::vector<OutboxEvent> pending_events(int limit = 1000);

  const StoreOptions& options() const;
  Database& database();

 private:
  struct Impl;
  explicit Store(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace metaroom::storage
