// metaroomctl driven as a user would: every subcommand against --db on a real SQLite store built
// with the Store API (tests/query_fixture.hpp), the same subcommands over DDS against the query
// service on a private domain and against a real metaroomd process (DDS domain 65), the errors
// with their exit codes, golden --json outputs, and the pictures decoded back with stb_image.

#include "daemon/query_service.hpp"
#include "daemon_test_support.hpp"
#include "query_fixture.hpp"
#include "sim/sweep_dir.hpp"
#include "storage/store.hpp"

#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <poll.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;
using namespace metaroom;

namespace {

struct CtlRun {
  int code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Ctl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::temp_directory_path() / ("metaroomctl_test_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    qtest::build_query_fixture(db());
  }
  static void TearDownTestSuite() {
    // METAROOM_DOCS_IMAGES=DIR keeps the example pictures (docs/images/ in the repository).
    if (const char* docs = std::getenv("METAROOM_DOCS_IMAGES")) {
      fs::copy_file(*dir_ / "kitchen.png", fs::path(docs) / "render_kitchen.png",
                    fs::copy_options::overwrite_existing);
      fs::copy_file(*dir_ / "conv.png", fs::path(docs) / "convergence_kitchen.png",
                    fs::copy_options::overwrite_existing);
      fs::copy_file(*dir_ / "conv.svg", fs::path(docs) / "convergence_kitchen.svg",
                    fs::copy_options::overwrite_existing);
    }
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string db() { return (*dir_ / "store.db").string(); }
  static std::string file(const std::string& name) { return (*dir_ / name).string(); }

  /// Runs metaroomctl with `args` (shell words), capturing stdout, stderr and the exit code.
  static CtlRun ctl(const std::string& args) {
    const std::string out = file("stdout"), err = file("stderr");
    const std::string cmd = std::string(METAROOMCTL_PATH) + " " + args + " >" + out + " 2>" + err;
    const int st = std::system(cmd.c_str());
    CtlRun r;
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }
  static CtlRun db_ctl(const std::string& args) { return ctl("--db " + db() + " " + args); }
  /// Runs metaroomctl with stdout and stderr on a pseudo-terminal (as a person at a shell), and
  /// returns what the terminal received (`out`, both streams interleaved) and the exit code.
  static CtlRun tty_ctl(const std::string& args) {
    CtlRun r;
    int master = -1;
    const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
    if (pid < 0) return r;
    if (pid == 0) {
      const std::string cmd = std::string(METAROOMCTL_PATH) + " " + args;
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    char buf[4096];
    for (;;) {  // until the child closes the terminal (EIO on Linux) or 120 s pass
      pollfd p{master, POLLIN, 0};
      if (poll(&p, 1, 120000) <= 0) break;
      const ssize_t n = read(master, buf, sizeof buf);
      if (n <= 0) break;
      r.out.append(buf, static_cast<std::size_t>(n));
    }
    int st = 0;
    waitpid(pid, &st, 0);
    close(master);
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
  }
  static json db_json(const std::string& args) {
    const CtlRun r = db_ctl("--json " + args);
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    return json::parse(r.out);
  }

  static fs::path* dir_;
};
fs::path* Ctl::dir_ = nullptr;

TEST_F(Ctl, ListingsOverDbMatchTheStore) {
  auto store = storage::Store::open_read_only(db());
  const auto kitchen = *store.room("kitchen");

  const json rooms = db_json("rooms");
  ASSERT_EQ(rooms["rooms"].size(), store.rooms().size());
  EXPECT_EQ(rooms["rooms"][0]["waypoint"], "kitchen");
  EXPECT_EQ(rooms["rooms"][0]["versions"], store.latest_version(kitchen.id)->version);

  const json history = db_json("history kitchen");
  const auto versions = store.history(kitchen.id);
  ASSERT_EQ(history["versions"].size(), versions.size());
  for (std::size_t i = 0; i < versions.size(); ++i) {
    EXPECT_EQ(history["versions"][i]["points_added"], versions[i].points_added);
    EXPECT_EQ(history["versions"][i]["points_removed"], versions[i].points_removed);
    EXPECT_EQ(history["versions"][i]["points"], versions[i].point_count);
  }

  const json obs = db_json("observations kitchen");
  EXPECT_EQ(obs["observations"].size(), store.observations(kitchen.id).size());
  // --since / --until with ISO 8601: only the middle observation.
  const json mid =
      db_json("observations kitchen --since 2026-12-01T09:30:00Z --until 2026-12-01T10:30:00Z");
  ASSERT_EQ(mid["observations"].size(), 1u);
  EXPECT_EQ(mid["observations"][0]["stamp_ns"], qtest::kQueryT0 + 2 * qtest::kHour);

  storage::ObjectQuery all;
  all.room_id = kitchen.id;
  const auto objects = store.objects(all);
  const json objs = db_json("objects kitchen");
  ASSERT_EQ(objs["objects"].size(), objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(objs["objects"][i]["id"], objects[i].id);
    EXPECT_NEAR(objs["objects"][i]["centroid"][0].get<double>(), objects[i].centroid.x(), 1e-9);
  }
  const json chairs = db_json("objects kitchen --class semi_dynamic --kind chair");
  EXPECT_EQ(chairs["objects"].size(), 3u);
  for (const auto& o : chairs["objects"]) EXPECT_EQ(o["kind"], "chair");
  const json dyn = db_json("objects kitchen --class dynamic");
  EXPECT_EQ(dyn["objects"].size(), 2u);
  // Paging: two at a time walks every object once.
  std::vector<std::int64_t> ids;
  std::int64_t after = 0;
  for (int guard = 0; guard < 10; ++guard) {
    const json page = db_json("objects kitchen --limit 2 --after-id " + std::to_string(after));
    for (const auto& o : page["objects"]) ids.push_back(o["id"]);
    if (page["next_after_id"].is_null()) break;
    after = page["next_after_id"];
  }
  ASSERT_EQ(ids.size(), objects.size());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], objects[i].id);

