#include "storage/schema.hpp"

#include <chrono>

namespace metaroom::storage {

namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Version 1: everything the daemon, the object pipeline and the query service need.
// Times are INTEGER ns since the epoch (UTC); positions REAL metres in the map frame;
// clouds are cloud-codec blobs (storage/cloud_codec.hpp), frames are frame-codec blobs.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE schema_version (
  version INTEGER PRIMARY KEY,
  applied_ns INTEGER NOT NULL,
  description TEXT NOT NULL
);
CREATE TABLE robots (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  first_seen_ns INTEGER NOT NULL
);
CREATE TABLE rooms (
  id INTEGER PRIMARY KEY,
  waypoint TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL DEFAULT '',
  bounds TEXT NOT NULL DEFAULT '',
  created_ns INTEGER NOT NULL,
  updated_ns INTEGER NOT NULL
);
CREATE TABLE sweeps (
  id INTEGER PRIMARY KEY,
  robot_id INTEGER NOT NULL REFERENCES robots(id),
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  sweep_uid TEXT NOT NULL,
  start_ns INTEGER NOT NULL,
  received_ns INTEGER NOT NULL,
  frame_count INTEGER NOT NULL,
  frames_pruned INTEGER NOT NULL DEFAULT 0,
  UNIQUE (robot_id, sweep_uid)
);
CREATE INDEX sweeps_room_time ON sweeps(room_id, start_ns);
CREATE TABLE sweep_frames (
  sweep_id INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  stamp_ns INTEGER NOT NULL,
  width INTEGER NOT NULL,
  height INTEGER NOT NULL,
  pose BLOB NOT NULL,            -- T_map_camera, 16 doubles column-major
  fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL,
  intr_width INTEGER NOT NULL, intr_height INTEGER NOT NULL,
  odom_pose BLOB,                -- T_odom_base, 16 doubles, NULL when absent
  odom_stamp_ns INTEGER,
  data BLOB,                     -- frame codec; NULL once retention pruned it
  data_bytes INTEGER NOT NULL,
  PRIMARY KEY (sweep_id, idx)
);
CREATE TABLE detections (
  sweep_id INTEGER NOT NULL REFERENCES sweeps(id) ON DELETE CASCADE,
  frame_idx INTEGER NOT NULL,
  seq INTEGER NOT NULL,
  class_name TEXT NOT NULL,
  x_min INTEGER NOT NULL, y_min INTEGER NOT NULL, x_max INTEGER NOT NULL, y_max INTEGER NOT NULL,
  score REAL NOT NULL,
  PRIMARY KEY (sweep_id, frame_idx, seq)
);
CREATE TABLE observations (
  id INTEGER PRIMARY KEY,
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  sweep_id INTEGER REFERENCES sweeps(id),
  generation INTEGER NOT NULL DEFAULT 0,
  stamp_ns INTEGER NOT NULL,
  committed_ns INTEGER NOT NULL,
  status INTEGER NOT NULL,       -- 0 received, 1 processed, 2 rejected
  reason TEXT NOT NULL DEFAULT '',
  origin_x REAL NOT NULL, origin_y REAL NOT NULL, origin_z REAL NOT NULL,
  reg_converged INTEGER NOT NULL, reg_fitness REAL NOT NULL, reg_iterations INTEGER NOT NULL,
  reg_pose BLOB NOT NULL,        -- T_map_observation, 16 doubles
  timings TEXT NOT NULL DEFAULT '',
  cloud BLOB,
  point_count INTEGER NOT NULL,
  thinned INTEGER NOT NULL DEFAULT 0,
  UNIQUE (sweep_id, generation)
);
CREATE INDEX observations_room_time ON observations(room_id, stamp_ns);
CREATE TABLE metaroom_versions (
  id INTEGER PRIMARY KEY,
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  version INTEGER NOT NULL,
  parent_id INTEGER REFERENCES metaroom_versions(id),
  observation_id INTEGER REFERENCES observations(id),
  created_ns INTEGER NOT NULL,   -- valid time: the causing observation's stamp
  committed_ns INTEGER NOT NULL,
  points_added INTEGER NOT NULL,
  points_removed INTEGER NOT NULL,
  point_count INTEGER NOT NULL,
  is_snapshot INTEGER NOT NULL,
  converged INTEGER NOT NULL,
  stored_bytes INTEGER NOT NULL, -- size of the version's blobs
  UNIQUE (room_id, version)
);
-- The points live apart from the version rows, so that listing a history reads small rows only.
CREATE TABLE metaroom_blobs (
  version_id INTEGER PRIMARY KEY REFERENCES metaroom_versions(id),
  snapshot BLOB,                 -- full cloud when is_snapshot
  added BLOB,                    -- delta against the parent otherwise
  removed BLOB                   -- positions only (identified at the quantum)
);
CREATE INDEX metaroom_versions_room_time ON metaroom_versions(room_id, created_ns);
CREATE TABLE tracks (
  id INTEGER PRIMARY KEY,
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  class INTEGER NOT NULL,
  kind TEXT NOT NULL DEFAULT '',
  state INTEGER NOT NULL,
  first_seen_ns INTEGER NOT NULL,
  last_seen_ns INTEGER NOT NULL,
  times_seen INTEGER NOT NULL,
  times_moved INTEGER NOT NULL,
  model BLOB
);
CREATE INDEX tracks_room ON tracks(room_id, last_seen_ns);
CREATE TABLE objects (
  id INTEGER PRIMARY KEY,
  observation_id INTEGER NOT NULL REFERENCES observations(id),
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  track_id INTEGER REFERENCES tracks(id),
  stamp_ns INTEGER NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  box BLOB NOT NULL,             -- center 3, quaternion wxyz 4, extents 3 (doubles)
  features BLOB NOT NULL,        -- doubles
  class INTEGER NOT NULL,
  kind TEXT NOT NULL DEFAULT '',
  pickup_probability REAL NOT NULL,
  class_confidence REAL NOT NULL,
  match_score REAL NOT NULL,
  point_count INTEGER NOT NULL,
  cloud BLOB
);
CREATE INDEX objects_room_time ON objects(room_id, stamp_ns);
CREATE INDEX objects_observation ON objects(observation_id);
CREATE INDEX objects_track ON objects(track_id, stamp_ns);
-- Clustered by (track, time): a trajectory is one contiguous range of the b-tree.
CREATE TABLE trajectory_points (
  track_id INTEGER NOT NULL REFERENCES tracks(id),
  stamp_ns INTEGER NOT NULL,
  object_id INTEGER NOT NULL REFERENCES objects(id),
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  box BLOB NOT NULL,
  PRIMARY KEY (track_id, stamp_ns, object_id)
) WITHOUT ROWID;
CREATE TABLE anomalies (
  id INTEGER PRIMARY KEY,
  room_id INTEGER NOT NULL REFERENCES rooms(id),
  observation_id INTEGER REFERENCES observations(id),
  object_id INTEGER REFERENCES objects(id),
  track_id INTEGER REFERENCES tracks(id),
  kind INTEGER NOT NULL,
  stamp_ns INTEGER NOT NULL,
  score REAL NOT NULL,
  description TEXT NOT NULL,
  evidence TEXT NOT NULL
);
CREATE INDEX anomalies_time ON anomalies(stamp_ns);
CREATE INDEX anomalies_room_time ON anomalies(room_id, stamp_ns);
CREATE TABLE labels (
  id INTEGER PRIMARY KEY,
  object_id INTEGER NOT NULL REFERENCES objects(id),
  label TEXT NOT NULL,
  source TEXT NOT NULL,
  created_ns INTEGER NOT NULL
);
CREATE INDEX labels_object ON labels(object_id);
CREATE TABLE models (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  version INTEGER NOT NULL,
  created_ns INTEGER NOT NULL,
  parameters BLOB NOT NULL,
  loocv_accuracy REAL NOT NULL,
  sample_count INTEGER NOT NULL,
  UNIQUE (name, version)
);
CREATE TABLE outbox (
  id INTEGER PRIMARY KEY,
  topic TEXT NOT NULL,
  payload BLOB NOT NULL,
  created_ns INTEGER NOT NULL,
  published_ns INTEGER
);
CREATE INDEX outbox_pending ON outbox(id) WHERE published_ns IS NULL;
)sql";

