// The pipeline of one stored sweep (daemon/pipeline.hpp) on simulator sweeps and a real SQLite
// store, without DDS: the first observation initialises the meta-room and its bounds, every
// later one is registered and makes a new version, dynamic clusters become objects with tracks,
// events carry the ids the commit assigned, a restart (a new pipeline, tracks rebuilt from the
// store) continues the same tracks, and an observation that cannot be registered leaves the
// meta-room as it was while the observation is still kept.

#include "daemon/pipeline.hpp"
#include "core/difference.hpp"
#include "core/semantic_classes.hpp"
#include "daemon/batch.hpp"
#include "daemon/events.hpp"
#include "daemon/room_state.hpp"
#include "daemon/track_cache.hpp"
#include "sim/scenarios.hpp"
#include "sim/sweep_dir.hpp"
#include "storage/store.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using metaroom::daemon::Pipeline;
using metaroom::daemon::PipelineOutcome;
using metaroom::storage::Id;
using metaroom::storage::Store;

constexpr int kObservations = 5;

/// office-week, one room, kObservations sweeps at 160 x 120 (seed 3): generated once.
const std::vector<fs::path>& sweep_dirs() {
  static const std::vector<fs::path> dirs = [] {
    // Per process: ctest runs the tests of this file side by side.
    const fs::path root =
        fs::path(METAROOM_BINARY_DIR) / "pipeline_test" / ("data_" + std::to_string(::getpid()));
    {
      fs::remove_all(root);
      metaroom::sim::GenerateOptions o;
      o.scenario = "office-week";
      o.seed = 3;
      o.out = root;
      o.rooms = 1;
      o.observations = kObservations;
      o.sensor.width = 160;
      o.sensor.height = 120;
      metaroom::sim::generate(o);
    }
    return metaroom::list_sweep_dirs(root);
  }();
  return dirs;
}

fs::path fresh_db(const std::string& name) {
  const fs::path d =
      fs::path(METAROOM_BINARY_DIR) / "pipeline_test" / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d / "metaroom.db";
}

PipelineOutcome store_and_process(Store& store, Pipeline& pipeline, const fs::path& dir) {
  const auto stored = store.store_sweep(metaroom::read_sweep_dir(dir), 1);
  return pipeline.process_sweep(store, stored.sweep_id);
}

TEST(Pipeline, TheFirstObservationInitialisesTheMetaRoomAndEveryLaterOneMakesANewVersion) {
  ASSERT_EQ(sweep_dirs().size(), static_cast<std::size_t>(kObservations));
  Store store = Store::open(fresh_db("versions").string());
  Pipeline pipeline(metaroom::CoreParams{});
  std::size_t objects = 0;
  for (int k = 0; k < kObservations; ++k) {
    const PipelineOutcome out = store_and_process(store, pipeline, sweep_dirs()[k]);
    ASSERT_TRUE(out.processed) << k << ": " << out.failure;
    EXPECT_TRUE(out.registered) << k << ": " << out.update_note;
    EXPECT_EQ(out.metaroom_version, k + 1);
    EXPECT_EQ(out.previous_version, k);
    EXPECT_GT(out.metaroom_points, 10000u);
    objects += out.objects;
    if (k == 0) {
      // The paper's initialisation has no dynamic clusters: only the detected objects.
      EXPECT_EQ(out.objects, out.detected_objects);
    }
  }
  const auto room = store.rooms().at(0);
  std::string error;
  const auto bounds = metaroom::daemon::room_bounds_from_json(room.bounds, &error);
  ASSERT_TRUE(bounds) << error;
  EXPECT_LT(bounds->floor_z, 0.2);
  EXPECT_GT(bounds->ceiling_z, 2.0);
  EXPECT_TRUE(metaroom::daemon::movers_from_json(room.bounds, &error)) << error;

  // Every observation is stored registered, in the map frame, inside the room.
  for (const auto& o : store.observations(room.id, 0, 0, 100, true)) {
    EXPECT_TRUE(o.registration.converged) << o.id;
    EXPECT_GT(o.cloud.size(), 1000u);
  }
  const auto history = store.history(room.id);
  ASSERT_EQ(history.size(), static_cast<std::size_t>(kObservations));
  for (std::size_t v = 1; v < history.size(); ++v) EXPECT_NE(history[v].observation_id, 0);

  // The semi-dynamic things of office-week move between visits: later observations have objects,
  // each on a track, with the ten box features and a trajectory point.
  EXPECT_GT(objects, 0u);
  metaroom::storage::ObjectQuery q;
  q.room_id = room.id;
  const auto rows = store.objects(q);
  EXPECT_EQ(rows.size(), objects);
  for (const auto& o : rows) {
    EXPECT_NE(o.track_id, 0) << o.id;
    EXPECT_EQ(o.features.size(), 10u);
    EXPECT_GE(o.pickup_probability, 0.0);
    EXPECT_GT(o.point_count, 0);
  }
  std::size_t trajectory_points = 0;
  for (const auto& t : store.tracks(room.id)) trajectory_points += store.trajectory(t.id).size();
  EXPECT_EQ(trajectory_points, objects);
}