  const auto tracks = store.tracks(kitchen.id);
  const json tr = db_json("tracks kitchen");
  ASSERT_EQ(tr["tracks"].size(), tracks.size());
  const json traj = db_json("trajectory " + std::to_string(tracks.front().id));
  const auto points = store.trajectory(tracks.front().id);
  ASSERT_EQ(traj["points"].size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    EXPECT_NEAR(traj["points"][i]["centroid"][1].get<double>(), points[i].centroid.y(), 1e-9);

  const json anomalies = db_json("anomalies --room kitchen");
  ASSERT_EQ(anomalies["anomalies"].size(), 1u);
  EXPECT_EQ(anomalies["anomalies"][0]["kind"], "unexpected_object");
  EXPECT_EQ(anomalies["anomalies"][0]["evidence"]["likelihood"], 0.1);

  const json status = db_json("status");
  const auto stats = store.stats();
  EXPECT_EQ(status["objects"], stats.objects);
  EXPECT_EQ(status["observations"], stats.observations);
  EXPECT_TRUE(status["daemon"].is_null());
}

/// Checks a change report's navigation goal against the fixture's geometry: a 4 x 3 m kitchen
/// with walls along y = 0 and x = 0 (the x = 0 wall only up to y = 1.5 from version 3), a table
/// top at 0.75 m over [2, 3] x [2, 2.5], the robot at (2, 1.5); defaults: 0.5 m standoff, 0.3 m
/// robot radius, 5 cm cells.
void expect_goal_in_the_open(const json& object) {
  ASSERT_TRUE(object.contains("goal")) << object.dump();
  const json& g = object["goal"];
  ASSERT_TRUE(g["found"].get<bool>()) << g.dump();
  const double gx = g["position"][0].get<double>(), gy = g["position"][1].get<double>();
  const double cx = object["box"]["center"][0].get<double>(),
               cy = object["box"]["center"][1].get<double>();
  // Facing the object's centre.
  EXPECT_NEAR(g["yaw"].get<double>(), std::atan2(cy - gy, cx - gx), 1e-9);
  // At the standoff (or one of the wider rings) from the box edge: the centre distance exceeds
  // it by at most the box's half diagonal and at least its half width.
  const double half = object["box"]["extents"][0].get<double>() / 2;
  const double standoff = g["standoff"].get<double>();
  EXPECT_TRUE(standoff == 0.5 || standoff == 0.75 || standoff == 1.0) << standoff;
  const double d = std::hypot(gx - cx, gy - cy);
  EXPECT_GE(d, standoff + half - 1e-9);
  EXPECT_LE(d, standoff + half * std::sqrt(2.0) + 1e-9);
  // Inside the room, a robot radius (less one cell) off the walls, not under the table.
  EXPECT_GT(gx, 0.3 - 0.05);
  EXPECT_GT(gy, 0.3 - 0.05);
  EXPECT_LT(gx, 4.0);
  EXPECT_LT(gy, 3.0);
  EXPECT_FALSE(gx > 2.0 - 0.3 && gx < 3.0 + 0.3 && gy > 2.0 - 0.3 && gy < 2.5 + 0.3) << g.dump();
  // A path from the robot at least as long as the straight line.
  EXPECT_GE(g["path_length"].get<double>(), std::hypot(gx - 2.0, gy - 1.5) - 0.1);
}

TEST_F(Ctl, ChangesReportMovedNewAndGoneObjects) {
  // Observation 1 -> 2: the chair moved 0.54 m, the person is gone.
  const json a = db_json("changes kitchen --from 1 --to 2");
  ASSERT_EQ(a["moved"].size(), 1u);
  EXPECT_EQ(a["moved"][0]["kind"], "chair");
  EXPECT_NEAR(a["moved"][0]["distance"].get<double>(), std::hypot(0.5, 0.2), 1e-9);
  ASSERT_EQ(a["gone"].size(), 1u);
  EXPECT_EQ(a["gone"][0]["kind"], "person");
  EXPECT_TRUE(a["new"].empty());
  // Default: the last two observations (2 -> 3): the chair stayed, a box is new.
  const json b = db_json("changes kitchen");
  EXPECT_EQ(b["from"]["id"], 2);
  EXPECT_EQ(b["to"]["id"], 3);
  ASSERT_EQ(b["unchanged"].size(), 1u);
  ASSERT_EQ(b["new"].size(), 1u);
  EXPECT_EQ(b["new"][0]["kind"], "box");

  // Navigation goals for the moved chair and the new box, planned from the robot's position at
  // the later observation over the meta-room in force then; none for unchanged or gone objects.
  EXPECT_EQ(a["navigation"]["robot"], json::array({2.0, 1.5}));
  EXPECT_EQ(a["navigation"]["metaroom_version"], 2);
  EXPECT_EQ(b["navigation"]["metaroom_version"], 3);
  EXPECT_NEAR(a["navigation"]["floor_z"].get<double>(), 0.0, 1e-6);
  expect_goal_in_the_open(a["moved"][0]);
  expect_goal_in_the_open(b["new"][0]);
  EXPECT_FALSE(a["gone"][0].contains("goal"));
  EXPECT_FALSE(b["unchanged"][0].contains("goal"));
  // The table shows them too.
  const CtlRun table = db_ctl("changes kitchen --from 1 --to 2");
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("GOAL"), std::string::npos) << table.out;
  char where[64];
  std::snprintf(where, sizeof where, "%.3f, %.3f",
                a["moved"][0]["goal"]["position"][0].get<double>(),
                a["moved"][0]["goal"]["position"][1].get<double>());
  EXPECT_NE(table.out.find(where), std::string::npos) << where << "\n" << table.out;
}

TEST_F(Ctl, JsonOutputMatchesGoldenFiles) {
  // Regenerate with METAROOM_UPDATE_GOLDEN=1 after an intended change, and review the diff.
  const std::string golden_dir = std::string(METAROOM_SOURCE_DIR) + "/tests/golden/metaroomctl/";
  const bool update = std::getenv("METAROOM_UPDATE_GOLDEN") != nullptr;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"rooms", "rooms"},
      {"history", "history kitchen"},
      {"observations", "observations kitchen"},
      {"objects", "objects kitchen --class semi_dynamic"},
      {"tracks", "tracks kitchen"},
      {"trajectory", "trajectory 1"},
      {"changes", "changes kitchen --from 1 --to 2"},
      {"anomalies", "anomalies"},
  };
  // The subcommands that write a file or report the store: their output names the file (in
  // this run's temporary directory: compared by file name) and the store's size in bytes
  // (SQLite's page allocation: checked to be positive, not compared).
  const std::vector<std::pair<std::string, std::string>> file_cases = {
      {"status", "status"},
      {"export_metaroom", "export metaroom kitchen --version 2 " + file("g.pcd")},
      {"export_metaroom_at", "export metaroom kitchen --at 2026-12-01T10:30:00Z " + file("g.ply")},
      {"export_observation", "export observation 2 " + file("g.ply")},
      {"export_object", "export object 1 " + file("g.pcd")},
      {"render", "render kitchen " + file("g.png")},
      {"render_version", "render kitchen --version 1 --observation 2 " + file("g.png")},
      {"plot_png", "plot convergence kitchen " + file("g.png")},
      {"plot_svg", "plot convergence kitchen " + file("g.svg")},
  };
  std::vector<std::pair<std::string, std::string>> all = cases;
  all.insert(all.end(), file_cases.begin(), file_cases.end());
  for (const auto& [name, args] : all) {
    CtlRun r = db_ctl("--json " + args);
    ASSERT_EQ(r.code, 0) << args << ": " << r.err;
    // Room timestamps are set from the fixture's constants, so the whole output is stable.
    json got = json::parse(r.out);
    if (got.contains("file")) {
      ASSERT_TRUE(fs::exists(got["file"].get<std::string>())) << args;
      got["file"] = fs::path(got["file"].get<std::string>()).filename().string();
    }
    if (got.contains("store_bytes")) {
      EXPECT_GT(got["store_bytes"].get<std::int64_t>(), 0) << args;
      got.erase("store_bytes");
    }
    const std::string path = golden_dir + name + ".json";
    if (update) {
      std::ofstream(path) << got.dump(2) << '\n';
      continue;
    }
    ASSERT_TRUE(fs::exists(path)) << path;
    EXPECT_EQ(got, json::parse(slurp(path))) << args;
  }
}

