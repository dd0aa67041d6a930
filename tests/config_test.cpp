// Config parsing: the shipped file documents exactly the keys the code knows, with their
// defaults; bad files are errors that name the key and the line.

#include "daemon/config.hpp"
#include "daemon/service.hpp"

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace {

using metaroom::daemon::apply_overrides;
using metaroom::daemon::ConfigError;
using metaroom::daemon::DaemonConfig;
using metaroom::daemon::describe;
using metaroom::daemon::load_config;
using metaroom::daemon::parse_config;

const std::string kShipped = std::string(METAROOM_SOURCE_DIR) + "/config/metaroomd.toml";

// Parses `text` expecting a ConfigError; returns it.
ConfigError error_of(const std::string& text) {
  try {
    parse_config(text, "test.toml");
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return ConfigError("", -1, "");
}

TEST(Config, AnEmptyFileGivesTheDefaults) {
  EXPECT_EQ(describe(parse_config("")), describe(DaemonConfig{}));
}

TEST(Config, TheShippedFileStatesExactlyTheDefaults) {
  const DaemonConfig shipped = load_config(kShipped);
  EXPECT_EQ(describe(shipped), describe(DaemonConfig{}));
}

TEST(Config, TheShippedFileDocumentsEveryKeyTheCodeKnows) {
  const toml::table root = toml::parse_file(kShipped);
  std::set<std::string> in_file;
  for (auto&& [section, node] : root) {
    ASSERT_TRUE(node.is_table()) << section;
    for (auto&& [key, value] : *node.as_table())
      in_file.insert(std::string(section.str()) + "." + std::string(key.str()));
  }
  std::set<std::string> in_code;
  for (const auto& [key, value] : describe(DaemonConfig{})) in_code.insert(key);
  EXPECT_EQ(in_file, in_code);
}

TEST(Config, ValuesInTheFileOverrideTheDefaults) {
  const DaemonConfig c = parse_config(R"(
[store]
path = "/tmp/x.db"
[registration]
method = "gicp"
max_iterations = 50
[difference]
distance = 1      # an integer is accepted where a real is expected
[sliding_window]
refuse_came_and_went = true
mover_from_small_planes = true
mover_part_here = true
mover_refresh_standing = true
went_no_return = true
min_share_after_whole = 0.3
mover_arrived_here = true
mover_arrival_span = true
mover_arrival_planes_standing = true
mover_arrival_seen_before = true
mover_arrival_object_sized = true
)");
  EXPECT_EQ(c.store.path, "/tmp/x.db");
  EXPECT_EQ(c.core.registration.method, "gicp");
  EXPECT_EQ(c.core.registration.max_iterations, 50);
  EXPECT_DOUBLE_EQ(c.core.difference.distance, 1.0);
  EXPECT_DOUBLE_EQ(c.core.observation.voxel_leaf, 0.01);
  EXPECT_TRUE(c.core.sliding_window.refuse_came_and_went);
  EXPECT_TRUE(c.core.sliding_window.mover_from_small_planes);
  EXPECT_TRUE(c.core.sliding_window.mover_part_here);
  EXPECT_TRUE(c.core.sliding_window.mover_refresh_standing);
  EXPECT_TRUE(c.core.sliding_window.went_no_return);
  EXPECT_DOUBLE_EQ(c.core.sliding_window.min_share_after_whole, 0.3);
  EXPECT_TRUE(c.core.sliding_window.mover_arrived_here);
  EXPECT_TRUE(c.core.sliding_window.mover_arrival_span);
  EXPECT_TRUE(c.core.sliding_window.mover_arrival_planes_standing);
  EXPECT_TRUE(c.core.sliding_window.mover_arrival_seen_before);
  EXPECT_TRUE(c.core.sliding_window.mover_arrival_object_sized);
}

TEST(Config, ThePublishSectionReachesTheCore) {
  const DaemonConfig c = parse_config(R"(
[publish]
surface_radius = 0.05
surface_max_curvature = 0.05
surface_min_neighbours = 12
surface_max_shift = 0.015
incremental = false
)");
  EXPECT_DOUBLE_EQ(c.core.publish.surface_radius, 0.05);
  EXPECT_DOUBLE_EQ(c.core.publish.surface_max_curvature, 0.05);
  EXPECT_EQ(c.core.publish.surface_min_neighbours, 12);
  EXPECT_DOUBLE_EQ(c.core.publish.surface_max_shift, 0.015);
  EXPECT_FALSE(c.core.publish.incremental);
  EXPECT_TRUE(metaroom::PublishParams{}.incremental);
  bool logged = false;  // the start-up log lists it
  for (const auto& [key, value] : describe(c))
    logged = logged || (key == "publish.surface_radius" && value == "0.05");
  EXPECT_TRUE(logged);
  EXPECT_EQ(error_of("[publish]\nsurface_radius = 2.0\n").key(), "publish.surface_radius");
}

TEST(Config, AnUnknownKeyIsNamedWithItsLine) {
  const auto e = error_of("[store]\npath = \"a.db\"\npaht = \"b.db\"\n");
  EXPECT_EQ(e.key(), "store.paht");
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("test.toml:3"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();
}

TEST(Config, AnUnknownSectionIsNamedWithItsLine) {
  const auto e = error_of("\n\n[stroe]\npath = \"a.db\"\n");
  EXPECT_EQ(e.key(), "stroe");
  EXPECT_EQ(e.line(), 3);
}

TEST(Config, AWrongTypeIsNamedWithItsLine) {
  auto e = error_of("[observation]\nvoxel_leaf = \"one centimetre\"\n");
  EXPECT_EQ(e.key(), "observation.voxel_leaf");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("must be a number"), std::string::npos) << e.what();

  e = error_of("[processing]\nworkers = 1.5\n");
  EXPECT_EQ(e.key(), "processing.workers");
  EXPECT_NE(std::string(e.what()).find("must be an integer"), std::string::npos) << e.what();

  e = error_of("store = 3\n");
  EXPECT_EQ(e.key(), "store");
  EXPECT_EQ(e.line(), 1);
}

TEST(Config, AnOutOfRangeValueIsNamedWithItsLineAndRange) {
  auto e = error_of("[difference]\n\ndistance = -0.01\n");
  EXPECT_EQ(e.key(), "difference.distance");
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("must be in ["), std::string::npos) << e.what();

  e = error_of("[dds]\ndomain_id = 233\n");
  EXPECT_EQ(e.key(), "dds.domain_id");

  e = error_of("[registration]\nmethod = \"icp\"\n");
  EXPECT_EQ(e.key(), "registration.method");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("ndt, gicp, icp_plane"), std::string::npos) << e.what();

  e = error_of("[observation]\nvoxel_leaf = nan\n");
  EXPECT_EQ(e.key(), "observation.voxel_leaf");
}

