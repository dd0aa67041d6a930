// The observation store: round trips of every record type, sweep dedup, all-or-nothing
// observation commits, a 50-version history read back exactly at every version and at times,
// schema creation / migration from version 1 / refusal of newer schemas, damaged files, readers
// alongside the writer, retention, backup.
#include "storage/store.hpp"
#include "storage/cloud_codec.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <thread>

namespace {

using metaroom::PointCloud;
using namespace metaroom::storage;
namespace fs = std::filesystem;

constexpr std::int64_t kSec = 1000000000;
constexpr std::int64_t kT0 = 1780000000 * kSec;

class TempDb : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("metaroom_store_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name = "store.db") const { return (dir_ / name).string(); }
  fs::path dir_;
};

PointCloud random_cloud(std::size_t n, std::uint32_t seed, float extent = 5.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, extent);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), u(rng) * 0.5f);
    c.rgb.push_back(rng() & 0xffffffu);
  }
  return c;
}

metaroom::Sweep make_sweep(const std::string& robot, const std::string& id, int frames, int w,
                           int h, std::uint32_t seed) {
  metaroom::Sweep s;
  s.robot = robot;
  s.room = "kitchen";
  s.sweep_id = id;
  s.start_ns = kT0;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> depth(0.6f, 4.0f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int f = 0; f < frames; ++f) {
    metaroom::Frame fr;
    fr.width = w;
    fr.height = h;
    fr.stamp_ns = kT0 + f * kSec / 10;
    fr.T_map_camera = Eigen::Translation3d(0.1 * f, 0.2, 1.1) *
                      Eigen::AngleAxisd(0.3 * f, Eigen::Vector3d::UnitZ());
    fr.intrinsics.width = w;
    fr.intrinsics.height = h;
    for (int i = 0; i < w * h; ++i) {
      if (rng() % 7 == 0) {
        fr.cloud_camera.xyz.emplace_back(nan, nan, nan);
      } else {
        const float z = depth(rng);
        fr.cloud_camera.xyz.emplace_back(0.001f * static_cast<float>(i % w) * z, 0.002f * z, z);
      }
      fr.cloud_camera.rgb.push_back(rng() & 0xffffffu);
    }
    if (f % 2 == 0) {
      fr.detections.push_back({"chair", 1, 2, 10, 12, 0.9});
      fr.detections.push_back({"person", 3, 4, 5, 6, 0.4});
    }
    if (f == 1)
      fr.odometry = metaroom::Odometry{Eigen::Isometry3d(Eigen::Translation3d(1, 2, 0)), kT0 + 5};
    s.frames.push_back(std::move(fr));
  }
  return s;
}

// A set of (quantized position, rgb): how versions compare (meta-room versions are sets at the
// quantum; see docs/storage.md).
std::vector<std::tuple<long, long, long, std::uint32_t>> as_set(const PointCloud& c) {
  std::vector<std::tuple<long, long, long, std::uint32_t>> v;
  for (std::size_t i = 0; i < c.size(); ++i) {
    v.emplace_back(std::lrint(c.xyz[i].x() * 1000.0), std::lrint(c.xyz[i].y() * 1000.0),
                   std::lrint(c.xyz[i].z() * 1000.0), c.has_rgb() ? c.rgb[i] : 0u);
  }
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end(),
                      [](const auto& a, const auto& b) {
                        return std::get<0>(a) == std::get<0>(b) &&
                               std::get<1>(a) == std::get<1>(b) && std::get<2>(a) == std::get<2>(b);
                      }),
          v.end());
  return v;
}

ObservationCommit simple_commit(Id room, std::int64_t stamp, const PointCloud& metaroom_cloud) {
  ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = stamp;
  c.observation.cloud = random_cloud(500, static_cast<std::uint32_t>(stamp % 1000));
  c.metaroom = MetaroomUpdate{metaroom_cloud, false};
  return c;
}

TEST_F(TempDb, FreshStoreHasTheCurrentSchemaAndPassesIntegrityCheck) {
  Store s = Store::open(path());
  EXPECT_EQ(s.schema_version(), kSchemaVersion);
  EXPECT_TRUE(s.integrity_check().empty());
  Statement jm(s.database(), "PRAGMA journal_mode");
  ASSERT_TRUE(jm.step());
  EXPECT_EQ(jm.column_text(0), "wal");
  Statement sync(s.database(), "PRAGMA synchronous");
  ASSERT_TRUE(sync.step());
  EXPECT_EQ(sync.column_int(0), 2);  // FULL
}