TEST_F(Ctl, TablesHaveAHeaderAndOneLinePerRow) {
  const CtlRun r = db_ctl("objects kitchen");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("ID", 0), 0u) << header;
  EXPECT_NE(header.find("CLASS"), std::string::npos);
  int rows = 0;
  for (std::string l; std::getline(lines, l);) rows += l.empty() ? 0 : 1;
  EXPECT_EQ(rows, 5);
  const CtlRun none = db_ctl("tracks office");
  ASSERT_EQ(none.code, 0);
  EXPECT_EQ(none.out, "(none)\n");
}

// Relative time arguments (`2h`, `yesterday`, `today`, `now`, `3d`) are counted back from the
// clock when metaroomctl runs, through every option that takes a time: on a copy of the fixture
// with a room whose observations, objects and anomalies lie at known distances before now and
// on either side of yesterday's midnight (UTC), each argument selects exactly the rows the
// test's own arithmetic says. (A run that straddles midnight UTC or takes over 20 minutes
// could differ; the rows sit 20 minutes or more from every boundary.)
TEST_F(Ctl, RelativeTimesAreCountedBackFromNowThroughTheCli) {
  const std::string path = file("relative.db");
  fs::copy_file(db(), path, fs::copy_options::overwrite_existing);
  const std::int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  constexpr std::int64_t kDay = 24 * qtest::kHour, kMin = qtest::kHour / 60;
  const std::int64_t today = now - now % kDay, yesterday = today - kDay;
  // Stamps, oldest first: 3 days back; yesterday's midnight -/+ 30 min; 3 h and 1 h back.
  const std::vector<std::int64_t> stamps = {now - 3 * kDay - qtest::kHour, yesterday - 30 * kMin,
                                            yesterday + 30 * kMin, now - 3 * qtest::kHour,
                                            now - qtest::kHour};
  {
    auto store = storage::Store::open(path);
    const auto lab = store.ensure_room("lab", "", stamps.front());
    for (const std::int64_t t : stamps) {
      storage::ObservationCommit c;
      c.observation.room_id = lab;
      c.observation.stamp_ns = t;
      c.observation.cloud = qtest::grid(0, 1, 0, 1, 0, 0, 0.1, 0x808080u);
      c.objects.push_back(
          qtest::make_object(0.5, 0.5, 0.2, storage::ObjectClass::dynamic, "box", t));
      storage::TrackUpdate tu;
      tu.track.room_id = lab;
      tu.track.object_class = storage::ObjectClass::dynamic;
      tu.track.kind = "box";
      tu.track.first_seen_ns = tu.track.last_seen_ns = t;
      tu.track.times_seen = 1;
      tu.object_indices = {0};
      c.tracks.push_back(tu);
      storage::AnomalyRecord a;
      a.room_id = lab;
      a.kind = storage::AnomalyKind::unexpected_object;
      a.stamp_ns = t;
      a.score = 0.5;
      a.description = "box";
      a.evidence = "{}";
      c.anomalies.push_back(a);
      c.anomaly_object_index.push_back(0);
      store.commit_observation(c);
    }
  }
  // The stamps an interval [since, until) keeps (until 0: open).
  auto expected = [&](std::int64_t since, std::int64_t until) {
    std::vector<std::int64_t> out;
    for (const std::int64_t t : stamps)
      if (t >= since && (until == 0 || t < until)) out.push_back(t);
    return out;
  };
  auto got = [&](const std::string& args, const char* key) {
    const CtlRun r = ctl("--db " + path + " --json " + args);
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    std::vector<std::int64_t> out;
    if (r.code != 0) return out;
    const json j = json::parse(r.out);  // kept: a range-for over a temporary's member dangles
    for (const auto& row : j[key]) out.push_back(row["stamp_ns"]);
    return out;
  };
  struct Case {
    std::string since, until;
    std::int64_t since_ns, until_ns;
  };
  const std::vector<Case> cases = {
      {"2h", "", now - 2 * qtest::kHour, 0},
      {"4h", "", now - 4 * qtest::kHour, 0},
      {"yesterday", "", yesterday, 0},
      {"yesterday", "today", yesterday, today},
      {"3d", "2h", now - 3 * kDay, now - 2 * qtest::kHour},
      {"1w", "now", now - 7 * kDay, now},
      {"", "yesterday", 0, yesterday},
      {"200m", "", now - 200 * kMin, 0},
      {"7200s", "30m", now - 2 * qtest::kHour, now - 30 * kMin},
  };
  for (const Case& c : cases) {
    std::string opts;
    if (!c.since.empty()) opts += " --since " + c.since;
    if (!c.until.empty()) opts += " --until " + c.until;
    const auto want = expected(c.since_ns, c.until_ns);
    EXPECT_EQ(got("observations lab" + opts, "observations"), want) << opts;
    EXPECT_EQ(got("objects lab" + opts, "objects"), want) << opts;
    EXPECT_EQ(got("anomalies --room lab" + opts, "anomalies"), want) << opts;
  }
  // export --at with a relative time: the fixture's kitchen versions are all weeks old, so "1h"
  // gives the latest (3); a time before the first version is an error naming it.
  const CtlRun at =
      ctl("--db " + path + " --json export metaroom kitchen --at 1h " + file("r.pcd"));
  ASSERT_EQ(at.code, 0) << at.err;
  EXPECT_EQ(json::parse(at.out)["version"]["version"], 3);
  EXPECT_EQ(ctl("--db " + path + " export metaroom kitchen --at 100w " + file("r.pcd")).code, 66);
  // A relative form that is not one is a usage error naming it.
  const CtlRun bad = ctl("--db " + path + " observations lab --since 2 hours");
  EXPECT_EQ(bad.code, 64);
  const CtlRun bad2 = ctl("--db " + path + " objects lab --until 5y");
  EXPECT_EQ(bad2.code, 64);
  EXPECT_NE(bad2.err.find("5y"), std::string::npos) << bad2.err;
}