TEST(Config, TheQueryPriorityIsValidatedAndReachesTheQueryService) {
  EXPECT_EQ(DaemonConfig{}.query.realtime_priority, 0);  // off unless asked for
  EXPECT_EQ(metaroom::daemon::query_service_options(DaemonConfig{}).realtime_priority, 0);
  const DaemonConfig c = parse_config("[query]\nrealtime_priority = 20\n");
  EXPECT_EQ(c.query.realtime_priority, 20);
  EXPECT_EQ(metaroom::daemon::query_service_options(c).realtime_priority, 20);
  for (const char* bad :
       {"[query]\nrealtime_priority = 100\n", "[query]\nrealtime_priority = -1\n"}) {
    const auto e = error_of(bad);
    EXPECT_EQ(e.key(), "query.realtime_priority") << bad;
    EXPECT_EQ(e.line(), 2) << bad;
    EXPECT_NE(std::string(e.what()).find("[0, 99]"), std::string::npos) << e.what();
  }
}

TEST(Config, TheWorkerPolicyIsValidatedAndAppliedToTheCallingThread) {
  EXPECT_EQ(DaemonConfig{}.processing.worker_policy, "other");
  const DaemonConfig c = parse_config("[processing]\nworker_policy = \"idle\"\n");
  EXPECT_EQ(c.processing.worker_policy, "idle");
  const auto e = error_of("[processing]\nworker_policy = \"fifo\"\n");
  EXPECT_EQ(e.key(), "processing.worker_policy");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("other, batch, idle"), std::string::npos) << e.what();
  // Each class reaches the thread that asks (a fresh thread each: leaving SCHED_IDLE needs
  // privileges a daemon does not have, so the test's own thread is not touched).
  for (const auto& [name, policy] : std::vector<std::pair<std::string, int>>{
           {"other", SCHED_OTHER}, {"batch", SCHED_BATCH}, {"idle", SCHED_IDLE}}) {
    metaroom::daemon::ProcessingParams p;
    p.worker_policy = name;
    p.worker_nice = 7;
    std::string warning;
    int got = -1, nice_value = -100;
    std::thread([&] {
      warning = metaroom::daemon::apply_worker_scheduling(p);
      sched_param sp{};
      pthread_getschedparam(pthread_self(), &got, &sp);
      errno = 0;
      nice_value = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
    }).join();
    EXPECT_EQ(warning, "") << name;
    EXPECT_EQ(got, policy) << name;
    if (policy != SCHED_IDLE) {
      EXPECT_EQ(nice_value, 7) << name;
    }
  }
}

TEST(Config, ContradictoryValuesAreErrors) {
  const auto e = error_of("[observation]\nmin_range = 5.0\nmax_range = 4.0\n");
  EXPECT_EQ(e.key(), "observation.min_range");
}

TEST(Config, ATomlSyntaxErrorGivesItsLine) {
  const auto e = error_of("[store]\npath = \"unterminated\n");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("test.toml:2"), std::string::npos) << e.what();
}

