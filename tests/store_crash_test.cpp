// Crash safety: a real child process (store_crash_writer) commits observations in a loop and is
// killed with SIGKILL at random moments, at least 50 times. After every kill the database must
// pass PRAGMA integrity_check, hold every observation whose commit had returned (the child
// printed its index), and hold no partial observation: each observation has its version, all its
// objects, its track, trajectory points, anomaly and outbox events, and versions are contiguous
// and read back exactly.
#include "storage/store.hpp"
#include "store_crash_scenario.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>
#include <sstream>
#include <thread>

namespace {

using namespace metaroom::storage;
namespace fs = std::filesystem;

std::vector<std::tuple<long, long, long, std::uint32_t>> as_set(const metaroom::PointCloud& c) {
  std::vector<std::tuple<long, long, long, std::uint32_t>> v;
  for (std::size_t i = 0; i < c.size(); ++i) {
    v.emplace_back(std::lrint(c.xyz[i].x() * 1000.0), std::lrint(c.xyz[i].y() * 1000.0),
                   std::lrint(c.xyz[i].z() * 1000.0), c.rgb[i]);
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

std::int64_t scalar(Database& db, const std::string& sql) {
  Statement st(db, sql);
  st.step();
  return st.column_int64(0);
}

// Runs the writer for `run_ms`, then SIGKILLs it. Returns the indices it reported as committed.
std::vector<std::int64_t> run_and_kill(const std::string& db, int run_ms, bool* exited_early) {
  int out[2];
  if (::pipe(out) != 0) throw std::runtime_error("pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::close(out[0]);
    ::close(out[1]);
    ::execl(STORE_CRASH_WRITER, STORE_CRASH_WRITER, db.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  std::this_thread::sleep_for(std::chrono::milliseconds(run_ms));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  *exited_early = !(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  std::string text;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(out[0], buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
  ::close(out[0]);
  std::vector<std::int64_t> acked;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) acked.push_back(std::stoll(line));
  }
  return acked;
}

TEST(StoreCrash, SurvivesFiftyRandomSigkillsWithEveryReturnedWriteIntact) {
  const fs::path dir = fs::temp_directory_path() / ("metaroom_crash_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "crash.db").string();
  std::mt19937 rng(20261213);
  std::set<std::int64_t> acked_all;
  std::set<std::int64_t> verified;  // versions already read back
  constexpr int kKills = 60;
  int kills_with_progress = 0;
  for (int round = 0; round < kKills; ++round) {
    bool early = false;
    // Mostly mid-loop kills; some very early ones land in open / migration / first commit.
    const int ms =
        round % 10 == 0 ? static_cast<int>(rng() % 15) : 20 + static_cast<int>(rng() % 280);
    const auto acked = run_and_kill(db, ms, &early);
    ASSERT_FALSE(early) << "writer exited by itself in round " << round << " (see its stderr)";
    acked_all.insert(acked.begin(), acked.end());
    if (!acked.empty()) ++kills_with_progress;
    if (!fs::exists(db)) continue;  // killed before the file was created

    Store s = Store::open(db);  // recovery from the WAL happens here
    ASSERT_TRUE(s.integrity_check().empty()) << "round " << round;
    const auto room = s.room("crash-room");
    if (!room) {
      ASSERT_TRUE(acked_all.empty());
      continue;
    }
    Database& d = s.database();
    const auto observations = s.observations(room->id, 0, 0, 1000000);
    std::set<std::int64_t> present;
    for (const auto& o : observations) present.insert(o.stamp_ns - crash_scenario::kT0);
    for (std::int64_t i : acked_all)
      ASSERT_TRUE(present.count(i)) << "acked observation " << i << " lost in round " << round;
    if (present.empty()) {  // killed after the room's commit, before the first observation's
      ASSERT_TRUE(acked_all.empty()) << "round " << round;
      continue;
    }
    // Contiguous: the writer only moves forward, so the stored indices are 0..n-1.
    ASSERT_EQ(static_cast<std::int64_t>(present.size()), *present.rbegin() + 1)
        << "round " << round;
    const auto n = static_cast<std::int64_t>(observations.size());
    // No partial observation: every child row count matches exactly.
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM metaroom_versions"), n);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM objects"), n * crash_scenario::kObjects);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM tracks"), n);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM trajectory_points"), n * 2);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM anomalies"), n);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM outbox"), n * crash_scenario::kEvents);
    EXPECT_EQ(scalar(d,
                     "SELECT count(*) FROM observations o WHERE NOT EXISTS (SELECT 1 FROM "
                     "metaroom_versions v WHERE v.observation_id=o.id)"),
              0);
    EXPECT_EQ(scalar(d,
                     "SELECT count(*) FROM observations o WHERE (SELECT count(*) FROM objects "
                     "b WHERE b.observation_id=o.id) != 3"),
              0);
    EXPECT_EQ(scalar(d, "SELECT coalesce(max(version),0) FROM metaroom_versions"), n);
    // Read back the versions not yet checked (each once over the whole test) and the latest.
    for (const auto& o : observations) {
      const std::int64_t i = o.stamp_ns - crash_scenario::kT0;
      if (verified.count(i) && i != n - 1) continue;
      const auto v = s.version_at(room->id, o.stamp_ns);
      ASSERT_TRUE(v);
      ASSERT_EQ(v->observation_id, o.id);
      ASSERT_EQ(as_set(s.read_version(room->id, v->version)),
                as_set(crash_scenario::metaroom_after(i)))
          << "version of observation " << i;
      ASSERT_EQ(as_set(s.observation(o.id)->cloud),
                as_set(crash_scenario::cloud(2000, 500000 + static_cast<std::uint32_t>(i), 5.0f)));
      verified.insert(i);
    }
  }
  EXPECT_GE(kills_with_progress, 30) << "too few kills landed after a commit";
  EXPECT_GT(acked_all.size(), 100u);
  RecordProperty("observations_committed", static_cast<int>(acked_all.size()));
  std::printf("%d SIGKILLs, %d after at least one commit, %zu observations acked and verified\n",
              kKills, kills_with_progress, acked_all.size());
  fs::remove_all(dir);
}

}  // namespace