// Long work shows a progress bar on a terminal and nothing on a pipe: render asks for every
// track's trajectory (one query each) behind "render: trajectories [i/n]".
TEST_F(Ctl, RenderShowsAProgressBarOnATerminalOnly) {
  const CtlRun tty = tty_ctl("--db " + db() + " render kitchen " + file("tty.png"));
  ASSERT_EQ(tty.code, 0) << tty.out;
  // The fixture's kitchen has three tracks (chair, person, box): three steps, the last full.
  EXPECT_NE(tty.out.find("\rrender: trajectories [1/3] "), std::string::npos) << tty.out;
  EXPECT_NE(tty.out.find("\rrender: trajectories [3/3] ####################\x1b[K"),
            std::string::npos)
      << tty.out;
  EXPECT_NE(tty.out.find("wrote " + file("tty.png")), std::string::npos) << tty.out;
  // The same picture as without a terminal, and on a pipe no control characters at all.
  const CtlRun pipe = db_ctl("render kitchen " + file("pipe.png"));
  ASSERT_EQ(pipe.code, 0) << pipe.err;
  EXPECT_EQ(slurp(file("tty.png")), slurp(file("pipe.png")));
  EXPECT_EQ(pipe.err, "");
  EXPECT_EQ(pipe.out.find('\r'), std::string::npos);
  EXPECT_EQ(pipe.out.find('\x1b'), std::string::npos);
}

TEST_F(Ctl, ErrorsNameWhatIsWrongAndHaveTheirExitCodes) {
  struct Case {
    std::string args;
    int code;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"--db " + db() + " history attic", 66, "unknown room \"attic\""},
      {"--db " + db() + " trajectory 999", 66, "unknown track 999"},
      {"--db " + db() + " export object 999 " + file("x.pcd"), 66, "unknown object 999"},
      {"--db " + db() + " export observation 77 " + file("x.ply"), 66, "unknown observation 77"},
      {"--db " + db() + " export metaroom kitchen --version 9 " + file("x.pcd"), 66,
       "no version 9"},
      {"--db " + db() + " export metaroom kitchen " + file("x.xyz"), 64, ".pcd or .ply"},
      {"--db " + db() + " objects kitchen --class furniture", 65, "unknown class \"furniture\""},
      {"--db " + db() + " objects kitchen --limit 0", 65, "limit"},
      {"--db " + db() + " observations kitchen --since lastweek", 64, "lastweek"},
      {"--db " + db() + " changes office", 66, "no observations"},
      {"--db " + db() + " render office " + file("o.png"), 66, "no meta-room version"},
      {"--db " + db() + " render kitchen " + file("o.jpg"), 64, ".png"},
      {"--db " + db() + " label 999 pickup", 66, "unknown object 999"},
      {"--db " + db() + " label 1 maybe", 64, "maybe"},
      {"--domain 219 --timeout 0.3 label 1 pickup", 69, "no metaroomd"},
      {"--db " + file("missing.db") + " rooms", 66, "does not exist"},
      {"--db " + db() + " frobnicate", 64, "subcommand"},
      {"--db " + db() + " publish " + dir_->string(), 64, "--db does not apply"},
      {"--domain 219 --timeout 0.3 rooms", 69, "no metaroomd"},
  };
  for (const auto& c : cases) {
    const CtlRun r = ctl(c.args);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\nstderr: " << r.err;
  }
  // A file that is not a metaroom store.
  std::ofstream(file("junk.db")) << "not a database at all, not even close to one";
  const CtlRun junk = ctl("--db " + file("junk.db") + " rooms");
  EXPECT_NE(junk.code, 0);
  EXPECT_FALSE(junk.err.empty());
}