TEST(RoomState, TheRoomRecordKeepsTheMoversAndARecordWithoutThemHasNone) {
  metaroom::RoomBounds b;
  b.floor_z = 0.01;
  b.ceiling_z = 2.6;
  b.polygon = {{0, 0}, {4, 0}, {4, 3}, {0, 3}};
  metaroom::Mover m;
  m.centroid = {1.5f, -0.25f, 0.45f};
  m.z_max = 0.93f;
  m.extent = 0.66f;
  m.points = 2345;
  m.version = 7;
  metaroom::Mover arrival = m;  // a sighting of an arrival (mover_needs_seen_elsewhere)
  arrival.moved = false;
  const std::string text = metaroom::daemon::room_bounds_to_json(b, {arrival, m});
  std::string error;
  const auto movers = metaroom::daemon::movers_from_json(text, &error);
  ASSERT_TRUE(movers) << error;
  ASSERT_EQ(movers->size(), 2u);
  EXPECT_FALSE((*movers)[0].moved);
  EXPECT_TRUE((*movers)[1].moved);
  // An entry written before session 8 has no "moved": it was a mover.
  nlohmann::json older = nlohmann::json::parse(text);
  older["movers"][0].erase("moved");
  const auto before8 = metaroom::daemon::movers_from_json(older.dump(), &error);
  ASSERT_TRUE(before8) << error;
  EXPECT_TRUE((*before8)[0].moved);
  EXPECT_EQ((*movers)[1].centroid, m.centroid);
  EXPECT_EQ((*movers)[1].z_max, m.z_max);
  EXPECT_EQ((*movers)[1].extent, m.extent);
  EXPECT_EQ((*movers)[1].points, m.points);
  EXPECT_EQ((*movers)[1].version, m.version);
  // The bounds read as before.
  const auto back = metaroom::daemon::room_bounds_from_json(text, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->polygon.size(), 4u);
  // A record written before movers existed: bounds only, no movers.
  nlohmann::json old = nlohmann::json::parse(text);
  old.erase("movers");
  old.erase("movers_format");
  const auto none = metaroom::daemon::movers_from_json(old.dump(), &error);
  ASSERT_TRUE(none) << error;
  EXPECT_TRUE(none->empty());
  // Another format or a damaged entry is an error that says so.
  nlohmann::json future = nlohmann::json::parse(text);
  future["movers_format"] = 2;
  EXPECT_FALSE(metaroom::daemon::movers_from_json(future.dump(), &error));
  EXPECT_NE(error.find("format 2"), std::string::npos) << error;
  nlohmann::json broken = nlohmann::json::parse(text);
  broken["movers"][0]["centroid"] = {1.0, 2.0};
  EXPECT_FALSE(metaroom::daemon::movers_from_json(broken.dump(), &error));
  EXPECT_NE(error.find("centroid"), std::string::npos) << error;
}

