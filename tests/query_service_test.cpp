// The DDS query service over real DDS on a private domain (loopback config): every kind answers
// as the engine does, bad requests get error replies, clouds come whole in chunks, paging and
// the result-size limit hold, replies reach only the client that asked.

#include "daemon/query_service.hpp"
#include "client/query_client.hpp"
#include "client/query_wire.hpp"
#include "daemon/service.hpp"
#include "proto/topics.h"
#include "query_fixture.hpp"
#include "storage/cloud_codec.hpp"

#include <gtest/gtest.h>

#include <linux/capability.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace fs = std::filesystem;
using namespace metaroom;
using nlohmann::json;
using std::chrono::milliseconds;

namespace {

constexpr milliseconds kTimeout{10000};

/// served() counts after the last reply sample is written, so it may trail the client by a hair.
std::uint64_t served_soon(const daemon::QueryService& s, std::uint64_t want) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (s.served() < want && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(milliseconds(1));
  return s.served();
}

/// How many of this process's threads run at SCHED_FIFO `priority` (/proc/self/task/*/stat:
/// rt_priority is field 40, policy field 41).
int fifo_threads(int priority) {
  int n = 0;
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    std::ifstream in(task.path() / "stat");
    std::string stat;
    std::getline(in, stat);
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    std::vector<std::string> f;
    for (std::string field; rest >> field;) f.push_back(field);
    if (f.size() >= 39 && std::stoi(f[38]) == SCHED_FIFO && std::stoi(f[37]) == priority) ++n;
  }
  return n;
}

/// Drops CAP_SYS_NICE from the calling thread's effective set (threads it creates inherit
/// that); with RLIMIT_RTPRIO 0, SCHED_FIFO is then refused as for an unprivileged daemon.
void drop_sys_nice_in_this_thread() {
  __user_cap_header_struct header{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2] = {};
  ASSERT_EQ(syscall(SYS_capget, &header, data), 0);
  data[CAP_SYS_NICE / 32].effective &= ~(1u << (CAP_SYS_NICE % 32));
  ASSERT_EQ(syscall(SYS_capset, &header, data), 0);
}

/// Points sorted, so that clouds in different (but each deterministic) orders compare.
std::vector<std::array<float, 3>> sorted_points(const PointCloud& c) {
  std::vector<std::array<float, 3>> v;
  for (const auto& p : c.xyz) v.push_back({p.x(), p.y(), p.z()});
  std::sort(v.begin(), v.end());
  return v;
}

class QueryServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    path_ = new std::string(
        (fs::temp_directory_path() / ("query_service_test_" + std::to_string(getpid()) + ".db"))
            .string());
    fs::remove(*path_);
    qtest::build_query_fixture(*path_);
  }
  static void TearDownTestSuite() {
    fs::remove(*path_);
    fs::remove(*path_ + "-wal");
    fs::remove(*path_ + "-shm");
    delete path_;
  }
  static std::string* path_;
  dds::Domain domain{212, ""};
};
std::string* QueryServiceTest::path_ = nullptr;

TEST_F(QueryServiceTest, EveryKindAnswersAsTheEngineDoes) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(domain);
  ASSERT_TRUE(client.wait_for_service(kTimeout));
  auto local_store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(local_store);
  const std::vector<std::pair<std::string, json>> queries = {
      {"status", json::object()},
      {"rooms", json::object()},
      {"history", {{"room", "kitchen"}}},
      {"metaroom", {{"room", "kitchen"}, {"version", 2}}},
      {"metaroom", {{"room", "kitchen"}, {"at_ns", qtest::kQueryT0 + 3 * qtest::kHour}}},
      {"observations", {{"room", "kitchen"}}},
      {"observation", {{"id", 1}, {"cloud", true}}},
      {"objects", {{"room", "kitchen"}, {"class", "dynamic"}}},
      {"object", {{"id", 2}, {"cloud", true}}},
      {"tracks", {{"room", "kitchen"}}},
      {"trajectory", {{"track", 1}}},
      {"changes", {{"room", "kitchen"}}},
      {"anomalies", json::object()},
  };
  ASSERT_EQ(query::query_kinds().size(), 12u);  // every kind is in the list above
  for (const auto& [kind, params] : queries) {
    const auto remote = client.query(kind, params, kTimeout);
    const auto expected = local.run(kind, params);
    ASSERT_EQ(remote.status, query::Status::ok) << kind << ": " << remote.error;
    if (kind == "status") {  // the store file may differ by the WAL's size between the two reads
      EXPECT_EQ(remote.results["objects"], expected.results["objects"]);
      continue;
    }
    EXPECT_EQ(remote.results, expected.results) << kind;
    EXPECT_EQ(remote.payload, expected.payload) << kind;
  }
}

TEST_F(QueryServiceTest, TheServiceThreadPathAnswersAsTheListenerDoes) {
  // answer_in_listener false: every request is taken through the waitset by the service thread.
  daemon::QueryServiceOptions options;
  options.answer_in_listener = false;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  client::QueryClient client(domain);
  auto local_store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(local_store);
  for (const auto& [kind, params] :
       std::vector<std::pair<std::string, json>>{{"trajectory", {{"track", 1}}},
                                                 {"objects", {{"room", "kitchen"}}},
                                                 {"observation", {{"id", 1}, {"cloud", true}}},
                                                 {"rooms", json::object()}}) {
    const auto r = client.query(kind, params, kTimeout);
    ASSERT_EQ(r.status, query::Status::ok) << kind << ": " << r.error;
    const auto expected = local.run(kind, params);
    EXPECT_EQ(r.results, expected.results) << kind;
    EXPECT_EQ(r.payload, expected.payload) << kind;
  }
  EXPECT_EQ(served_soon(service, 4), 4u);
}