TEST_F(TempDb, RoomsRobotsAndBoundsRoundTrip) {
  Store s = Store::open(path());
  const Id a = s.ensure_room("wp1", "kitchen", kT0);
  EXPECT_EQ(s.ensure_room("wp1", "ignored", kT0 + 1), a);
  const Id b = s.ensure_room("wp2", "", kT0);
  EXPECT_NE(a, b);
  s.set_room_bounds(a, R"({"floor":0.0})", kT0 + 2);
  const auto r = s.room("wp1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->name, "kitchen");
  EXPECT_EQ(r->bounds, R"({"floor":0.0})");
  EXPECT_EQ(r->updated_ns, kT0 + 2);
  EXPECT_EQ(s.rooms().size(), 2u);
  EXPECT_FALSE(s.room("nope"));
  EXPECT_THROW(s.set_room_bounds(999, "{}", kT0), StoreError);
  EXPECT_THROW(s.ensure_room("", "", kT0), StoreError);
  const Id robot = s.ensure_robot("r1", kT0);
  EXPECT_EQ(s.ensure_robot("r1", kT0 + 9), robot);
  ASSERT_EQ(s.robots().size(), 1u);
  EXPECT_EQ(s.robots()[0].first_seen_ns, kT0);
}

TEST_F(TempDb, RawSweepsRoundTripWithNoReturnPixelsPosesAndDetections) {
  Store s = Store::open(path());
  const auto sweep = make_sweep("r1", "sweep-7", 3, 32, 24, 5);
  const auto res = s.store_sweep(sweep, kT0 + kSec);
  EXPECT_TRUE(res.inserted);
  const auto back = s.load_sweep(res.sweep_id);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->sweep.robot, "r1");
  EXPECT_EQ(back->sweep.room, "kitchen");
  EXPECT_EQ(back->sweep.sweep_id, "sweep-7");
  EXPECT_EQ(back->received_ns, kT0 + kSec);
  ASSERT_EQ(back->sweep.frames.size(), 3u);
  for (std::size_t f = 0; f < 3; ++f) {
    const auto& a = sweep.frames[f];
    const auto& b = back->sweep.frames[f];
    EXPECT_EQ(b.width, a.width);
    EXPECT_EQ(b.stamp_ns, a.stamp_ns);
    EXPECT_TRUE(b.T_map_camera.isApprox(a.T_map_camera, 0));
    EXPECT_EQ(b.detections.size(), a.detections.size());
    if (!a.detections.empty()) {
      EXPECT_EQ(b.detections[1].class_name, "person");
      EXPECT_EQ(b.detections[1].score, 0.4);
    }
    EXPECT_EQ(b.odometry.has_value(), a.odometry.has_value());
    ASSERT_EQ(b.cloud_camera.size(), a.cloud_camera.size());
    for (std::size_t i = 0; i < a.cloud_camera.size(); ++i) {
      const auto& p = a.cloud_camera.xyz[i];
      const auto& q = b.cloud_camera.xyz[i];
      if (std::isnan(p.z())) {
        ASSERT_TRUE(std::isnan(q.z()));
      } else {
        ASSERT_LE((p - q).cwiseAbs().maxCoeff(), 6e-5f);
      }
      ASSERT_EQ(a.cloud_camera.rgb[i], b.cloud_camera.rgb[i]);
    }
  }
  EXPECT_TRUE(back->sweep.frames[1].odometry->T_odom_base.isApprox(
      sweep.frames[1].odometry->T_odom_base, 0));
}

TEST_F(TempDb, StoringAnExistingSweepReturnsItsIdAndWritesNothing) {
  Store s = Store::open(path());
  const auto sweep = make_sweep("r1", "s1", 2, 16, 12, 1);
  const auto first = s.store_sweep(sweep, kT0);
  const auto changes_before = sqlite3_total_changes(s.database().handle());
  const auto again = s.store_sweep(make_sweep("r1", "s1", 1, 8, 8, 2), kT0 + 5);
  EXPECT_FALSE(again.inserted);
  EXPECT_EQ(again.sweep_id, first.sweep_id);
  EXPECT_EQ(sqlite3_total_changes(s.database().handle()), changes_before);
  EXPECT_EQ(s.load_sweep(first.sweep_id)->sweep.frames.size(), 2u);
  // Same sweep id from another robot is a different sweep.
  EXPECT_TRUE(s.store_sweep(make_sweep("r2", "s1", 1, 8, 8, 3), kT0).inserted);
  EXPECT_EQ(s.stats().sweeps, 2);
}