TEST(Pipeline, EventsCarryTheIdsTheCommitAssigned) {
  Store store = Store::open(fresh_db("events").string());
  Pipeline pipeline(metaroom::CoreParams{});
  std::map<Id, PipelineOutcome> outcomes;  // by observation id
  for (int k = 0; k < 3; ++k) {
    const PipelineOutcome out = store_and_process(store, pipeline, sweep_dirs()[k]);
    ASSERT_TRUE(out.processed) << out.failure;
    EXPECT_EQ(out.event_ids.size(), 1 + out.objects + out.anomalies);
    outcomes[out.observation_id] = out;
  }
  std::size_t object_events = 0;
  for (const auto& e : store.pending_events()) {
    if (e.topic == metaroom::daemon::kTopicObservationProcessed) {
      const auto ev = metaroom::daemon::observation_event(e);
      ASSERT_TRUE(outcomes.count(ev.observation_id)) << ev.observation_id;
      EXPECT_EQ(ev.metaroom_version, outcomes[ev.observation_id].metaroom_version);
      EXPECT_EQ(ev.object_count, outcomes[ev.observation_id].objects);
    } else if (e.topic == metaroom::daemon::kTopicDynamicObject) {
      const auto ev = metaroom::daemon::object_event(e);
      const auto obj = store.object(ev.object_id, false);
      ASSERT_TRUE(obj) << ev.object_id;
      EXPECT_EQ(obj->observation_id, ev.observation_id);
      EXPECT_EQ(obj->track_id, ev.track_id);
      EXPECT_NEAR(obj->centroid.x(), ev.centroid[0], 1e-9);
      ++object_events;
    }
  }
  std::size_t objects = 0;
  for (const auto& [id, o] : outcomes) objects += o.objects;
  EXPECT_EQ(object_events, objects);
}

TEST(Pipeline, ARestartRebuildsTheTracksFromTheStoreAndContinuesThem) {
  // One pipeline throughout vs. a new pipeline (and track cache) before every observation.
  Store a = Store::open(fresh_db("restart_a").string());
  Store b = Store::open(fresh_db("restart_b").string());
  Pipeline continuous(metaroom::CoreParams{});
  for (int k = 0; k < 4; ++k) {
    const PipelineOutcome oa = store_and_process(a, continuous, sweep_dirs()[k]);
    Pipeline restarted(metaroom::CoreParams{});
    const PipelineOutcome ob = store_and_process(b, restarted, sweep_dirs()[k]);
    ASSERT_TRUE(oa.processed && ob.processed);
    // The meta-room comes from the store in both cases: identical versions.
    EXPECT_EQ(oa.metaroom_points, ob.metaroom_points) << k;
    EXPECT_EQ(oa.objects, ob.objects) << k;
  }
  const auto tracks_a = a.tracks(), tracks_b = b.tracks();
  // The rebuilt models are the last views rather than the most diverse ones, so a few matches
  // may differ; most tracks must continue.
  ASSERT_FALSE(tracks_a.empty());
  const double ratio = static_cast<double>(tracks_b.size()) / static_cast<double>(tracks_a.size());
  EXPECT_LT(ratio, 1.3) << tracks_a.size() << " vs " << tracks_b.size();
  int continued = 0;
  for (const auto& t : tracks_b) continued += t.times_seen > 1;
  EXPECT_GT(continued, 0) << "no track was matched again after a restart";
}

TEST(Pipeline, WithStampOrderSweepsStoredOutOfOrderGiveTheSameMetaRoomAcrossRestarts) {
  // Sweeps arriving out of time order: one pipeline throughout vs. a new one before every sweep,
  // which restores the window from the store. Both must hold the same window (the newest views by
  // stamp, the sweep merged last at its end), so every version is the same.
  metaroom::CoreParams p;
  p.sliding_window.stamp_order = true;
  Store a = Store::open(fresh_db("stamp_a").string());
  Store b = Store::open(fresh_db("stamp_b").string());
  Pipeline continuous(p);
  const std::vector<int> order{2, 4, 0, 3, 1};
  for (int k : order) {
    const PipelineOutcome oa = store_and_process(a, continuous, sweep_dirs()[k]);
    Pipeline restarted(p);
    const PipelineOutcome ob = store_and_process(b, restarted, sweep_dirs()[k]);
    ASSERT_TRUE(oa.processed && ob.processed) << k;
    EXPECT_EQ(oa.metaroom_points, ob.metaroom_points) << k;
  }
  const Id room = b.rooms().at(0).id;
  const auto state = metaroom::daemon::load_room_state(b, room, 0, p);
  const auto& stamps = state.room.history_stamp_ns;
  ASSERT_EQ(stamps.size(), state.room.history.size());
  ASSERT_EQ(stamps.size(), static_cast<std::size_t>(kObservations));
  std::vector<std::int64_t> by_time;
  for (const auto& o : b.observations(room, 0, 0, 100, false)) by_time.push_back(o.stamp_ns);
  std::sort(by_time.begin(), by_time.end());
  ASSERT_EQ(by_time.size(), static_cast<std::size_t>(kObservations));
  // The last merged (sweep 1, the second oldest) is at the end, the others in stamp order.
  EXPECT_EQ(stamps.back(), by_time[1]);
  EXPECT_TRUE(std::is_sorted(stamps.begin(), stamps.end() - 1));
  EXPECT_EQ(stamps.front(), by_time[0]);
}