TEST_F(QueryServiceTest, BadRequestsGetErrorRepliesNamingTheProblem) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(domain);
  struct Case {
    std::string kind, params;
    query::Status status;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"rooms", "{not json", query::Status::bad_request, "not valid JSON"},
      {"rooms", "[1,2]", query::Status::bad_request, "JSON object"},
      {"teleport", "{}", query::Status::bad_request, "unknown query kind \"teleport\""},
      {"", "{}", query::Status::bad_request, "unknown query kind \"\""},
      {"history", "{}", query::Status::bad_request, "missing parameter \"room\""},
      {"history", R"({"room":"attic"})", query::Status::not_found, "unknown room \"attic\""},
      {"history", R"({"room":7})", query::Status::bad_request, "must be a string"},
      {"objects", R"({"room":"kitchen","colour":"red"})", query::Status::bad_request,
       "unknown parameter \"colour\""},
      {"objects", R"({"limit":100000})", query::Status::bad_request, "limit"},
      {"objects", R"({"since_ns":5,"until_ns":3})", query::Status::bad_request, "until_ns"},
      {"trajectory", R"({"track":424242})", query::Status::not_found, "unknown track 424242"},
      {"trajectory", R"({"track":-1})", query::Status::bad_request, "positive id"},
      {"object", R"({"id":99})", query::Status::not_found, "unknown object 99"},
      {"metaroom", R"({"room":"kitchen","version":8})", query::Status::not_found, "no version 8"},
      {"metaroom", R"({"room":"office"})", query::Status::not_found, "no meta-room version"},
      {"changes", R"({"room":"kitchen","from":1,"to":77})", query::Status::not_found,
       "unknown observation 77"},
  };
  for (const auto& c : cases) {
    const auto r = client.query_raw(c.kind, c.params, kTimeout);
    EXPECT_EQ(r.status, c.status) << c.kind << " " << c.params << ": " << r.error;
    EXPECT_NE(r.error.find(c.says), std::string::npos)
        << c.kind << " " << c.params << ": " << r.error;
  }
  // The service is still answering after all of that.
  EXPECT_EQ(client.query("rooms", json::object(), kTimeout).status, query::Status::ok);
  EXPECT_EQ(served_soon(service, cases.size() + 1), cases.size() + 1);
}

TEST_F(QueryServiceTest, LargeCloudsArriveWholeInChunks) {
  daemon::QueryServiceOptions options;
  options.chunk_bytes = 1000;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  client::QueryClient client(domain);
  const auto r = client.query("metaroom", {{"room", "kitchen"}, {"version", 3}}, kTimeout);
  ASSERT_EQ(r.status, query::Status::ok) << r.error;
  EXPECT_GT(r.payload.size(), 3000u);  // really more than three chunks
  auto store = storage::Store::open_read_only(*path_);
  const auto expected = store.read_version(store.room("kitchen")->id, 3);
  const auto got = storage::decode_cloud(r.payload);
  ASSERT_EQ(got.size(), expected.size());
  const auto a = sorted_points(got), b = sorted_points(expected);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t k = 0; k < 3; ++k) ASSERT_NEAR(a[i][k], b[i][k], 1e-5) << i;
}

TEST_F(QueryServiceTest, PagingWalksEveryObjectOnce) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(domain);
  std::vector<std::int64_t> ids;
  json p = {{"room", "kitchen"}, {"limit", 2}};
  for (int guard = 0; guard < 10; ++guard) {
    const auto r = client.query("objects", p, kTimeout);
    ASSERT_EQ(r.status, query::Status::ok);
    EXPECT_LE(r.results["objects"].size(), 2u);
    for (const auto& o : r.results["objects"]) ids.push_back(o["id"]);
    if (r.results["next_after_id"].is_null()) break;
    p["after_id"] = r.results["next_after_id"];
  }
  EXPECT_EQ(ids, (std::vector<std::int64_t>{1, 2, 3, 4, 5}));
}

TEST_F(QueryServiceTest, OversizedResultsAreRefusedWithAHint) {
  daemon::QueryServiceOptions options;
  options.max_results_bytes = 200;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  client::QueryClient client(domain);
  const auto r = client.query("objects", {{"room", "kitchen"}}, kTimeout);
  EXPECT_EQ(r.status, query::Status::bad_request);
  EXPECT_NE(r.error.find("smaller page"), std::string::npos) << r.error;
}

TEST_F(QueryServiceTest, RepliesReachOnlyTheClientThatAsked) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient a(domain, "client-a"), b(domain, "client-b");
  // Both ask at once, many times, for different things; each gets its own answers.
  std::thread ta([&] {
    for (int i = 0; i < 20; ++i) {
      const auto r = a.query("trajectory", {{"track", 1}}, kTimeout);
      ASSERT_EQ(r.results["track"]["id"], 1);
    }
  });
  for (int i = 0; i < 20; ++i) {
    const auto r = b.query("history", {{"room", "kitchen"}}, kTimeout);
    ASSERT_EQ(r.results["room"], "kitchen");
  }
  ta.join();
  EXPECT_EQ(served_soon(service, 40), 40u);
}

TEST_F(QueryServiceTest, NoServiceMeansUnavailableNotAHang) {
  client::QueryClient client(domain);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(client.query("rooms", json::object(), milliseconds(300)),
               client::BackendUnavailable);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
}

TEST_F(QueryServiceTest, DaemonStatusIsReported) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), [] {
    return query::DaemonStatus{7, qtest::kQueryT0, 42.0};
  });
  service.start();
  client::QueryClient client(domain);
  const auto r = client.query("status", json::object(), kTimeout);
  ASSERT_EQ(r.status, query::Status::ok);
  EXPECT_EQ(r.results["daemon"]["queue_depth"], 7);
  EXPECT_EQ(r.results["daemon"]["uptime_s"], 42.0);
  EXPECT_EQ(r.results["daemon"]["last_processed"], "2026-12-01T08:00:00.000Z");
  service.stop();
  service.stop();  // idempotent
}

