#include "daemon/pipeline.hpp"

#include "core/anomaly.hpp"
#include "core/object_class.hpp"
#include "core/pickup.hpp"
#include "core/reidentification.hpp"
#include "core/sequential_registration.hpp"
#include "core/sweep_semantics.hpp"
#include "daemon/events.hpp"
#include "daemon/pickup_store.hpp"
#include "daemon/room_state.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <unordered_set>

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

storage::ObjectClass to_store_class(TrackClass c) {
  switch (c) {
    case TrackClass::static_object:
      return storage::ObjectClass::static_;
    case TrackClass::semi_dynamic:
      return storage::ObjectClass::semi_dynamic;
    case TrackClass::dynamic:
      return storage::ObjectClass::dynamic;
    default:
      return storage::ObjectClass::unknown;
  }
}

TrackClass from_store_class(storage::ObjectClass c) {
  switch (c) {
    case storage::ObjectClass::static_:
      return TrackClass::static_object;
    case storage::ObjectClass::semi_dynamic:
      return TrackClass::semi_dynamic;
    case storage::ObjectClass::dynamic:
      return TrackClass::dynamic;
    default:
      return TrackClass::unknown;
  }
}

/// How much history a class rests on [0,1]: a kind prior is a guess (0.5); a learned class
/// grows with the observations of its room the track has lived through (full at 10).
double class_confidence(const ClassDecision& d) {
  if (d.track_class == TrackClass::unknown) return 0.0;
  if (d.from_prior) return 0.5;
  return std::min(1.0, d.visits / 10.0);
}

/// An object as the store keeps it: points, centroid, the gravity-aligned box re-
/// identification also uses, and the ten box features of the pick-up classifier (seeds/002).
storage::ObjectRecord object_record(const PointCloud& points, const std::string& kind,
                                    std::int64_t stamp_ns, const PickupModel& model) {
  storage::ObjectRecord o;
  o.stamp_ns = stamp_ns;
  o.cloud = points;
  o.kind = kind;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points.xyz) sum += p.cast<double>();
  o.centroid = points.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(points.size()));
  const ObjectBox box = fit_object_box(points);
  o.box = storage::to_store_box(box);
  const BoxFeatures f = box_features(box.sides);
  o.features.assign(f.begin(), f.end());
  o.pickup_probability = pickup_probability(model, f);
  o.point_count = static_cast<int>(points.size());
  return o;
}

storage::AnomalyRecord anomaly_record(const Anomaly& a, std::int64_t stamp_ns) {
  storage::AnomalyRecord r;
  r.kind = a.type == "static_vanished" ? storage::AnomalyKind::static_vanished
           : a.type == "static_moved"  ? storage::AnomalyKind::static_moved
                                       : storage::AnomalyKind::unexpected_object;
  r.stamp_ns = stamp_ns;
  r.track_id = a.track_id;
  r.score = a.score;
  r.description = a.type + ": " + a.evidence;
  const nlohmann::json ev = {{"type", a.type},
                             {"room", a.room},
                             {"track_id", a.track_id},
                             {"kind", a.kind},
                             {"position", {a.position.x(), a.position.y(), a.position.z()}},
                             {"moved_to", {a.moved_to.x(), a.moved_to.y(), a.moved_to.z()}},
                             {"points", a.points},
                             {"seen_through", a.seen_through},
                             {"room_probability", a.room_probability},
                             {"place_probability", a.place_probability},
                             {"history", a.history},
                             {"evidence", a.evidence}};
  r.evidence = ev.dump();
  return r;
}

/// How far the frames' odometry base positions spread [m]; 0 unless every frame has odometry.
double odometry_travel(const Sweep& sweep) {
  double travel = 0.0;
  for (const Frame& a : sweep.frames) {
    if (!a.odometry) return 0.0;
    for (const Frame& b : sweep.frames)
      if (b.odometry)
        travel = std::max(
            travel,
            (a.odometry->T_odom_base.translation() - b.odometry->T_odom_base.translation()).norm());
  }
  return travel;
}