TEST(Pipeline, TheShellLayerIsStoredApartFromTheCoreAndEveryUpdateResumesItsCounts) {
  // The pipeline reloads the room from the store before every update, so a cube counted by
  // more than one observation proves the counts were stored and restored; a new pipeline
  // (a restart) goes on from the same layer.
  metaroom::CoreParams p;
  p.occlusion.shell_layer_voxel = 0.01;
  p.occlusion.shell_layer_min_observations = 2;
  p.occlusion.shell_layer_min_fraction = 0.0;
  p.publish.surface_radius = 0.0;  // the version is core + layer as they are
  Store store = Store::open(fresh_db("layer").string());
  for (int k = 0; k < 4; ++k) {
    Pipeline restarted(p);
    const PipelineOutcome out = store_and_process(store, restarted, sweep_dirs()[k]);
    ASSERT_TRUE(out.processed && out.registered) << k << ": " << out.failure << out.update_note;
  }
  const Id room = store.rooms().at(0).id;
  const auto latest = store.latest_version(room);
  ASSERT_TRUE(latest);
  const auto row = store.read_layer(room);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->version, latest->version);
  EXPECT_GE(*std::max_element(row->seen.begin(), row->seen.end()), 3u);
  const auto state = metaroom::daemon::load_room_state(store, room, 0, p);
  const metaroom::ShellLayer& layer = state.room.shell_layer;
  EXPECT_EQ(layer.candidates.size(), row->candidates.size());
  ASSERT_GT(layer.points.size(), 100u);
  // The version holds core + layer; the loaded core holds none of the layer's points.
  const metaroom::PointCloud version = store.read_version(room, latest->version);
  EXPECT_NEAR(static_cast<double>(version.size()),
              static_cast<double>(state.room.cloud.size() + layer.points.size()), 10.0);
  metaroom::DifferenceParams half_mm;
  half_mm.distance = 0.0005;
  EXPECT_GT(metaroom::difference(layer.points, state.room.cloud, half_mm).indices.size(),
            layer.points.size() - 10);
  // With the layer off the same store reads as before: the version is the core.
  metaroom::CoreParams no_layer;
  no_layer.occlusion.shell_layer_voxel = 0.0;
  no_layer.publish.surface_radius = 0.0;
  const auto off = metaroom::daemon::load_room_state(store, room, 0, no_layer);
  EXPECT_TRUE(off.room.shell_layer.candidates.empty());
  EXPECT_EQ(off.room.cloud.size(), version.size());
}

