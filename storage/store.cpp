#include "storage/store.hpp"

#include "storage/byte_io.hpp"
#include "storage/cloud_codec.hpp"
#include "storage/frame_codec.hpp"

#include <sqlite3.h>
#include <zstd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <unordered_map>
#include <unordered_set>

namespace metaroom::storage {

namespace {

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// ---- the shell layer's state blob: zstd of [u32 magic "MRL1"][u64 n][u8 has_rgb][u8 has_label]
// [n x 3 float xyz][n x u32 rgb][n x u32 label][n x u32 seen][n x u8 entered]. Raw floats, not
// the cloud codec: the codec quantizes and reorders, and the counts follow the samples' order.
constexpr std::uint32_t kLayerMagic = 0x314c524d;  // "MRL1"

std::vector<std::uint8_t> encode_layer(const ShellLayerRecord& l, int zstd_level) {
  const std::size_t n = l.candidates.size();
  if (l.seen.size() != n || l.entered.size() != n || !l.candidates.consistent())
    throw StoreError("shell layer: its counts do not match its samples");
  std::vector<std::uint8_t> raw;
  raw.reserve(14 + n * 25);
  detail::put(raw, kLayerMagic);
  detail::put(raw, static_cast<std::uint64_t>(n));
  detail::put(raw, static_cast<std::uint8_t>(l.candidates.has_rgb()));
  detail::put(raw, static_cast<std::uint8_t>(l.candidates.has_label()));
  for (const Eigen::Vector3f& p : l.candidates.xyz) {
    if (!p.allFinite()) throw StoreError("shell layer: a sample is not finite");
    for (int a = 0; a < 3; ++a) detail::put(raw, p[a]);
  }
  for (std::uint32_t v : l.candidates.rgb) detail::put(raw, v);
  for (std::uint32_t v : l.candidates.label) detail::put(raw, v);
  for (std::uint32_t v : l.seen) detail::put(raw, v);
  for (std::uint8_t v : l.entered) detail::put(raw, v);
  std::vector<std::uint8_t> out(ZSTD_compressBound(raw.size()));
  const std::size_t z = ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), zstd_level);
  if (ZSTD_isError(z)) throw StoreError(std::string("shell layer: zstd: ") + ZSTD_getErrorName(z));
  out.resize(z);
  return out;
}

void decode_layer(const std::uint8_t* data, std::size_t size, ShellLayerRecord& l,
                  std::size_t expected) {
  const unsigned long long content = ZSTD_getFrameContentSize(data, size);
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN ||
      content > (1ull << 34))
    throw StoreError("shell layer: not a zstd frame of known size");
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(content));
  const std::size_t got = ZSTD_decompress(raw.data(), raw.size(), data, size);
  if (ZSTD_isError(got) || got != raw.size()) throw StoreError("shell layer: damaged zstd frame");
  if (raw.size() < 14 || detail::get<std::uint32_t>(raw.data()) != kLayerMagic)
    throw StoreError("shell layer: not a layer state (bad magic)");
  const auto n = detail::get<std::uint64_t>(raw.data() + 4);
  const bool has_rgb = raw[12] != 0, has_label = raw[13] != 0;
  const std::size_t need = 14 + n * (12 + (has_rgb ? 4 : 0) + (has_label ? 4 : 0) + 5);
  if (n != expected || raw.size() != need)
    throw StoreError("shell layer: size does not match its " + std::to_string(expected) +
                     " candidates");
  const std::uint8_t* p = raw.data() + 14;
  l.candidates = PointCloud{};
  l.candidates.xyz.resize(n);
  for (auto& x : l.candidates.xyz)
    for (int a = 0; a < 3; ++a, p += 4) x[a] = detail::get<float>(p);
  l.candidates.rgb.resize(has_rgb ? n : 0);
  for (auto& v : l.candidates.rgb) v = detail::get<std::uint32_t>(p), p += 4;
  l.candidates.label.resize(has_label ? n : 0);
  for (auto& v : l.candidates.label) v = detail::get<std::uint32_t>(p), p += 4;
  l.seen.resize(n);
  for (auto& v : l.seen) v = detail::get<std::uint32_t>(p), p += 4;
  l.entered.assign(p, p + n);
}

// ---- small value <-> blob helpers ----
std::vector<std::uint8_t> doubles_blob(const double* v, std::size_t n) {
  std::vector<std::uint8_t> out(n * sizeof(double));
  if (n) std::memcpy(out.data(), v, out.size());
  return out;
}
std::vector<double> blob_doubles(const std::vector<std::uint8_t>& b, const char* what) {
  if (b.size() % sizeof(double) != 0) {
    throw StoreError(std::string("corrupt ") + what + " column (" + std::to_string(b.size()) +
                     " bytes)");
  }
  std::vector<double> v(b.size() / sizeof(double));
  if (!v.empty()) std::memcpy(v.data(), b.data(), b.size());
  return v;
}
std::vector<std::uint8_t> pose_blob(const Eigen::Isometry3d& T) {
  const Eigen::Matrix4d m = T.matrix();
  return doubles_blob(m.data(), 16);
}
Eigen::Isometry3d blob_pose(const std::vector<std::uint8_t>& b) {
  const auto v = blob_doubles(b, "pose");
  if (v.size() != 16) throw StoreError("corrupt pose column");
  Eigen::Isometry3d T;
  T.matrix() = Eigen::Map<const Eigen::Matrix4d>(v.data());
  return T;
}
std::vector<std::uint8_t> box_blob(const OrientedBox& b) {
  const double v[10] = {b.center.x(),   b.center.y(),   b.center.z(),   b.rotation.w(),
                        b.rotation.x(), b.rotation.y(), b.rotation.z(), b.extents.x(),
                        b.extents.y(),  b.extents.z()};
  return doubles_blob(v, 10);
}
OrientedBox blob_box(const std::vector<std::uint8_t>& b) {
  const auto v = blob_doubles(b, "box");
  if (v.size() != 10) throw StoreError("corrupt box column");
  OrientedBox box;
  box.center = Eigen::Vector3d(v[0], v[1], v[2]);
  box.rotation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
  box.extents = Eigen::Vector3d(v[7], v[8], v[9]);
  return box;
}
bool finite_pose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

// Decodes a cloud column, or an empty cloud for NULL. Blob corruption becomes a StoreError
// that names the row.
PointCloud cloud_column(const Statement& st, int col, const std::string& what) {
  if (st.is_null(col)) return PointCloud{};
  auto [p, n] = st.column_blob_view(col);
  try {
    return decode_cloud(p, n);
  } catch (const CodecError& e) {
    throw StoreError(what + ": " + e.what());
  }
}

std::optional<Id> opt_id(const Statement& st, int col) {
  if (st.is_null(col)) return std::nullopt;
  return st.column_int64(col);
}
void bind_id_or_null(Statement& st, int index, Id id) {
  if (id == 0) {
    st.bind_null(index);
  } else {
    st.bind(index, id);
  }
}

PointSet decode_set(const Statement& st, int col, double quantum, const std::string& what) {
  return to_point_set(cloud_column(st, col, what), quantum);
}

PointCloud thin(const PointCloud& cloud, double voxel) {
  std::unordered_set<std::uint64_t> seen;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    const auto ix = static_cast<std::int64_t>(std::floor(p.x() / voxel)) & 0x1fffff;
    const auto iy = static_cast<std::int64_t>(std::floor(p.y() / voxel)) & 0x1fffff;
    const auto iz = static_cast<std::int64_t>(std::floor(p.z() / voxel)) & 0x1fffff;
    const std::uint64_t k = (static_cast<std::uint64_t>(ix) << 42) |
                            (static_cast<std::uint64_t>(iy) << 21) | static_cast<std::uint64_t>(iz);
    if (seen.insert(k).second) keep.push_back(i);
  }
  PointCloud out = select(cloud, keep);
  out.sensor_origin = cloud.sensor_origin;
  return out;
}

constexpr const char* kVersionCols =
    "id, room_id, version, parent_id, observation_id, created_ns, points_added, points_removed, "
    "point_count, is_snapshot, converged, stored_bytes";

MetaroomVersionInfo read_version_row(const Statement& st) {
  MetaroomVersionInfo v;
  v.id = st.column_int64(0);
  v.room_id = st.column_int64(1);
  v.version = st.column_int(2);
  v.parent_id = opt_id(st, 3).value_or(0);
  v.observation_id = opt_id(st, 4).value_or(0);
  v.created_ns = st.column_int64(5);
  v.points_added = st.column_int(6);
  v.points_removed = st.column_int(7);
  v.point_count = st.column_int(8);
  v.snapshot = st.column_int(9) != 0;
  v.converged = st.column_int(10) != 0;
  v.stored_bytes = st.column_int64(11);
  return v;
}