TEST_F(QueryServiceTest, AQuickQueryIsNotHeldUpBehindASlowOne) {
  // Client a's status request is held in the slow lane (its daemon-status callback waits for
  // the test); client b's trajectory and objects pages are answered meanwhile.
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> in_callback{false};
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), [&] {
    in_callback = true;
    released.wait();
    return query::DaemonStatus{1, 0, 1.0};
  });
  service.start();
  client::QueryClient a(domain, "slow-a"), b(domain, "quick-b");
  ASSERT_TRUE(a.wait_for_service(kTimeout));
  std::thread ta([&] {
    const auto r = a.query("status", json::object(), kTimeout);
    EXPECT_EQ(r.status, query::Status::ok) << r.error;
    EXPECT_EQ(r.results["daemon"]["queue_depth"], 1);
  });
  const auto deadline = std::chrono::steady_clock::now() + kTimeout;
  while (!in_callback && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(milliseconds(1));
  EXPECT_TRUE(in_callback.load());
  for (int i = 0; i < 5; ++i) {
    const auto r = b.query("trajectory", {{"track", 1}}, kTimeout);
    EXPECT_EQ(r.status, query::Status::ok) << r.error;
    EXPECT_EQ(b.query("objects", {{"room", "kitchen"}}, kTimeout).results["count"], 5);
  }
  release.set_value();
  ta.join();
  // What goes to the slow lane.
  EXPECT_TRUE(daemon::QueryService::is_slow("metaroom", R"({"room":"kitchen"})"));
  EXPECT_TRUE(daemon::QueryService::is_slow("changes", "{}"));
  EXPECT_TRUE(daemon::QueryService::is_slow("object", R"({"id":1,"cloud":true})"));
  EXPECT_FALSE(daemon::QueryService::is_slow("object", R"({"id":1})"));
  EXPECT_FALSE(daemon::QueryService::is_slow("trajectory", R"({"track":1})"));
  EXPECT_FALSE(daemon::QueryService::is_slow("objects", R"({"room":"kitchen"})"));
}

TEST_F(QueryServiceTest, WithoutTheSlowLaneEveryKindStillAnswers) {
  daemon::QueryServiceOptions options;
  options.slow_lane = false;
  options.mmap_bytes = 0;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  client::QueryClient client(domain);
  auto local_store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(local_store);
  for (const auto& [kind, params] :
       std::vector<std::pair<std::string, json>>{{"metaroom", {{"room", "kitchen"}}},
                                                 {"changes", {{"room", "kitchen"}}},
                                                 {"trajectory", {{"track", 1}}}}) {
    const auto r = client.query(kind, params, kTimeout);
    ASSERT_EQ(r.status, query::Status::ok) << kind << ": " << r.error;
    EXPECT_EQ(r.results, local.run(kind, params).results) << kind;
  }
}

TEST_F(QueryServiceTest, AtARealTimePriorityTheServiceThreadRunsSchedFifoOrSaysWhyNot) {
  daemon::QueryServiceOptions options;
  options.realtime_priority = 7;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  if (service.priority_warning().empty()) {
    EXPECT_EQ(fifo_threads(7), 1);  // the service thread only: not the slow lane, not DDS's
  } else {                          // an unprivileged run (no CAP_SYS_NICE, RLIMIT_RTPRIO below 7)
    EXPECT_NE(service.priority_warning().find("SCHED_FIFO priority 7 refused"), std::string::npos)
        << service.priority_warning();
    EXPECT_EQ(fifo_threads(7), 0);
  }
  client::QueryClient client(domain);
  auto local_store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(local_store);
  const json params = {{"track", 1}};
  const auto r = client.query("trajectory", params, kTimeout);
  ASSERT_EQ(r.status, query::Status::ok) << r.error;
  EXPECT_EQ(r.results, local.run("trajectory", params).results);
  service.stop();
  EXPECT_EQ(fifo_threads(7), 0);
}

TEST_F(QueryServiceTest, WhenTheRealTimePriorityIsRefusedRequestsAreStillAnswered) {
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_RTPRIO, &saved), 0);
  rlimit none = saved;
  none.rlim_cur = 0;
  ASSERT_EQ(setrlimit(RLIMIT_RTPRIO, &none), 0);
  std::string warning;
  query::QueryResult r;
  // The service starts from a thread without CAP_SYS_NICE, so its thread has none either.
  std::thread unprivileged([&] {
    drop_sys_nice_in_this_thread();
    daemon::QueryServiceOptions options;
    options.realtime_priority = 9;
    daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
    service.start();
    warning = service.priority_warning();
    client::QueryClient client(domain);
    r = client.query("objects", {{"room", "kitchen"}, {"limit", 5}}, kTimeout);
  });
  unprivileged.join();
  setrlimit(RLIMIT_RTPRIO, &saved);
  EXPECT_NE(warning.find("SCHED_FIFO priority 9 refused"), std::string::npos) << warning;
  EXPECT_NE(warning.find("LimitRTPRIO"), std::string::npos) << warning;
  ASSERT_EQ(r.status, query::Status::ok) << r.error;
  auto local_store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(local_store);
  EXPECT_EQ(r.results, local.run("objects", json{{"room", "kitchen"}, {"limit", 5}}).results);
}

TEST_F(QueryServiceTest, APriorityOutsideTheSchedFifoRangeIsRefusedAtStart) {
  for (const int bad : {-1, 100}) {
    daemon::QueryServiceOptions options;
    options.realtime_priority = bad;
    daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
    try {
      service.start();
      ADD_FAILURE() << "started with realtime_priority " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("outside [0, 99]"), std::string::npos) << e.what();
    }
  }
}