TEST(Pipeline, ADenoisedPublishedMetaRoomLeavesEveryUpdateAsItWasAndARestartContinuesTheSame) {
  // Publishing off vs on: with it on the version holds the published (denoised) meta-room and
  // the raw core is stored apart, so every update starts from exactly the core it would have
  // started from with publishing off (the registration never sees the sheet). A restart (a new
  // pipeline on a reopened store) in the middle of the sequence changes nothing.
  // The shell layer off: with it on and the core not apart, the core is the version minus the
  // layer's points at the store's quantum, which also drops a core point sharing a 1 mm cube
  // with a layer point; the core stored apart keeps it, so the two would differ by those.
  metaroom::CoreParams off;
  off.occlusion.shell_layer_voxel = 0.0;
  off.publish.surface_radius = 0.0;
  metaroom::CoreParams on = off;
  on.publish.surface_radius = 0.04;
  // Publishing incrementally (the default) or in full: the same versions, bit for bit at the
  // store's quantum; after the restart the first publication is full.
  metaroom::CoreParams on_full = on;
  on_full.publish.incremental = false;
  const fs::path db_off = fresh_db("publish_off"), db_on = fresh_db("publish_on"),
                 db_restart = fresh_db("publish_restart"), db_full = fresh_db("publish_full");
  Store a = Store::open(db_off.string());
  Store b = Store::open(db_on.string());
  Store d = Store::open(db_full.string());
  std::optional<Store> c(Store::open(db_restart.string()));
  Pipeline pipe_a(off), pipe_b(on), pipe_d(on_full);
  std::optional<Pipeline> pipe_c(std::in_place, on);
  for (int k = 0; k < kObservations; ++k) {
    if (k == 2) {  // the restart: the process and its store connection go away
      pipe_c.reset();
      c.reset();
      c.emplace(Store::open(db_restart.string()));
      pipe_c.emplace(on);
    }
    const PipelineOutcome oa = store_and_process(a, pipe_a, sweep_dirs()[k]);
    const PipelineOutcome ob = store_and_process(b, pipe_b, sweep_dirs()[k]);
    const PipelineOutcome oc = store_and_process(*c, *pipe_c, sweep_dirs()[k]);
    const PipelineOutcome od = store_and_process(d, pipe_d, sweep_dirs()[k]);
    ASSERT_TRUE(oa.registered && ob.registered && oc.registered && od.registered) << k;
    EXPECT_TRUE(oa.publish_path.empty()) << oa.publish_path;
    EXPECT_EQ(ob.publish_path.rfind(k == 0 ? "full" : "incremental", 0), 0u)
        << k << ob.publish_path;
    EXPECT_EQ(oc.publish_path.rfind(k == 0 || k == 2 ? "full" : "incremental", 0), 0u)
        << k << oc.publish_path;
    EXPECT_EQ(od.publish_path, "full (incremental publishing off)") << k;
    EXPECT_TRUE(ob.state_note.empty()) << ob.state_note;
    const Id room = a.rooms().at(0).id;
    const auto sa = metaroom::daemon::load_room_state(a, room, 0, off);
    const auto sb = metaroom::daemon::load_room_state(b, room, 0, on);
    const auto sc = metaroom::daemon::load_room_state(*c, room, 0, on);
    // The core and the layer each update continues from: the same with and without publishing.
    EXPECT_EQ(sb.room.cloud.xyz, sa.room.cloud.xyz) << k;
    EXPECT_EQ(ob.objects, oa.objects) << k;
    // ... and with a restart in the middle: the same versions and cores.
    EXPECT_EQ(sc.room.cloud.xyz, sb.room.cloud.xyz) << k;
    EXPECT_EQ(c->read_version(room, oc.metaroom_version).xyz,
              b.read_version(room, ob.metaroom_version).xyz)
        << k;
    // ... and published in full every time: the same versions.
    const auto vd = d.read_version(room, od.metaroom_version);
    EXPECT_EQ(vd.xyz, b.read_version(room, ob.metaroom_version).xyz) << k;
    EXPECT_EQ(vd.rgb, b.read_version(room, ob.metaroom_version).rgb) << k;
    // What is published is the denoised meta-room, not the core.
    const auto core_row = b.read_core(room);
    ASSERT_TRUE(core_row && core_row->apart) << k;
    EXPECT_EQ(core_row->version, ob.metaroom_version);
    const metaroom::PointCloud published_off = a.read_version(room, oa.metaroom_version);
    const metaroom::PointCloud published_on = b.read_version(room, ob.metaroom_version);
    metaroom::DifferenceParams half_mm;
    half_mm.distance = 0.0005;
    EXPECT_GT(metaroom::difference(published_on, published_off, half_mm).indices.size(),
              published_on.size() / 10)
        << k;
  }
}