constexpr const char* kObservationCols =
    "id, room_id, sweep_id, generation, stamp_ns, status, reason, origin_x, origin_y, origin_z, "
    "reg_converged, reg_fitness, reg_iterations, reg_pose, timings, point_count, thinned";

ObservationRecord read_observation_row(const Statement& st) {
  ObservationRecord o;
  o.id = st.column_int64(0);
  o.room_id = st.column_int64(1);
  o.sweep_id = opt_id(st, 2).value_or(0);
  o.generation = st.column_int(3);
  o.stamp_ns = st.column_int64(4);
  o.status = static_cast<ObservationStatus>(st.column_int(5));
  o.reason = st.column_text(6);
  o.sensor_origin = Eigen::Vector3f(static_cast<float>(st.column_double(7)),
                                    static_cast<float>(st.column_double(8)),
                                    static_cast<float>(st.column_double(9)));
  o.registration.converged = st.column_int(10) != 0;
  o.registration.fitness = st.column_double(11);
  o.registration.iterations = st.column_int(12);
  o.registration.T_map_observation = blob_pose(st.column_blob(13));
  o.timings = st.column_text(14);
  o.point_count = st.column_int(15);
  o.cloud_thinned = st.column_int(16) != 0;
  return o;
}

constexpr const char* kObjectCols =
    "id, observation_id, room_id, track_id, stamp_ns, cx, cy, cz, box, features, class, kind, "
    "pickup_probability, class_confidence, match_score, point_count";

ObjectRecord read_object_row(const Statement& st) {
  ObjectRecord o;
  o.id = st.column_int64(0);
  o.observation_id = st.column_int64(1);
  o.room_id = st.column_int64(2);
  o.track_id = opt_id(st, 3).value_or(0);
  o.stamp_ns = st.column_int64(4);
  o.centroid = Eigen::Vector3d(st.column_double(5), st.column_double(6), st.column_double(7));
  o.box = blob_box(st.column_blob(8));
  o.features = blob_doubles(st.column_blob(9), "features");
  o.object_class = static_cast<ObjectClass>(st.column_int(10));
  o.kind = st.column_text(11);
  o.pickup_probability = st.column_double(12);
  o.class_confidence = st.column_double(13);
  o.match_score = st.column_double(14);
  o.point_count = st.column_int(15);
  return o;
}

constexpr const char* kTrackCols =
    "id, room_id, class, kind, state, first_seen_ns, last_seen_ns, times_seen, times_moved";

TrackRecord read_track_row(const Statement& st) {
  TrackRecord t;
  t.id = st.column_int64(0);
  t.room_id = st.column_int64(1);
  t.object_class = static_cast<ObjectClass>(st.column_int(2));
  t.kind = st.column_text(3);
  t.state = static_cast<TrackState>(st.column_int(4));
  t.first_seen_ns = st.column_int64(5);
  t.last_seen_ns = st.column_int64(6);
  t.times_seen = st.column_int(7);
  t.times_moved = st.column_int(8);
  return t;
}

constexpr const char* kAnomalyCols =
    "id, room_id, observation_id, object_id, track_id, kind, stamp_ns, score, description, "
    "evidence";

AnomalyRecord read_anomaly_row(const Statement& st) {
  AnomalyRecord a;
  a.id = st.column_int64(0);
  a.room_id = st.column_int64(1);
  a.observation_id = opt_id(st, 2).value_or(0);
  a.object_id = opt_id(st, 3).value_or(0);
  a.track_id = opt_id(st, 4).value_or(0);
  a.kind = static_cast<AnomalyKind>(st.column_int(5));
  a.stamp_ns = st.column_int64(6);
  a.score = st.column_double(7);
  a.description = st.column_text(8);
  a.evidence = st.column_text(9);
  return a;
}

}  // namespace

// The writer keeps each room's latest version in memory, so a new version's delta is one merge.
struct CachedVersion {
  Id id = 0;
  int version = 0;
  int last_snapshot_version = 0;
  std::int64_t changed_since_snapshot = 0;  ///< points added + removed since that snapshot
  PointSet set;
};

struct Store::Impl {
  Impl(const std::string& path, const OpenOptions& o, const StoreOptions& so)
      : db(path, o), options(so) {}
  Database db;
  StoreOptions options;
  std::unordered_map<Id, CachedVersion> latest;

  CloudCodecParams codec() const {
    CloudCodecParams p;
    p.quantum = options.quantum;
    p.zstd_level = options.zstd_level;
    return p;
  }
  void require_writer() const {
    if (db.read_only()) throw StoreError("store " + db.path() + " is open read-only");
  }
  std::vector<std::uint8_t> encode(const PointCloud& c) const { return encode_cloud(c, codec()); }
  std::vector<std::uint8_t> encode(const PointSet& s) const {
    return encode_cloud(to_cloud(s, options.quantum), codec());
  }

  // Reconstructs the latest version of a room with its snapshot bookkeeping.
  CachedVersion load_latest(Id room_id) {
    CachedVersion c;
    auto& st = db.cached(
        "SELECT id, version FROM metaroom_versions WHERE room_id=? ORDER BY version DESC LIMIT 1");
    st.bind(1, room_id);
    if (!st.step()) return c;
    c.id = st.column_int64(0);
    c.version = st.column_int(1);
    st.reset();
    c.set = read_set(room_id, c.version, &c.last_snapshot_version, &c.changed_since_snapshot);
    return c;
  }

  PointSet read_set(Id room_id, int version, int* snapshot_version = nullptr,
                    std::int64_t* changed = nullptr) {
    auto& base = db.cached(
        "SELECT v.version, b.snapshot FROM metaroom_versions v JOIN metaroom_blobs b ON "
        "b.version_id=v.id WHERE v.room_id=? AND v.version<=? AND v.is_snapshot=1 ORDER BY "
        "v.version DESC LIMIT 1");
    base.bind(1, room_id).bind(2, version);
    if (!base.step()) {
      throw StoreError("room " + std::to_string(room_id) + " has no meta-room version " +
                       std::to_string(version));
    }
    const int base_version = base.column_int(0);
    const std::string where =
        "meta-room version " + std::to_string(base_version) + " of room " + std::to_string(room_id);
    PointSet set = decode_set(base, 1, options.quantum, where);
    base.reset();
    auto& chain_st = db.cached(
        "SELECT v.version, b.added, b.removed, v.points_added, v.points_removed FROM "
        "metaroom_versions v JOIN metaroom_blobs b ON b.version_id=v.id WHERE v.room_id=? AND "
        "v.version>? AND v.version<=? ORDER BY v.version");
    chain_st.bind(1, room_id).bind(2, base_version).bind(3, version);
    std::vector<SetDelta> chain;
    std::int64_t changed_points = 0;
    int last = base_version;
    while (chain_st.step()) {
      const int v = chain_st.column_int(0);
      const std::string w =
          "meta-room version " + std::to_string(v) + " of room " + std::to_string(room_id);
      SetDelta d;
      d.added = decode_set(chain_st, 1, options.quantum, w);
      d.removed = decode_set(chain_st, 2, options.quantum, w);
      changed_points += chain_st.column_int64(3) + chain_st.column_int64(4);
      chain.push_back(std::move(d));
      last = v;
    }
    chain_st.reset();
    if (last != version) {
      throw StoreError("room " + std::to_string(room_id) + " has no meta-room version " +
                       std::to_string(version));
    }
    if (snapshot_version) *snapshot_version = base_version;
    if (changed) *changed = changed_points;
    return chain.empty() ? set : apply_chain(set, chain);
  }

  bool room_exists(Id room_id) {
    auto& st = db.cached("SELECT 1 FROM rooms WHERE id=?");
    st.bind(1, room_id);
    const bool ok = st.step();
    st.reset();
    return ok;
  }