TEST_F(QueryServiceTest,
       WithARealTimePriorityTheDaemonsDdsThreadsInheritItAndTheCallerKeepsItsOwn) {
  daemon::DaemonConfig config;
  config.dds.domain_id = 215;  // 211 is metaroomctl_test's DdsAnswersEqualDbAnswers
  std::string warning = "stale";
  {
    const auto plain = daemon::open_daemon_domain(config, warning);  // priority 0: untouched
    EXPECT_EQ(warning, "");
    EXPECT_EQ(fifo_threads(6), 0);
  }
  config.query.realtime_priority = 6;
  const auto rt_domain = daemon::open_daemon_domain(config, warning);
  if (warning.empty()) {
    EXPECT_GE(fifo_threads(6), 2);  // at least Cyclone's receive threads
  } else {                          // an unprivileged run
    EXPECT_NE(warning.find("SCHED_FIFO priority 6 refused"), std::string::npos) << warning;
    EXPECT_EQ(fifo_threads(6), 0);
  }
  int policy = -1;
  sched_param param{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
  EXPECT_EQ(policy, SCHED_OTHER);
  // The domain works: a service on it answers.
  daemon::QueryService service(*rt_domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(*rt_domain);
  const auto r = client.query("rooms", json::object(), kTimeout);
  EXPECT_EQ(r.status, query::Status::ok) << r.error;
}

// The one write: with `labels` the service stores a label through its own writable connection
// and answers what query::add_label answers; without, it refuses (a read-only deployment); the
// read-only engine refuses too. Bad labels and unknown objects are errors that name them.
TEST_F(QueryServiceTest, ALabelIsWrittenOnlyByAServiceThatTakesLabels) {
  const std::string copy = *path_ + ".labels.db";
  fs::copy_file(*path_, copy, fs::copy_options::overwrite_existing);
  client::QueryClient client(domain);
  {
    daemon::QueryService refusing(domain, storage::Store::open_read_only(copy));
    refusing.start();
    const auto r = client.query("label", {{"object", 2}, {"label", "pickup"}}, kTimeout);
    EXPECT_EQ(r.status, query::Status::bad_request);
    EXPECT_NE(r.error.find("does not take labels"), std::string::npos) << r.error;
  }
  EXPECT_TRUE(storage::Store::open_read_only(copy).labels(0).empty());
  {
    auto ro = storage::Store::open_read_only(copy);
    const auto r = query::QueryEngine(ro).run("label", json{{"object", 2}, {"label", "pickup"}});
    EXPECT_EQ(r.status, query::Status::bad_request);
    EXPECT_NE(r.error.find("writes"), std::string::npos) << r.error;
  }
  daemon::QueryServiceOptions options;
  options.labels = true;
  daemon::QueryService service(domain, storage::Store::open_read_only(copy), {}, options);
  service.start();
  const auto ok = client.query("label", {{"object", 2}, {"label", "leave"}}, kTimeout);
  ASSERT_EQ(ok.status, query::Status::ok) << ok.error;
  const auto labels = storage::Store::open_read_only(copy).labels(2);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(ok.results, (json{{"label_id", labels[0].id}, {"object_id", 2}, {"label", "leave"}}));
  EXPECT_EQ(labels[0].label, "leave");
  EXPECT_EQ(labels[0].source, "dds:" + client.client_id());
  struct Case {
    json params;
    query::Status status;
    std::string says;
  };
  for (const Case& c : std::vector<Case>{
           {{{"object", 999}, {"label", "pickup"}}, query::Status::not_found, "unknown object 999"},
           {{{"object", 2}, {"label", "maybe"}}, query::Status::bad_request, "\"maybe\""},
           {{{"object", 2}}, query::Status::bad_request, "missing parameter \"label\""},
           {{{"object", -1}, {"label", "pickup"}}, query::Status::bad_request, "positive id"},
           {{{"object", 2}, {"label", "pickup"}, {"by", "me"}},
            query::Status::bad_request,
            "unknown parameter \"by\""}}) {
    const auto r = client.query("label", c.params, kTimeout);
    EXPECT_EQ(r.status, c.status) << c.params.dump();
    EXPECT_NE(r.error.find(c.says), std::string::npos) << c.params.dump() << ": " << r.error;
  }
  const auto garbled = client.query_raw("label", "{not json", kTimeout);
  EXPECT_EQ(garbled.status, query::Status::bad_request);
  service.stop();
  EXPECT_EQ(storage::Store::open_read_only(copy).labels(0).size(), 1u);  // errors wrote nothing
  fs::remove(copy);
  fs::remove(copy + "-wal");
  fs::remove(copy + "-shm");
}

TEST_F(QueryServiceTest, TheTextPathWritesTheSameBytesAsTheJsonTree) {
  // The fixture's kinds, then a store of awkward values: the direct writer of object pages and
  // trajectories (QueryEngine::run_text) against nlohmann's dump of the tree run() builds.
  auto store = storage::Store::open_read_only(*path_);
  query::QueryEngine engine(store);
  const std::vector<std::pair<std::string, json>> fixture_queries = {
      {"objects", {{"room", "kitchen"}}},
      {"objects", {{"room", "kitchen"}, {"limit", 2}}},
      {"objects", {{"room", "kitchen"}, {"limit", 2}, {"after_id", 2}}},
      {"objects", {{"track", 1}}},
      {"objects", {{"class", "semi_dynamic"}}},
      {"objects", json::object()},
      {"trajectory", {{"track", 1}}},
      {"trajectory", {{"track", 999}}},
      {"objects", {{"room", "attic"}}},
      {"rooms", json::object()},
      {"history", {{"room", "kitchen"}}},
      {"tracks", {{"room", "kitchen"}}},
  };
  for (const auto& [kind, params] : fixture_queries) {
    const auto tree = engine.run(kind, params);
    const auto text = engine.run_text(kind, params.dump());
    EXPECT_EQ(text.status, tree.status) << kind << " " << params;
    EXPECT_EQ(text.error, tree.error) << kind << " " << params;
    EXPECT_TRUE(text.results.is_null());
    EXPECT_EQ(text.results_text, tree.results.is_null() ? "" : tree.results.dump())
        << kind << " " << params;
  }

  const std::string odd_path = *path_ + ".odd.db";
  fs::remove(odd_path);
  {
    auto w = storage::Store::open(odd_path);
    const auto room = w.ensure_room("hall \"B\"", "", qtest::kQueryT0);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1e3, 1e3);
    const double odd[] = {0.0, -0.0, 0.1, 1.0 / 3.0, 2.0, 1e-300, 1e300, -5e-7, 123456789.0, 1e21};
    const char* kinds[] = {"chair", "", "caf\u00e9 \"t\u00f6\u00f6l\"", "tab\there", "back\\slash"};
    std::vector<storage::Id> tracks;
    for (int obs = 0; obs < 3; ++obs) {
      storage::ObservationCommit c;
      c.observation.room_id = room;
      c.observation.stamp_ns = obs == 0 ? 0 : qtest::kQueryT0 + obs * qtest::kHour;
      c.observation.cloud = qtest::grid(0, 1, 0, 1, 0, 0, 0.5, 0xffffff);
      for (int k = 0; k < 12; ++k) {
        storage::ObjectRecord o;
        o.stamp_ns = c.observation.stamp_ns;
        o.centroid = {odd[k % 10], u(rng), odd[(k + 3) % 10]};
        o.box.center = {u(rng), odd[(k + 5) % 10], 0.5};
        o.box.extents = {odd[(k + 1) % 10], 0.25, u(rng)};
        o.box.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitZ()));
        o.object_class = static_cast<storage::ObjectClass>(k % 4);
        o.kind = kinds[k % 5];
        o.pickup_probability = k % 3 ? u(rng) / 1e3 : -1.0;
        o.class_confidence = odd[(k + 7) % 10];
        o.match_score = u(rng);
        o.point_count = k * 7;
        c.objects.push_back(o);
        storage::TrackUpdate t;
        t.track.id = tracks.empty() ? 0 : tracks[static_cast<std::size_t>(k)];
        t.track.room_id = room;
        t.track.object_class = o.object_class;
        t.track.kind = o.kind;
        t.track.first_seen_ns = qtest::kQueryT0;
        t.track.last_seen_ns = o.stamp_ns;
        t.object_indices = {static_cast<std::size_t>(k)};
        c.tracks.push_back(t);
      }
      const auto res = w.commit_observation(c);
      if (tracks.empty()) tracks = res.track_ids;
    }
  }
  auto odd_store = storage::Store::open_read_only(odd_path);
  query::QueryEngine odd_engine(odd_store);
  std::vector<json> queries = {{{"room", "hall \"B\""}},
                               {{"room", "hall \"B\""}, {"limit", 5}, {"after_id", 5}},
                               {{"kind", "tab\there"}},
                               {{"limit", 36}}};
  int compared = 0;
  for (const auto& params : queries) {
    const auto tree = odd_engine.run("objects", params);
    ASSERT_EQ(tree.status, query::Status::ok) << params << ": " << tree.error;
    EXPECT_EQ(odd_engine.run_text("objects", params.dump()).results_text, tree.results.dump())
        << params;
    ++compared;
  }
  for (int track = 1; track <= 12; ++track) {
    const json params = {{"track", track}};
    const auto tree = odd_engine.run("trajectory", params);
    ASSERT_EQ(tree.status, query::Status::ok) << tree.error;
    EXPECT_EQ(tree.results["count"], 3);
    EXPECT_EQ(odd_engine.run_text("trajectory", params.dump()).results_text, tree.results.dump())
        << params;
    ++compared;
  }
  EXPECT_EQ(compared, 16);

  // Typed rows of the same awkward values: the engine's rows put back into a tree, and the rows
  // through the IDL structs and Cyclone's serialisation (a service on this store), equal run()'s.
  daemon::QueryService odd_service(domain, storage::Store::open_read_only(odd_path));
  odd_service.start();
  client::QueryClient client(domain);
  std::vector<std::pair<std::string, json>> typed = {{"trajectory", {{"track", 1}}},
                                                     {"trajectory", {{"track", 7}}}};
  for (const auto& params : queries) typed.push_back({"objects", params});
  for (const auto& [kind, params] : typed) {
    const auto tree = odd_engine.run(kind, params);
    ASSERT_EQ(tree.status, query::Status::ok) << kind << params << ": " << tree.error;
    const auto rows = odd_engine.run_rows(kind, params.dump());
    ASSERT_TRUE(rows.rows.present) << kind << params;
    EXPECT_EQ(query::results_tree(rows), tree.results) << kind << params;
    const auto remote = client.query_rows(kind, params, kTimeout);
    ASSERT_EQ(remote.status, query::Status::ok) << remote.error;
    ASSERT_TRUE(remote.rows.present);
    EXPECT_EQ(query::results_tree(remote), tree.results) << kind << params;
    EXPECT_EQ(client.query(kind, params, kTimeout).results, tree.results) << kind << params;
  }
  odd_service.stop();
  fs::remove(odd_path);
  fs::remove(odd_path + "-wal");
  fs::remove(odd_path + "-shm");
}

