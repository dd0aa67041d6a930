// The query service's read model (client/read_model.hpp) answers exactly what the SQL path
// answers: the engine with the model and the engine without it give the same bytes for every
// track's trajectory and object pages by track, room, room + class (+ kind, time range), with
// paging limits, unknown ids, and rows written after the model was loaded.

#include "client/read_model.hpp"
#include "client/query_engine.hpp"
#include "storage/store.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace metaroom;
using nlohmann::json;

namespace {

constexpr std::int64_t kT0 = 1796112000LL * 1000000000LL, kMinute = 60LL * 1000000000LL;
constexpr int kRooms = 3, kObsPerRoom = 12, kObjectsPerObs = 8;

/// One observation of `room` with kObjectsPerObs objects; object k continues track_ids[k] when
/// given (else a new track), except every fifth, left without a track.
storage::ObservationCommit make_commit(std::mt19937& rng, storage::Id room, std::int64_t t,
                                       const std::vector<storage::Id>& track_ids) {
  storage::ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = t;
  std::uniform_real_distribution<double> u(0.0, 5.0), angle(-3.0, 3.0);
  const char* kinds[] = {"chair", "box", "person", ""};
  for (int k = 0; k < kObjectsPerObs; ++k) {
    storage::ObjectRecord o;
    // Two objects of one observation share a stamp; some carry their own (stamp order differs
    // from id order for the trajectory).
    o.stamp_ns = k % 3 == 0 ? t + (kObjectsPerObs - k) * 1000 : 0;
    const double x = u(rng), y = u(rng);
    o.centroid = {x, y, 0.3 + 0.1 * k};
    o.box.center = o.centroid;
    o.box.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()));
    o.box.extents = {0.4, 0.3 + 0.01 * k, 0.2};
    o.object_class = static_cast<storage::ObjectClass>(k % 4);
    o.kind = kinds[k % 4];
    o.pickup_probability = u(rng) / 5.0;
    o.class_confidence = 0.5 + u(rng) / 10.0;
    o.match_score = 1.0 / (1.0 + u(rng));
    o.point_count = 10 + k;
    c.objects.push_back(o);
    if (k % 5 == 4) continue;  // no track
    storage::TrackUpdate tu;
    tu.track.id = track_ids.empty() ? 0 : track_ids[static_cast<std::size_t>(k)];
    tu.track.room_id = room;
    tu.track.object_class = o.object_class;
    tu.track.kind = o.kind;
    tu.track.first_seen_ns = kT0;
    tu.track.last_seen_ns = t;
    tu.track.times_seen = static_cast<int>(t / kMinute % 1000);
    tu.object_indices = {static_cast<std::size_t>(k)};
    c.tracks.push_back(tu);
  }
  return c;
}

class ReadModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("read_model_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "store.db").string();
    writer_.emplace(storage::Store::open(path_));
    for (int r = 0; r < kRooms; ++r) {
      const auto room = writer_->ensure_room("room" + std::to_string(r), "", kT0);
      rooms_.push_back(room);
      std::vector<storage::Id> tracks;
      for (int o = 0; o < kObsPerRoom; ++o) {
        const auto res = writer_->commit_observation(
            make_commit(rng_, room, kT0 + (r * kObsPerRoom + o) * kMinute, tracks));
        if (o == 0) {
          // Track k of the first observation, in object order (objects without a track skip).
          tracks.assign(kObjectsPerObs, 0);
          std::size_t t = 0;
          for (int k = 0; k < kObjectsPerObs; ++k)
            if (k % 5 != 4) tracks[static_cast<std::size_t>(k)] = res.track_ids[t++];
        }
      }
    }
    sql_store_.emplace(storage::Store::open_read_only(path_));
    model_store_.emplace(storage::Store::open_read_only(path_));
    model_.emplace(*model_store_);
    sql_.emplace(*sql_store_);
    with_model_.emplace(*model_store_);
    with_model_->use_read_model(&*model_);
  }
  void TearDown() override {
    with_model_.reset();
    sql_.reset();
    model_.reset();
    model_store_.reset();
    sql_store_.reset();
    writer_.reset();
    fs::remove_all(dir_);
  }

  /// Both engines' text answers (status, error, results) to one query.
  void expect_same(const std::string& kind, const json& params) {
    const auto a = sql_->run_text(kind, params.dump());
    const auto b = with_model_->run_text(kind, params.dump());
    EXPECT_EQ(a.status, b.status) << kind << " " << params.dump();
    EXPECT_EQ(a.error, b.error) << kind << " " << params.dump();
    EXPECT_EQ(a.results_text, b.results_text) << kind << " " << params.dump();
    // The tree path (run) with the model gives the same tree as without.
    const auto ta = sql_->run(kind, params), tb = with_model_->run(kind, params);
    EXPECT_EQ(ta.results, tb.results) << kind << " " << params.dump();
    EXPECT_EQ(ta.error, tb.error);
  }

  std::int64_t tracks() { return sql_store_->stats().tracks; }

  fs::path dir_;
  std::string path_;
  std::mt19937 rng_{5};
  std::vector<storage::Id> rooms_;
  std::optional<storage::Store> writer_, sql_store_, model_store_;
  std::optional<query::ReadModel> model_;
  std::optional<query::QueryEngine> sql_, with_model_;
};