TEST(Pipeline, TwoWorkersSharingTheRoomsPublicationsPublishIncrementallyWhicheverPublishedLast) {
  // The daemon's workers share one PublicationCache: a room's sweeps alternating between two
  // pipelines still publish from the last publication; a private cache would publish in full.
  const metaroom::CoreParams p;
  Store store = Store::open(fresh_db("publish_shared").string());
  auto tracks = std::make_shared<metaroom::daemon::TrackCache>();
  auto shared = std::make_shared<metaroom::daemon::PublicationCache>();
  Pipeline w0(p, 0, false, tracks, shared), w1(p, 0, false, tracks, shared);
  for (int k = 0; k < 3; ++k) {
    const PipelineOutcome out = store_and_process(store, k % 2 ? w1 : w0, sweep_dirs()[k]);
    ASSERT_TRUE(out.registered) << k;
    EXPECT_EQ(out.publish_path.rfind(k == 0 ? "full" : "incremental", 0), 0u)
        << k << " " << out.publish_path;
  }
}

TEST(Pipeline, AStoreWithoutTheCoreApartTakesTheVersionAsTheCoreAndSaysSoAndAStaleOneIsAnError) {
  metaroom::CoreParams on;
  on.publish.surface_radius = 0.04;
  Store store = Store::open(fresh_db("publish_old").string());
  Pipeline pipeline(on);
  for (int k = 0; k < 2; ++k)
    ASSERT_TRUE(store_and_process(store, pipeline, sweep_dirs()[k]).registered) << k;
  const Id room = store.rooms().at(0).id;
  const int latest = store.latest_version(room)->version;
  // A core row of an older version: the latest version's core is missing, a clear error.
  store.database().exec("UPDATE metaroom_cores SET version = version - 1");
  try {
    metaroom::daemon::load_room_state(store, room, 0, on);
    FAIL() << "a stale core accepted";
  } catch (const metaroom::storage::StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("latest version is " + std::to_string(latest)),
              std::string::npos)
        << e.what();
  }
  // No row (a database written before schema 5): the version is the core, and it says so.
  store.database().exec("DELETE FROM metaroom_cores");
  const auto state = metaroom::daemon::load_room_state(store, room, 0, on);
  EXPECT_NE(state.note.find("taken as the core"), std::string::npos) << state.note;
  EXPECT_TRUE(state.room.initialised);
  EXPECT_GT(state.room.cloud.size(), 1000u);
  // ... and an update goes on from it (and stores a core apart again).
  const PipelineOutcome next = store_and_process(store, pipeline, sweep_dirs()[2]);
  EXPECT_TRUE(next.registered) << next.failure << next.update_note;
  EXPECT_NE(next.state_note.find("taken as the core"), std::string::npos) << next.state_note;
  ASSERT_TRUE(store.read_core(room));
  EXPECT_TRUE(store.read_core(room)->apart);
}

TEST(Pipeline, AnObservationOutsideTheRoomLeavesTheMetaRoomAsItWasAndIsStillKept) {
  Store store = Store::open(fresh_db("outside").string());
  Pipeline pipeline(metaroom::CoreParams{});
  const PipelineOutcome first = store_and_process(store, pipeline, sweep_dirs()[0]);
  ASSERT_TRUE(first.processed);
  const Id room = store.rooms().at(0).id;
  // The same room's cloud, 40 m away: nothing of it is inside the room's bounds.
  auto cloud = store.observation(first.observation_id, true)->cloud;
  for (auto& p : cloud.xyz) p.x() += 40.f;
  cloud.sensor_origin.x() += 40.f;
  const PipelineOutcome out =
      pipeline.process_cloud(store, store.rooms().at(0).waypoint, cloud, 1797000000000000000);
  EXPECT_TRUE(out.processed);
  EXPECT_FALSE(out.registered);
  EXPECT_NE(out.update_note.find("room bounds"), std::string::npos) << out.update_note;
  EXPECT_EQ(out.metaroom_version, 1);
  EXPECT_EQ(store.history(room).size(), 1u);
  const auto kept = store.observation(out.observation_id, true);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->status, metaroom::storage::ObservationStatus::processed);
  EXPECT_FALSE(kept->registration.converged);
  EXPECT_EQ(kept->reason, out.update_note);
  EXPECT_GT(kept->cloud.size(), 0u);
}