/// Every frame's sequential registration result, as the observation's report keeps it.
nlohmann::json sequence_report(const SequenceResult& r) {
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const SequenceFrameResult& f = r.frames[k];
    frames.push_back({{"frame", k},
                      {"registered", f.registered},
                      {"converged", f.converged},
                      {"fallback", f.fallback},
                      {"note", f.note},
                      {"fitness", f.fitness},
                      {"correction_translation", f.correction_translation},
                      {"correction_rotation", f.correction_rotation},
                      {"carried_objects", f.carried_objects},
                      {"resting_by_motion", f.resting_by_motion},
                      {"seen_through_points", f.seen_through_points}});
    // skip_edges > 0 only (the report is unchanged without them)
    if (!f.skip_edges.empty()) {
      nlohmann::json skips = nlohmann::json::array();
      for (const SkipEdgeResult& e : f.skip_edges)
        skips.push_back({{"from", e.from},
                         {"registered", e.registered},
                         {"converged", e.converged},
                         {"fallback", e.fallback},
                         {"note", e.note},
                         {"fitness", e.fitness},
                         {"correction_translation", e.correction_translation},
                         {"correction_rotation", e.correction_rotation}});
      frames.back()["skip_edges"] = skips;
      frames.back()["graph_correction_translation"] = f.graph_correction_translation;
    }
  }
  return {{"ok", r.ok},
          {"failure", r.failure},
          {"mode", to_string(r.mode)},
          {"fallbacks", r.fallbacks},
          {"seconds", r.seconds},
          {"frames", frames}};
}

/// The room's floor height from its stored bounds (0 when unknown).
double load_floor_z(storage::Store& store, storage::Id room_id) {
  const auto rec = store.room(room_id);
  if (!rec) return 0.0;
  std::string error;
  const auto bounds = room_bounds_from_json(rec->bounds, &error);
  return bounds ? bounds->floor_z : 0.0;
}

}  // namespace

Publication PublicationCache::take(storage::Id room) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = rooms_.find(room);
  if (it == rooms_.end()) return {};
  Publication p = std::move(it->second);
  rooms_.erase(it);
  return p;
}

void PublicationCache::put(storage::Id room, Publication p) {
  std::lock_guard<std::mutex> lock(mutex_);
  rooms_[room] = std::move(p);
  order_.erase(std::remove(order_.begin(), order_.end(), room), order_.end());
  order_.push_back(room);
  while (order_.size() > kKept) {
    rooms_.erase(order_.front());
    order_.erase(order_.begin());
  }
}

Pipeline::Pipeline(CoreParams params, int generation, bool fresh_start,
                   std::shared_ptr<TrackCache> tracks,
                   std::shared_ptr<PublicationCache> publications)
    : params_(std::move(params)),
      classes_(SemanticClasses::from_params(params_.semantic_classes).classes),
      tracks_(tracks ? std::move(tracks) : std::make_shared<TrackCache>()),
      generation_(generation),
      fresh_start_(fresh_start),
      publications_(publications ? std::move(publications) : std::make_shared<PublicationCache>()) {
  if (fresh_start_) tracks_->start_empty();
}