TEST_F(ReadModelTest, EveryTrajectoryIsTheOneTheStoreGives) {
  const auto n = tracks();
  ASSERT_GT(n, 10);
  for (std::int64_t t = 1; t <= n; ++t) expect_same("trajectory", {{"track", t}});
  // The trajectory really has points in stamp order (some objects carry an earlier own stamp).
  const auto r = with_model_->run("trajectory", json{{"track", 1}});
  ASSERT_EQ(r.status, query::Status::ok);
  EXPECT_EQ(r.results["count"], kObsPerRoom);
}

TEST_F(ReadModelTest, ObjectPagesByTrackRoomAndClassAreTheStoresWithEveryLimit) {
  const char* classes[] = {"static", "semi_dynamic", "dynamic", "unknown"};
  for (int limit : {1, 3, 7, 100}) {
    for (std::int64_t t = 1; t <= tracks(); t += 3)
      expect_same("objects", {{"track", t}, {"limit", limit}});
    for (int r = 0; r < kRooms; ++r) {
      const std::string room = "room" + std::to_string(r);
      expect_same("objects", {{"room", room}, {"limit", limit}});
      for (const char* c : classes) {
        expect_same("objects", {{"room", room}, {"class", c}, {"limit", limit}});
        expect_same("objects", {{"room", room}, {"class", c}, {"kind", "chair"}, {"limit", limit}});
      }
      expect_same("objects", {{"room", room}, {"kind", "box"}, {"limit", limit}});
      expect_same("objects", {{"room", room}, {"kind", "no such kind"}, {"limit", limit}});
      expect_same("objects", {{"room", room},
                              {"since_ns", kT0 + (r * kObsPerRoom + 3) * kMinute},
                              {"until_ns", kT0 + (r * kObsPerRoom + 7) * kMinute},
                              {"limit", limit}});
      expect_same("objects", {{"room", room}, {"track", 2}, {"limit", limit}});
    }
  }
}

TEST_F(ReadModelTest, PagingWalksTheSameRowsAsTheStore) {
  for (const json& base :
       {json{{"room", "room1"}, {"class", "dynamic"}, {"limit", 2}},
        json{{"track", 4}, {"limit", 5}}, json{{"room", "room2"}, {"limit", 9}}}) {
    json p = base;
    int pages = 0;
    for (;; ++pages) {
      expect_same("objects", p);
      const auto r = with_model_->run("objects", p);
      ASSERT_EQ(r.status, query::Status::ok) << r.error;
      if (r.results["next_after_id"].is_null()) break;
      p["after_id"] = r.results["next_after_id"];
      ASSERT_LT(pages, 1000);
    }
    EXPECT_GT(pages, 0) << base.dump();
  }
}

TEST_F(ReadModelTest, UnknownIdsAndBadParametersGetTheStoresErrors) {
  expect_same("trajectory", {{"track", 999999}});
  expect_same("trajectory", {{"track", 0}});
  expect_same("trajectory", {{"track", "x"}});
  expect_same("objects", {{"track", 999999}});
  expect_same("objects", {{"room", "nowhere"}});
  expect_same("objects", {{"room", "room0"}, {"class", "furniture"}});
  expect_same("objects", {{"room", "room0"}, {"limit", 0}});
  expect_same("objects", {{"room", "room0"}, {"after_id", -1}});
  expect_same("objects", {{"room", "room0"}, {"since_ns", 5}, {"until_ns", 4}});
  const auto r = with_model_->run("objects", json{{"room", "nowhere"}});
  EXPECT_EQ(r.status, query::Status::not_found);
  EXPECT_EQ(r.error, "unknown room \"nowhere\"");
}