TEST_F(TempDb, MalformedSweepsAreRejectedAndNothingIsStored) {
  Store s = Store::open(path());
  auto empty = make_sweep("r1", "e", 0, 8, 8, 1);
  EXPECT_THROW(s.store_sweep(empty, kT0), StoreError);
  auto wrong = make_sweep("r1", "w", 2, 8, 8, 1);
  wrong.frames[1].width = 9;  // 64 points do not make a 9x8 frame
  EXPECT_THROW(s.store_sweep(wrong, kT0), StoreError);
  auto pose = make_sweep("r1", "p", 1, 8, 8, 1);
  pose.frames[0].T_map_camera.matrix()(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(s.store_sweep(pose, kT0), StoreError);
  auto noid = make_sweep("r1", "", 1, 8, 8, 1);
  EXPECT_THROW(s.store_sweep(noid, kT0), StoreError);
  EXPECT_EQ(s.stats().sweeps, 0);
}

TEST_F(TempDb, PendingSweepsAreThoseWithoutAnObservation) {
  Store s = Store::open(path());
  const Id a = s.store_sweep(make_sweep("r1", "a", 1, 8, 8, 1), kT0).sweep_id;
  const Id b = s.store_sweep(make_sweep("r1", "b", 1, 8, 8, 2), kT0 + 1).sweep_id;
  ASSERT_EQ(s.pending_sweeps().size(), 2u);
  ObservationCommit c;
  c.observation.room_id = s.room("kitchen")->id;
  c.observation.sweep_id = a;
  c.observation.stamp_ns = kT0;
  s.commit_observation(c);
  const auto pending = s.pending_sweeps();
  ASSERT_EQ(pending.size(), 1u);
  EXPECT_EQ(pending[0].id, b);
  EXPECT_EQ(pending[0].sweep_id, "b");
  // Processing the same sweep twice in one generation is refused, a rebuild generation is not.
  EXPECT_THROW(s.commit_observation(c), StoreError);
  c.observation.generation = 1;
  EXPECT_NO_THROW(s.commit_observation(c));
  EXPECT_EQ(s.pending_sweeps(1).size(), 1u);
}

TEST_F(TempDb, AFullObservationCommitRoundTripsEveryRecordType) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "lab", kT0);
  const Id sweep = s.store_sweep(make_sweep("r1", "x", 1, 8, 8, 1), kT0).sweep_id;
  ObservationCommit c;
  c.observation.room_id = room;
  c.observation.sweep_id = sweep;
  c.observation.stamp_ns = kT0 + 10;
  c.observation.cloud = random_cloud(3000, 4);
  c.observation.sensor_origin = Eigen::Vector3f(1, 2, 1.5f);
  c.observation.registration.converged = true;
  c.observation.registration.fitness = 0.0012;
  c.observation.registration.iterations = 17;
  c.observation.registration.T_map_observation =
      Eigen::Translation3d(0.5, 0, 0) * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ());
  c.observation.timings = R"({"registration":0.4})";
  c.metaroom = MetaroomUpdate{random_cloud(2000, 5), true};
  for (int i = 0; i < 3; ++i) {
    ObjectRecord o;
    o.cloud = random_cloud(100 + i, 10 + static_cast<std::uint32_t>(i), 0.3f);
    o.centroid = Eigen::Vector3d(i, 2 * i, 0.5);
    o.box.center = o.centroid;
    o.box.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * i, Eigen::Vector3d::UnitZ()));
    o.box.extents = Eigen::Vector3d(0.4, 0.5, 0.9);
    o.features = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10.5};
    o.object_class = ObjectClass::semi_dynamic;
    o.kind = "chair";
    o.pickup_probability = 0.25;
    o.class_confidence = 0.8;
    o.match_score = 0.9;
    c.objects.push_back(o);
  }
  TrackUpdate t;
  t.track.object_class = ObjectClass::semi_dynamic;
  t.track.kind = "chair";
  t.track.first_seen_ns = kT0 + 10;
  t.track.last_seen_ns = kT0 + 10;
  t.track.times_seen = 1;
  t.track.model = random_cloud(50, 77, 0.3f);
  t.store_model = true;
  t.object_indices = {0, 2};
  c.tracks.push_back(t);
  AnomalyRecord an;
  an.kind = AnomalyKind::unexpected_object;
  an.score = 0.97;
  an.description = "bicycle in the kitchen";
  an.evidence = R"({"likelihood":0.03})";
  c.anomalies.push_back(an);
  c.anomaly_object_index = {1};
  c.events.push_back({0, "ObservationProcessed", {1, 2, 3}, 0, 0});
  c.events.push_back({0, "Anomaly", {}, kT0 + 11, 0});

  const auto r = s.commit_observation(c);
  ASSERT_EQ(r.object_ids.size(), 3u);
  ASSERT_EQ(r.track_ids.size(), 1u);
  EXPECT_EQ(r.version, 1);
  EXPECT_EQ(r.points_added, static_cast<int>(to_point_set(c.metaroom->cloud, 0.001).size()));

  const auto o = s.observation(r.observation_id);
  ASSERT_TRUE(o);
  EXPECT_EQ(o->room_id, room);
  EXPECT_EQ(o->sweep_id, sweep);
  EXPECT_EQ(o->stamp_ns, kT0 + 10);
  EXPECT_EQ(o->status, ObservationStatus::processed);
  EXPECT_EQ(o->sensor_origin, c.observation.sensor_origin);
  EXPECT_TRUE(o->registration.converged);
  EXPECT_EQ(o->registration.fitness, 0.0012);
  EXPECT_EQ(o->registration.iterations, 17);
  EXPECT_TRUE(
      o->registration.T_map_observation.isApprox(c.observation.registration.T_map_observation, 0));
  EXPECT_EQ(o->timings, c.observation.timings);
  EXPECT_EQ(as_set(o->cloud), as_set(c.observation.cloud));
  EXPECT_EQ(o->point_count, 3000);

  ObjectQuery q;
  q.observation_id = r.observation_id;
  q.with_points = true;
  const auto objs = s.objects(q);
  ASSERT_EQ(objs.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(objs[i].id, r.object_ids[i]);
    EXPECT_EQ(objs[i].centroid, c.objects[i].centroid);
    EXPECT_TRUE(objs[i].box.rotation.isApprox(c.objects[i].box.rotation, 0));
    EXPECT_EQ(objs[i].box.extents, c.objects[i].box.extents);
    EXPECT_EQ(objs[i].features, c.objects[i].features);
    EXPECT_EQ(objs[i].object_class, ObjectClass::semi_dynamic);
    EXPECT_EQ(objs[i].kind, "chair");
    EXPECT_EQ(objs[i].pickup_probability, 0.25);
    EXPECT_EQ(objs[i].stamp_ns, kT0 + 10);
    EXPECT_EQ(as_set(objs[i].cloud), as_set(c.objects[i].cloud));
    EXPECT_EQ(objs[i].track_id, i == 1 ? 0 : r.track_ids[0]);
  }
  const auto tr = s.track(r.track_ids[0]);
  ASSERT_TRUE(tr);
  EXPECT_EQ(tr->room_id, room);
  EXPECT_EQ(tr->kind, "chair");
  EXPECT_EQ(tr->times_seen, 1);
  EXPECT_EQ(as_set(tr->model), as_set(t.track.model));
  const auto traj = s.trajectory(r.track_ids[0]);
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_EQ(traj[0].object_id, r.object_ids[0]);
  EXPECT_EQ(traj[1].centroid, c.objects[2].centroid);
  const auto anomalies = s.anomalies(room);
  ASSERT_EQ(anomalies.size(), 1u);
  EXPECT_EQ(anomalies[0].object_id, r.object_ids[1]);
  EXPECT_EQ(anomalies[0].description, "bicycle in the kitchen");
  EXPECT_EQ(anomalies[0].kind, AnomalyKind::unexpected_object);
  EXPECT_EQ(anomalies[0].observation_id, r.observation_id);
  const auto events = s.pending_events();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].topic, "ObservationProcessed");
  EXPECT_EQ(events[0].payload, (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_EQ(events[0].created_ns, kT0 + 10);
  EXPECT_TRUE(events[1].payload.empty());
  s.mark_published({events[0].id}, kT0 + 20);
  ASSERT_EQ(s.pending_events().size(), 1u);
  EXPECT_EQ(s.pending_events()[0].topic, "Anomaly");

  // Labels and models.
  const Id label = s.add_label({0, r.object_ids[0], "pickup", "metaroomctl", kT0 + 30});
  EXPECT_GT(label, 0);
  EXPECT_THROW(s.add_label({0, 424242, "pickup", "x", 0}), StoreError);
  const auto labels = s.labels(r.object_ids[0]);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(labels[0].label, "pickup");
  EXPECT_EQ(labels[0].source, "metaroomctl");
  s.store_model({0, "pickup", 0, kT0, {0.1, -0.2, 0.3}, 0.91, 40});
  s.store_model({0, "pickup", 0, kT0 + 1, {0.5}, 0.93, 41});
  const auto m = s.latest_model("pickup");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->version, 2);
  EXPECT_EQ(m->parameters, std::vector<double>{0.5});
  EXPECT_EQ(m->loocv_accuracy, 0.93);
  EXPECT_FALSE(s.latest_model("other"));

  // Track update in a second observation: last_seen moves, trajectory grows.
  ObservationCommit c2;
  c2.observation.room_id = room;
  c2.observation.stamp_ns = kT0 + 100;
  ObjectRecord o2 = c.objects[0];
  o2.centroid = Eigen::Vector3d(3, 3, 0.5);
  c2.objects.push_back(o2);
  TrackUpdate t2;
  t2.track = *s.track(r.track_ids[0], false);
  t2.track.last_seen_ns = kT0 + 100;
  t2.track.times_seen = 2;
  t2.track.times_moved = 1;
  t2.object_indices = {0};
  c2.tracks.push_back(t2);
  s.commit_observation(c2);
  EXPECT_EQ(s.trajectory(r.track_ids[0]).size(), 3u);
  EXPECT_EQ(s.trajectory(r.track_ids[0]).back().centroid, Eigen::Vector3d(3, 3, 0.5));
  EXPECT_EQ(s.track(r.track_ids[0])->times_moved, 1);
  EXPECT_EQ(as_set(s.track(r.track_ids[0])->model), as_set(t.track.model));  // model kept

  // Object queries by filters and paging.
  ObjectQuery byk;
  byk.kind = "chair";
  byk.limit = 2;
  auto page1 = s.objects(byk);
  ASSERT_EQ(page1.size(), 2u);
  byk.after_id = page1.back().id;
  EXPECT_EQ(s.objects(byk).size(), 2u);
  ObjectQuery bytrack;
  bytrack.track_id = r.track_ids[0];
  EXPECT_EQ(s.objects(bytrack).size(), 3u);
  ObjectQuery bytime;
  bytime.room_id = room;
  bytime.from_ns = kT0 + 50;
  EXPECT_EQ(s.objects(bytime).size(), 1u);
  EXPECT_EQ(s.observations(room).size(), 2u);
  EXPECT_EQ(s.observations(room, kT0 + 50).size(), 1u);
}