TEST_F(Ctl, EverySubcommandHasHelp) {
  for (const std::string sub :
       {"status", "rooms", "history", "observations", "objects", "tracks", "trajectory", "changes",
        "anomalies", "export", "export metaroom", "export observation", "export object", "label",
        "publish", "render", "plot", "plot convergence"}) {
    const CtlRun r = ctl(sub + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub << ": " << r.out;
  }
}

TEST_F(Ctl, ReadingNeverChangesTheDatabase) {
  const std::string before = slurp(db());
  for (const char* args :
       {"rooms", "history kitchen", "objects kitchen", "status", "changes kitchen"})
    ASSERT_EQ(db_ctl(args).code, 0) << args;
  EXPECT_EQ(slurp(db()), before);
  EXPECT_FALSE(fs::exists(db() + "-journal"));
}

TEST_F(Ctl, ExportWritesEveryPointAsPcdAndPly) {
  auto store = storage::Store::open_read_only(db());
  const auto kitchen = *store.room("kitchen");
  const auto v1 = store.read_version(kitchen.id, 1);
  ASSERT_EQ(db_ctl("export metaroom kitchen --version 1 " + file("v1.pcd")).code, 0);
  const std::string pcd = slurp(file("v1.pcd"));
  EXPECT_NE(pcd.find("POINTS " + std::to_string(v1.size()) + "\n"), std::string::npos);
  const auto header_end = pcd.find("DATA binary\n") + 12;
  EXPECT_EQ(pcd.size() - header_end, v1.size() * 16);
  // The first point is the store's first point (both in the codec's order).
  float xyz[3];
  std::memcpy(xyz, pcd.data() + header_end, sizeof xyz);
  EXPECT_FLOAT_EQ(xyz[0], v1.xyz[0].x());
  EXPECT_FLOAT_EQ(xyz[2], v1.xyz[0].z());

  // --at a time between versions 2 and 3 gives version 2.
  const json at = db_json("export metaroom kitchen --at 2026-12-01T10:30:00Z " + file("at.ply"));
  EXPECT_EQ(at["version"]["version"], 2);
  const std::string ply = slurp(file("at.ply"));
  const auto v2 = store.read_version(kitchen.id, 2);
  EXPECT_NE(ply.find("element vertex " + std::to_string(v2.size()) + "\n"), std::string::npos);
  EXPECT_EQ(ply.size() - (ply.find("end_header\n") + 11), v2.size() * 15);

  const json obj = db_json("export object 1 " + file("o1.pcd"));
  EXPECT_EQ(obj["points_written"], store.object(1)->cloud.size());
  const json ob = db_json("export observation 2 " + file("obs2.ply"));
  EXPECT_EQ(ob["points_written"], store.observation(2)->cloud.size());
}

TEST_F(Ctl, LabelIsTheOnlyWriteAndIsStored) {
  // On a copy so that the other tests' store stays as built.
  fs::copy_file(db(), file("label.db"), fs::copy_options::overwrite_existing);
  const CtlRun r = ctl("--db " + file("label.db") + " --json label 2 pickup");
  ASSERT_EQ(r.code, 0) << r.err;
  auto store = storage::Store::open_read_only(file("label.db"));
  const auto labels = store.labels(2);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(labels[0].label, "pickup");
  EXPECT_EQ(labels[0].source, "metaroomctl");
  EXPECT_EQ(json::parse(r.out)["label_id"], labels[0].id);
}

TEST_F(Ctl, RenderShowsObjectsInTheirClassColours) {
  const json info = db_json("render kitchen " + file("kitchen.png"));
  int w = 0, h = 0, n = 0;
  unsigned char* px = stbi_load(file("kitchen.png").c_str(), &w, &h, &n, 3);
  ASSERT_NE(px, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, info["width"].get<int>());
  EXPECT_EQ(h, info["height"].get<int>());
  // The size from the fixture's geometry alone: the 4 x 3 m room with 0.2 m margins at 5 mm a
  // pixel (the finest the renderer uses; 4 m over 900 px would be finer) is 880 x 680 map
  // pixels, after a 20 px left margin and a 40 px title band, before a 20 px gap, the 200 px
  // legend and a 50 px foot (the float grid may add one pixel).
  EXPECT_DOUBLE_EQ(info["resolution"].get<double>(), 0.005);
  EXPECT_NEAR(w, 20 + 880 + 20 + 200, 1);
  EXPECT_NEAR(h, 40 + 680 + 50, 1);
  auto pixel = [&](double x, double y) {
    const double u = info["map_left"].get<double>() +
                     (x - info["x_min"].get<double>()) / info["resolution"].get<double>();
    const double v = info["map_top"].get<double>() +
                     (info["y_max"].get<double>() - y) / info["resolution"].get<double>();
    const auto i =
        (static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u)) *
        3;
    return std::array<int, 3>{px[i], px[i + 1], px[i + 2]};
  };
  // Version 3's observation has the chair (semi-dynamic: orange) and the box (dynamic: red).
  EXPECT_EQ(info["observation_id"], 3);
  // The chair's track (three sightings) is drawn as a line in the first track colour; the
  // person's and the box's single sightings are not lines.
  EXPECT_EQ(info["tracks"], 1);
  EXPECT_EQ((pixel(1.1, 1.04)), (std::array<int, 3>{0, 150, 136}));
  EXPECT_EQ((pixel(1.5, 1.2)), (std::array<int, 3>{255, 150, 0}));
  EXPECT_EQ((pixel(3.2, 0.6)), (std::array<int, 3>{230, 30, 30}));
  // The floor is height-shaded (not the white background, not an object colour), and the table
  // top (0.75 m) is lighter than the floor.
  const auto floor = pixel(0.6, 2.6), table = pixel(2.5, 2.25);
  EXPECT_LT(floor[0], 250);
  EXPECT_GT(table[0] + table[1] + table[2], floor[0] + floor[1] + floor[2]);
  stbi_image_free(px);

  // An older version with the objects of observation 1: the person is red at (3.0, 1.0).
  const json old = db_json("render kitchen --version 1 " + file("v1.png"));
  px = stbi_load(file("v1.png").c_str(), &w, &h, &n, 3);
  ASSERT_NE(px, nullptr);
  const auto i = (static_cast<std::size_t>(old["map_top"].get<double>() +
                                           (old["y_max"].get<double>() - 1.0) /
                                               old["resolution"].get<double>()) *
                      w +
                  static_cast<std::size_t>(old["map_left"].get<double>() +
                                           (3.0 - old["x_min"].get<double>()) /
                                               old["resolution"].get<double>())) *
                 3;
  EXPECT_EQ(px[i], 230);
  EXPECT_EQ(px[i + 1], 30);
  stbi_image_free(px);
}