TEST_F(QueryServiceTest, TypedRowsAnswerAsTheJsonTextAndAsTheStoreHoldsThem) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(domain), json_client(domain);
  json_client.set_typed_replies(false);
  auto store = storage::Store::open_read_only(*path_);
  query::QueryEngine local(store);
  const std::vector<std::pair<std::string, json>> queries = {
      {"objects", {{"room", "kitchen"}}},
      {"objects", {{"room", "kitchen"}, {"class", "dynamic"}}},
      {"objects", {{"room", "kitchen"}, {"limit", 1}}},
      {"objects", {{"track", 1}}},
      {"objects", {{"observation", 2}}},
      {"objects", json::object()},
      {"objects", {{"room", "kitchen"}, {"kind", "no such kind"}}},
      {"trajectory", {{"track", 1}}},
      {"trajectory", {{"track", 2}}},
  };
  for (const auto& [kind, params] : queries) {
    const auto expected = local.run(kind, params);
    ASSERT_EQ(expected.status, query::Status::ok) << kind << params << ": " << expected.error;
    const auto rows = client.query_rows(kind, params, kTimeout);
    ASSERT_EQ(rows.status, query::Status::ok) << rows.error;
    ASSERT_TRUE(rows.rows.present) << kind << params;
    EXPECT_EQ(query::results_tree(rows), expected.results) << kind << params;
    // query() (metaroomctl over DDS) builds the tree from the rows; the JSON text gives the same.
    EXPECT_EQ(client.query(kind, params, kTimeout).results, expected.results) << kind << params;
    EXPECT_EQ(json_client.query(kind, params, kTimeout).results, expected.results)
        << kind << params;
  }
  // The rows themselves are the store's records (ground truth, not the engine's JSON).
  const auto traj = client.query_rows("trajectory", {{"track", 1}}, kTimeout);
  const auto points = store.trajectory(1);
  ASSERT_TRUE(traj.rows.trajectory);
  ASSERT_EQ(traj.rows.points.size(), points.size());
  ASSERT_FALSE(points.empty());
  EXPECT_EQ(traj.results["count"], points.size());
  EXPECT_EQ(traj.rows.track.id, 1);
  EXPECT_EQ(traj.rows.track_room, "kitchen");
  EXPECT_EQ(traj.rows.track.kind, store.track(1, false)->kind);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(traj.rows.points[i].object_id, points[i].object_id);
    EXPECT_EQ(traj.rows.points[i].stamp_ns, points[i].stamp_ns);
    EXPECT_EQ(traj.rows.points[i].centroid, points[i].centroid);
    EXPECT_EQ(traj.rows.points[i].box.extents, points[i].box.extents);
    EXPECT_EQ(traj.rows.point_rooms[i], "kitchen");
  }
  storage::ObjectQuery q;
  q.track_id = 1;
  const auto objects = store.objects(q);
  const auto page = client.query_rows("objects", {{"track", 1}}, kTimeout);
  ASSERT_FALSE(page.rows.trajectory);
  ASSERT_EQ(page.rows.objects.size(), objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(page.rows.objects[i].id, objects[i].id);
    EXPECT_EQ(page.rows.objects[i].object_class, objects[i].object_class);
    EXPECT_EQ(page.rows.objects[i].box.center, objects[i].box.center);
    EXPECT_EQ(page.rows.objects[i].pickup_probability, objects[i].pickup_probability);
  }
  // Errors and the other kinds are as query() gives them: no rows.
  const auto missing = client.query_rows("trajectory", {{"track", 999}}, kTimeout);
  EXPECT_EQ(missing.status, query::Status::not_found);
  EXPECT_EQ(missing.error, "unknown track 999");
  EXPECT_FALSE(missing.rows.present);
  const auto rooms = client.query_rows("rooms", json::object(), kTimeout);
  EXPECT_FALSE(rooms.rows.present);
  EXPECT_EQ(rooms.results, local.run("rooms", json::object()).results);
}