TEST_F(TempDb, TheShellLayerRoundTripsWithItsVersionAndTheLatestReplacesIt) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "office", kT0);
  const Id other = s.ensure_room("wp2", "hall", kT0);
  EXPECT_FALSE(s.read_layer(room));  // never written
  auto layer_of = [](std::size_t n, std::uint32_t seed) {
    ShellLayerRecord l;
    l.voxel = 0.01;
    l.candidates = random_cloud(n, seed);
    l.candidates.label.assign(n, 1001);
    for (std::size_t i = 0; i < n; ++i) {
      l.seen.push_back(static_cast<std::uint32_t>(1 + (i * 7 + seed) % 5));
      l.entered.push_back(static_cast<std::uint8_t>(l.seen.back() >= 3));
    }
    return l;
  };
  ObservationCommit first = simple_commit(room, kT0, random_cloud(3000, 1));
  first.metaroom->layer = layer_of(5000, 2);
  s.commit_observation(first);
  ObservationCommit second = simple_commit(room, kT0 + 1, random_cloud(3000, 3));
  second.metaroom->layer = layer_of(7000, 4);
  s.commit_observation(second);
  s.commit_observation(simple_commit(other, kT0 + 2, random_cloud(1000, 5)));  // no layer
  const auto back = s.read_layer(room);
  ASSERT_TRUE(back);
  const ShellLayerRecord want = layer_of(7000, 4);
  EXPECT_EQ(back->version, 2);  // the version it was committed with
  EXPECT_EQ(back->voxel, want.voxel);
  // Exactly as given, in the same order (the counts follow the samples): no quantum, no reorder.
  EXPECT_EQ(back->candidates.xyz, want.candidates.xyz);
  EXPECT_EQ(back->candidates.rgb, want.candidates.rgb);
  EXPECT_EQ(back->candidates.label, want.candidates.label);
  EXPECT_EQ(back->seen, want.seen);
  EXPECT_EQ(back->entered, want.entered);
  EXPECT_FALSE(s.read_layer(other));
  // Counts that do not match the samples are refused, and nothing of the commit is written.
  ObservationCommit bad = simple_commit(room, kT0 + 3, random_cloud(3000, 6));
  bad.metaroom->layer = layer_of(100, 7);
  bad.metaroom->layer->seen.pop_back();
  EXPECT_THROW(s.commit_observation(bad), StoreError);
  EXPECT_EQ(s.latest_version(room)->version, 2);
  EXPECT_EQ(s.read_layer(room)->candidates.size(), 7000u);
}

TEST_F(TempDb, TheRawCoreIsStoredApartFromThePublishedVersionAndReadBackAtTheQuantum) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "office", kT0);
  EXPECT_FALSE(s.read_core(room));  // never written
  // Version 1 without a core apart (publishing off): the row says the version is the core.
  s.commit_observation(simple_commit(room, kT0, random_cloud(3000, 1)));
  auto first = s.read_core(room);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->version, 1);
  EXPECT_FALSE(first->apart);
  EXPECT_TRUE(first->cloud.empty());
  // Version 2 publishes one cloud and keeps another as its core.
  const PointCloud published = random_cloud(4000, 2), core = random_cloud(3500, 3);
  ObservationCommit second = simple_commit(room, kT0 + 1, published);
  second.metaroom->core = core;
  s.commit_observation(second);
  const auto back = s.read_core(room);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->version, 2);
  EXPECT_TRUE(back->apart);
  // The core as the version path would give it: the same set at the quantum, key order.
  const PointSet want = to_point_set(core, s.options().quantum);
  const PointCloud want_cloud = to_cloud(want, s.options().quantum);
  EXPECT_EQ(back->cloud.xyz, want_cloud.xyz);
  EXPECT_EQ(back->cloud.rgb, want_cloud.rgb);
  EXPECT_EQ(back->cloud.label, want_cloud.label);
  // The version is what was published, not the core.
  EXPECT_EQ(s.read_version(room, 2).xyz,
            to_cloud(to_point_set(published, s.options().quantum), s.options().quantum).xyz);
  // A commit without a core apart replaces the row: the version is the core again.
  s.commit_observation(simple_commit(room, kT0 + 2, random_cloud(3000, 4)));
  EXPECT_FALSE(s.read_core(room)->apart);
  EXPECT_EQ(s.read_core(room)->version, 3);
}

