#include "daemon/pipeline.hpp"

#include "daemon/events.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <stdexcept>

namespace metaroom::daemon {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void check_cancelled(const std::function<bool()>& cancelled) {
  if (cancelled && cancelled()) throw Cancelled();
}

}  // namespace

PipelineOutcome Pipeline::process_sweep(storage::Store& store, storage::Id sweep_row_id,
                                        const std::function<bool()>& cancelled) {
  const auto t0 = Clock::now();
  std::optional<storage::SweepRecord> rec = store.load_sweep(sweep_row_id);
  if (!rec) throw std::runtime_error("sweep " + std::to_string(sweep_row_id) + " is not stored");
  check_cancelled(cancelled);
  ObservationResult built;
  if (rec->frames_pruned) {
    built.ok = false;
    built.failure = "the sweep's frame data was removed by retention";
  } else {
    built = build_observation(rec->sweep, params_.observation);
  }
  built.observation.stamp_ns = rec->sweep.start_ns;
  const double seconds_observation = since(t0);
  check_cancelled(cancelled);
  PipelineOutcome out =
      finish(store, rec->room_id, rec->sweep.room, rec->sweep.robot, rec->sweep.sweep_id,
             sweep_row_id, built, seconds_observation, cancelled);
  out.seconds_total = since(t0);
  return out;
}

PipelineOutcome Pipeline::reject_sweep(storage::Store& store, storage::Id sweep_row_id,
                                       const std::string& reason) {
  std::optional<storage::SweepRecord> rec = store.load_sweep(sweep_row_id);
  if (!rec) throw std::runtime_error("sweep " + std::to_string(sweep_row_id) + " is not stored");
  ObservationResult built;
  built.ok = false;
  built.failure = reason;
  built.observation.stamp_ns = rec->sweep.start_ns;
  return finish(store, rec->room_id, rec->sweep.room, rec->sweep.robot, rec->sweep.sweep_id,
                sweep_row_id, built, 0.0, {});
}

PipelineOutcome Pipeline::process_cloud(storage::Store& store, const std::string& room,
                                        const PointCloud& cloud_map, std::int64_t stamp_ns) {
  const auto t0 = Clock::now();
  ObservationResult built = observation_from_cloud(cloud_map, stamp_ns, params_.observation);
  built.observation.stamp_ns = stamp_ns;
  const storage::Id room_id = store.ensure_room(room, "", wall_ns());
  PipelineOutcome out = finish(store, room_id, room, "", "", 0, built, since(t0), {});
  out.seconds_total = since(t0);
  return out;
}

PipelineOutcome Pipeline::finish(storage::Store& store, storage::Id room_id,
                                 const std::string& room, const std::string& robot,
                                 const std::string& sweep_uid, storage::Id sweep_row_id,
                                 const ObservationResult& built, double seconds_observation,
                                 const std::function<bool()>& cancelled) {
  PipelineOutcome out;
  out.seconds_observation = seconds_observation;
  const auto t_update = Clock::now();

  storage::ObservationCommit commit;
  storage::ObservationRecord& obs = commit.observation;
  obs.room_id = room_id;
  obs.sweep_id = sweep_row_id;
  obs.generation = generation_;
  obs.stamp_ns = built.observation.stamp_ns;

  const std::optional<storage::MetaroomVersionInfo> previous = store.latest_version(room_id);
  out.previous_version = previous ? previous->version : 0;
  out.metaroom_version = out.previous_version;

  if (!built.ok) {
    obs.status = storage::ObservationStatus::rejected;
    obs.reason = built.failure.empty() ? "observation could not be built" : built.failure;
    out.failure = obs.reason;
  } else {
    obs.status = storage::ObservationStatus::processed;
    obs.cloud = built.observation.cloud;
    obs.sensor_origin = built.observation.cloud.sensor_origin;
    const bool first_of_run = fresh_start_ && !started_rooms_.count(room_id);
    if (!previous || first_of_run) {
      started_rooms_.insert(room_id);
      // Paper V: the meta-room is initialised with the room's first observation.
      storage::MetaroomUpdate update;
      update.cloud = built.observation.cloud;
      update.converged = false;
      commit.metaroom = std::move(update);
    }
    // Later observations: the meta-room update (Algorithm 1) goes here once core/metaroom.hpp
    // is in the tree; until then the meta-room stays at its current version.
  }
  nlohmann::json timings = {{"observation", seconds_observation},
                            {"filter", built.seconds_filter},
                            {"icp", built.seconds_icp},
                            {"merge", built.seconds_merge},
                            {"outliers", built.seconds_outliers}};
  out.seconds_update = since(t_update);
  timings["update"] = out.seconds_update;
  obs.timings = timings.dump();

  // The ObservationProcessed event: ids are assigned by the commit, so the payload carries what
  // is known now and the publisher resolves observation_id/version from the store (events.hpp).
  ObservationProcessedEvent ev;
  ev.robot = robot;
  ev.room = room;
  ev.sweep_id = sweep_uid;
  ev.previous_version = out.previous_version;
  ev.object_count = static_cast<std::uint32_t>(commit.objects.size());
  ev.seconds_observation = seconds_observation;
  ev.seconds_update = out.seconds_update;
  ev.stamp_ns = obs.stamp_ns;
  if (built.ok) commit.events.push_back(to_outbox(ev, wall_ns()));

  check_cancelled(cancelled);  // the last point at which shutdown abandons the work
  const storage::ObservationCommitResult res = store.commit_observation(commit);
  out.processed = built.ok;
  out.observation_id = res.observation_id;
  if (res.version > 0) out.metaroom_version = res.version;
  out.points_added = res.points_added;
  out.points_removed = res.points_removed;
  out.objects = res.object_ids.size();
  out.event_ids = res.event_ids;
  if (res.version > 0) {
    if (auto v = store.version_info(room_id, res.version))
      out.metaroom_points = static_cast<std::size_t>(v->point_count);
  } else if (previous) {
    out.metaroom_points = static_cast<std::size_t>(previous->point_count);
  }
  return out;
}

}  // namespace metaroom::daemon