PipelineOutcome Pipeline::process_sweep(storage::Store& store, storage::Id sweep_row_id,
                                        const std::function<bool()>& cancelled) {
  const auto t0 = Clock::now();
  std::optional<storage::SweepRecord> rec = store.load_sweep(sweep_row_id);
  if (!rec) throw std::runtime_error("sweep " + std::to_string(sweep_row_id) + " is not stored");
  check_cancelled(cancelled);
  ObservationResult built;
  SweepSemanticsResult semantics;
  nlohmann::json sequence;  // null unless the sweep is a moving sequence
  if (rec->frames_pruned) {
    built.ok = false;
    built.failure = "the sweep's frame data was removed by retention";
  } else {
    // Issue 9, moving sequences: a sweep recorded while driving is registered frame to frame
    // from its odometry first (semi-dynamic paper III-A); its frames then carry those poses.
    Sweep& sweep = rec->sweep;
    if (params_.moving_sequence.enabled &&
        odometry_travel(sweep) > params_.moving_sequence.min_travel) {
      SequenceInput in;
      in.frames = sweep.frames;
      const SequenceResult seq =
          register_sequence(in, classes_, params_.detection_points, params_.semi_dynamic,
                            params_.sequential_registration);
      sequence = sequence_report(seq);
      // Pixels another frame of the sequence saw past (a person or carried box that moved,
      // detected or not) are blanked: they never reach the map.
      if (seq.ok)
        for (std::size_t k = 0; k < sweep.frames.size() && k < seq.frames.size(); ++k) {
          sweep.frames[k].T_map_camera = seq.frames[k].T_map_camera;
          auto& xyz = sweep.frames[k].cloud_camera.xyz;
          for (std::size_t i : seq.frames[k].seen_through)
            if (i < xyz.size()) xyz[i].setConstant(std::numeric_limits<float>::quiet_NaN());
          for (std::size_t i : seq.frames[k].unconfirmed)
            if (i < xyz.size()) xyz[i].setConstant(std::numeric_limits<float>::quiet_NaN());
        }
    }
    check_cancelled(cancelled);
    // Issue 9: detected people, carried boxes and resting semi-dynamic objects never reach
    // the map; they are tracked as objects of their class.
    if (params_.sweep_semantics.enabled) semantics = select_sweep_points(sweep, classes_, params_);
    built = build_observation(semantics.used ? semantics.map_sweep : sweep, params_.observation);
  }
  built.observation.stamp_ns = rec->sweep.start_ns;
  const double seconds_observation = since(t0);
  check_cancelled(cancelled);
  // Detections of classes in no semantic list come along (category unknown) for their kind.
  std::vector<DetectedObject> detected = semantics.objects;
  detected.insert(detected.end(), semantics.unknown_objects.begin(),
                  semantics.unknown_objects.end());
  PipelineOutcome out =
      finish(store, rec->room_id, rec->sweep.room, rec->sweep.robot, rec->sweep.sweep_id,
             sweep_row_id, built, detected, seconds_observation, cancelled, sequence);
  out.detected_objects = semantics.objects.size();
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
                sweep_row_id, built, {}, 0.0, {});
}

PipelineOutcome Pipeline::process_cloud(storage::Store& store, const std::string& room,
                                        const PointCloud& cloud_map, std::int64_t stamp_ns) {
  const auto t0 = Clock::now();
  ObservationResult built = observation_from_cloud(cloud_map, stamp_ns, params_.observation);
  built.observation.stamp_ns = stamp_ns;
  const storage::Id room_id = store.ensure_room(room, "", wall_ns());
  PipelineOutcome out = finish(store, room_id, room, "", "", 0, built, {}, since(t0), {});
  out.seconds_total = since(t0);
  return out;
}