TEST_F(QueryServiceTest, TypedPagingWalksEveryObjectOnce) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  client::QueryClient client(domain);
  std::vector<std::int64_t> ids;
  json p = {{"room", "kitchen"}, {"limit", 2}};
  for (int guard = 0; guard < 10; ++guard) {
    const auto r = client.query_rows("objects", p, kTimeout);
    ASSERT_EQ(r.status, query::Status::ok) << r.error;
    ASSERT_TRUE(r.rows.present);
    EXPECT_LE(r.rows.objects.size(), 2u);
    EXPECT_EQ(r.results["count"], r.rows.objects.size());
    EXPECT_EQ(r.results["room"], "kitchen");
    for (const auto& o : r.rows.objects) ids.push_back(o.id);
    if (r.results["next_after_id"].is_null()) break;
    p["after_id"] = r.results["next_after_id"];
  }
  EXPECT_EQ(ids, (std::vector<std::int64_t>{1, 2, 3, 4, 5}));
}

TEST_F(QueryServiceTest, TheResultLimitCountsTypedRowsToo) {
  daemon::QueryServiceOptions options;
  options.max_results_bytes = 200;  // the kitchen's five object rows are about 1 KB as CDR
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
  service.start();
  client::QueryClient client(domain);
  const auto r = client.query_rows("objects", {{"room", "kitchen"}}, kTimeout);
  EXPECT_EQ(r.status, query::Status::bad_request);
  EXPECT_NE(r.error.find("smaller page"), std::string::npos) << r.error;
  EXPECT_FALSE(r.rows.present);
}

/// A stand-in service on the query topics that answers the n-th request with `reply(n, rq)`
/// (which fills the reply's fields), for replies the real service never writes.
class FakeService {
 public:
  using Fill = std::function<void(int, metaroom_msgs_msg_dds__QueryReply_&)>;
  FakeService(const dds::Domain& d, Fill fill) : fill_(std::move(fill)) {
    const auto rq_topic = dds::create_topic(d, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                            METAROOM_TOPIC_QUERY_REQUESTS);
    const auto rep_topic = dds::create_topic(d, &metaroom_msgs_msg_dds__QueryReply__desc,
                                             METAROOM_TOPIC_QUERY_REPLIES);
    reader_ = dds::create_reader(d, rq_topic, dds::TopicKind::queries);
    writer_ = dds::create_writer(d, rep_topic, dds::TopicKind::queries);
    thread_ = std::thread([this] { run(); });
  }
  ~FakeService() {
    stop_ = true;
    thread_.join();
  }
  std::vector<std::uint8_t> formats_asked;  ///< reply_format of each request (read after stop)

