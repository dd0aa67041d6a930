#include "daemon/batch.hpp"

#include "daemon/pipeline.hpp"
#include "sim/sweep_dir.hpp"
#include "storage/store.hpp"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>

namespace metaroom::daemon {
namespace {

namespace fs = std::filesystem;

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

// A map-frame cloud with its sensor origin from a PCD (VIEWPOINT) or PLY (obj_info origin).
PointCloud read_map_cloud(const fs::path& file) {
  pcl::PointCloud<pcl::PointXYZ> c;
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  const std::string ext = lower_ext(file);
  int rc = -1;
  if (ext == ".pcd") {
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 blob;
    int version = 0;
    rc = reader.read(file.string(), blob, origin, orientation, version);
    if (rc == 0) pcl::fromPCLPointCloud2(blob, c);
  } else {
    pcl::PLYReader reader;
    pcl::PCLPointCloud2 blob;
    int version = 0;
    rc = reader.read(file.string(), blob, origin, orientation, version);
    if (rc == 0) pcl::fromPCLPointCloud2(blob, c);
  }
  if (rc != 0) throw std::runtime_error(file.string() + ": not a readable " + ext + " file");
  PointCloud out;
  for (const auto& p : c.points)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      out.xyz.emplace_back(p.x, p.y, p.z);
  out.sensor_origin = origin.head<3>();
  if (out.empty()) throw std::runtime_error(file.string() + ": no finite points");
  return out;
}

void log_outcome(const std::string& what, const PipelineOutcome& o, BatchResult& r) {
  if (!o.state_note.empty()) spdlog::warn("{}: room state: {}", what, o.state_note);
  if (o.processed) {
    ++r.processed;
    spdlog::info("{}: observation {}, meta-room version {} (+{} -{} points; {:.2f} s){}{}", what,
                 o.observation_id, o.metaroom_version, o.points_added, o.points_removed,
                 o.seconds_total, o.publish_path.empty() ? "" : "; published ", o.publish_path);
  } else {
    ++r.failed;
    spdlog::warn("{}: not processed: {}", what, o.failure);
  }
}

}  // namespace

BatchResult batch_ingest(const DaemonConfig& config, const std::string& db, const std::string& room,
                         const std::vector<std::string>& paths) {
  for (const auto& p : paths) {
    if (!fs::exists(p)) throw std::runtime_error(p + ": no such file or directory");
    if (fs::is_regular_file(p)) {
      const std::string ext = lower_ext(p);
      if (ext != ".pcd" && ext != ".ply")
        throw std::runtime_error(p + ": not a sweep directory, .pcd or .ply");
      if (room.empty()) throw std::runtime_error(p + ": a PCD/PLY cloud needs --room");
    }
  }
  const fs::path dbp(db);
  if (dbp.has_parent_path()) fs::create_directories(dbp.parent_path());
  storage::StoreOptions opts;
  opts.busy_timeout_ms = config.store.busy_timeout_ms;
  storage::Store store = storage::Store::open(db, opts);
  Pipeline pipeline(config.core);
  BatchResult r;
  for (const auto& p : paths) {
    try {
      if (fs::is_directory(p)) {
        Sweep sweep = read_sweep_dir(p);
        if (!room.empty()) sweep.room = room;
        if (sweep.robot.empty()) sweep.robot = "batch";
        const storage::StoreSweepResult s = store.store_sweep(sweep, wall_ns());
        if (!s.inserted) {
          ++r.already_stored;
          spdlog::info("{}: sweep {}/{} already stored (not stored again)", p, sweep.robot,
                       sweep.sweep_id);
          continue;
        }
        ++r.stored;
        log_outcome(p, pipeline.process_sweep(store, s.sweep_id), r);
      } else {
        const PointCloud cloud = read_map_cloud(p);
        log_outcome(p, pipeline.process_cloud(store, room, cloud, wall_ns()), r);
      }
    } catch (const std::exception& e) {
      ++r.failed;
      spdlog::error("{}: {}", p, e.what());
    }
  }
  return r;
}

BatchResult batch_rebuild(const DaemonConfig& config, const std::string& db,
                          const std::string& room) {
  if (!fs::exists(db)) throw std::runtime_error(db + ": no such database");
  storage::StoreOptions opts;
  opts.busy_timeout_ms = config.store.busy_timeout_ms;
  storage::Store store = storage::Store::open(db, opts);
  std::optional<storage::RoomRecord> only;
  if (!room.empty()) {
    only = store.room(room);
    if (!only) throw std::runtime_error("unknown room '" + room + "'");
  }
  int generation = 0;
  for (const auto& rr : store.rooms())
    for (const auto& o : store.observations(rr.id, 0, 0, 1000000, false))
      generation = std::max(generation, o.generation);
  ++generation;
  spdlog::info("rebuild: generation {}", generation);
  // The new generation re-identifies from no tracks; the old generation's tracks stay as history,
  // closed, so that the daemon's restart (which continues every open track) sees one generation.
  const int closed = store.close_open_tracks(only ? only->id : 0);
  spdlog::info("rebuild: closed {} open track(s) of the previous generation", closed);
  Pipeline pipeline(config.core, generation, true);
  BatchResult r;
  for (const auto& s : store.pending_sweeps(generation, 1000000)) {
    if (only && s.room_id != only->id) continue;
    const std::string what = "sweep " + s.robot + "/" + s.sweep_id + " (room " + s.room + ")";
    try {
      log_outcome(what, pipeline.process_sweep(store, s.id), r);
    } catch (const std::exception& e) {
      ++r.failed;
      spdlog::error("{}: {}", what, e.what());
    }
  }
  return r;
}

}  // namespace metaroom::daemon