PipelineOutcome Pipeline::finish(storage::Store& store, storage::Id room_id,
                                 const std::string& room, const std::string& robot,
                                 const std::string& sweep_uid, storage::Id sweep_row_id,
                                 const ObservationResult& built,
                                 const std::vector<DetectedObject>& detected,
                                 double seconds_observation, const std::function<bool()>& cancelled,
                                 const nlohmann::json& sequence) {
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
  const bool first_of_run = fresh_start_ && !started_rooms_.count(room_id);

  UpdateResult u;
  double seconds_room_state = 0.0;
  double seconds_publish = 0.0;
  std::vector<Anomaly> anomalies;
  ReidResult reid;
  // Anomaly (a) is judged against the meta-room before this update, with the tracks (step 5).
  PointCloud metaroom_before;
  int merged = 0;
  bool judge_removed = false;
  if (!built.ok) {
    obs.status = storage::ObservationStatus::rejected;
    obs.reason = built.failure.empty() ? "observation could not be built" : built.failure;
    out.failure = obs.reason;
  } else {
    // 1. The room's meta-room, bounds and sliding window, from the store (a fresh start of
    //    `rebuild` begins the room anew, as the paper's initialisation).
    LoadedRoom state;
    const auto t_state = Clock::now();
    if (!first_of_run) state = load_room_state(store, room_id, generation_, params_);
    seconds_room_state = since(t_state);
    out.state_note = state.note;
    MetaRoom& mr = state.room;
    metaroom_before = mr.cloud;  // anomaly (a) compares against it
    merged = previous && !first_of_run ? previous->version : 0;
    check_cancelled(cancelled);

    // 2. Paper IV: initialise, or register -> difference both ways -> cluster -> occlusion ->
    //    apply -> sliding window -> dynamic clusters.
    u = update_metaroom(mr, built.observation, params_);
    check_cancelled(cancelled);
    if (u.ok && !u.initialised &&
        static_cast<double>(u.points_removed) > params_.update_guard.max_removed_fraction *
                                                    static_cast<double>(u.metaroom_points_before)) {
      // Every point moved: the registration converged to a wrong pose (UpdateGuardParams).
      u.ok = false;
      u.failure = "update refused: it would remove " + std::to_string(u.points_removed) + " of " +
                  std::to_string(u.metaroom_points_before) +
                  " meta-room points (registration presumably wrong)";
    }
    if (!u.ok && !mr.initialised) {
      obs.status = storage::ObservationStatus::rejected;  // nothing to keep it against
      obs.reason = u.failure;
      out.failure = obs.reason;
    } else if (!u.ok) {
      // The meta-room stays as it is, the observation is kept (issue 4, stage 3), unregistered.
      obs.status = storage::ObservationStatus::processed;
      obs.reason = u.failure;
      obs.cloud = built.observation.cloud;
      obs.sensor_origin = built.observation.cloud.sensor_origin;
      obs.registration.converged = false;
      obs.registration.fitness = u.registration.fitness;
      obs.registration.iterations = u.registration.iterations;
      out.update_note = u.failure;
    } else {
      obs.status = storage::ObservationStatus::processed;
      obs.cloud = mr.history.back();  // registered to the meta-room and cropped to the room
      obs.sensor_origin = obs.cloud.sensor_origin;
      obs.registration.converged = true;
      obs.registration.fitness = u.registration.fitness;
      obs.registration.iterations = u.registration.iterations;
      obs.registration.T_map_observation = u.registration.T_target_source;
      out.registered = true;
      // The bounds are refit after every update when room_bounds.refine_distance > 0: persist them.
      if (u.initialised || state.bounds_recomputed || u.movers_remembered > 0 ||
          params_.room_bounds.refine_distance > 0.0)
        store.set_room_bounds(room_id, room_bounds_to_json(mr.bounds, mr.movers), wall_ns());
      if (first_of_run) started_rooms_.insert(room_id);
      storage::MetaroomUpdate update;
      // Published: core + shell layer, denoised with publish.surface_radius (docs/metaroom.md);
      // the raw core is then stored apart, the next update's (and a restart's) starting point.
      // Incrementally (PublishParams::incremental): from this room's last publication here.
      const auto t_publish = Clock::now();
      if (params_.publish.surface_radius > 0.0) {
        // The core as the store keeps it (its quantum, key order), published and stored: each
        // version is then the projection of exactly the core the next update (or a restart)
        // loads, so the next publication changes only around that update's own changes, not
        // also around this update's additions moved onto the quantum by the reload.
        const double q = store.options().quantum;
        mr.cloud = storage::to_cloud(storage::to_point_set(mr.cloud, q), q);
      }
      SurfaceProjectionResult published;
      Publication last = publications_->take(room_id);
      update.cloud = published_cloud_incremental(mr, params_.publish, last, &published);
      if (!last.raw.empty()) publications_->put(room_id, std::move(last));
      if (params_.publish.surface_radius > 0.0) {
        update.core = mr.cloud;
        out.publish_path = published.incremental
                               ? "incremental (" + std::to_string(published.reprojected) + " of " +
                                     std::to_string(update.cloud.size()) +
                                     " points fitted again, " + std::to_string(published.changed) +
                                     " changed)"
                               : "full (" + published.note + ")";
      }
      seconds_publish = since(t_publish);
      if (params_.occlusion.shell_layer_voxel > 0.0)
        update.layer = shell_layer_record(mr.shell_layer, params_.occlusion.shell_layer_voxel);
      update.converged = merged + 1 >= params_.anomaly.min_metaroom_observations;
      commit.metaroom = std::move(update);

      // 3. Dynamic clusters -> objects (box features, pick-up probability: seeds/002).
      const PickupModelState pickup = current_pickup_model(store, params_, wall_ns());
      //    Detected objects (issue 9) are in the map frame at the pose estimates: registered with
      //    the observation. A dynamic cluster standing where one of them is is what the detection
      //    missed of it (its edges), not another object.
      //    A detection of a class in no semantic list (category unknown: a bicycle) is no object
      //    by itself, since its points stayed in the map; a dynamic cluster made mostly of its
      //    points (at least half in its 3 cm voxels) takes its class as kind, the one sharing
      //    most if several (a laptop on a desk is "laptop", the wall behind the desk nothing).
      std::vector<ObjectBox> detected_boxes;
      std::vector<std::pair<std::unordered_set<std::int64_t>, std::string>> unknown_voxels;
      constexpr double kKindVoxel = 0.03;  // [m]
      auto voxel_key = [](const Eigen::Vector3f& p) {
        const auto q = [](float v) {
          return static_cast<std::int64_t>(std::floor(v / kKindVoxel)) & 0x1fffff;
        };
        return (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
      };
      for (const DetectedObject& d : detected) {
        PointCloud pts = transformed(d.cloud, u.registration.T_target_source);
        if (d.category == SemanticCategory::unknown) {
          std::unordered_set<std::int64_t> cells;
          for (const auto& p : pts.xyz)
            if (p.allFinite()) cells.insert(voxel_key(p));
          unknown_voxels.emplace_back(std::move(cells), d.kind);
          continue;
        }
        detected_boxes.push_back(fit_object_box(pts));
        commit.objects.push_back(object_record(pts, d.kind, obs.stamp_ns, pickup.model));
      }
      for (const DynamicCluster& c : u.dynamic.clusters) {
        bool part_of_detected = false;
        for (const ObjectBox& b : detected_boxes)
          part_of_detected =
              part_of_detected || box_footprint_contains(b, c.centroid.x(), c.centroid.y(), 0.1);
        if (part_of_detected) continue;
        std::string kind;
        double best_share = 0.5;
        for (const auto& [cells, k] : unknown_voxels) {
          std::size_t in = 0, n = 0;
          for (const auto& p : c.points.xyz) {
            if (!p.allFinite()) continue;
            ++n;
            in += cells.count(voxel_key(p));
          }
          const double share = n ? static_cast<double>(in) / static_cast<double>(n) : 0.0;
          if (share >= best_share) {
            best_share = share;
            kind = k;
          }
        }
        commit.objects.push_back(object_record(c.points, kind, obs.stamp_ns, pickup.model));
      }

      // 4. Anomaly (a) after the tracks are loaded (step 5).
      judge_removed = !u.initialised;
    }
  }

  // 5. Re-identification, classes and anomaly (b) under the track lock, which is held through
  //    the commit so the tracks in memory change only with what was committed.
  std::unique_lock<std::mutex> track_lock = tracks_->lock();
  TrackSet tracks = tracks_->tracks(store, params_);
  // 4. Anomaly (a): parts of a converged meta-room the sensor saw through, joined by the
  //    meta-room's known objects (its tracks absorbed into the structure, before this update).
  if (judge_removed) {
    RemovedStructureInput in;
    in.metaroom = &metaroom_before;
    in.metaroom_observations = merged;
    in.observation = &obs.cloud;
    in.room = room;
    in.object_boxes = metaroom_object_boxes(tracks, room);
    const RemovedStructureResult removed = detect_removed_structure(in, params_.anomaly);
    if (removed.ok)
      for (const Anomaly& a : removed.anomalies) anomalies.push_back(a);
  }
  std::vector<long> anomaly_object(anomalies.size(), -1);
  std::vector<std::int64_t> update_track;  // per commit.tracks: core id (provisional if new)
  if (out.registered && (!u.initialised || !commit.objects.empty())) {
    ReidInput in;
    in.room = room;
    in.stamp_ns = obs.stamp_ns;
    in.floor_z = load_floor_z(store, room_id);
    in.observation = &obs.cloud;
    for (const storage::ObjectRecord& o : commit.objects) in.views.push_back({o.cloud, o.kind});
    reid = reidentify(tracks, in, params_.reid);
    if (reid.ok) {
      std::map<std::int64_t, std::vector<std::size_t>> views_of;
      for (std::size_t i = 0; i < reid.matches.size(); ++i)
        if (reid.matches[i].track_id != 0) views_of[reid.matches[i].track_id].push_back(i);
      for (std::int64_t id : reid.present_as_structure) views_of[id];
      for (std::int64_t id : reid.closed) views_of[id];
      for (const auto& [id, views] : views_of) {
        const Track* t = tracks.find(id);
        if (!t) continue;
        const ClassDecision d = classify_track(*t, params_.object_class);
        const bool is_new =
            std::find(reid.new_tracks.begin(), reid.new_tracks.end(), id) != reid.new_tracks.end();
        storage::TrackUpdate tu;
        tu.track.id = is_new ? 0 : id;
        tu.track.room_id = room_id;
        tu.track.object_class = to_store_class(d.track_class);
        tu.track.kind = t->kind;
        tu.track.state = t->open ? storage::TrackState::open : storage::TrackState::closed;
        tu.track.first_seen_ns = t->first_ns;
        tu.track.last_seen_ns = t->last_ns;
        tu.track.times_seen = t->sightings();
        tu.track.times_moved = d.moves;
        tu.object_indices = views;
        for (std::size_t i : views) {
          storage::ObjectRecord& o = commit.objects[i];
          o.object_class = tu.track.object_class;
          o.class_confidence = class_confidence(d);
          o.match_score =
              reid.matches[i].new_track ? 0.0 : 1.0 / (1.0 + reid.matches[i].costs.total);
        }
        commit.tracks.push_back(std::move(tu));
        update_track.push_back(id);
      }
      for (const Anomaly& a :
           location_anomalies(tracks, reid, room, params_.anomaly, params_.object_class)) {
        long index = -1;
        for (std::size_t i = 0; i < reid.matches.size(); ++i)
          if (reid.matches[i].track_id == a.track_id) index = static_cast<long>(i);
        anomalies.push_back(a);
        anomaly_object.push_back(index);
      }
    }
  }
  for (const Anomaly& a : anomalies) {
    commit.anomalies.push_back(anomaly_record(a, obs.stamp_ns));
    if (a.track_id != 0 && std::find(reid.new_tracks.begin(), reid.new_tracks.end(), a.track_id) !=
                               reid.new_tracks.end())
      commit.anomalies.back().track_id = 0;  // provisional id: the object row names the track
  }
  commit.anomaly_object_index = anomaly_object;

  nlohmann::json timings = {{"observation", seconds_observation},
                            {"filter", built.seconds_filter},
                            {"icp", built.seconds_icp},
                            {"merge", built.seconds_merge},
                            {"outliers", built.seconds_outliers},
                            {"crop", u.seconds.crop},
                            {"registration", u.seconds.registration},
                            {"difference", u.seconds.difference},
                            {"clustering", u.seconds.clustering},
                            {"occlusion", u.seconds.occlusion},
                            {"apply", u.seconds.apply},
                            {"sliding_window", u.seconds.sliding_window},
                            {"surface", u.seconds.surface},
                            {"dynamic_clusters", u.seconds.dynamic_clusters},
                            {"report", u.seconds.report},
                            {"reidentification", reid.seconds},
                            {"room_state", seconds_room_state},
                            {"publish", seconds_publish}};
  if (!out.publish_path.empty()) timings["publish_path"] = out.publish_path;
  out.seconds_update = since(t_update);
  timings["update"] = out.seconds_update;
  if (!sequence.is_null()) {
    timings["sequence_registration"] = sequence;
    out.moving_sequence = true;
  }
  obs.timings = timings.dump();

  // 6. Events, written with the ids the commit assigns (events.hpp).
  if (built.ok) {
    commit.make_events = [&](const storage::ObservationCommitResult& res) {
      std::vector<storage::OutboxEvent> events;
      const std::int64_t now = wall_ns();
      ObservationProcessedEvent ev;
      ev.robot = robot;
      ev.room = room;
      ev.sweep_id = sweep_uid;
      ev.observation_id = res.observation_id;
      ev.previous_version = out.previous_version;
      ev.metaroom_version = res.version > 0 ? res.version : out.previous_version;
      ev.points_added = static_cast<std::uint64_t>(res.points_added);
      ev.points_removed = static_cast<std::uint64_t>(res.points_removed);
      ev.metaroom_points =
          commit.metaroom ? commit.metaroom->cloud.size() : (previous ? previous->point_count : 0);
      ev.object_count = static_cast<std::uint32_t>(commit.objects.size());
      ev.seconds_observation = seconds_observation;
      ev.seconds_update = out.seconds_update;
      ev.seconds_total = seconds_observation + out.seconds_update;
      ev.stamp_ns = obs.stamp_ns;
      events.push_back(to_outbox(ev, now));
      std::vector<std::int64_t> object_track(commit.objects.size(), 0);
      for (std::size_t k = 0; k < commit.tracks.size(); ++k)
        for (std::size_t i : commit.tracks[k].object_indices) object_track[i] = res.track_ids[k];
      for (std::size_t i = 0; i < commit.objects.size(); ++i) {
        const storage::ObjectRecord& o = commit.objects[i];
        DynamicObjectEvent de;
        de.object_id = res.object_ids[i];
        de.track_id = object_track[i];
        de.room = room;
        de.observation_id = res.observation_id;
        de.class_name = track_class_name(from_store_class(o.object_class));
        de.centroid = {o.centroid.x(), o.centroid.y(), o.centroid.z()};
        de.box_center = {o.box.center.x(), o.box.center.y(), o.box.center.z()};
        de.box_extent = {o.box.extents.x(), o.box.extents.y(), o.box.extents.z()};
        de.box_yaw = storage::from_store_box(o.box).yaw;
        de.points = static_cast<std::uint32_t>(o.cloud.size());
        de.class_score = o.class_confidence;
        de.pickup_score = o.pickup_probability;
        de.stamp_ns = obs.stamp_ns;
        events.push_back(to_outbox(de, now));
      }
      for (std::size_t i = 0; i < commit.anomalies.size(); ++i) {
        const storage::AnomalyRecord& a = commit.anomalies[i];
        AnomalyEvent ae;
        ae.anomaly_id = res.anomaly_ids[i];
        ae.room = room;
        ae.observation_id = res.observation_id;
        ae.object_id = anomaly_object[i] >= 0
                           ? res.object_ids[static_cast<std::size_t>(anomaly_object[i])]
                           : 0;
        ae.kind = anomalies[i].type;
        ae.description = a.description;
        ae.score = a.score;
        ae.stamp_ns = obs.stamp_ns;
        events.push_back(to_outbox(ae, now));
      }
      return events;
    };
  }

  check_cancelled(cancelled);  // the last point at which shutdown abandons the work
  const storage::ObservationCommitResult res = store.commit_observation(commit);

  // The commit holds: the tracks in memory take its ids (provisional ones become the store's).
  for (std::size_t k = 0; k < update_track.size(); ++k)
    for (Track& t : tracks.tracks)
      if (t.id == update_track[k] && t.id != res.track_ids[k]) t.id = res.track_ids[k];
  for (const Track& t : tracks.tracks) tracks.next_id = std::max(tracks.next_id, t.id + 1);
  tracks_->install(std::move(tracks));
  track_lock.unlock();

  out.processed = built.ok && obs.status == storage::ObservationStatus::processed;
  out.observation_id = res.observation_id;
  if (res.version > 0) out.metaroom_version = res.version;
  out.points_added = res.points_added;
  out.points_removed = res.points_removed;
  out.objects = res.object_ids.size();
  out.anomalies = res.anomaly_ids.size();
  out.new_tracks = reid.new_tracks.size();
  out.event_ids = res.event_ids;
  out.track_ids = res.track_ids;
  if (res.version > 0) {
    if (auto v = store.version_info(room_id, res.version))
      out.metaroom_points = static_cast<std::size_t>(v->point_count);
  } else if (previous) {
    out.metaroom_points = static_cast<std::size_t>(previous->point_count);
  }
  return out;
}

}  // namespace metaroom::daemon