TEST_F(Ctl, ConvergencePlotIsWrittenAsPngAndSvg) {
  ASSERT_EQ(db_ctl("plot convergence kitchen " + file("conv.png")).code, 0);
  int w = 0, h = 0, n = 0;
  unsigned char* px = stbi_load(file("conv.png").c_str(), &w, &h, &n, 3);
  ASSERT_NE(px, nullptr);
  EXPECT_EQ(w, 900);
  EXPECT_EQ(h, 480);
  int green = 0, red = 0;
  for (int k = 0; k < w * h; ++k) {
    const unsigned char* p = px + 3 * k;
    green += p[0] == 46 && p[1] == 160 && p[2] == 67;
    red += p[0] == 214 && p[1] == 39 && p[2] == 40;
  }
  stbi_image_free(px);
  EXPECT_GT(green, 100);  // versions added points
  EXPECT_GT(red, 100);    // version 3 removed some
  ASSERT_EQ(db_ctl("plot convergence kitchen " + file("conv.svg")).code, 0);
  const std::string svg = slurp(file("conv.svg"));
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("fill=\"#2ea043\""), std::string::npos);
}

TEST_F(Ctl, DdsAnswersEqualDbAnswers) {
  constexpr int kDomain = 211;
  dds::Domain domain(kDomain, "");
  daemon::QueryService service(domain, storage::Store::open_read_only(db()), [] {
    return query::DaemonStatus{3, qtest::kQueryT0, 12.5};
  });
  service.start();
  const std::string dds = "--domain " + std::to_string(kDomain) + " --timeout 10 --json ";
  for (const char* args : {"rooms", "history kitchen", "observations kitchen", "objects kitchen",
                           "tracks kitchen", "trajectory 1", "changes kitchen", "anomalies"}) {
    const CtlRun over_dds = ctl(dds + args);
    ASSERT_EQ(over_dds.code, 0) << args << ": " << over_dds.err;
    EXPECT_EQ(json::parse(over_dds.out), db_json(args)) << args;
  }
  const CtlRun st = ctl(dds + "status");
  ASSERT_EQ(st.code, 0) << st.err;
  EXPECT_EQ(json::parse(st.out)["daemon"]["queue_depth"], 3);
  // Clouds travel in chunks and arrive whole.
  ASSERT_EQ(ctl(dds + "export metaroom kitchen " + file("dds.pcd")).code, 0);
  ASSERT_EQ(db_ctl("export metaroom kitchen " + file("db.pcd")).code, 0);
  EXPECT_EQ(slurp(file("dds.pcd")), slurp(file("db.pcd")));
  ASSERT_EQ(ctl(dds + "render kitchen " + file("dds.png")).code, 0);
  ASSERT_EQ(db_ctl("render kitchen " + file("db.png")).code, 0);
  EXPECT_EQ(slurp(file("dds.png")), slurp(file("db.png")));
  // Errors come back over DDS with the same codes and texts.
  const CtlRun bad = ctl(dds + "history attic");
  EXPECT_EQ(bad.code, 66);
  EXPECT_NE(bad.err.find("unknown room \"attic\""), std::string::npos) << bad.err;
  const CtlRun bad_class = ctl(dds + "objects kitchen --class furniture");
  EXPECT_EQ(bad_class.code, 65);
  // This service was not given labels (a read-only deployment): a label is refused, not lost.
  const CtlRun no_label = ctl(dds + "label 1 pickup");
  EXPECT_EQ(no_label.code, 65);
  EXPECT_NE(no_label.err.find("does not take labels"), std::string::npos) << no_label.err;
  service.stop();
  EXPECT_GE(service.served(), 10u);
}

// `label` over DDS: the query service (with labels, as metaroomd runs it) writes the label to
// its store, answering what --db answers; errors have the codes and texts of --db.
TEST_F(Ctl, LabelOverDdsIsWrittenByTheQueryService) {
  constexpr int kDomain = 214;  // 211: DdsAnswersEqualDbAnswers, 212: query_service_test
  fs::copy_file(db(), file("dds_label.db"), fs::copy_options::overwrite_existing);
  fs::copy_file(db(), file("db_label.db"), fs::copy_options::overwrite_existing);
  dds::Domain domain(kDomain, "");
  daemon::QueryServiceOptions options;
  options.labels = true;
  daemon::QueryService service(domain, storage::Store::open_read_only(file("dds_label.db")), {},
                               options);
  service.start();
  const std::string dds = "--domain " + std::to_string(kDomain) + " --timeout 10 ";
  const std::string direct = "--db " + file("db_label.db") + " ";
  const CtlRun a = ctl(dds + "--json label 2 pickup"), b = ctl(direct + "--json label 2 pickup");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(json::parse(a.out), json::parse(b.out));
  const CtlRun t = ctl(dds + "label 3 leave");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_EQ(t.out, "object 3 labelled leave (label 2)\n");
  {
    auto store = storage::Store::open_read_only(file("dds_label.db"));
    const auto labels = store.labels(0);
    ASSERT_EQ(labels.size(), 2u);
    EXPECT_EQ(labels[0].object_id, 2);
    EXPECT_EQ(labels[0].label, "pickup");
    EXPECT_EQ(labels[0].source.rfind("dds:metaroomctl-", 0), 0u) << labels[0].source;
    EXPECT_EQ(labels[1].object_id, 3);
    EXPECT_EQ(labels[1].label, "leave");
    EXPECT_GT(labels[1].created_ns, qtest::kQueryT0);
  }
  for (const std::string args : {"label 999 pickup", "label 0 pickup"}) {
    const CtlRun over = ctl(dds + args), here = ctl(direct + args);
    EXPECT_NE(over.code, 0) << args;
    EXPECT_EQ(over.code, here.code) << args << "\n" << over.err;
    EXPECT_EQ(over.err, here.err) << args;
  }
  EXPECT_EQ(ctl(dds + "label 999 pickup").code, 66);
  EXPECT_NE(ctl(dds + "label 999 pickup").err.find("unknown object 999"), std::string::npos);
  EXPECT_EQ(ctl(dds + "label 1 maybe").code, 64);  // CLI11 refuses it before any request
  service.stop();
  // The refused ones wrote nothing.
  EXPECT_EQ(storage::Store::open_read_only(file("dds_label.db")).labels(0).size(), 2u);
}