 private:
  void run() {
    int n = 0;
    while (!stop_) {
      void* samples[1] = {};
      dds_sample_info_t info;
      if (dds_take(reader_.get(), samples, &info, 1, 1) <= 0) {
        std::this_thread::sleep_for(milliseconds(1));
        continue;
      }
      const auto* rq = static_cast<const metaroom_msgs_msg_dds__QueryRequest_*>(samples[0]);
      if (info.valid_data) {
        const std::string id = rq->client_id;
        formats_asked.push_back(rq->reply_format);
        metaroom_msgs_msg_dds__QueryReply_ rep{};
        rep.client_id = const_cast<char*>(id.c_str());
        rep.request_id = rq->request_id;
        rep.error = const_cast<char*>("");
        rep.results_json = const_cast<char*>("{\"count\":1}");
        rep.chunk_count = 1;
        fill_(n++, rep);
        dds_write(writer_.get(), &rep);
      }
      dds_return_loan(reader_.get(), samples, 1);
    }
  }
  Fill fill_;
  dds::Entity reader_, writer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST_F(QueryServiceTest, MalformedTypedRepliesAreInternalErrorsNamingTheFault) {
  metaroom_msgs_msg_dds__QueryObject_ object{};
  object.room = const_cast<char*>("kitchen");
  object.kind = const_cast<char*>("chair");
  object.object_class = 9;  // no such class
  metaroom_msgs_msg_dds__QueryTrack_ tracks[2] = {};
  for (auto& t : tracks) {
    t.room = const_cast<char*>("kitchen");
    t.kind = const_cast<char*>("chair");
  }
  metaroom_msgs_msg_dds__QueryTrajectoryPoint_ point{};
  point.room = const_cast<char*>("kitchen");
  auto seq = [](auto& s, auto* buffer, std::uint32_t n) {
    s._buffer = buffer;
    s._length = s._maximum = n;
    s._release = false;
  };
  FakeService fake(domain, [&](int n, metaroom_msgs_msg_dds__QueryReply_& rep) {
    rep.format = query::kReplyRows;
    if (n == 0) seq(rep.objects, &object, 1);  // unknown class
    if (n == 1) seq(rep.points, &point, 1);    // points without their track
    if (n == 2) {                              // a track and object rows at once
      object.object_class = 1;
      seq(rep.track, tracks, 1);
      seq(rep.objects, &object, 1);
    }
    if (n == 3) {  // a bad track state
      tracks[0].state = 4;
      seq(rep.track, tracks, 1);
    }
    if (n == 4) rep.format = 7;  // a format this client does not know
    if (n == 5) {                // well formed: one object row
      object.object_class = 1;
      seq(rep.objects, &object, 1);
    }
  });
  client::QueryClient client(domain);
  ASSERT_TRUE(client.wait_for_service(kTimeout));
  const std::vector<std::string> faults = {"unknown class 9", "points without their track",
                                           "both a track and object rows", "unknown state 4",
                                           "unknown format 7"};
  for (const auto& fault : faults) {
    const auto r = client.query_rows("objects", {{"room", "kitchen"}}, kTimeout);
    EXPECT_EQ(r.status, query::Status::internal) << fault;
    EXPECT_NE(r.error.find(fault), std::string::npos) << r.error;
    EXPECT_FALSE(r.rows.present) << fault;
    EXPECT_TRUE(r.results.is_null()) << fault;
  }
  const auto good = client.query_rows("objects", {{"room", "kitchen"}}, kTimeout);
  ASSERT_EQ(good.status, query::Status::ok) << good.error;
  ASSERT_EQ(good.rows.objects.size(), 1u);
  EXPECT_EQ(good.rows.object_rooms[0], "kitchen");
  EXPECT_EQ(good.rows.objects[0].kind, "chair");
}

TEST_F(QueryServiceTest, AnUnknownReplyFormatIsABadRequestNamingIt) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_));
  service.start();
  const auto rq_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                          METAROOM_TOPIC_QUERY_REQUESTS);
  const auto rep_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryReply__desc,
                                           METAROOM_TOPIC_QUERY_REPLIES);
  auto writer = dds::create_writer(domain, rq_topic, dds::TopicKind::queries);
  auto reader = dds::create_reader(domain, rep_topic, dds::TopicKind::queries);
  ASSERT_TRUE(dds::wait_for_readers(writer.get(), 1, DDS_SECS(10)));
  // Matched both ways: the service's reply writer and this reader.
  for (int i = 0; i < 1000; ++i) {
    dds_subscription_matched_status_t st{};
    dds_get_subscription_matched_status(reader.get(), &st);
    if (st.current_count > 0) break;
    std::this_thread::sleep_for(milliseconds(10));
  }
  metaroom_msgs_msg_dds__QueryRequest_ rq{};
  rq.client_id = const_cast<char*>("raw-client");
  rq.request_id = 41;
  rq.kind = const_cast<char*>("objects");
  rq.params_json = const_cast<char*>("{\"room\":\"kitchen\"}");
  rq.reply_format = 7;
  ASSERT_EQ(dds_write(writer.get(), &rq), DDS_RETCODE_OK);
  std::string error;
  int status = -1;
  for (int i = 0; i < 2000 && status < 0; ++i) {
    void* samples[1] = {};
    dds_sample_info_t info;
    if (dds_take(reader.get(), samples, &info, 1, 1) > 0) {
      const auto* r = static_cast<const metaroom_msgs_msg_dds__QueryReply_*>(samples[0]);
      if (info.valid_data && r->request_id == 41) {
        status = r->status;
        error = r->error;
        EXPECT_EQ(r->format, query::kReplyJson);
      }
      dds_return_loan(reader.get(), samples, 1);
    } else {
      std::this_thread::sleep_for(milliseconds(5));
    }
  }
  EXPECT_EQ(status, static_cast<int>(query::Status::bad_request));
  EXPECT_NE(error.find("unknown reply_format 7"), std::string::npos) << error;
}

/// A client of its own participant that announces its request writer first and its reply
/// reader only when asked: the order in which a busy service may discover a new client's two
/// endpoints (the reply race of bench/BENCHMARKS.md, "Query API", session 17).
class LateReaderClient {
 public:
  explicit LateReaderClient(int domain_id) : domain_(domain_id, "") {
    request_topic_ = dds::create_topic(domain_, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                       METAROOM_TOPIC_QUERY_REQUESTS);
    reply_topic_ = dds::create_topic(domain_, &metaroom_msgs_msg_dds__QueryReply__desc,
                                     METAROOM_TOPIC_QUERY_REPLIES);
    writer_ = dds::create_writer(domain_, request_topic_, dds::TopicKind::queries);
  }
  bool wait_for_service() { return dds::wait_for_readers(writer_.get(), 1, DDS_SECS(10)); }
  void send(std::uint64_t id, const char* kind, const char* params) {
    metaroom_msgs_msg_dds__QueryRequest_ rq{};
    rq.client_id = const_cast<char*>("late-reader");
    rq.request_id = id;
    rq.kind = const_cast<char*>(kind);
    rq.params_json = const_cast<char*>(params);
    ASSERT_EQ(dds_write(writer_.get(), &rq), DDS_RETCODE_OK);
  }
  void create_reader() {
    reader_ = dds::create_reader(domain_, reply_topic_, dds::TopicKind::queries);
  }
  /// Statuses of the first reply samples to `ids` received within `timeout`, by request id.
  std::map<std::uint64_t, int> replies(std::size_t count, milliseconds timeout) {
    std::map<std::uint64_t, int> got;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
      void* samples[4] = {};
      dds_sample_info_t infos[4];
      const dds_return_t n = dds_take(reader_.get(), samples, infos, 4, 4);
      for (dds_return_t i = 0; i < n; ++i) {
        const auto* r = static_cast<const metaroom_msgs_msg_dds__QueryReply_*>(samples[i]);
        if (infos[i].valid_data && std::string(r->client_id) == "late-reader" &&
            r->chunk_index == 0)
          got[r->request_id] = r->status;
      }
      if (n > 0)
        dds_return_loan(reader_.get(), samples, n);
      else
        std::this_thread::sleep_for(milliseconds(5));
    }
    return got;
  }

 private:
  dds::Domain domain_;
  dds_entity_t request_topic_ = 0, reply_topic_ = 0;
  dds::Entity writer_, reader_;
};