TEST_F(TempDb, ADamagedCoreRowIsAClearError) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "office", kT0);
  ObservationCommit c = simple_commit(room, kT0, random_cloud(3000, 1));
  c.metaroom->core = random_cloud(2000, 2);
  s.commit_observation(c);
  ASSERT_TRUE(s.read_core(room));
  s.database().exec("UPDATE metaroom_cores SET point_count = point_count + 1");
  try {
    s.read_core(room);
    FAIL() << "a core of another count accepted";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("meta-room core of room"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("damaged"), std::string::npos) << e.what();
  }
  s.database().exec("UPDATE metaroom_cores SET cloud = x'00112233445566778899'");
  try {
    s.read_core(room);
    FAIL() << "a blob that is no cloud accepted";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("meta-room core of room"), std::string::npos) << e.what();
  }
}

TEST_F(TempDb, AVersionFourDatabaseIsMigratedWithItsVersionsAndHasNoCoreUntilTheNextCommit) {
  Id room = 0;
  {
    Store s = Store::open(path());
    room = s.ensure_room("wp1", "office", kT0);
    for (int i = 0; i < 3; ++i)
      s.commit_observation(
          simple_commit(room, kT0 + i, random_cloud(2000, static_cast<std::uint32_t>(i))));
  }
  {  // what schema 4 had: no metaroom_cores, its versions and layers as they were
    Database db(path());
    db.exec("DROP TABLE metaroom_cores");
    db.exec("DELETE FROM schema_version WHERE version = 5");
    EXPECT_EQ(schema_version(db), 4);
  }
  Store s = Store::open(path());
  EXPECT_EQ(s.schema_version(), kSchemaVersion);
  EXPECT_EQ(s.latest_version(room)->version, 3);
  EXPECT_EQ(s.read_version(room, 3).size(),
            to_point_set(random_cloud(2000, 2), s.options().quantum).size());
  EXPECT_FALSE(s.read_core(room));  // the caller takes the version as the core
  ObservationCommit next = simple_commit(room, kT0 + 3, random_cloud(2000, 3));
  next.metaroom->core = random_cloud(1000, 4);
  s.commit_observation(next);
  ASSERT_TRUE(s.read_core(room));
  EXPECT_EQ(s.read_core(room)->version, 4);
  EXPECT_TRUE(s.read_core(room)->apart);
}

TEST_F(TempDb, AFailingCommitWritesNothing) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "", kT0);
  s.commit_observation(simple_commit(room, kT0, random_cloud(1000, 1)));
  const auto before = s.stats();
  // Fails late, inside the transaction (unknown track), after the observation, version and
  // objects were inserted: all of it must roll back.
  ObservationCommit bad = simple_commit(room, kT0 + 1, random_cloud(1000, 2));
  ObjectRecord o;
  o.cloud = random_cloud(10, 3);
  bad.objects.push_back(o);
  TrackUpdate t;
  t.track.id = 987654;
  t.object_indices = {0};
  bad.tracks.push_back(t);
  bad.events.push_back({0, "ObservationProcessed", {9}, 0, 0});
  EXPECT_THROW(s.commit_observation(bad), StoreError);
  const auto after = s.stats();
  EXPECT_EQ(after.observations, before.observations);
  EXPECT_EQ(after.versions, before.versions);
  EXPECT_EQ(after.objects, before.objects);
  EXPECT_EQ(after.pending_events, before.pending_events);
  // The next good commit continues the version chain from the last committed version.
  const auto r = s.commit_observation(simple_commit(room, kT0 + 2, random_cloud(1000, 4)));
  EXPECT_EQ(r.version, 2);
  EXPECT_EQ(as_set(s.read_version(room, 2)), as_set(random_cloud(1000, 4)));
  // Bad references are refused before anything is written.
  ObservationCommit idx = simple_commit(room, kT0 + 3, random_cloud(10, 5));
  TrackUpdate ti;
  ti.object_indices = {3};
  idx.tracks.push_back(ti);
  EXPECT_THROW(s.commit_observation(idx), StoreError);
  ObservationCommit unknown_room = simple_commit(4242, kT0, random_cloud(10, 5));
  EXPECT_THROW(s.commit_observation(unknown_room), StoreError);
  ObservationCommit nan_cloud = simple_commit(room, kT0 + 4, random_cloud(10, 5));
  nan_cloud.metaroom->cloud.xyz[0].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(s.commit_observation(nan_cloud), StoreError);
  EXPECT_EQ(s.stats().versions, 2);
}

// The issue's history test: 50 versions, each read back (snapshot + deltas) equal to the cloud
// that was written, also through a fresh reader connection, and the version in force at times.
TEST_F(TempDb, EveryVersionOfAFiftyVersionHistoryReadsBackExactly) {
  StoreOptions opt;
  opt.snapshot_every = 16;  // several snapshots and delta chains within 50 versions
  Store s = Store::open(path(), opt);
  const Id room = s.ensure_room("wp1", "", kT0);
  std::mt19937 rng(99);
  PointCloud cur = random_cloud(5000, 1);
  std::vector<PointCloud> written;
  for (int v = 1; v <= 50; ++v) {
    if (v > 1) {
      PointCloud next;
      for (std::size_t i = 0; i < cur.size(); ++i) {
        const auto r = rng() % 100;
        if (r < 3) continue;
        next.xyz.push_back(cur.xyz[i]);
        next.rgb.push_back(r < 4 ? 0x123456u : cur.rgb[i]);
      }
      metaroom::append(next, random_cloud(150, 1000 + static_cast<std::uint32_t>(v)));
      cur = next;
    }
    const auto r = s.commit_observation(simple_commit(room, kT0 + v * 60 * kSec, cur));
    ASSERT_EQ(r.version, v);
    written.push_back(cur);
  }
  const auto hist = s.history(room);
  ASSERT_EQ(hist.size(), 50u);
  int snapshots = 0;
  for (const auto& h : hist) snapshots += h.snapshot ? 1 : 0;
  EXPECT_GE(snapshots, 3);
  EXPECT_LT(snapshots, 50);
  EXPECT_EQ(hist[0].parent_id, 0);
  EXPECT_EQ(hist[1].parent_id, hist[0].id);
  for (int v = 1; v <= 50; ++v) {
    EXPECT_EQ(as_set(s.read_version(room, v)), as_set(written[static_cast<std::size_t>(v - 1)]))
        << "version " << v;
    EXPECT_EQ(hist[static_cast<std::size_t>(v - 1)].point_count,
              static_cast<int>(as_set(written[static_cast<std::size_t>(v - 1)]).size()));
  }
  Store reader = Store::open_read_only(path());
  for (int v : {1, 16, 17, 33, 50}) {
    EXPECT_EQ(as_set(reader.read_version(room, v)),
              as_set(written[static_cast<std::size_t>(v - 1)]));
  }
  EXPECT_EQ(reader.version_at(room, kT0 + 10 * 60 * kSec)->version, 10);
  EXPECT_EQ(reader.version_at(room, kT0 + 10 * 60 * kSec + 59 * kSec)->version, 10);
  EXPECT_FALSE(reader.version_at(room, kT0));
  EXPECT_EQ(reader.latest_version(room)->version, 50);
  EXPECT_THROW(reader.read_version(room, 51), StoreError);
  EXPECT_THROW(reader.read_version(room, 0), StoreError);
  EXPECT_EQ(reader.history(room, 45).size(), 5u);
  // A writer reopened with an empty cache continues the chain exactly.
  {
    Store again = Store::open(path(), opt);
    PointCloud more = cur;
    metaroom::append(more, random_cloud(10, 5555));
    EXPECT_EQ(again.commit_observation(simple_commit(room, kT0 + 51 * 60 * kSec, more)).version,
              51);
    EXPECT_EQ(as_set(again.read_version(room, 51)), as_set(more));
  }
}