TEST(Config, AMissingFileIsAClearError) {
  try {
    load_config("/nonexistent/metaroomd.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/metaroomd.toml: cannot open"),
              std::string::npos);
  }
}

TEST(Config, DescribeListsEverySectionInFileOrder) {
  const auto values = describe(DaemonConfig{});
  ASSERT_FALSE(values.empty());
  EXPECT_EQ(values.front().first, "log.level");
  EXPECT_EQ(values.front().second, "\"info\"");
  // The resolved values come in the order the shipped file documents them, so the start-up log
  // reads like the file.
  const toml::table root = toml::parse_file(kShipped);
  std::vector<std::pair<std::uint32_t, std::string>> by_line;  // toml::table iterates sorted by key
  for (auto&& [section, node] : root) {
    for (auto&& [key, value] : *node.as_table()) {
      by_line.emplace_back(key.source().begin.line,
                           std::string(section.str()) + "." + std::string(key.str()));
    }
  }
  std::sort(by_line.begin(), by_line.end());
  std::vector<std::string> in_file;
  for (const auto& entry : by_line) in_file.push_back(entry.second);
  std::vector<std::string> in_code;
  for (const auto& [key, value] : values) in_code.push_back(key);
  EXPECT_EQ(in_code, in_file);
}

TEST(Config, OverridesSetKeysOverAConfigAndLeaveTheRestAlone) {
  DaemonConfig base = parse_config("[store]\npath = \"a.db\"\n[occlusion]\nrange_margin = 0.3\n");
  const DaemonConfig c = apply_overrides(
      base, {"occlusion.furniture_hole=0.01", "sliding_window.mover_arrival_seen_before=1",
             "registration.method=gicp", "dynamic_clusters.objects_on_slivers=false",
             "clustering.min_points=40", "occlusion.furniture_hole=0.02"});
  EXPECT_EQ(c.store.path, "a.db");  // from the file, untouched
  EXPECT_DOUBLE_EQ(c.core.occlusion.range_margin, 0.3);
  EXPECT_DOUBLE_EQ(c.core.occlusion.furniture_hole, 0.02);       // the later assignment wins
  EXPECT_TRUE(c.core.sliding_window.mover_arrival_seen_before);  // 1 stands for true
  EXPECT_EQ(c.core.registration.method, "gicp");                 // a bare word is a string
  EXPECT_FALSE(c.core.dynamic_clusters.objects_on_slivers);
  EXPECT_EQ(c.core.clustering.min_points, 40);
  // Nothing else moved: every other resolved value equals the base's.
  auto expected = describe(base), got = describe(c);
  ASSERT_EQ(expected.size(), got.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < got.size(); ++i) differing += got[i] != expected[i];
  EXPECT_EQ(
      differing,
      5u);  // furniture_hole, mover_arrival_seen_before, method, objects_on_slivers, min_points
}

TEST(Config, ABadOverrideIsNamedByItsPositionAndLosesNothing) {
  const DaemonConfig base;
  const auto error_of_overrides = [&](const std::vector<std::string>& a) {
    try {
      apply_overrides(base, a, "--set");
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "no error";
    return ConfigError("", -1, "");
  };
  auto e = error_of_overrides({"store.path=x.db", "occlusion.furniture_hol=0.01"});
  EXPECT_EQ(e.key(), "occlusion.furniture_hol");
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("--set:2"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();

  e = error_of_overrides({"dds.domain_id=300"});
  EXPECT_NE(std::string(e.what()).find("must be in ["), std::string::npos) << e.what();
  e = error_of_overrides({"occlusion.range_margin=wide"});
  EXPECT_NE(std::string(e.what()).find("must be a number"), std::string::npos) << e.what();
  e = error_of_overrides({"sliding_window.mover_arrived_here=2"});
  EXPECT_NE(std::string(e.what()).find("must be true or false"), std::string::npos) << e.what();
  e = error_of_overrides({"noequals"});
  EXPECT_NE(std::string(e.what()).find("section.key=value"), std::string::npos) << e.what();
  e = error_of_overrides({"nosection=1"});
  EXPECT_NE(std::string(e.what()).find("not section.key"), std::string::npos) << e.what();
  e = error_of_overrides({"store.path=a\nlog.level = \"off\""});
  EXPECT_NE(std::string(e.what()).find("line break"), std::string::npos) << e.what();
  e = error_of_overrides({"registration.method=teleport"});
  EXPECT_NE(std::string(e.what()).find("must be one of"), std::string::npos) << e.what();
  e = error_of_overrides({"dynamic_clusters.min_points=100000", "dynamic_clusters.max_points=10"});
  EXPECT_NE(std::string(e.what()).find("must not exceed"), std::string::npos) << e.what();
  // A file's booleans stay strict: 1 is accepted from a command line only.
  EXPECT_NE(std::string(error_of("[publish]\nincremental = 1\n").what()).find("true or false"),
            std::string::npos);
}

}  // namespace