  Id ensure_robot_tx(const std::string& name, std::int64_t now_ns) {
    auto& ins = db.cached("INSERT OR IGNORE INTO robots(name, first_seen_ns) VALUES (?,?)");
    ins.bind(1, name).bind(2, now_ns).run();
    auto& sel = db.cached("SELECT id FROM robots WHERE name=?");
    sel.bind(1, name);
    sel.step();
    const Id id = sel.column_int64(0);
    sel.reset();
    return id;
  }
  Id ensure_room_tx(const std::string& waypoint, const std::string& name, std::int64_t now_ns) {
    auto& ins = db.cached(
        "INSERT OR IGNORE INTO rooms(waypoint, name, created_ns, updated_ns) VALUES (?,?,?,?)");
    ins.bind(1, waypoint).bind(2, name).bind(3, now_ns).bind(4, now_ns).run();
    auto& sel = db.cached("SELECT id FROM rooms WHERE waypoint=?");
    sel.bind(1, waypoint);
    sel.step();
    const Id id = sel.column_int64(0);
    sel.reset();
    return id;
  }
};

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

Store Store::open(const std::string& path, const StoreOptions& options) {
  if (!(options.quantum > 0 && options.quantum <= 0.1) || options.snapshot_every < 1 ||
      !(options.snapshot_fraction > 0)) {
    throw StoreError(
        "store options: quantum must be in (0, 0.1] m, snapshot_every >= 1, "
        "snapshot_fraction > 0");
  }
  OpenOptions o;
  o.preset = options.bulk_load ? Preset::bulk_load : Preset::writer;
  o.busy_timeout_ms = options.busy_timeout_ms;
  auto impl = std::make_unique<Impl>(path, o, options);
  migrate(impl->db);
  return Store(std::move(impl));
}

Store Store::open_read_only(const std::string& path, int busy_timeout_ms) {
  if (!std::filesystem::exists(path)) throw StoreError("store " + path + " does not exist");
  OpenOptions o;
  o.preset = Preset::reader;
  o.busy_timeout_ms = busy_timeout_ms;
  auto impl = std::make_unique<Impl>(path, o, StoreOptions{});
  require_current_schema(impl->db);
  return Store(std::move(impl));
}

const StoreOptions& Store::options() const { return impl_->options; }
Database& Store::database() { return impl_->db; }

// ---------------------------------------------------------------- writes

Id Store::ensure_robot(const std::string& name, std::int64_t now_ns) {
  impl_->require_writer();
  if (name.empty()) throw StoreError("robot name is empty");
  Transaction tx(impl_->db);
  const Id id = impl_->ensure_robot_tx(name, now_ns);
  tx.commit();
  return id;
}

Id Store::ensure_room(const std::string& waypoint, const std::string& name, std::int64_t now_ns) {
  impl_->require_writer();
  if (waypoint.empty()) throw StoreError("room waypoint id is empty");
  Transaction tx(impl_->db);
  const Id id = impl_->ensure_room_tx(waypoint, name, now_ns);
  tx.commit();
  return id;
}

void Store::set_room_bounds(Id room_id, const std::string& bounds, std::int64_t now_ns) {
  impl_->require_writer();
  Transaction tx(impl_->db);
  auto& st = impl_->db.cached("UPDATE rooms SET bounds=?, updated_ns=? WHERE id=?");
  st.bind(1, bounds).bind(2, now_ns).bind(3, room_id).run();
  if (impl_->db.changes() == 0) throw StoreError("unknown room id " + std::to_string(room_id));
  tx.commit();
}

int Store::close_open_tracks(Id room_id) {
  impl_->require_writer();
  Transaction tx(impl_->db);
  auto& st = impl_->db.cached("UPDATE tracks SET state=? WHERE state=? AND (?=0 OR room_id=?)");
  st.bind(1, static_cast<int>(TrackState::closed))
      .bind(2, static_cast<int>(TrackState::open))
      .bind(3, room_id)
      .bind(4, room_id)
      .run();
  const int n = impl_->db.changes();
  tx.commit();
  return n;
}

StoreSweepResult Store::store_sweep(const Sweep& sweep, std::int64_t received_ns) {
  impl_->require_writer();
  if (sweep.robot.empty() || sweep.room.empty() || sweep.sweep_id.empty()) {
    throw StoreError("store_sweep: robot, room and sweep_id must be non-empty");
  }
  if (sweep.frames.empty())
    throw StoreError("store_sweep: sweep " + sweep.sweep_id + " has no frames");
  if (auto existing = find_sweep(sweep.robot, sweep.sweep_id)) return {*existing, false};

  // Encode outside the write transaction, so the lock is held only for the inserts.
  std::vector<std::vector<std::uint8_t>> blobs;
  blobs.reserve(sweep.frames.size());
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    const Frame& f = sweep.frames[i];
    if (!finite_pose(f.T_map_camera) || (f.odometry && !finite_pose(f.odometry->T_odom_base))) {
      throw StoreError("store_sweep: frame " + std::to_string(i) + " has a non-finite pose");
    }
    try {
      blobs.push_back(encode_frame(f.cloud_camera, f.width, f.height));
    } catch (const CodecError& e) {
      throw StoreError("store_sweep: frame " + std::to_string(i) + ": " + e.what());
    }
  }
  Database& db = impl_->db;
  Transaction tx(db);
  const Id robot = impl_->ensure_robot_tx(sweep.robot, received_ns);
  const Id room = impl_->ensure_room_tx(sweep.room, "", received_ns);
  {
    auto& dup = db.cached("SELECT id FROM sweeps WHERE robot_id=? AND sweep_uid=?");
    dup.bind(1, robot).bind(2, sweep.sweep_id);
    if (dup.step()) {
      const Id id = dup.column_int64(0);
      dup.reset();
      return {id, false};  // transaction rolls back: nothing was written
    }
    dup.reset();
  }
  auto& ins = db.cached(
      "INSERT INTO sweeps(robot_id, room_id, sweep_uid, start_ns, received_ns, frame_count) "
      "VALUES (?,?,?,?,?,?)");
  ins.bind(1, robot).bind(2, room).bind(3, sweep.sweep_id).bind(4, sweep.start_ns);
  ins.bind(5, received_ns).bind(6, static_cast<std::int64_t>(sweep.frames.size())).run();
  const Id sweep_row = db.last_insert_rowid();
  auto& fr = db.cached(
      "INSERT INTO sweep_frames(sweep_id, idx, stamp_ns, width, height, pose, fx, fy, cx, cy, "
      "intr_width, intr_height, odom_pose, odom_stamp_ns, data, data_bytes) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  auto& det = db.cached(
      "INSERT INTO detections(sweep_id, frame_idx, seq, class_name, x_min, y_min, x_max, y_max, "
      "score) VALUES (?,?,?,?,?,?,?,?,?)");
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    const Frame& f = sweep.frames[i];
    fr.reset();
    fr.bind(1, sweep_row).bind(2, static_cast<std::int64_t>(i)).bind(3, f.stamp_ns);
    fr.bind(4, f.width).bind(5, f.height).bind_blob(6, pose_blob(f.T_map_camera));
    fr.bind(7, f.intrinsics.fx).bind(8, f.intrinsics.fy).bind(9, f.intrinsics.cx);
    fr.bind(10, f.intrinsics.cy).bind(11, f.intrinsics.width).bind(12, f.intrinsics.height);
    if (f.odometry) {
      fr.bind_blob(13, pose_blob(f.odometry->T_odom_base)).bind(14, f.odometry->stamp_ns);
    } else {
      fr.bind_null(13).bind_null(14);
    }
    fr.bind_blob(15, blobs[i]).bind(16, static_cast<std::int64_t>(blobs[i].size()));
    fr.run();
    for (std::size_t k = 0; k < f.detections.size(); ++k) {
      const Detection& d = f.detections[k];
      det.reset();
      det.bind(1, sweep_row).bind(2, static_cast<std::int64_t>(i));
      det.bind(3, static_cast<std::int64_t>(k)).bind(4, d.class_name).bind(5, d.x_min);
      det.bind(6, d.y_min).bind(7, d.x_max).bind(8, d.y_max).bind(9, d.score).run();
    }
  }
  tx.commit();
  return {sweep_row, true};
}