TEST_F(TempDb, TwoWritersTakingTurnsOnOneRoomKeepTheVersionChainExact) {
  // metaroomd's two workers each hold a writer connection; the room queue never lets them
  // process one room at the same time, but either may take the room's next sweep.
  Store a = Store::open(path());
  Store b = Store::open(path());
  const Id room = a.ensure_room("wp1", "", kT0);
  std::vector<PointCloud> written;
  for (int v = 1; v <= 6; ++v) {
    PointCloud cloud = random_cloud(2000, 50 + static_cast<std::uint32_t>(v / 2));
    metaroom::append(cloud, random_cloud(100, 500 + static_cast<std::uint32_t>(v)));
    Store& writer = (v % 3 == 0) ? a : b;  // a, then b twice, then a ...: caches go stale
    const auto r = writer.commit_observation(simple_commit(room, kT0 + v, cloud));
    EXPECT_EQ(r.version, v);
    written.push_back(cloud);
  }
  for (int v = 1; v <= 6; ++v)
    EXPECT_EQ(as_set(a.read_version(room, v)), as_set(written[v - 1])) << "version " << v;
}

TEST_F(TempDb, AConvergedRoomsNewVersionCostsUnderTenPercentOfASnapshot) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "", kT0);
  PointCloud cur = random_cloud(60000, 1, 6.0f);
  const auto first = s.commit_observation(simple_commit(room, kT0, cur));
  std::mt19937 rng(4);
  for (int v = 2; v <= 5; ++v) {  // converged: about 1 % of the points change per version
    PointCloud next;
    for (std::size_t i = 0; i < cur.size(); ++i) {
      if (rng() % 200 != 0) next.push_from(cur, i);
    }
    metaroom::append(next, random_cloud(300, 70 + static_cast<std::uint32_t>(v), 6.0f));
    cur = next;
    s.commit_observation(simple_commit(room, kT0 + v, cur));
  }
  const auto hist = s.history(room);
  ASSERT_EQ(hist.size(), 5u);
  ASSERT_TRUE(hist[0].snapshot);
  for (std::size_t i = 1; i < hist.size(); ++i) {
    EXPECT_FALSE(hist[i].snapshot);
    EXPECT_LT(static_cast<double>(hist[i].stored_bytes),
              0.10 * static_cast<double>(hist[0].stored_bytes))
        << "version " << hist[i].version;
  }
  EXPECT_EQ(first.version, 1);
}

TEST_F(TempDb, VersionOneDatabasesAreMigratedWithTheirData) {
  {
    Database db(path());
    migrate(db, 1);
    db.exec("INSERT INTO rooms(waypoint, name, created_ns, updated_ns) VALUES ('wp9','old',1,1)");
  }
  {
    Database db(path(), OpenOptions{Preset::reader});
    EXPECT_EQ(schema_version(db), 1);
    EXPECT_THROW(Store::open_read_only(path()), StoreError);  // readers never migrate
  }
  Store s = Store::open(path());
  EXPECT_EQ(s.schema_version(), kSchemaVersion);
  ASSERT_TRUE(s.room("wp9"));
  EXPECT_EQ(s.room("wp9")->name, "old");
  EXPECT_NO_THROW(s.apply_retention(RetentionPolicy{}, kT0));  // uses the v2 table
  Statement runs(s.database(), "SELECT count(*) FROM retention_runs");
  runs.step();
  EXPECT_EQ(runs.column_int(0), 1);
}

TEST_F(TempDb, ANewerSchemaIsRefusedWithAClearMessage) {
  { Store s = Store::open(path()); }
  {
    Database db(path());
    db.exec(
        "INSERT INTO schema_version(version, applied_ns, description) VALUES (99, 0, 'future')");
  }
  for (int reader = 0; reader < 2; ++reader) {
    try {
      if (reader) {
        Store::open_read_only(path());
      } else {
        Store::open(path());
      }
      FAIL() << "newer schema accepted";
    } catch (const StoreError& e) {
      EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("newer than this build"), std::string::npos);
    }
  }
}