TEST(Pipeline, AnUpdateRemovingMoreThanTheGuardAllowsIsRefusedAndTheMetaRoomKept) {
  // A wrong registration makes every point differ: the update would remove the meta-room. Here the
  // guard is set so low that an ordinary update's removals trip it.
  metaroom::CoreParams params;
  // The outcome's removals are the stored version's delta; with a denoised publication that
  // also holds the points the projection moved, not only the update's removals from the core.
  params.publish.surface_radius = 0.0;
  Store probe = Store::open(fresh_db("guard_probe").string());
  Pipeline unguarded(params);
  PipelineOutcome normal;
  int k = 0;
  while (k < kObservations && normal.points_removed == 0)
    normal = store_and_process(probe, unguarded, sweep_dirs()[k++]);
  ASSERT_GT(normal.points_removed, 0) << "no observation removed anything";
  ASSERT_GT(k, 1);

  Store store = Store::open(fresh_db("guard").string());
  Pipeline pipeline(params);
  for (int i = 0; i + 1 < k; ++i)
    ASSERT_TRUE(store_and_process(store, pipeline, sweep_dirs()[i]).processed);
  params.update_guard.max_removed_fraction =
      0.5 * normal.points_removed / static_cast<double>(normal.metaroom_points);
  Pipeline guarded(params);
  const PipelineOutcome out = store_and_process(store, guarded, sweep_dirs()[k - 1]);
  EXPECT_TRUE(out.processed);
  EXPECT_FALSE(out.registered);
  EXPECT_EQ(out.metaroom_version, k - 1);
  EXPECT_NE(out.update_note.find("update refused"), std::string::npos) << out.update_note;
  EXPECT_EQ(out.objects, 0u);
}

TEST(Pipeline, AMovingSequenceIsRegisteredFrameToFrameAndEveryFrameResultIsRecorded) {
  // The corridor of the semi-dynamic paper: 6 frames 1 m apart with noisy wheel odometry, a
  // person carrying a box, two resting boxes (all detected).
  const fs::path root =
      fs::path(METAROOM_BINARY_DIR) / "pipeline_test" / ("corridor_" + std::to_string(::getpid()));
  fs::remove_all(root);
  metaroom::sim::GenerateOptions o;
  o.scenario = "corridor";
  o.seed = 2;
  o.out = root;
  o.sensor.width = 320;
  o.sensor.height = 240;
  metaroom::sim::generate(o);
  const auto dirs = metaroom::list_sweep_dirs(root);
  ASSERT_EQ(dirs.size(), 1u);

  Store store = Store::open(fresh_db("moving_db").string());
  Pipeline pipeline(metaroom::CoreParams{});
  const PipelineOutcome out = store_and_process(store, pipeline, dirs[0]);
  ASSERT_TRUE(out.processed) << out.failure;
  EXPECT_TRUE(out.moving_sequence);
  EXPECT_EQ(out.metaroom_version, 1);
  const auto obs = store.observation(out.observation_id, false);
  ASSERT_TRUE(obs);
  const auto report = nlohmann::json::parse(obs->timings);
  ASSERT_TRUE(report.contains("sequence_registration")) << obs->timings;
  const auto& seq = report["sequence_registration"];
  EXPECT_TRUE(seq["ok"].get<bool>()) << seq.dump();
  EXPECT_EQ(seq["mode"], "semi_dynamic");
  ASSERT_EQ(seq["frames"].size(), 6u);
  int registered = 0;
  for (const auto& f : seq["frames"]) {
    registered += f["registered"].get<bool>();
    EXPECT_TRUE(f.contains("fallback") && f.contains("fitness") &&
                f.contains("correction_translation"));
  }
  EXPECT_GE(registered, 4) << seq.dump();
  // The person was detected: it is an object of its class, never part of the meta-room.
  EXPECT_GT(out.detected_objects, 0u);
  metaroom::storage::ObjectQuery q;
  q.room_id = obs->room_id;
  q.kind = "person";
  EXPECT_FALSE(store.objects(q).empty());
}