ObservationCommitResult Store::commit_observation(const ObservationCommit& c) {
  impl_->require_writer();
  Database& db = impl_->db;
  const ObservationRecord& obs = c.observation;
  const Id room_id = obs.room_id;
  if (!impl_->room_exists(room_id)) throw StoreError("unknown room id " + std::to_string(room_id));
  if (!c.anomaly_object_index.empty() && c.anomaly_object_index.size() != c.anomalies.size()) {
    throw StoreError("commit_observation: anomaly_object_index must be empty or one per anomaly");
  }
  for (long idx : c.anomaly_object_index) {
    if (idx < -1 || idx >= static_cast<long>(c.objects.size())) {
      throw StoreError("commit_observation: anomaly object index " + std::to_string(idx) +
                       " out of range");
    }
  }
  std::vector<long> object_track(c.objects.size(), -1);  // index into c.tracks
  for (std::size_t t = 0; t < c.tracks.size(); ++t) {
    for (std::size_t idx : c.tracks[t].object_indices) {
      if (idx >= c.objects.size()) {
        throw StoreError("commit_observation: track update " + std::to_string(t) +
                         " names object index " + std::to_string(idx) + " of " +
                         std::to_string(c.objects.size()));
      }
      if (object_track[idx] != -1) {
        throw StoreError("commit_observation: object index " + std::to_string(idx) +
                         " belongs to two track updates");
      }
      object_track[idx] = static_cast<long>(t);
    }
  }
  if (!finite_pose(obs.registration.T_map_observation) || !obs.sensor_origin.allFinite() ||
      !std::isfinite(obs.registration.fitness)) {
    throw StoreError("commit_observation: non-finite registration pose, fitness or origin");
  }

  // Everything expensive (encoding, the delta) happens before the write lock is taken.
  std::vector<std::uint8_t> obs_blob;
  std::vector<std::vector<std::uint8_t>> object_blobs;
  CachedVersion next;
  std::vector<std::uint8_t> snap_blob, added_blob, removed_blob, layer_blob, core_blob;
  std::int64_t core_points = 0;
  bool is_snapshot = false;
  SetDelta delta;
  try {
    if (!obs.cloud.empty()) obs_blob = impl_->encode(obs.cloud);
    for (const ObjectRecord& o : c.objects) object_blobs.push_back(impl_->encode(o.cloud));
    if (c.metaroom) {
      auto it = impl_->latest.find(room_id);
      if (it != impl_->latest.end()) {
        // Another connection (the daemon's other worker, which may process this room next time)
        // may have committed since this one cached the room: then the cache is stale.
        auto& chk =
            db.cached("SELECT coalesce(max(version),0) FROM metaroom_versions WHERE room_id=?");
        chk.bind(1, room_id);
        chk.step();
        const int stored_latest = chk.column_int(0);
        chk.reset();
        if (stored_latest != it->second.version) {
          impl_->latest.erase(it);
          it = impl_->latest.end();
        }
      }
      if (it == impl_->latest.end())
        it = impl_->latest.emplace(room_id, impl_->load_latest(room_id)).first;
      const CachedVersion& prev = it->second;
      next.set = to_point_set(c.metaroom->cloud, impl_->options.quantum);
      next.version = prev.version + 1;
      delta = diff_sets(prev.set, next.set);
      const std::int64_t changed =
          prev.changed_since_snapshot +
          static_cast<std::int64_t>(delta.added.size() + delta.removed.size());
      is_snapshot = prev.version == 0 ||
                    next.version - prev.last_snapshot_version >= impl_->options.snapshot_every ||
                    static_cast<double>(changed) >
                        impl_->options.snapshot_fraction * static_cast<double>(next.set.size());
      if (c.metaroom->layer)
        layer_blob = encode_layer(*c.metaroom->layer, impl_->options.zstd_level);
      if (c.metaroom->core) {
        const PointSet core = to_point_set(*c.metaroom->core, impl_->options.quantum);
        core_points = static_cast<std::int64_t>(core.size());
        core_blob = impl_->encode(core);
      }
      if (is_snapshot) {
        snap_blob = impl_->encode(next.set);
        next.last_snapshot_version = next.version;
        next.changed_since_snapshot = 0;
      } else {
        added_blob = impl_->encode(delta.added);
        removed_blob = impl_->encode(delta.removed);
        next.last_snapshot_version = prev.last_snapshot_version;
        next.changed_since_snapshot = changed;
      }
    }
  } catch (const CodecError& e) {
    throw StoreError(std::string("commit_observation: ") + e.what());
  }

  ObservationCommitResult r;
  Transaction tx(db);
  {
    // The cached latest version must still be the latest (a second writer would break the chain).
    auto& chk = db.cached("SELECT coalesce(max(version),0) FROM metaroom_versions WHERE room_id=?");
    chk.bind(1, room_id);
    chk.step();
    const int stored_latest = chk.column_int(0);
    chk.reset();
    if (c.metaroom && stored_latest != next.version - 1) {
      impl_->latest.erase(room_id);
      throw StoreError("commit_observation: room " + std::to_string(room_id) +
                       " gained a version from another writer; retry");
    }
  }
  auto& ins = db.cached(
      "INSERT INTO observations(room_id, sweep_id, generation, stamp_ns, committed_ns, status, "
      "reason, origin_x, origin_y, origin_z, reg_converged, reg_fitness, reg_iterations, reg_pose, "
      "timings, cloud, point_count) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  ins.bind(1, room_id);
  bind_id_or_null(ins, 2, obs.sweep_id);
  ins.bind(3, obs.generation).bind(4, obs.stamp_ns).bind(5, wall_ns());  // committed_ns
  ins.bind(6, static_cast<int>(obs.status)).bind(7, obs.reason);
  ins.bind(8, static_cast<double>(obs.sensor_origin.x()));
  ins.bind(9, static_cast<double>(obs.sensor_origin.y()));
  ins.bind(10, static_cast<double>(obs.sensor_origin.z()));
  ins.bind(11, obs.registration.converged ? 1 : 0).bind(12, obs.registration.fitness);
  ins.bind(13, obs.registration.iterations)
      .bind_blob(14, pose_blob(obs.registration.T_map_observation));
  ins.bind(15, obs.timings);
  if (obs_blob.empty()) {
    ins.bind_null(16);
  } else {
    ins.bind_blob(16, obs_blob);
  }
  ins.bind(17, static_cast<std::int64_t>(obs.cloud.size()));
  try {
    ins.run();
  } catch (const SqliteError& e) {
    if (e.code() == SQLITE_CONSTRAINT_UNIQUE) {
      throw StoreError("commit_observation: sweep " + std::to_string(obs.sweep_id) +
                       " already has an observation of generation " +
                       std::to_string(obs.generation));
    }
    throw;
  }
  r.observation_id = db.last_insert_rowid();

  if (c.metaroom) {
    const auto it = impl_->latest.find(room_id);
    auto& vs = db.cached(
        "INSERT INTO metaroom_versions(room_id, version, parent_id, observation_id, created_ns, "
        "committed_ns, points_added, points_removed, point_count, is_snapshot, converged, "
        "stored_bytes) VALUES (?,?,?,?,?,?,?,?,?,?,?,?)");
    vs.bind(1, room_id).bind(2, next.version);
    bind_id_or_null(vs, 3, it->second.id);
    vs.bind(4, r.observation_id).bind(5, obs.stamp_ns).bind(6, wall_ns());
    vs.bind(7, static_cast<std::int64_t>(delta.added.size()));
    vs.bind(8, static_cast<std::int64_t>(delta.removed.size()));
    vs.bind(9, static_cast<std::int64_t>(next.set.size())).bind(10, is_snapshot ? 1 : 0);
    vs.bind(11, c.metaroom->converged ? 1 : 0);
    vs.bind(12,
            static_cast<std::int64_t>(snap_blob.size() + added_blob.size() + removed_blob.size()));
    vs.run();
    next.id = db.last_insert_rowid();
    auto& vb = db.cached(
        "INSERT INTO metaroom_blobs(version_id, snapshot, added, removed) VALUES (?,?,?,?)");
    vb.bind(1, next.id);
    if (is_snapshot) {
      vb.bind_blob(2, snap_blob).bind_null(3).bind_null(4);
    } else {
      vb.bind_null(2).bind_blob(3, added_blob).bind_blob(4, removed_blob);
    }
    vb.run();
    if (c.metaroom->layer) {  // the layer's bookkeeping, with the version it belongs to
      auto& ly = db.cached(
          "INSERT OR REPLACE INTO metaroom_layers(room_id, version, voxel, candidates, state) "
          "VALUES (?,?,?,?,?)");
      ly.bind(1, room_id).bind(2, next.version).bind(3, c.metaroom->layer->voxel);
      ly.bind(4, static_cast<std::int64_t>(c.metaroom->layer->candidates.size()));
      ly.bind_blob(5, layer_blob);
      ly.run();
    }
    {  // the raw core (or NULL: the version is the core), with the version it belongs to
      auto& co = db.cached(
          "INSERT OR REPLACE INTO metaroom_cores(room_id, version, point_count, cloud) "
          "VALUES (?,?,?,?)");
      co.bind(1, room_id).bind(2, next.version).bind(3, core_points);
      if (c.metaroom->core) {
        co.bind_blob(4, core_blob);
      } else {
        co.bind_null(4);
      }
      co.run();
    }
    r.version_id = next.id;
    r.version = next.version;
    r.points_added = static_cast<int>(delta.added.size());
    r.points_removed = static_cast<int>(delta.removed.size());
  }

  // Tracks first (objects reference them).
  for (const TrackUpdate& u : c.tracks) {
    const TrackRecord& t = u.track;
    std::vector<std::uint8_t> model_blob;
    if (u.store_model && !t.model.empty()) {
      try {
        model_blob = impl_->encode(t.model);
      } catch (const CodecError& e) {
        throw StoreError(std::string("commit_observation: track model: ") + e.what());
      }
    }
    if (t.id == 0) {
      auto& st = db.cached(
          "INSERT INTO tracks(room_id, class, kind, state, first_seen_ns, last_seen_ns, "
          "times_seen, times_moved, model) VALUES (?,?,?,?,?,?,?,?,?)");
      st.bind(1, t.room_id == 0 ? room_id : t.room_id).bind(2, static_cast<int>(t.object_class));
      st.bind(3, t.kind).bind(4, static_cast<int>(t.state)).bind(5, t.first_seen_ns);
      st.bind(6, t.last_seen_ns).bind(7, t.times_seen).bind(8, t.times_moved);
      if (model_blob.empty()) {
        st.bind_null(9);
      } else {
        st.bind_blob(9, model_blob);
      }
      st.run();
      r.track_ids.push_back(db.last_insert_rowid());
    } else {
      auto& st = db.cached(
          "UPDATE tracks SET class=?, kind=?, state=?, last_seen_ns=?, times_seen=?, "
          "times_moved=?, model=CASE WHEN ? THEN ? ELSE model END WHERE id=?");
      st.bind(1, static_cast<int>(t.object_class)).bind(2, t.kind);
      st.bind(3, static_cast<int>(t.state)).bind(4, t.last_seen_ns).bind(5, t.times_seen);
      st.bind(6, t.times_moved).bind(7, u.store_model ? 1 : 0);
      if (model_blob.empty()) {
        st.bind_null(8);
      } else {
        st.bind_blob(8, model_blob);
      }
      st.bind(9, t.id).run();
      if (db.changes() == 0)
        throw StoreError("commit_observation: unknown track id " + std::to_string(t.id));
      r.track_ids.push_back(t.id);
    }
  }

  auto& ob = db.cached(
      "INSERT INTO objects(observation_id, room_id, track_id, stamp_ns, cx, cy, cz, box, features, "
      "class, kind, pickup_probability, class_confidence, match_score, point_count, cloud) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  auto& tp = db.cached(
      "INSERT INTO trajectory_points(track_id, object_id, room_id, stamp_ns, cx, cy, "
      "cz, box) VALUES (?,?,?,?,?,?,?,?)");
  for (std::size_t i = 0; i < c.objects.size(); ++i) {
    const ObjectRecord& o = c.objects[i];
    if (!o.centroid.allFinite())
      throw StoreError("commit_observation: object " + std::to_string(i) +
                       " has a non-finite centroid");
    const Id track =
        object_track[i] >= 0 ? r.track_ids[static_cast<std::size_t>(object_track[i])] : o.track_id;
    const std::int64_t stamp = o.stamp_ns != 0 ? o.stamp_ns : obs.stamp_ns;
    const auto box = box_blob(o.box);
    ob.reset();
    ob.bind(1, r.observation_id).bind(2, room_id);
    bind_id_or_null(ob, 3, track);
    ob.bind(4, stamp).bind(5, o.centroid.x()).bind(6, o.centroid.y()).bind(7, o.centroid.z());
    ob.bind_blob(8, box).bind_blob(9, doubles_blob(o.features.data(), o.features.size()));
    ob.bind(10, static_cast<int>(o.object_class)).bind(11, o.kind);
    ob.bind(12, o.pickup_probability).bind(13, o.class_confidence).bind(14, o.match_score);
    ob.bind(15, static_cast<std::int64_t>(o.cloud.size())).bind_blob(16, object_blobs[i]);
    ob.run();
    const Id oid = db.last_insert_rowid();
    r.object_ids.push_back(oid);
    if (track != 0) {
      tp.reset();
      tp.bind(1, track).bind(2, oid).bind(3, room_id).bind(4, stamp);
      tp.bind(5, o.centroid.x()).bind(6, o.centroid.y()).bind(7, o.centroid.z());
      tp.bind_blob(8, box).run();
    }
  }

  auto& an = db.cached(
      "INSERT INTO anomalies(room_id, observation_id, object_id, track_id, kind, stamp_ns, score, "
      "description, evidence) VALUES (?,?,?,?,?,?,?,?,?)");
  for (std::size_t i = 0; i < c.anomalies.size(); ++i) {
    const AnomalyRecord& a = c.anomalies[i];
    Id object_id = a.object_id;
    if (!c.anomaly_object_index.empty() && c.anomaly_object_index[i] >= 0) {
      object_id = r.object_ids[static_cast<std::size_t>(c.anomaly_object_index[i])];
    }
    an.reset();
    an.bind(1, a.room_id == 0 ? room_id : a.room_id).bind(2, r.observation_id);
    bind_id_or_null(an, 3, object_id);
    bind_id_or_null(an, 4, a.track_id);
    an.bind(5, static_cast<int>(a.kind)).bind(6, a.stamp_ns != 0 ? a.stamp_ns : obs.stamp_ns);
    an.bind(7, a.score).bind(8, a.description).bind(9, a.evidence).run();
    r.anomaly_ids.push_back(db.last_insert_rowid());
  }

  auto& ev = db.cached("INSERT INTO outbox(topic, payload, created_ns) VALUES (?,?,?)");
  std::vector<OutboxEvent> id_events;
  if (c.make_events) id_events = c.make_events(r);
  std::vector<const OutboxEvent*> all_events;
  for (const OutboxEvent& e : c.events) all_events.push_back(&e);
  for (const OutboxEvent& e : id_events) all_events.push_back(&e);
  for (const OutboxEvent* ep : all_events) {
    const OutboxEvent& e = *ep;
    if (e.topic.empty()) throw StoreError("commit_observation: outbox event without a topic");
    ev.reset();
    ev.bind(1, e.topic)
        .bind_blob(2, e.payload)
        .bind(3, e.created_ns != 0 ? e.created_ns : obs.stamp_ns)
        .run();
    r.event_ids.push_back(db.last_insert_rowid());
  }
  tx.commit();  // synchronous=FULL: on disk when this returns
  if (c.metaroom) impl_->latest[room_id] = std::move(next);
  return r;
}

Id Store::add_label(const LabelRecord& label) {
  impl_->require_writer();
  if (label.label.empty()) throw StoreError("add_label: empty label");
  Database& db = impl_->db;
  Transaction tx(db);
  auto& chk = db.cached("SELECT 1 FROM objects WHERE id=?");
  chk.bind(1, label.object_id);
  const bool exists = chk.step();
  chk.reset();
  if (!exists) throw StoreError("add_label: unknown object id " + std::to_string(label.object_id));
  auto& st = db.cached("INSERT INTO labels(object_id, label, source, created_ns) VALUES (?,?,?,?)");
  st.bind(1, label.object_id)
      .bind(2, label.label)
      .bind(3, label.source)
      .bind(4, label.created_ns)
      .run();
  const Id id = db.last_insert_rowid();
  tx.commit();
  return id;
}

Id Store::store_model(const ModelRecord& model) {
  impl_->require_writer();
  if (model.name.empty()) throw StoreError("store_model: empty name");
  Database& db = impl_->db;
  Transaction tx(db);
  auto& v = db.cached("SELECT coalesce(max(version),0)+1 FROM models WHERE name=?");
  v.bind(1, model.name);
  v.step();
  const int version = v.column_int(0);
  v.reset();
  auto& st = db.cached(
      "INSERT INTO models(name, version, created_ns, parameters, loocv_accuracy, sample_count) "
      "VALUES (?,?,?,?,?,?)");
  st.bind(1, model.name).bind(2, version).bind(3, model.created_ns);
  st.bind_blob(4, doubles_blob(model.parameters.data(), model.parameters.size()));
  st.bind(5, model.loocv_accuracy).bind(6, model.sample_count).run();
  const Id id = db.last_insert_rowid();
  tx.commit();
  return id;
}

void Store::mark_published(const std::vector<Id>& event_ids, std::int64_t now_ns) {
  impl_->require_writer();
  Database& db = impl_->db;
  Transaction tx(db);
  auto& st = db.cached("UPDATE outbox SET published_ns=? WHERE id=? AND published_ns IS NULL");
  for (Id id : event_ids) {
    st.reset();
    st.bind(1, now_ns).bind(2, id).run();
  }
  tx.commit();
}

RetentionResult Store::apply_retention(const RetentionPolicy& policy, std::int64_t now_ns) {
  impl_->require_writer();
  if (!(policy.keep_raw_frames_days >= 0) || !(policy.thin_observations_days >= 0) ||
      !(policy.thin_voxel > 0) || policy.batch < 1) {
    throw StoreError("retention policy: days must be >= 0, thin_voxel > 0, batch >= 1");
  }
  Database& db = impl_->db;
  RetentionResult r;
  constexpr double kDay = 86400.0e9;
  const auto raw_cutoff = now_ns - static_cast<std::int64_t>(policy.keep_raw_frames_days * kDay);
  const auto thin_cutoff = now_ns - static_cast<std::int64_t>(policy.thin_observations_days * kDay);
  // Raw frames: drop the pixel data, keep poses, intrinsics and detections. Short batches, each
  // its own transaction, so an ingest waits at most one batch.
  while (true) {
    Transaction tx(db);
    auto& sel = db.cached(
        "SELECT id FROM sweeps WHERE received_ns < ? AND frames_pruned=0 ORDER BY id LIMIT ?");
    sel.bind(1, raw_cutoff).bind(2, policy.batch);
    std::vector<Id> ids;
    while (sel.step()) ids.push_back(sel.column_int64(0));
    sel.reset();
    if (ids.empty()) break;
    for (Id id : ids) {
      auto& bytes =
          db.cached("SELECT coalesce(sum(length(data)),0) FROM sweep_frames WHERE sweep_id=?");
      bytes.bind(1, id);
      bytes.step();
      r.bytes_freed += bytes.column_int64(0);
      bytes.reset();
      db.cached("UPDATE sweep_frames SET data=NULL WHERE sweep_id=?").bind(1, id).run();
      db.cached("UPDATE sweeps SET frames_pruned=1 WHERE id=?").bind(1, id).run();
      ++r.frames_pruned;
    }
    tx.commit();
  }
  // Old observation clouds: thinned to one point per voxel (meta-room versions are all kept).
  while (true) {
    std::vector<std::pair<Id, PointCloud>> rows;
    {
      auto& sel = db.cached(
          "SELECT id, cloud FROM observations WHERE stamp_ns < ? AND thinned=0 AND cloud IS NOT "
          "NULL ORDER BY id LIMIT ?");
      sel.bind(1, thin_cutoff).bind(2, policy.batch);
      while (sel.step()) {
        const Id id = sel.column_int64(0);
        r.bytes_freed += static_cast<std::int64_t>(sel.column_blob_view(1).second);
        rows.emplace_back(id, cloud_column(sel, 1, "observation " + std::to_string(id)));
      }
      sel.reset();
    }
    if (rows.empty()) break;
    std::vector<std::vector<std::uint8_t>> blobs;
    for (auto& [id, cloud] : rows) {
      blobs.push_back(impl_->encode(thin(cloud, policy.thin_voxel)));
      r.bytes_freed -= static_cast<std::int64_t>(blobs.back().size());
    }
    Transaction tx(db);
    auto& upd = db.cached("UPDATE observations SET cloud=?, thinned=1, point_count=? WHERE id=?");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      upd.reset();
      upd.bind_blob(1, blobs[i])
          .bind(2, static_cast<std::int64_t>(peek_cloud(blobs[i].data(), blobs[i].size()).count));
      upd.bind(3, rows[i].first).run();
      ++r.observations_thinned;
    }
    tx.commit();
  }
  Transaction tx(db);
  db.cached(
        "INSERT INTO retention_runs(run_ns, frames_pruned, observations_thinned, bytes_freed) "
        "VALUES (?,?,?,?)")
      .bind(1, now_ns)
      .bind(2, r.frames_pruned)
      .bind(3, r.observations_thinned)
      .bind(4, r.bytes_freed)
      .run();
  tx.commit();
  db.checkpoint(false);
  return r;
}