TEST_F(ReadModelTest, AFilterTheModelDoesNotIndexIsLeftToTheStore) {
  std::vector<storage::ObjectRecord> rows;
  storage::ObjectQuery q;
  q.room_id = rooms_[0];
  q.observation_id = 1;
  EXPECT_FALSE(model_->objects(q, rows));
  q.observation_id = 0;
  q.with_points = true;
  EXPECT_FALSE(model_->objects(q, rows));
  q.with_points = false;
  EXPECT_TRUE(model_->objects(q, rows));
  EXPECT_EQ(rows.size(), static_cast<std::size_t>(kObsPerRoom * kObjectsPerObs));
  expect_same("objects", {{"room", "room0"}, {"observation", 1}});
}

TEST_F(ReadModelTest, RowsWrittenAfterTheLoadAppearAfterARefresh) {
  const auto before = model_->stats();
  EXPECT_EQ(before.objects, static_cast<std::size_t>(kRooms * kObsPerRoom * kObjectsPerObs));
  // A new room and an observation in it with new tracks, and one continuing room0's tracks 1-8.
  const auto room = writer_->ensure_room("late", "", kT0);
  const auto fresh = writer_->commit_observation(make_commit(rng_, room, kT0 + 900 * kMinute, {}));
  std::vector<storage::Id> continued(kObjectsPerObs, 0);
  for (int k = 0; k < kObjectsPerObs; ++k) continued[static_cast<std::size_t>(k)] = k + 1;
  const auto more =
      writer_->commit_observation(make_commit(rng_, rooms_[0], kT0 + 901 * kMinute, continued));
  const storage::Id late_track = fresh.track_ids.front();

  // Not refreshed yet: what the model does not know (room, track) comes from the store, so
  // those answers are already the store's; room0's page lags by the one commit.
  expect_same("objects", {{"room", "late"}});
  expect_same("trajectory", {{"track", late_track}});
  expect_same("objects", {{"track", late_track}});
  const auto lag = with_model_->run("objects", json{{"room", "room0"}, {"limit", 10000}});
  EXPECT_EQ(lag.results["count"], kObsPerRoom * kObjectsPerObs);
  const auto lag_t = with_model_->run("trajectory", json{{"track", 1}});
  EXPECT_EQ(lag_t.results["count"], kObsPerRoom);  // the model's, one point behind the store
  EXPECT_EQ(sql_->run("trajectory", json{{"track", 1}}).results["count"], kObsPerRoom + 1);

  model_->refresh(*writer_, more.track_ids);
  model_->refresh(*writer_, fresh.track_ids);  // the second one finds no new object: tracks only
  const auto after = model_->stats();
  EXPECT_EQ(after.objects, before.objects + 2 * kObjectsPerObs);
  EXPECT_EQ(after.rooms, before.rooms + 1);
  EXPECT_EQ(after.last_object_id, more.object_ids.back());
  storage::Id id = 0;
  EXPECT_TRUE(model_->room_id("late", id));
  EXPECT_EQ(id, room);
  expect_same("objects", {{"room", "late"}});
  expect_same("objects", {{"room", "room0"}, {"limit", 10000}});
  expect_same("objects", {{"room", "room0"}, {"class", "dynamic"}, {"after_id", 20}});
  for (std::int64_t t = 1; t <= tracks(); ++t) {
    expect_same("trajectory", {{"track", t}});
    expect_same("objects", {{"track", t}, {"limit", 3}});
  }
  storage::TrackRecord t;
  ASSERT_TRUE(model_->track(1, t));
  EXPECT_EQ(t.last_seen_ns, kT0 + 901 * kMinute);  // the continued track's row was re-read
}

TEST_F(ReadModelTest, TracksClosedWithoutNamingThemAreReReadWhole) {
  EXPECT_GT(writer_->close_open_tracks(0), 0);
  model_->refresh_all_tracks(*writer_);
  storage::TrackRecord t;
  ASSERT_TRUE(model_->track(2, t));
  EXPECT_EQ(t.state, storage::TrackState::closed);
  for (std::int64_t id = 1; id <= tracks(); id += 5) expect_same("trajectory", {{"track", id}});
}

}  // namespace