TEST(Pipeline, ADynamicClusterWhereADetectionOfAnUnlistedClassStandsTakesItsClassAsKind) {
  // office-week's laptops, monitors ("tv") and backpacks come and go and their detector classes
  // are in no semantic list (default: door; box, chair, cart; person). Their points stay in the
  // map, the meta-room's dynamic clusters find them, and a cluster standing where such a
  // detection is keeps its class as kind (the bicycle of scripts/demo). Checked against the
  // ground truth: most of the object's points carry the label of an object of that detector
  // class (a laptop on a desk is "laptop", not "desk").
  const metaroom::SemanticClasses listed = metaroom::SemanticClasses::defaults();
  Store store = Store::open(fresh_db("unlisted_kind").string());
  Pipeline pipeline(metaroom::CoreParams{});
  int unlisted = 0;
  for (int k = 0; k < kObservations; ++k) {
    const PipelineOutcome out = store_and_process(store, pipeline, sweep_dirs()[k]);
    ASSERT_TRUE(out.processed) << k << ": " << out.failure;
    const metaroom::GroundTruth gt = metaroom::read_ground_truth(sweep_dirs()[k]);
    metaroom::storage::ObjectQuery q;
    q.observation_id = out.observation_id;
    q.with_points = true;
    for (const auto& o : store.objects(q)) {
      if (o.kind.empty() || listed.category(o.kind) != metaroom::SemanticCategory::unknown)
        continue;
      ++unlisted;
      ASSERT_TRUE(o.cloud.has_label()) << "the simulator's labels should reach the store";
      std::map<std::uint32_t, int> votes;
      for (std::uint32_t l : o.cloud.label) ++votes[l];
      const auto best =
          std::max_element(votes.begin(), votes.end(),
                           [](const auto& a, const auto& b) { return a.second < b.second; });
      const metaroom::GtObject* g = gt.find(best->first);
      EXPECT_TRUE(g && g->detector_class == o.kind)
          << "observation " << k << ": object of kind " << o.kind << " at (" << o.centroid.x()
          << ", " << o.centroid.y() << ") is mostly " << (g ? g->kind : "unlabelled points");
    }
  }
  EXPECT_GT(unlisted, 0) << "no dynamic cluster took an unlisted detector class as its kind";
}

TEST(Pipeline, ASweepStandingStillIsNotAMovingSequence) {
  Store store = Store::open(fresh_db("still").string());
  Pipeline pipeline(metaroom::CoreParams{});
  const PipelineOutcome out = store_and_process(store, pipeline, sweep_dirs()[0]);
  ASSERT_TRUE(out.processed);
  EXPECT_FALSE(out.moving_sequence);
  const auto obs = store.observation(out.observation_id, false);
  EXPECT_FALSE(nlohmann::json::parse(obs->timings).contains("sequence_registration"));
}

TEST(Pipeline, ARebuildClosesTheOldGenerationsTracksSoARestartContinuesOnlyTheNewOnes) {
  const fs::path db = fresh_db("rebuild");
  std::size_t first_run_tracks = 0;
  {
    Store store = Store::open(db.string());
    Pipeline pipeline(metaroom::CoreParams{});
    for (int k = 0; k < 3; ++k)
      ASSERT_TRUE(store_and_process(store, pipeline, sweep_dirs()[k]).processed);
    first_run_tracks = store.tracks().size();
    ASSERT_GT(first_run_tracks, 0u);
  }
  const auto result =
      metaroom::daemon::batch_rebuild(metaroom::daemon::DaemonConfig{}, db.string(), "");
  EXPECT_EQ(result.processed, 3);
  EXPECT_EQ(result.failed, 0);
  Store store = Store::open(db.string());
  std::set<Id> open_now;
  for (const auto& t : store.tracks())
    if (t.state == metaroom::storage::TrackState::open) open_now.insert(t.id);
  // Every track of the first generation is closed (kept as history); the open ones are the
  // rebuild's, and they are what a restarted daemon continues.
  std::size_t closed = 0;
  for (const auto& t : store.tracks())
    if (t.state == metaroom::storage::TrackState::closed) ++closed;
  EXPECT_GE(closed, first_run_tracks);
  const auto loaded = metaroom::daemon::load_tracks(store, metaroom::CoreParams{});
  ASSERT_FALSE(loaded.tracks.empty());
  for (const auto& t : loaded.tracks) {
    EXPECT_TRUE(open_now.count(t.id)) << t.id;
    for (const auto& p : store.trajectory(t.id)) {
      const auto o = store.object(p.object_id, false);
      ASSERT_TRUE(o);
      EXPECT_EQ(store.observation(o->observation_id, false)->generation, 1) << "track " << t.id;
    }
  }
}

}  // namespace