// ---------------------------------------------------------------- maintenance

std::vector<std::string> Store::integrity_check() { return impl_->db.integrity_check(); }
std::pair<int, int> Store::checkpoint(bool truncate) { return impl_->db.checkpoint(truncate); }
void Store::backup_to(const std::string& dest_path) { impl_->db.backup_to(dest_path); }
void Store::vacuum() {
  impl_->require_writer();
  impl_->db.exec("VACUUM");
}
int Store::schema_version() { return storage::schema_version(impl_->db); }

StoreStats Store::stats() {
  Database& db = impl_->db;
  auto count = [&](const char* sql) {
    auto& st = db.cached(sql);
    st.step();
    const auto v = st.column_int64(0);
    st.reset();
    return v;
  };
  StoreStats s;
  s.rooms = count("SELECT count(*) FROM rooms");
  s.sweeps = count("SELECT count(*) FROM sweeps");
  s.observations = count("SELECT count(*) FROM observations");
  s.versions = count("SELECT count(*) FROM metaroom_versions");
  s.objects = count("SELECT count(*) FROM objects");
  s.tracks = count("SELECT count(*) FROM tracks");
  s.anomalies = count("SELECT count(*) FROM anomalies");
  s.pending_events = count("SELECT count(*) FROM outbox WHERE published_ns IS NULL");
  std::error_code ec;
  const auto main = std::filesystem::file_size(db.path(), ec);
  s.file_bytes = ec ? 0 : static_cast<std::int64_t>(main);
  const auto wal = std::filesystem::file_size(db.path() + "-wal", ec);
  if (!ec) s.file_bytes += static_cast<std::int64_t>(wal);
  return s;
}

