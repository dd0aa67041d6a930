// Crash-loop protection: starts are counted per sweep across "restarts" (new journal objects on
// the same directory) until processing ends.

#include "daemon/inflight.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

namespace {

TEST(InflightJournal, CountsStartsAcrossRestartsUntilProcessingEnds) {
  const auto dir =
      std::filesystem::path(METAROOM_BINARY_DIR) / ("inflight_test_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  {
    metaroom::daemon::InflightJournal j(dir);
    EXPECT_EQ(j.starts(7), 0);
    EXPECT_EQ(j.begin(7), 1);  // the daemon dies while processing sweep 7 ...
    EXPECT_EQ(j.begin(8), 1);
    j.end(8);  // ... sweep 8 had finished
  }
  {
    metaroom::daemon::InflightJournal j(dir);  // restart
    EXPECT_EQ(j.starts(7), 1);
    EXPECT_EQ(j.starts(8), 0);
    EXPECT_EQ(j.begin(7), 2);
  }
  metaroom::daemon::InflightJournal j(dir);
  EXPECT_EQ(j.starts(7), 2);
  j.end(7);
  EXPECT_EQ(j.starts(7), 0);
  j.end(12345);  // ending what never began is harmless
  std::filesystem::remove_all(dir);
}

TEST(InflightJournal, AStartCutShortByShutdownIsTakenBackAndEarlierCrashesStayCounted) {
  const auto dir =
      std::filesystem::path(METAROOM_BINARY_DIR) / ("inflight_abandon_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  metaroom::daemon::InflightJournal j(dir);
  EXPECT_EQ(j.begin(3), 1);
  j.abandon(3);  // stopped by SIGTERM while computing: not a crash
  EXPECT_EQ(j.starts(3), 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "3"));
  EXPECT_EQ(j.begin(4), 1);  // crashed once ...
  EXPECT_EQ(j.begin(4), 2);  // ... and abandoned at shutdown on the retry
  j.abandon(4);
  EXPECT_EQ(j.starts(4), 1);
  j.abandon(99);  // taking back what never began is harmless
  EXPECT_EQ(j.starts(99), 0);
  std::filesystem::remove_all(dir);
}

TEST(InflightJournal, AnUnreadableMarkerCountsAsNoStart) {
  const auto dir =
      std::filesystem::path(METAROOM_BINARY_DIR) / ("inflight_garbage_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  metaroom::daemon::InflightJournal j(dir);
  std::ofstream(dir / "5") << "garbage";
  EXPECT_EQ(j.starts(5), 0);
  EXPECT_EQ(j.begin(5), 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
