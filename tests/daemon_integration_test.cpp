// metaroomd as a real process on a private DDS domain on loopback, fed by a real publisher:
// a patrol is acked, processed and visible in the store; SIGKILL mid-patrol loses no acked sweep
// and the robot's resends complete the rest; every kind of bad input is rejected with a reason
// while a good sweep sent alongside still goes through; systemd notify, watchdog, SIGHUP, SIGTERM.

#include "client/query_client.hpp"
#include "client/query_engine.hpp"
#include "daemon/dds_sweep_publisher.hpp"
#include "daemon/ingest_validate.hpp"
#include "daemon_test_support.hpp"
#include "storage/store.hpp"
#include "topics.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <thread>

namespace {

using metaroom::Sweep;
using metaroom::dds::PublishOptions;
using metaroom::dds::SweepPublisher;
using metaroom::testing::Box;
using metaroom::testing::Daemon;
using metaroom::testing::render_sweep;
namespace fs = std::filesystem;

constexpr int kFrames = 6;
constexpr int kWidth = 64;
constexpr int kHeight = 48;
constexpr std::int64_t kT0 = 1797000000000000000;

fs::path test_dir(const std::string& name) {
  const fs::path d =
      fs::path(METAROOM_BINARY_DIR) / "daemon_it" / (name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

Sweep patrol_sweep(const std::string& robot, const std::string& room, int k) {
  std::vector<Box> objects = {{{1.0, 0.5, 0.0}, {1.5, 1.0, 0.8}}};
  if (k % 2 == 1) objects.push_back({{-1.5, -1.2, 0.0}, {-1.1, -0.8, 0.5}});  // comes and goes
  return render_sweep(robot, room, room + "-" + std::to_string(k), kFrames, kWidth, kHeight,
                      objects, kT0 + std::int64_t{k} * 3600000000000);
}

/// Publish and wait for the processed ack (sweeps are processed in seconds here).
PublishOptions until_processed() {
  PublishOptions opt;
  opt.wait_processed = true;
  opt.ack_timeout = 20;
  opt.processed_timeout = 120;
  return opt;
}

struct Fixture {
  explicit Fixture(const std::string& name, const std::string& extra = "")
      : domain_id(metaroom::testing::private_domain()),
        daemon(METAROOMD_PATH, test_dir(name), domain_id, extra),
        domain(domain_id, "") {}
  int domain_id;
  Daemon daemon;
  metaroom::dds::Domain domain;
};

TEST(DaemonIntegration, APatrolIsAckedProcessedAndVisibleInTheStore) {
  Fixture fx("patrol");
  fx.daemon.start();
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  SweepPublisher robot(fx.domain, "robot-1");
  ASSERT_TRUE(robot.wait_for_daemon(std::chrono::seconds(10)));
  const PublishOptions opt = until_processed();
  std::set<std::int64_t> observation_ids;
  const std::vector<std::string> rooms = {"kitchen", "office"};
  for (int k = 0; k < 2; ++k)
    for (const auto& room : rooms) {
      const auto r = robot.publish(patrol_sweep("robot-1", room, k), opt);
      EXPECT_TRUE(r.stored) << room << k << " " << r.reason << "\n" << fx.daemon.log_text();
      EXPECT_TRUE(r.processed) << room << k << " " << r.reason << "\n" << fx.daemon.log_text();
      EXPECT_EQ(r.attempts, 1);
      EXPECT_GT(r.observation_id, 0);
      EXPECT_GE(r.metaroom_version, 1);
      observation_ids.insert(r.observation_id);
    }
  EXPECT_EQ(observation_ids.size(), 4u);

  // A resent sweep is acked again and never stored twice.
  const auto again = robot.publish(patrol_sweep("robot-1", "kitchen", 0), PublishOptions{});
  EXPECT_TRUE(again.stored);

  fx.daemon.signal(SIGTERM);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(fx.daemon.wait_exit(std::chrono::seconds(10)), 0) << fx.daemon.log_text();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  // A stop is not a crash: no sweep keeps a counted start in the inflight journal.
  const fs::path inflight = fx.daemon.db().string() + ".inflight";
  ASSERT_TRUE(fs::is_directory(inflight));
  EXPECT_TRUE(fs::is_empty(inflight));

  auto store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
  const auto stats = store.stats();
  EXPECT_EQ(stats.sweeps, 4);
  EXPECT_EQ(stats.observations, 4);
  EXPECT_EQ(stats.rooms, 2);
  EXPECT_EQ(stats.pending_events, 0);
  for (const auto& room : rooms) {
    const auto rec = store.room(room);
    ASSERT_TRUE(rec) << room;
    EXPECT_GE(store.history(rec->id).size(), 1u);
    EXPECT_EQ(store.observations(rec->id).size(), 2u);
    for (int k = 0; k < 2; ++k) {
      const auto id = store.find_sweep("robot-1", room + "-" + std::to_string(k));
      ASSERT_TRUE(id);
      const auto sweep = store.load_sweep(*id);
      ASSERT_TRUE(sweep);
      EXPECT_EQ(sweep->sweep.frames.size(), static_cast<std::size_t>(kFrames));
    }
  }
  EXPECT_TRUE(store.pending_sweeps().empty());
}

/// Takes every sample of `reader` that arrived, as T, into `out` (numeric fields only).
template <typename T>
void take_all(dds_entity_t reader, std::vector<T>& out) {
  for (;;) {
    void* samples[16] = {nullptr};
    dds_sample_info_t info[16];
    const dds_return_t n = dds_take(reader, samples, info, 16, 16);
    if (n <= 0) return;
    // A shallow copy: its strings point into the loan, so callers read numeric fields only.
    for (int i = 0; i < n; ++i)
      if (info[i].valid_data) out.push_back(*static_cast<T*>(samples[i]));
    dds_return_loan(reader, samples, n);
  }
}

TEST(DaemonIntegration, ObservationAndDynamicObjectEventsNameWhatTheStoreHolds) {
  Fixture fx("events");
  namespace mdds = metaroom::dds;
  const dds_entity_t obs_topic = mdds::create_topic(
      fx.domain, &metaroom_msgs_msg_dds__ObservationProcessed__desc, METAROOM_TOPIC_OBSERVATIONS);
  const dds_entity_t obj_topic = mdds::create_topic(
      fx.domain, &metaroom_msgs_msg_dds__DynamicObject__desc, METAROOM_TOPIC_DYNAMIC_OBJECTS);
  mdds::Entity obs_reader = mdds::create_reader(fx.domain, obs_topic, mdds::TopicKind::events);
  mdds::Entity obj_reader = mdds::create_reader(fx.domain, obj_topic, mdds::TopicKind::events);
  fx.daemon.start();
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  SweepPublisher robot(fx.domain, "robot-1");
  ASSERT_TRUE(robot.wait_for_daemon(std::chrono::seconds(10)));
  const PublishOptions opt = until_processed();
  // A tall cabinet stays; a person-sized box is there only in the middle visit.
  const Box cabinet{{1.6, 1.0, 0.0}, {2.2, 1.6, 1.9}};
  const Box visitor{{-1.4, -1.0, 0.0}, {-1.0, -0.6, 1.8}};
  std::map<std::int64_t, int> version_of;  // observation id -> version the ack reported
  for (int k = 0; k < 3; ++k) {
    std::vector<Box> objects = {cabinet};
    if (k == 1) objects.push_back(visitor);
    const Sweep sweep = render_sweep("robot-1", "hall", "hall-" + std::to_string(k), 12, 96, 72,
                                     objects, kT0 + std::int64_t{k} * 3600000000000);
    const auto r = robot.publish(sweep, opt);
    ASSERT_TRUE(r.processed) << k << " " << r.reason << "\n" << fx.daemon.log_text();
    version_of[r.observation_id] = static_cast<int>(r.metaroom_version);
  }
  std::vector<metaroom_msgs_msg_dds__ObservationProcessed_> observations;
  std::vector<metaroom_msgs_msg_dds__DynamicObject_> objects;
  for (int i = 0; i < 50 && observations.size() < 3; ++i) {
    take_all(obs_reader.get(), observations);
    take_all(obj_reader.get(), objects);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  take_all(obj_reader.get(), objects);
  // The query service answers object pages and trajectories from its read model, which each
  // worker refreshes after its commit and before the ack: what the daemon answers over DDS now
  // is what the store holds (the engine over SQLite, as metaroomctl --db reads it).
  {
    auto sql_store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
    metaroom::query::QueryEngine sql(sql_store);
    EXPECT_NE(fx.daemon.log_text().find("query read model: "), std::string::npos)
        << fx.daemon.log_text();
    metaroom::client::QueryClient client(fx.domain);
    ASSERT_TRUE(client.wait_for_service(std::chrono::milliseconds(10000)));
    const nlohmann::json page = {{"room", "hall"}, {"limit", 1000}};
    const auto over_dds = client.query("objects", page, std::chrono::milliseconds(10000));
    const auto from_sql = sql.run("objects", page);
    ASSERT_EQ(over_dds.status, metaroom::query::Status::ok) << over_dds.error;
    EXPECT_EQ(over_dds.results, from_sql.results);
    EXPECT_FALSE(over_dds.results["objects"].empty());
    std::set<std::int64_t> track_ids;
    for (const auto& o : from_sql.results["objects"])
      if (o["track_id"].get<std::int64_t>() != 0)
        track_ids.insert(o["track_id"].get<std::int64_t>());
    EXPECT_FALSE(track_ids.empty());
    for (const std::int64_t t : track_ids) {
      const nlohmann::json p = {{"track", t}};
      EXPECT_EQ(client.query("trajectory", p, std::chrono::milliseconds(10000)).results,
                sql.run("trajectory", p).results)
          << "track " << t;
      EXPECT_EQ(client.query("objects", p, std::chrono::milliseconds(10000)).results,
                sql.run("objects", p).results)
          << "track " << t;
    }
  }
  fx.daemon.signal(SIGTERM);
  EXPECT_EQ(fx.daemon.wait_exit(std::chrono::seconds(10)), 0) << fx.daemon.log_text();

  ASSERT_EQ(observations.size(), 3u);
  std::uint32_t announced_objects = 0;
  for (const auto& e : observations) {
    ASSERT_TRUE(version_of.count(e.observation_id)) << e.observation_id;
    EXPECT_EQ(e.metaroom_version, version_of[e.observation_id]);
    announced_objects += e.object_count;
  }
  auto store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
  const auto room = store.room("hall");
  ASSERT_TRUE(room);
  EXPECT_EQ(store.history(room->id).size(), 3u) << "one meta-room version per observation";
  metaroom::storage::ObjectQuery q;
  q.room_id = room->id;
  const auto rows = store.objects(q);
  EXPECT_EQ(rows.size(), announced_objects);
  EXPECT_EQ(objects.size(), rows.size());
  for (const auto& e : objects) {
    const auto obj = store.object(e.object_id, false);
    ASSERT_TRUE(obj) << e.object_id;
    EXPECT_EQ(obj->observation_id, e.observation_id);
    EXPECT_EQ(obj->track_id, e.track_id);
    EXPECT_NEAR(obj->centroid.x(), e.centroid[0], 1e-9);
  }
  // The visitor of the middle visit is a dynamic object of that observation, near where it stood.
  bool visitor_found = false;
  for (const auto& o : rows)
    visitor_found = visitor_found ||
                    (std::abs(o.centroid.x() + 1.2) < 0.3 && std::abs(o.centroid.y() + 0.8) < 0.3);
  EXPECT_TRUE(visitor_found) << rows.size() << " objects";
}

TEST(DaemonIntegration, SigkillMidPatrolLosesNoAckedSweepAndResendsCompleteTheRest) {
  Fixture fx("sigkill");
  fx.daemon.start();
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  constexpr int kSweeps = 8;
  std::vector<Sweep> patrol;
  for (int k = 0; k < kSweeps; ++k)
    patrol.push_back(patrol_sweep("robot-7", k % 2 ? "lab" : "hall", k));
  std::set<std::string> acked;
  {
    SweepPublisher robot(fx.domain, "robot-7");
    ASSERT_TRUE(robot.wait_for_daemon(std::chrono::seconds(10)));
    // Send everything, then kill the daemon as soon as the third `stored` ack arrives: some
    // sweeps are stored, some in flight, some not yet assembled.
    for (const auto& s : patrol) robot.send(s);
    for (const auto& s : patrol) {
      if (robot.wait_ack(s.sweep_id, {METAROOM_ACK_STORED}, std::chrono::seconds(20)))
        acked.insert(s.sweep_id);
      if (acked.size() >= 3) break;
    }
    fx.daemon.kill9();
  }
  ASSERT_GE(acked.size(), 3u) << fx.daemon.log_text();
  {
    // Nothing acked is lost: it is all in the store, even though the process died.
    auto store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
    for (const auto& id : acked) EXPECT_TRUE(store.find_sweep("robot-7", id)) << id;
  }
  fx.daemon.start();
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  {
    // The robot resends everything it has no ack for (and, to be sure, one it has).
    SweepPublisher robot(fx.domain, "robot-7");
    ASSERT_TRUE(robot.wait_for_daemon(std::chrono::seconds(10)));
    const PublishOptions opt = until_processed();
    for (const auto& s : patrol) {
      if (acked.count(s.sweep_id) && s.sweep_id != *acked.begin()) continue;
      const auto r = robot.publish(s, opt);
      EXPECT_TRUE(r.stored) << s.sweep_id << " " << r.reason;
      EXPECT_TRUE(r.processed) << s.sweep_id << " " << r.reason << "\n" << fx.daemon.log_text();
    }
  }
  // Sweeps acked before the kill but not processed then are processed after the restart.
  auto store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
  for (int i = 0; i < 600 && !store.pending_sweeps().empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(store.pending_sweeps().empty()) << fx.daemon.log_text();
  const auto stats = store.stats();
  EXPECT_EQ(stats.sweeps, kSweeps);        // each exactly once
  EXPECT_EQ(stats.observations, kSweeps);  // each processed exactly once
  fx.daemon.signal(SIGTERM);
  EXPECT_EQ(fx.daemon.wait_exit(std::chrono::seconds(10)), 0) << fx.daemon.log_text();
}

// One bad sweep per validation, each with a good sweep sent right after it.
TEST(DaemonIntegration, EveryKindOfBadInputIsRejectedClearlyWhileAGoodSweepStillGoesThrough) {
  Fixture fx("bad_input", "[ingest]\nsweep_timeout = 2.0\n");
  fx.daemon.start();
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  SweepPublisher robot(fx.domain, "robot-3");
  ASSERT_TRUE(robot.wait_for_daemon(std::chrono::seconds(10)));

  const Sweep base = render_sweep("robot-3", "lab", "x", 3, 16, 12, {}, kT0);
  auto messages = [&](const std::string& id) {
    std::vector<metaroom::daemon::FrameMessage> m;
    for (std::size_t i = 0; i < base.frames.size(); ++i) {
      m.push_back(metaroom::dds::to_message(base, base.frames[i], static_cast<std::uint32_t>(i)));
      m.back().sweep_id = id;
    }
    return m;
  };
  using Msgs = std::vector<metaroom::daemon::FrameMessage>;
  struct Case {
    std::string id;
    void (*spoil)(Msgs&);
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"nan-pose", [](Msgs& m) { m[1].t_map_camera[3] = std::nan(""); }, "NaN or Inf"},
      {"non-rigid", [](Msgs& m) { m[0].t_map_camera[0] = 1.5; }, "not rigid"},
      {"zero-size", [](Msgs& m) { m[2].width = 0; }, "is empty"},
      {"absurd-size",
       [](Msgs& m) {
         m[0].width = 5000;
         m[0].intrinsics.width = 5000;
       },
       "exceeds the limit"},
      {"count-mismatch", [](Msgs& m) { m[2].frame_count = 4; }, "frame count mismatch"},
      {"duplicate-index",
       [](Msgs& m) {
         m[2].frame_index = 1;
         m[2].stamp_ns += 1;
       },
       "duplicate frame index 1"},
      {"unknown-encoding", [](Msgs& m) { m[1].encoding = "h264"; }, "unknown encoding 'h264'"},
      {"payload-size", [](Msgs& m) { m[0].depth_mm.resize(10); }, "depth_mm has 10 values"},
      {"zero-count", [](Msgs& m) { m[0].frame_count = 0; }, "frame_count is 0"},
      {"incomplete", [](Msgs& m) { m.pop_back(); }, "incomplete: 2 of 3 frames"},
  };
  for (const Case& c : cases) {
    Msgs bad = messages(c.id);
    c.spoil(bad);
    robot.send_messages(bad);
    const std::string good_id = "good-after-" + c.id;
    robot.send_messages(messages(good_id));
    const auto ack = robot.wait_ack(c.id, {METAROOM_ACK_REJECTED, METAROOM_ACK_STORED},
                                    std::chrono::seconds(15));
    ASSERT_TRUE(ack) << c.id << "\n" << fx.daemon.log_text();
    EXPECT_EQ(ack->status, METAROOM_ACK_REJECTED) << c.id;
    EXPECT_NE(ack->reason.find(c.expected), std::string::npos)
        << c.id << ": '" << ack->reason << "' lacks '" << c.expected << "'";
    const auto good = robot.wait_ack(good_id, {METAROOM_ACK_STORED, METAROOM_ACK_REJECTED},
                                     std::chrono::seconds(15));
    ASSERT_TRUE(good) << good_id;
    EXPECT_EQ(good->status, METAROOM_ACK_STORED) << good_id << ": " << good->reason;
  }
  const std::string log = fx.daemon.log_text();
  for (const Case& c : cases)
    EXPECT_NE(log.find("sweep robot-3/" + c.id + " rejected"), std::string::npos) << c.id;
  fx.daemon.signal(SIGTERM);
  EXPECT_EQ(fx.daemon.wait_exit(std::chrono::seconds(10)), 0);
  auto store = metaroom::storage::Store::open_read_only(fx.daemon.db().string());
  EXPECT_EQ(store.stats().sweeps, static_cast<std::int64_t>(cases.size()));  // only the good ones
  for (const Case& c : cases) EXPECT_FALSE(store.find_sweep("robot-3", c.id)) << c.id;
}

TEST(DaemonIntegration, NotifiesSystemdPingsTheWatchdogAndReloadsTheLogLevelOnSighup) {
  Fixture fx("systemd", "[log]\nlevel = \"info\"\n");
  fx.daemon.start(/*watchdog_usec=*/600000);
  ASSERT_TRUE(fx.daemon.wait_notify("READY=1", std::chrono::seconds(20))) << fx.daemon.log_text();
  EXPECT_TRUE(fx.daemon.wait_notify("WATCHDOG=1", std::chrono::seconds(3)))
      << fx.daemon.notifications();
  std::ofstream(fx.daemon.config(), std::ios::app) << "";
  {
    // Change the level in the file, then SIGHUP.
    std::ifstream in(fx.daemon.config());
    std::stringstream s;
    s << in.rdbuf();
    std::string text = s.str();
    text.replace(text.find("level = \"info\""), 14, "level = \"debug\"");
    std::ofstream(fx.daemon.config()) << text;
  }
  fx.daemon.signal(SIGHUP);
  EXPECT_TRUE(fx.daemon.wait_notify("RELOADING=1", std::chrono::seconds(5)));
  for (int i = 0; i < 100 && fx.daemon.log_text().find("log.level = debug") == std::string::npos;
       ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(fx.daemon.log_text().find("SIGHUP: reloaded"), std::string::npos)
      << fx.daemon.log_text();
  fx.daemon.signal(SIGINT);
  EXPECT_EQ(fx.daemon.wait_exit(std::chrono::seconds(6)), 0) << fx.daemon.log_text();
  EXPECT_TRUE(fx.daemon.wait_notify("STOPPING=1", std::chrono::seconds(1)));
}

}  // namespace