// ---------------------------------------------------------------- reads

namespace {
RoomRecord read_room_row(const Statement& st) {
  RoomRecord r;
  r.id = st.column_int64(0);
  r.waypoint = st.column_text(1);
  r.name = st.column_text(2);
  r.bounds = st.column_text(3);
  r.created_ns = st.column_int64(4);
  r.updated_ns = st.column_int64(5);
  return r;
}
constexpr const char* kRoomCols = "id, waypoint, name, bounds, created_ns, updated_ns";
}  // namespace

std::vector<RoomRecord> Store::rooms() {
  auto& st = impl_->db.cached(std::string("SELECT ") + kRoomCols + " FROM rooms ORDER BY id");
  std::vector<RoomRecord> out;
  while (st.step()) out.push_back(read_room_row(st));
  st.reset();
  return out;
}

std::optional<RoomRecord> Store::room(const std::string& waypoint) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kRoomCols + " FROM rooms WHERE waypoint=?");
  st.bind(1, waypoint);
  std::optional<RoomRecord> r;
  if (st.step()) r = read_room_row(st);
  st.reset();
  return r;
}

std::optional<RoomRecord> Store::room(Id room_id) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kRoomCols + " FROM rooms WHERE id=?");
  st.bind(1, room_id);
  std::optional<RoomRecord> r;
  if (st.step()) r = read_room_row(st);
  st.reset();
  return r;
}

std::vector<RobotRecord> Store::robots() {
  auto& st = impl_->db.cached("SELECT id, name, first_seen_ns FROM robots ORDER BY id");
  std::vector<RobotRecord> out;
  while (st.step()) out.push_back({st.column_int64(0), st.column_text(1), st.column_int64(2)});
  st.reset();
  return out;
}

std::optional<Id> Store::find_sweep(const std::string& robot, const std::string& sweep_uid) {
  auto& st = impl_->db.cached(
      "SELECT s.id FROM sweeps s JOIN robots r ON r.id=s.robot_id WHERE r.name=? AND "
      "s.sweep_uid=?");
  st.bind(1, robot).bind(2, sweep_uid);
  std::optional<Id> id;
  if (st.step()) id = st.column_int64(0);
  st.reset();
  return id;
}