TEST_F(TempDb, ForeignAndDamagedFilesGiveClearErrors) {
  {
    Database other(path("other.db"));
    other.exec("CREATE TABLE t(x)");
  }
  EXPECT_THROW(Store::open(path("other.db")), StoreError);
  {
    std::ofstream junk(path("junk.db"), std::ios::binary);
    for (int i = 0; i < 8192; ++i) junk.put(static_cast<char>(i * 31));
  }
  try {
    Store::open(path("junk.db"));
    FAIL() << "junk accepted";
  } catch (const SqliteError& e) {
    EXPECT_EQ(e.primary_code(), SQLITE_NOTADB);
    EXPECT_NE(std::string(e.what()).find("junk.db"), std::string::npos);
  }
  EXPECT_THROW(Store::open_read_only(path("missing.db")), StoreError);

  // Damage a real store in the middle (a page of the objects data): opening may work, but
  // integrity_check reports it and reads fail with errors, not crashes.
  {
    Store s = Store::open(path());
    const Id room = s.ensure_room("wp1", "", kT0);
    for (int i = 0; i < 20; ++i)
      s.commit_observation(
          simple_commit(room, kT0 + i, random_cloud(3000, static_cast<std::uint32_t>(i))));
    s.checkpoint(true);
  }
  const auto size = fs::file_size(path());
  {
    std::fstream f(path(), std::ios::in | std::ios::out | std::ios::binary);
    std::mt19937 rng(1);
    for (std::uintmax_t at = 8192; at < size; at += 4096 * 3) {
      f.seekp(static_cast<std::streamoff>(at));
      for (int i = 0; i < 512; ++i) f.put(static_cast<char>(rng()));
    }
  }
  bool reported = false;
  try {
    Store s = Store::open(path());
    reported = !s.integrity_check().empty();
    const Id room = s.room("wp1") ? s.room("wp1")->id : 1;
    for (int v = 1; v <= 20; ++v) {
      try {
        s.read_version(room, v);
      } catch (const std::runtime_error&) {
        reported = true;
      }
    }
  } catch (const std::runtime_error& e) {
    reported = true;
  }
  EXPECT_TRUE(reported);
}

TEST_F(TempDb, ReadersDoNotBlockTheWriterAndCannotWrite) {
  Store w = Store::open(path());
  const Id room = w.ensure_room("wp1", "", kT0);
  w.commit_observation(simple_commit(room, kT0, random_cloud(1000, 1)));
  Store r = Store::open_read_only(path(), 100);
  // A reader holding an open read transaction (a statement mid-iteration) ...
  Statement st(r.database(), "SELECT id FROM observations");
  ASSERT_TRUE(st.step());
  // ... does not stop the writer, and keeps its snapshot until it finishes.
  const auto res = w.commit_observation(simple_commit(room, kT0 + 1, random_cloud(1000, 2)));
  EXPECT_EQ(res.version, 2);
  EXPECT_FALSE(st.step());
  st.reset();
  EXPECT_EQ(r.latest_version(room)->version, 2);
  EXPECT_THROW(r.ensure_room("wp2", "", kT0), StoreError);
  EXPECT_THROW(r.database().exec("DELETE FROM rooms"), SqliteError);
  try {
    r.database().exec("INSERT INTO rooms(waypoint, created_ns, updated_ns) VALUES ('x',0,0)");
  } catch (const SqliteError& e) {
    EXPECT_EQ(e.primary_code(), SQLITE_READONLY);
    EXPECT_NE(e.operation().find("INSERT"), std::string::npos);
  }
}

TEST_F(TempDb, AReaderThreadReadingNonStopNeverStallsTheWriter) {
  StoreOptions no_wait;
  no_wait.busy_timeout_ms = 0;  // the writer throws SQLITE_BUSY instead of waiting for a lock
  Store w = Store::open(path(), no_wait);
  const Id room = w.ensure_room("wp1", "", kT0);
  w.commit_observation(simple_commit(room, kT0, random_cloud(3000, 1)));
  std::atomic<bool> stop{false};
  std::atomic<int> reads{0};
  std::atomic<bool> went_back{false};
  std::thread reader([&] {
    Store r = Store::open_read_only(path(), 0);  // busy_timeout 0: any lock wait would throw
    int last = 0;
    while (!stop) {
      const int v = r.latest_version(room)->version;
      if (v < last) went_back = true;
      last = v;
      if (r.read_version(room, v).empty()) went_back = true;
      ++reads;
    }
  });
  for (int i = 1; i <= 10; ++i) {
    const auto res = w.commit_observation(
        simple_commit(room, kT0 + i, random_cloud(3000, static_cast<std::uint32_t>(i + 1))));
    EXPECT_EQ(res.version, i + 1);
  }
  stop = true;
  reader.join();
  EXPECT_FALSE(went_back);
  EXPECT_GT(reads.load(), 0);
}

TEST_F(TempDb, RetentionPrunesOldFramesThinsOldCloudsAndKeepsVersions) {
  Store s = Store::open(path());
  const std::int64_t day = 86400 * kSec;
  const Id old_sweep = s.store_sweep(make_sweep("r1", "old", 2, 16, 12, 1), kT0).sweep_id;
  const Id new_sweep =
      s.store_sweep(make_sweep("r1", "new", 2, 16, 12, 2), kT0 + 80 * day).sweep_id;
  const Id room = s.room("kitchen")->id;
  ObservationCommit old_obs = simple_commit(room, kT0, random_cloud(5000, 3));
  old_obs.observation.cloud = random_cloud(20000, 8, 2.0f);
  const auto old_res = s.commit_observation(old_obs);
  const auto new_res =
      s.commit_observation(simple_commit(room, kT0 + 100 * day, random_cloud(5000, 4)));
  RetentionPolicy p;
  p.keep_raw_frames_days = 30;
  p.thin_observations_days = 90;
  p.thin_voxel = 0.1;
  p.batch = 1;
  const auto r = s.apply_retention(p, kT0 + 101 * day);
  EXPECT_EQ(r.frames_pruned, 1);
  EXPECT_EQ(r.observations_thinned, 1);
  EXPECT_GT(r.bytes_freed, 0);
  const auto pruned = s.load_sweep(old_sweep);
  ASSERT_TRUE(pruned);
  EXPECT_TRUE(pruned->frames_pruned);
  ASSERT_EQ(pruned->sweep.frames.size(), 2u);
  EXPECT_TRUE(pruned->sweep.frames[0].cloud_camera.empty());
  EXPECT_EQ(pruned->sweep.frames[0].detections.size(), 2u);  // metadata kept
  EXPECT_EQ(s.load_sweep(new_sweep)->sweep.frames[0].cloud_camera.size(), 16u * 12u);
  const auto thinned = s.observation(old_res.observation_id);
  EXPECT_TRUE(thinned->cloud_thinned);
  // 2 m cube at 10 cm: at most 20^3 voxels (plus the 0.5 z-scale keeps fewer).
  EXPECT_LE(thinned->cloud.size(), 8000u);
  EXPECT_GT(thinned->cloud.size(), 100u);
  EXPECT_EQ(s.observation(new_res.observation_id)->cloud.size(), 500u);
  EXPECT_EQ(as_set(s.read_version(room, 1)), as_set(random_cloud(5000, 3)));  // versions kept
  // Idempotent.
  const auto again = s.apply_retention(p, kT0 + 101 * day);
  EXPECT_EQ(again.frames_pruned + again.observations_thinned, 0);
  RetentionPolicy bad;
  bad.thin_voxel = 0;
  EXPECT_THROW(s.apply_retention(bad, kT0), StoreError);
}