// A real metaroomd (its own process, a copy of the fixture store, DDS domain 65 over the embedded
// loopback config) answers metaroomctl: every subcommand prints what --db prints on the daemon's
// live store (JSON and tables), errors have the same exit codes and texts, status carries the
// live daemon's queue depth, uptime and last processed sweep, and a published sweep is
// processed and then visible both ways.
TEST_F(Ctl, ARealDaemonAnswersEverySubcommandAsDbDoes) {
  constexpr int kDomain = 65;
  metaroom::testing::Daemon daemon(METAROOMD_PATH, *dir_ / "daemon", kDomain);
  fs::copy_file(db(), daemon.db(), fs::copy_options::overwrite_existing);
  const auto t_start = std::chrono::steady_clock::now();
  daemon.start();
  ASSERT_TRUE(daemon.wait_notify("READY=1", std::chrono::seconds(30))) << daemon.log_text();
  const std::string dds = "--domain " + std::to_string(kDomain) + " --timeout 10 ";
  const std::string live = "--db " + daemon.db().string() + " ";

  for (const char* args :
       {"rooms", "history kitchen", "history kitchen --limit 1 --after-version 1",
        "observations kitchen", "observations kitchen --since 2026-12-01T09:30:00Z",
        "objects kitchen", "objects kitchen --class dynamic", "objects kitchen --track 1",
        "objects kitchen --observation 3", "objects kitchen --limit 2 --after-id 1",
        "tracks kitchen", "tracks office", "trajectory 1", "changes kitchen",
        "changes kitchen --from 1 --to 2", "anomalies", "anomalies --room kitchen"}) {
    const CtlRun j = ctl(dds + "--json " + args);
    ASSERT_EQ(j.code, 0) << args << ": " << j.err << "\n" << daemon.log_text();
    EXPECT_EQ(json::parse(j.out), json::parse(ctl(live + "--json " + args).out)) << args;
    const CtlRun table = ctl(dds + args);
    EXPECT_EQ(table.code, 0) << args;
    EXPECT_EQ(table.out, ctl(live + args).out) << args;
  }

  // status: the store's counts as --db sees them, plus the live daemon's own state.
  const CtlRun st = ctl(dds + "--json status");
  ASSERT_EQ(st.code, 0) << st.err;
  const json status = json::parse(st.out), db_status = json::parse(ctl(live + "--json status").out);
  for (const char* k :
       {"rooms", "observations", "objects", "tracks", "anomalies", "schema_version"})
    EXPECT_EQ(status[k], db_status[k]) << k;
  EXPECT_GT(status["store_bytes"].get<std::int64_t>(), 0);
  EXPECT_TRUE(db_status["daemon"].is_null());
  ASSERT_TRUE(status["daemon"].is_object()) << st.out;
  EXPECT_EQ(status["daemon"]["queue_depth"], 0);
  EXPECT_EQ(status["daemon"]["processing"], 0);
  EXPECT_TRUE(status["daemon"]["last_processed"].is_null());  // nothing processed since start
  const double uptime = status["daemon"]["uptime_s"].get<double>();
  EXPECT_GT(uptime, 0.0);
  EXPECT_LT(uptime,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count());
  const CtlRun st_table = ctl(dds + "status");
  EXPECT_NE(st_table.out.find("queue_depth: 0"), std::string::npos) << st_table.out;

  // Clouds and pictures arrive whole: the same files as from --db.
  for (const std::string what : {"export metaroom kitchen", "export metaroom kitchen --version 1",
                                 "export metaroom kitchen --at 2026-12-01T10:30:00Z",
                                 "export observation 2", "export object 1"}) {
    for (const char* ext : {".pcd", ".ply"}) {
      ASSERT_EQ(ctl(dds + what + " " + file(std::string("d") + ext)).code, 0) << what;
      ASSERT_EQ(ctl(live + what + " " + file(std::string("l") + ext)).code, 0) << what;
      EXPECT_EQ(slurp(file(std::string("d") + ext)), slurp(file(std::string("l") + ext))) << what;
    }
  }
  for (const std::string what :
       {"render kitchen", "render kitchen --version 1", "render kitchen --observation 2"}) {
    ASSERT_EQ(ctl(dds + what + " " + file("d.png")).code, 0) << what;
    ASSERT_EQ(ctl(live + what + " " + file("l.png")).code, 0) << what;
    EXPECT_EQ(slurp(file("d.png")), slurp(file("l.png"))) << what;
  }
  for (const char* ext : {".png", ".svg"}) {
    ASSERT_EQ(ctl(dds + "plot convergence kitchen " + file(std::string("d") + ext)).code, 0);
    ASSERT_EQ(ctl(live + "plot convergence kitchen " + file(std::string("l") + ext)).code, 0);
    EXPECT_EQ(slurp(file(std::string("d") + ext)), slurp(file(std::string("l") + ext)));
  }

  // Errors: the same code and text from the daemon as from the database.
  struct Case {
    std::string args;
    int code;
    std::string says;
  };
  const std::vector<Case> errors = {
      {"history attic", 66, "unknown room \"attic\""},
      {"observations attic", 66, "unknown room \"attic\""},
      {"objects kitchen --track 999", 66, "unknown track 999"},
      {"objects kitchen --observation 77", 66, "unknown observation 77"},
      {"trajectory 999", 66, "unknown track 999"},
      {"export object 999 " + file("x.pcd"), 66, "unknown object 999"},
      {"export observation 77 " + file("x.ply"), 66, "unknown observation 77"},
      {"export metaroom kitchen --version 9 " + file("x.pcd"), 66, "no version 9"},
      {"objects kitchen --class furniture", 65, "unknown class \"furniture\""},
      {"objects kitchen --limit 0", 65, "limit"},
      {"history kitchen --limit 10001", 65, "limit"},
      {"changes office", 66, "no observations"},
      {"changes kitchen --from 1 --to 99", 66, "unknown observation 99"},
      {"anomalies --room attic", 66, "unknown room \"attic\""},
      {"render office " + file("o.png"), 66, "no meta-room version"},
      {"plot convergence office " + file("o.png"), 66, "no meta-room versions"},
  };
  for (const auto& c : errors) {
    const CtlRun over = ctl(dds + c.args), direct = ctl(live + c.args);
    EXPECT_EQ(over.code, c.code) << c.args << "\n" << over.err;
    EXPECT_NE(over.err.find(c.says), std::string::npos) << c.args << "\nstderr: " << over.err;
    EXPECT_EQ(over.code, direct.code) << c.args;
    EXPECT_EQ(over.err, direct.err) << c.args;
  }
  // label: the one write, done by the daemon; its error texts are --db's.
  const CtlRun label = ctl(dds + "--json label 1 pickup");
  ASSERT_EQ(label.code, 0) << label.err << "\n" << daemon.log_text();
  EXPECT_EQ(json::parse(label.out)["object_id"], 1);
  {
    const auto labels = storage::Store::open_read_only(daemon.db().string()).labels(1);
    ASSERT_EQ(labels.size(), 1u);
    EXPECT_EQ(labels[0].label, "pickup");
    EXPECT_EQ(json::parse(label.out)["label_id"], labels[0].id);
  }
  const CtlRun bad_label = ctl(dds + "label 999 leave");
  EXPECT_EQ(bad_label.code, 66);
  EXPECT_EQ(bad_label.err, ctl(live + "label 999 leave").err);
  // Usage errors are caught before any request.
  EXPECT_EQ(ctl(dds + "render kitchen " + file("o.jpg")).code, 64);
  EXPECT_EQ(ctl(dds + "observations kitchen --since lastweek").code, 64);

  // publish: a recorded sweep of a new room goes to the daemon, is stored and processed, and is
  // then visible over DDS and in the database; status names the time it was processed.
  const auto sweep = metaroom::testing::render_sweep("ctl-robot", "lab", "lab-0", 6, 64, 48,
                                                     {{{1.0, 0.5, 0.0}, {1.5, 1.0, 0.8}}},
                                                     qtest::kQueryT0 + 10 * qtest::kHour);
  metaroom::write_sweep_dir(*dir_ / "sweep-lab-0", sweep);
  const auto before_publish = std::chrono::system_clock::now();
  const CtlRun pub =
      ctl(dds + "--json publish " + (*dir_ / "sweep-lab-0").string() + " --wait-processed");
  ASSERT_EQ(pub.code, 0) << pub.out << pub.err << "\n" << daemon.log_text();
  const json published = json::parse(pub.out);
  EXPECT_EQ(published["stored"], 1);
  EXPECT_EQ(published["processed"], 1);
  const json after = json::parse(ctl(dds + "--json status").out);
  EXPECT_EQ(after["observations"], status["observations"].get<int>() + 1);
  ASSERT_FALSE(after["daemon"]["last_processed_ns"].get<std::int64_t>() == 0) << after.dump();
  EXPECT_GE(after["daemon"]["last_processed_ns"].get<std::int64_t>(),
            std::chrono::duration_cast<std::chrono::nanoseconds>(before_publish.time_since_epoch())
                .count());
  EXPECT_TRUE(after["daemon"]["last_processed"].is_string());
  EXPECT_EQ(json::parse(ctl(dds + "--json observations lab").out),
            json::parse(ctl(live + "--json observations lab").out));
  EXPECT_EQ(json::parse(ctl(dds + "--json rooms").out)["rooms"].size(), 3u);
  // On a terminal, publish draws a progress bar, one step per sweep, and ends the line.
  const auto sweep2 = metaroom::testing::render_sweep("ctl-robot", "lab", "lab-1", 6, 64, 48,
                                                      {{{1.0, 0.5, 0.0}, {1.5, 1.0, 0.8}}},
                                                      qtest::kQueryT0 + 11 * qtest::kHour);
  metaroom::write_sweep_dir(*dir_ / "sweep-lab-1", sweep2);
  const CtlRun tty = tty_ctl(dds + "publish " + (*dir_ / "sweep-lab-1").string());
  ASSERT_EQ(tty.code, 0) << tty.out << "\n" << daemon.log_text();
  EXPECT_NE(tty.out.find("\rpublish [1/1] ####################"), std::string::npos) << tty.out;
  EXPECT_NE(tty.out.find("\x1b[K\r\n"), std::string::npos) << tty.out;  // the pty's CR LF
  // Without a terminal and without --json: one plain line per sweep on stderr, no bar.
  const auto sweep3 = metaroom::testing::render_sweep("ctl-robot", "lab", "lab-2", 6, 64, 48,
                                                      {{{1.0, 0.5, 0.0}, {1.5, 1.0, 0.8}}},
                                                      qtest::kQueryT0 + 12 * qtest::kHour);
  metaroom::write_sweep_dir(*dir_ / "sweep-lab-2", sweep3);
  const CtlRun plain = ctl(dds + "publish " + (*dir_ / "sweep-lab-2").string());
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_NE(plain.err.find("stored in "), std::string::npos) << plain.err;
  EXPECT_EQ(plain.err.find('\r'), std::string::npos) << plain.err;
  EXPECT_EQ(plain.err.find('\x1b'), std::string::npos) << plain.err;
  // A sweep directory that does not exist is a usage error.
  EXPECT_EQ(ctl(dds + "publish " + file("no-such-sweep")).code, 64);

  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait_exit(std::chrono::seconds(10)), 0) << daemon.log_text();
  // With the daemon gone, DDS is unavailable and --db still answers.
  EXPECT_EQ(ctl("--domain " + std::to_string(kDomain) + " --timeout 0.5 rooms").code, 69);
  EXPECT_EQ(ctl(live + "rooms").code, 0);
}

}  // namespace