std::optional<SweepRecord> Store::load_sweep(Id sweep_id) {
  Database& db = impl_->db;
  auto& st = db.cached(
      "SELECT s.id, s.room_id, s.robot_id, s.received_ns, s.sweep_uid, s.start_ns, "
      "s.frame_count, s.frames_pruned, rm.waypoint, rb.name FROM sweeps s JOIN rooms rm ON "
      "rm.id=s.room_id JOIN robots rb ON rb.id=s.robot_id WHERE s.id=?");
  st.bind(1, sweep_id);
  if (!st.step()) {
    st.reset();
    return std::nullopt;
  }
  SweepRecord r;
  r.id = st.column_int64(0);
  r.room_id = st.column_int64(1);
  r.robot_id = st.column_int64(2);
  r.received_ns = st.column_int64(3);
  r.sweep.sweep_id = st.column_text(4);
  r.sweep.start_ns = st.column_int64(5);
  const int frame_count = st.column_int(6);
  r.frames_pruned = st.column_int(7) != 0;
  r.sweep.room = st.column_text(8);
  r.sweep.robot = st.column_text(9);
  st.reset();
  auto& fr = db.cached(
      "SELECT idx, stamp_ns, width, height, pose, fx, fy, cx, cy, intr_width, intr_height, "
      "odom_pose, odom_stamp_ns, data FROM sweep_frames WHERE sweep_id=? ORDER BY idx");
  fr.bind(1, sweep_id);
  while (fr.step()) {
    Frame f;
    const int idx = fr.column_int(0);
    f.stamp_ns = fr.column_int64(1);
    f.width = fr.column_int(2);
    f.height = fr.column_int(3);
    f.T_map_camera = blob_pose(fr.column_blob(4));
    f.intrinsics.fx = fr.column_double(5);
    f.intrinsics.fy = fr.column_double(6);
    f.intrinsics.cx = fr.column_double(7);
    f.intrinsics.cy = fr.column_double(8);
    f.intrinsics.width = fr.column_int(9);
    f.intrinsics.height = fr.column_int(10);
    if (!fr.is_null(11)) {
      Odometry o;
      o.T_odom_base = blob_pose(fr.column_blob(11));
      o.stamp_ns = fr.column_int64(12);
      f.odometry = o;
    }
    if (!fr.is_null(13)) {
      auto [p, n] = fr.column_blob_view(13);
      try {
        f.cloud_camera = decode_frame(p, n).cloud;
      } catch (const CodecError& e) {
        fr.reset();
        throw StoreError("sweep " + std::to_string(sweep_id) + " frame " + std::to_string(idx) +
                         ": " + e.what());
      }
    }
    r.sweep.frames.push_back(std::move(f));
  }
  fr.reset();
  if (static_cast<int>(r.sweep.frames.size()) != frame_count) {
    throw StoreError("sweep " + std::to_string(sweep_id) + " has " +
                     std::to_string(r.sweep.frames.size()) + " of " + std::to_string(frame_count) +
                     " frames stored");
  }
  auto& det = db.cached(
      "SELECT frame_idx, class_name, x_min, y_min, x_max, y_max, score FROM detections WHERE "
      "sweep_id=? ORDER BY frame_idx, seq");
  det.bind(1, sweep_id);
  while (det.step()) {
    const auto idx = static_cast<std::size_t>(det.column_int(0));
    if (idx >= r.sweep.frames.size()) continue;
    Detection d;
    d.class_name = det.column_text(1);
    d.x_min = det.column_int(2);
    d.y_min = det.column_int(3);
    d.x_max = det.column_int(4);
    d.y_max = det.column_int(5);
    d.score = det.column_double(6);
    r.sweep.frames[idx].detections.push_back(std::move(d));
  }
  det.reset();
  return r;
}

std::vector<SweepInfo> Store::pending_sweeps(int generation, int limit) {
  auto& st = impl_->db.cached(
      "SELECT s.id, s.room_id, rm.waypoint, rb.name, s.sweep_uid, s.start_ns, s.received_ns, "
      "s.frame_count FROM sweeps s JOIN rooms rm ON rm.id=s.room_id JOIN robots rb ON "
      "rb.id=s.robot_id WHERE NOT EXISTS (SELECT 1 FROM observations o WHERE o.sweep_id=s.id AND "
      "o.generation=?) ORDER BY s.received_ns, s.id LIMIT ?");
  st.bind(1, generation).bind(2, limit);
  std::vector<SweepInfo> out;
  while (st.step()) {
    SweepInfo s;
    s.id = st.column_int64(0);
    s.room_id = st.column_int64(1);
    s.room = st.column_text(2);
    s.robot = st.column_text(3);
    s.sweep_id = st.column_text(4);
    s.start_ns = st.column_int64(5);
    s.received_ns = st.column_int64(6);
    s.frame_count = st.column_int(7);
    out.push_back(std::move(s));
  }
  st.reset();
  return out;
}

std::optional<ObservationRecord> Store::observation(Id id, bool with_cloud) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kObservationCols +
                              ", cloud FROM observations WHERE id=?");
  st.bind(1, id);
  std::optional<ObservationRecord> r;
  if (st.step()) {
    r = read_observation_row(st);
    if (with_cloud) r->cloud = cloud_column(st, 17, "observation " + std::to_string(id));
  }
  st.reset();
  return r;
}

std::vector<ObservationRecord> Store::observations(Id room_id, std::int64_t from_ns,
                                                   std::int64_t to_ns, int limit, bool with_cloud) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kObservationCols +
                              ", CASE WHEN ? THEN cloud END FROM observations WHERE room_id=? AND "
                              "stamp_ns>=? AND stamp_ns<? ORDER BY stamp_ns, id LIMIT ?");
  st.bind(1, with_cloud ? 1 : 0).bind(2, room_id).bind(3, from_ns);
  st.bind(4, to_ns == 0 ? std::numeric_limits<std::int64_t>::max() : to_ns).bind(5, limit);
  std::vector<ObservationRecord> out;
  while (st.step()) {
    out.push_back(read_observation_row(st));
    if (with_cloud)
      out.back().cloud = cloud_column(st, 17, "observation " + std::to_string(out.back().id));
  }
  st.reset();
  return out;
}

std::vector<MetaroomVersionInfo> Store::history(Id room_id, int after_version, int limit) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kVersionCols +
                              " FROM metaroom_versions WHERE room_id=? AND version>? ORDER BY "
                              "version LIMIT ?");
  st.bind(1, room_id).bind(2, after_version).bind(3, limit);
  std::vector<MetaroomVersionInfo> out;
  while (st.step()) out.push_back(read_version_row(st));
  st.reset();
  return out;
}

std::optional<MetaroomVersionInfo> Store::version_info(Id room_id, int version) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kVersionCols +
                              " FROM metaroom_versions WHERE room_id=? AND version=?");
  st.bind(1, room_id).bind(2, version);
  std::optional<MetaroomVersionInfo> r;
  if (st.step()) r = read_version_row(st);
  st.reset();
  return r;
}

std::optional<MetaroomVersionInfo> Store::latest_version(Id room_id) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kVersionCols +
                              " FROM metaroom_versions WHERE room_id=? ORDER BY version DESC "
                              "LIMIT 1");
  st.bind(1, room_id);
  std::optional<MetaroomVersionInfo> r;
  if (st.step()) r = read_version_row(st);
  st.reset();
  return r;
}

std::optional<MetaroomVersionInfo> Store::version_at(Id room_id, std::int64_t t_ns) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kVersionCols +
                              " FROM metaroom_versions WHERE room_id=? AND created_ns<=? ORDER BY "
                              "created_ns DESC, version DESC LIMIT 1");
  st.bind(1, room_id).bind(2, t_ns);
  std::optional<MetaroomVersionInfo> r;
  if (st.step()) r = read_version_row(st);
  st.reset();
  return r;
}

PointSet Store::read_version_set(Id room_id, int version) {
  return impl_->read_set(room_id, version);
}

PointCloud Store::read_version(Id room_id, int version) {
  return to_cloud(impl_->read_set(room_id, version), impl_->options.quantum);
}