// Version 2: a log of retention runs (so operators can see what was pruned and when) and an
// index for object queries by detector kind.
constexpr const char* kMigrationV2 = R"sql(
CREATE TABLE retention_runs (
  id INTEGER PRIMARY KEY,
  run_ns INTEGER NOT NULL,
  frames_pruned INTEGER NOT NULL,
  observations_thinned INTEGER NOT NULL,
  bytes_freed INTEGER NOT NULL
);
CREATE INDEX objects_kind_time ON objects(kind, stamp_ns);
)sql";

// Version 3: indices for the Query API's object pages (issue 8). Pages are `... ORDER BY id
// LIMIT n` after a filter; an SQLite index ends with the rowid, so an index on the filter
// columns alone serves the order and the `id > after_id` seek: a page reads its n rows and
// nothing else. Before, objects by room + class went through objects_room_time and sorted the
// room's every object (5,000 in the benchmark store) in a temporary b-tree; by track likewise.
constexpr const char* kMigrationV3 = R"sql(
CREATE INDEX objects_room ON objects(room_id);
CREATE INDEX objects_room_class ON objects(room_id, class);
CREATE INDEX objects_track_page ON objects(track_id);
)sql";

// Version 4: the meta-room's shell layer (docs/metaroom.md "Shell layer"), one row per room,
// replaced with every version: the per-cube samples and counts an update resumes from. The
// published points are in the version itself; this is the bookkeeping behind them.
constexpr const char* kMigrationV4 = R"sql(
CREATE TABLE metaroom_layers (
  room_id INTEGER PRIMARY KEY REFERENCES rooms(id),
  version INTEGER NOT NULL,      -- the meta-room version this state belongs to
  voxel REAL NOT NULL,           -- cube side [m]
  candidates INTEGER NOT NULL,   -- count
  state BLOB NOT NULL            -- zstd: samples (xyz float, rgb, label), seen u32, entered u8
);
)sql";