// A request that arrives before the service has matched its client's reply reader is held, not
// answered into the void: once the reader appears (here 300 ms later) the replies come, quick
// and slow kinds alike, on the listener path and on the service-thread path. With the hold
// switched off (reply_match_wait_ms 0, the behaviour before session 17) the replies are lost and
// the client would time out.
TEST_F(QueryServiceTest, ARequestIsHeldUntilItsClientsReplyReaderIsMatched) {
  for (const bool in_listener : {true, false}) {
    SCOPED_TRACE(in_listener ? "answer_in_listener" : "service thread");
    daemon::QueryServiceOptions options;
    options.answer_in_listener = in_listener;
    daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
    service.start();
    LateReaderClient client(212);
    ASSERT_TRUE(client.wait_for_service());
    client.send(1, "rooms", "{}");
    client.send(2, "status", "{}");  // the slow lane's
    std::this_thread::sleep_for(milliseconds(300));
    EXPECT_EQ(service.served(), 0u);
    // Both paths hold both (the service thread no longer waits for the first inline).
    EXPECT_EQ(service.held_for_match(), 2u);
    client.create_reader();
    const auto got = client.replies(2, kTimeout);
    ASSERT_EQ(got.size(), 2u);
    EXPECT_EQ(got.at(1), static_cast<int>(query::Status::ok));
    EXPECT_EQ(got.at(2), static_cast<int>(query::Status::ok));
    ASSERT_EQ(served_soon(service, 2), 2u);
    const auto times = service.answer_times();
    ASSERT_EQ(times.size(), 2u);
    for (const auto& t : times) EXPECT_GE(t.match_wait_ms, 250.0) << t.kind;
  }
  daemon::QueryServiceOptions off;
  off.reply_match_wait_ms = 0;
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, off);
  service.start();
  LateReaderClient client(212);
  ASSERT_TRUE(client.wait_for_service());
  client.send(1, "rooms", "{}");
  ASSERT_EQ(served_soon(service, 1), 1u);  // answered at once, to no reader
  client.create_reader();
  EXPECT_TRUE(client.replies(1, milliseconds(1000)).empty());
  EXPECT_EQ(service.held_for_match(), 0u);
}

// The hold looks through every reader the reply writer has matched, however many: with 70 other
// clients' reply readers on the topic (more than one call's first array of 64), a new client's
// request is still held until its own reader is there, not answered into the void.
TEST_F(QueryServiceTest, ARequestIsHeldWhenTheReplyWriterHasMatchedManyOtherReaders) {
  daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {});
  service.start();
  dds::Domain crowd(212, "");
  const auto reply_topic = dds::create_topic(crowd, &metaroom_msgs_msg_dds__QueryReply__desc,
                                             METAROOM_TOPIC_QUERY_REPLIES);
  std::vector<dds::Entity> readers;
  for (int i = 0; i < 70; ++i)
    readers.push_back(dds::create_reader(crowd, reply_topic, dds::TopicKind::queries));
  // Every crowd reader has matched the service's reply writer (discovery is symmetric here).
  const auto deadline = std::chrono::steady_clock::now() + kTimeout;
  for (const auto& r : readers) {
    dds_instance_handle_t h = 0;
    while (dds_get_matched_publications(r.get(), &h, 1) < 1 &&
           std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(milliseconds(5));
    ASSERT_GE(dds_get_matched_publications(r.get(), &h, 1), 1);
  }
  std::this_thread::sleep_for(milliseconds(200));
  LateReaderClient client(212);
  ASSERT_TRUE(client.wait_for_service());
  client.send(1, "rooms", "{}");
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(service.served(), 0u);
  EXPECT_EQ(service.held_for_match(), 1u);
  client.create_reader();
  const auto got = client.replies(1, kTimeout);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got.at(1), static_cast<int>(query::Status::ok));
}

// A client whose reply reader never comes costs one bounded wait: its request is answered (to
// no one) after reply_match_wait_ms, and the service goes on answering others meanwhile, on the
// listener path and on the service-thread path alike.
TEST_F(QueryServiceTest, ARequestWhoseReplyReaderNeverComesIsAnsweredAfterTheWait) {
  for (const bool in_listener : {true, false}) {
    SCOPED_TRACE(in_listener ? "answer_in_listener" : "service thread");
    daemon::QueryServiceOptions options;
    options.reply_match_wait_ms = 1500;
    options.answer_in_listener = in_listener;
    daemon::QueryService service(domain, storage::Store::open_read_only(*path_), {}, options);
    service.start();
    LateReaderClient mute(212);
    ASSERT_TRUE(mute.wait_for_service());
    const auto t0 = std::chrono::steady_clock::now();
    mute.send(1, "rooms", "{}");
    client::QueryClient other(domain);
    ASSERT_TRUE(other.wait_for_service(kTimeout));
    const auto r = other.query("rooms", json::object(), kTimeout);
    EXPECT_EQ(r.status, query::Status::ok);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(1500));  // not behind the mute
    ASSERT_EQ(served_soon(service, 2), 2u);
    EXPECT_GE(std::chrono::steady_clock::now() - t0, milliseconds(1500));
    EXPECT_EQ(service.held_for_match(), 1u);
  }
}

// A reply that does not come names which side failed: here a "service" takes the request (its
// reliable reader acknowledges it) and never answers.
TEST_F(QueryServiceTest, ATimeoutSaysWhetherTheServiceAcknowledgedTheRequest) {
  const auto rq_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                          METAROOM_TOPIC_QUERY_REQUESTS);
  const auto rep_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryReply__desc,
                                           METAROOM_TOPIC_QUERY_REPLIES);
  auto silent_reader = dds::create_reader(domain, rq_topic, dds::TopicKind::queries);
  auto silent_writer = dds::create_writer(domain, rep_topic, dds::TopicKind::queries);
  client::QueryClient client(domain);
  ASSERT_TRUE(client.wait_for_service(kTimeout));
  try {
    client.query("rooms", json::object(), milliseconds(300));
    FAIL() << "a reply came from a service that never answers";
  } catch (const client::BackendUnavailable& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no reply to rooms request 1 within 300 ms"), std::string::npos) << what;
    EXPECT_NE(what.find("acknowledged the request; its reply did not arrive"), std::string::npos)
        << what;
  }
}

}  // namespace