std::optional<MetaroomCoreRecord> Store::read_core(Id room_id) {
  auto& st =
      impl_->db.cached("SELECT version, point_count, cloud FROM metaroom_cores WHERE room_id=?");
  st.bind(1, room_id);
  if (!st.step()) {
    st.reset();
    return std::nullopt;
  }
  MetaroomCoreRecord c;
  c.version = st.column_int(0);
  const std::int64_t n = st.column_int64(1);
  c.apart = !st.is_null(2);
  const std::string what = "meta-room core of room " + std::to_string(room_id) + " (version " +
                           std::to_string(c.version) + ")";
  try {
    // In key order at the quantum, as read_version() gives a version: the same core whether
    // it comes from this row or (publishing off) from the version.
    const double q = impl_->options.quantum;
    if (c.apart) c.cloud = to_cloud(to_point_set(cloud_column(st, 2, what), q), q);
  } catch (...) {
    st.reset();
    throw;
  }
  st.reset();
  if (c.apart && static_cast<std::int64_t>(c.cloud.size()) != n)
    throw StoreError(what + ": holds " + std::to_string(c.cloud.size()) + " points, its row says " +
                     std::to_string(n) + " (damaged)");
  return c;
}

std::optional<ShellLayerRecord> Store::read_layer(Id room_id) {
  auto& st = impl_->db.cached(
      "SELECT version, voxel, candidates, state FROM metaroom_layers WHERE room_id=?");
  st.bind(1, room_id);
  if (!st.step()) {
    st.reset();
    return std::nullopt;
  }
  ShellLayerRecord l;
  l.version = st.column_int(0);
  l.voxel = st.column_double(1);
  const auto n = static_cast<std::size_t>(st.column_int64(2));
  const auto [data, size] = st.column_blob_view(3);
  try {
    decode_layer(data, size, l, n);
  } catch (...) {
    st.reset();
    throw;
  }
  st.reset();
  return l;
}

std::vector<ObjectRecord> Store::objects(const ObjectQuery& q) {
  // The SQL names only the filters in use (so the planner picks the matching index); every
  // value is bound through numbered parameters, never spliced. One cached statement per shape.
  std::string sql = std::string("SELECT ") + kObjectCols +
                    ", CASE WHEN ? THEN cloud END FROM objects WHERE id > ?";
  if (q.room_id != 0) sql += " AND room_id = ?3";
  if (q.track_id != 0) sql += " AND track_id = ?4";
  if (q.observation_id != 0) sql += " AND observation_id = ?5";
  if (q.from_ns != 0) sql += " AND stamp_ns >= ?6";
  if (q.to_ns != 0) sql += " AND stamp_ns < ?7";
  if (q.object_class) sql += " AND class = ?8";
  if (!q.kind.empty()) sql += " AND kind = ?9";
  sql += " ORDER BY id LIMIT ?10";
  auto& st = impl_->db.cached(sql);
  st.bind(1, q.with_points ? 1 : 0).bind(2, q.after_id);
  if (q.room_id != 0) st.bind(3, q.room_id);
  if (q.track_id != 0) st.bind(4, q.track_id);
  if (q.observation_id != 0) st.bind(5, q.observation_id);
  if (q.from_ns != 0) st.bind(6, q.from_ns);
  if (q.to_ns != 0) st.bind(7, q.to_ns);
  if (q.object_class) st.bind(8, static_cast<int>(*q.object_class));
  if (!q.kind.empty()) st.bind(9, q.kind);
  st.bind(10, q.limit);
  std::vector<ObjectRecord> out;
  while (st.step()) {
    out.push_back(read_object_row(st));
    if (q.with_points)
      out.back().cloud = cloud_column(st, 16, "object " + std::to_string(out.back().id));
  }
  st.reset();
  return out;
}

std::optional<ObjectRecord> Store::object(Id id, bool with_points) {
  ObjectQuery q;
  q.after_id = id - 1;
  q.limit = 1;
  q.with_points = with_points;
  auto v = objects(q);
  if (v.empty() || v.front().id != id) return std::nullopt;
  return v.front();
}

std::vector<TrackRecord> Store::tracks(Id room_id, bool with_model) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kTrackCols +
                              ", CASE WHEN ? THEN model END FROM tracks WHERE ?=0 OR room_id=? "
                              "ORDER BY id");
  st.bind(1, with_model ? 1 : 0).bind(2, room_id).bind(3, room_id);
  std::vector<TrackRecord> out;
  while (st.step()) {
    out.push_back(read_track_row(st));
    if (with_model)
      out.back().model = cloud_column(st, 9, "track " + std::to_string(out.back().id));
  }
  st.reset();
  return out;
}

std::optional<TrackRecord> Store::track(Id id, bool with_model) {
  auto& st = impl_->db.cached(std::string("SELECT ") + kTrackCols +
                              ", CASE WHEN ? THEN model END FROM tracks WHERE id=?");
  st.bind(1, with_model ? 1 : 0).bind(2, id);
  std::optional<TrackRecord> r;
  if (st.step()) {
    r = read_track_row(st);
    if (with_model) r->model = cloud_column(st, 9, "track " + std::to_string(id));
  }
  st.reset();
  return r;
}

std::vector<TrajectoryPoint> Store::trajectory(Id track_id) {
  auto& st = impl_->db.cached(
      "SELECT track_id, object_id, room_id, stamp_ns, cx, cy, cz, box FROM trajectory_points "
      "WHERE track_id=? ORDER BY stamp_ns, object_id");
  st.bind(1, track_id);
  std::vector<TrajectoryPoint> out;
  while (st.step()) {
    TrajectoryPoint p;
    p.track_id = st.column_int64(0);
    p.object_id = st.column_int64(1);
    p.room_id = st.column_int64(2);
    p.stamp_ns = st.column_int64(3);
    p.centroid = Eigen::Vector3d(st.column_double(4), st.column_double(5), st.column_double(6));
    p.box = blob_box(st.column_blob(7));
    out.push_back(p);
  }
  st.reset();
  return out;
}

std::vector<AnomalyRecord> Store::anomalies(Id room_id, std::int64_t from_ns, std::int64_t to_ns,
                                            int limit) {
  const std::string sql = std::string("SELECT ") + kAnomalyCols + " FROM anomalies WHERE " +
                          (room_id != 0 ? "room_id=?1 AND " : "") +
                          "stamp_ns>=?2 AND stamp_ns<?3 ORDER BY stamp_ns, id LIMIT ?4";
  auto& st = impl_->db.cached(sql);
  if (room_id != 0) st.bind(1, room_id);
  st.bind(2, from_ns).bind(3, to_ns == 0 ? std::numeric_limits<std::int64_t>::max() : to_ns);
  st.bind(4, limit);
  std::vector<AnomalyRecord> out;
  while (st.step()) out.push_back(read_anomaly_row(st));
  st.reset();
  return out;
}

std::vector<LabelRecord> Store::labels(Id object_id) {
  auto& st = impl_->db.cached(
      "SELECT id, object_id, label, source, created_ns FROM labels WHERE ?=0 OR object_id=? "
      "ORDER BY id");
  st.bind(1, object_id).bind(2, object_id);
  std::vector<LabelRecord> out;
  while (st.step()) {
    out.push_back({st.column_int64(0), st.column_int64(1), st.column_text(2), st.column_text(3),
                   st.column_int64(4)});
  }
  st.reset();
  return out;
}

std::optional<ModelRecord> Store::latest_model(const std::string& name) {
  auto& st = impl_->db.cached(
      "SELECT id, name, version, created_ns, parameters, loocv_accuracy, sample_count FROM models "
      "WHERE name=? ORDER BY version DESC LIMIT 1");
  st.bind(1, name);
  std::optional<ModelRecord> r;
  if (st.step()) {
    ModelRecord m;
    m.id = st.column_int64(0);
    m.name = st.column_text(1);
    m.version = st.column_int(2);
    m.created_ns = st.column_int64(3);
    m.parameters = blob_doubles(st.column_blob(4), "model parameters");
    m.loocv_accuracy = st.column_double(5);
    m.sample_count = st.column_int(6);
    r = std::move(m);
  }
  st.reset();
  return r;
}

std::vector<OutboxEvent> Store::pending_events(int limit) {
  auto& st = impl_->db.cached(
      "SELECT id, topic, payload, created_ns FROM outbox WHERE published_ns IS NULL ORDER BY id "
      "LIMIT ?");
  st.bind(1, limit);
  std::vector<OutboxEvent> out;
  while (st.step()) {
    OutboxEvent e;
    e.id = st.column_int64(0);
    e.topic = st.column_text(1);
    e.payload = st.column_blob(2);
    e.created_ns = st.column_int64(3);
    out.push_back(std::move(e));
  }
  st.reset();
  return out;
}

}  // namespace metaroom::storage