TEST_F(TempDb, BackupAndVacuumGiveAnEquivalentSoundStore) {
  Store s = Store::open(path());
  const Id room = s.ensure_room("wp1", "", kT0);
  for (int i = 0; i < 5; ++i)
    s.commit_observation(
        simple_commit(room, kT0 + i, random_cloud(2000, static_cast<std::uint32_t>(i))));
  s.backup_to(path("backup.db"));
  s.vacuum();
  EXPECT_TRUE(s.integrity_check().empty());
  Store b = Store::open_read_only(path("backup.db"));
  EXPECT_TRUE(b.integrity_check().empty());
  EXPECT_EQ(b.history(room).size(), 5u);
  for (int v = 1; v <= 5; ++v)
    EXPECT_EQ(as_set(b.read_version(room, v)), as_set(s.read_version(room, v)));
  EXPECT_THROW(s.backup_to("/nonexistent-dir/x.db"), SqliteError);
}

// Schema 3 (issue 8): object pages by room, room + class and track seek through an index in id
// order; the plan has no sort (a temporary b-tree) and every page equals a brute-force filter
// of all objects. The SQL shapes are those Store::objects builds for these filters.
TEST_F(TempDb, ObjectPagesSeekThroughAnIndexAndMatchABruteForceFilter) {
  Store s = Store::open(path());
  std::vector<Id> rooms;
  for (int r = 0; r < 3; ++r) rooms.push_back(s.ensure_room("wp" + std::to_string(r), "", kT0));
  std::vector<std::vector<Id>> tracks(3);
  std::mt19937 rng(31);
  for (int i = 0; i < 30; ++i) {
    const std::size_t r = static_cast<std::size_t>(i % 3);
    ObservationCommit c =
        simple_commit(rooms[r], kT0 + i, random_cloud(50, static_cast<std::uint32_t>(i)));
    for (int k = 0; k < 12; ++k) {
      ObjectRecord o;
      o.stamp_ns = kT0 + i;
      o.centroid = {static_cast<double>(k), static_cast<double>(i), 0.5};
      o.box.center = o.centroid;
      o.object_class = static_cast<ObjectClass>(rng() % 4);
      o.kind = k % 2 ? "chair" : "box";
      o.point_count = 1;
      c.objects.push_back(o);
      TrackUpdate t;
      t.track.id = tracks[r].empty() ? 0 : tracks[r][static_cast<std::size_t>(k)];
      t.track.room_id = rooms[r];
      t.track.object_class = o.object_class;
      t.track.first_seen_ns = t.track.last_seen_ns = kT0 + i;
      t.object_indices = {static_cast<std::size_t>(k)};
      c.tracks.push_back(t);
    }
    const auto res = s.commit_observation(c);
    if (tracks[r].empty()) tracks[r] = res.track_ids;
  }
  const std::vector<std::pair<std::string, std::string>> plans = {
      {"room_id = ?3", "objects_room "},
      {"room_id = ?3 AND class = ?8", "objects_room_class "},
      {"track_id = ?4", "objects_track_page "}};
  for (const auto& [where, index] : plans) {
    Statement plan(s.database(), "EXPLAIN QUERY PLAN SELECT id FROM objects WHERE id > ? AND " +
                                     where + " ORDER BY id LIMIT ?10");
    std::string text;
    while (plan.step()) text += plan.column_text(3) + "\n";
    EXPECT_EQ(text.find("TEMP B-TREE"), std::string::npos) << where << ":\n" << text;
    EXPECT_NE(text.find("INDEX " + index), std::string::npos) << where << ":\n" << text;
  }
  ObjectQuery everything;
  everything.limit = 100000;
  const auto all = s.objects(everything);
  ASSERT_EQ(all.size(), 360u);
  auto brute = [&](const std::function<bool(const ObjectRecord&)>& keep, Id after, int limit) {
    std::vector<Id> ids;
    for (const auto& o : all)
      if (o.id > after && keep(o) && static_cast<int>(ids.size()) < limit) ids.push_back(o.id);
    return ids;
  };
  auto ids_of = [](const std::vector<ObjectRecord>& v) {
    std::vector<Id> ids;
    for (const auto& o : v) ids.push_back(o.id);
    return ids;
  };
  for (const Id room : rooms)
    for (int cls = 0; cls < 4; ++cls)
      for (const Id after : {Id{0}, Id{100}, Id{250}}) {
        ObjectQuery q;
        q.room_id = room;
        q.object_class = static_cast<ObjectClass>(cls);
        q.after_id = after;
        q.limit = 7;
        EXPECT_EQ(ids_of(s.objects(q)), brute(
                                            [&](const ObjectRecord& o) {
                                              return o.room_id == room &&
                                                     o.object_class == *q.object_class;
                                            },
                                            after, 7));
        q.object_class.reset();
        EXPECT_EQ(ids_of(s.objects(q)),
                  brute([&](const ObjectRecord& o) { return o.room_id == room; }, after, 7));
      }
  for (const auto& per_room : tracks)
    for (const Id track : per_room) {
      ObjectQuery q;
      q.track_id = track;
      q.after_id = 50;
      q.limit = 5;
      EXPECT_EQ(ids_of(s.objects(q)),
                brute([&](const ObjectRecord& o) { return o.track_id == track; }, 50, 5));
    }
}

}  // namespace