// Version 5: the meta-room's raw core apart from the published version (PublishParams, docs/
// storage.md): the version holds what is published (denoised with publish.surface_radius > 0),
// and an update after a restart must continue from the core the update made, not from the
// published sheet (NDT against a sheet slips). One row per room, replaced with every version;
// `cloud` NULL says the version itself is the core (publishing off when it was written).
constexpr const char* kMigrationV5 = R"sql(
CREATE TABLE metaroom_cores (
  room_id INTEGER PRIMARY KEY REFERENCES rooms(id),
  version INTEGER NOT NULL,      -- the meta-room version this core belongs to
  point_count INTEGER NOT NULL,  -- count (0 when cloud is NULL)
  cloud BLOB                     -- cloud codec at the store's quantum; NULL: the version is the core
);
)sql";

struct Migration {
  int version;
  const char* description;
  const char* sql;
};
constexpr Migration kMigrations[] = {
    {1, "initial schema", kSchemaV1},
    {2, "retention_runs, objects_kind_time", kMigrationV2},
    {3, "objects_room, objects_room_class, objects_track_page (query pages)", kMigrationV3},
    {4, "metaroom_layers (shell layer state)", kMigrationV4},
    {5, "metaroom_cores (raw core apart from the published version)", kMigrationV5},
};

bool has_table(Database& db, const char* name) {
  Statement st(db, "SELECT 1 FROM sqlite_master WHERE type='table' AND name=?");
  st.bind(1, name);
  return st.step();
}

}  // namespace

int schema_version(Database& db) {
  Statement app(db, "PRAGMA application_id");
  app.step();
  const auto app_id = app.column_int64(0);
  Statement count(db, "SELECT count(*) FROM sqlite_master");
  count.step();
  const bool empty = count.column_int64(0) == 0;
  if (empty && app_id == 0) return 0;
  if (app_id != kApplicationId || !has_table(db, "schema_version")) {
    throw StoreError("database " + db.path() +
                     " is not a metaroom store (foreign SQLite database); refusing to use it");
  }
  Statement st(db, "SELECT max(version) FROM schema_version");
  st.step();
  return st.is_null(0) ? 0 : st.column_int(0);
}

void migrate(Database& db, int target) {
  if (target < 1 || target > kSchemaVersion) {
    throw StoreError("migrate: no schema version " + std::to_string(target));
  }
  Transaction tx(db);  // one transaction: a crash mid-migration leaves the old schema intact
  int current = schema_version(db);
  if (current > kSchemaVersion) {
    throw StoreError("database " + db.path() + " has schema version " + std::to_string(current) +
                     ", newer than this build supports (" + std::to_string(kSchemaVersion) +
                     "): upgrade metaroom to open it");
  }
  if (current == 0) db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
  for (const Migration& m : kMigrations) {
    if (m.version <= current || m.version > target) continue;
    db.exec(m.sql);
    Statement st(db, "INSERT INTO schema_version(version, applied_ns, description) VALUES (?,?,?)");
    st.bind(1, m.version).bind(2, now_ns()).bind(3, m.description);
    st.run();
    current = m.version;
  }
  tx.commit();
}

void require_current_schema(Database& db) {
  const int v = schema_version(db);
  if (v == 0) throw StoreError("database " + db.path() + " is empty (no metaroom schema)");
  if (v > kSchemaVersion) {
    throw StoreError("database " + db.path() + " has schema version " + std::to_string(v) +
                     ", newer than this build supports (" + std::to_string(kSchemaVersion) +
                     "): upgrade metaroom to open it");
  }
  if (v < kSchemaVersion) {
    throw StoreError("database " + db.path() + " has schema version " + std::to_string(v) +
                     " and needs migration to " + std::to_string(kSchemaVersion) +
                     ": open it once read-write (metaroomd) to migrate");
  }
}

}  // namespace metaroom::storage
