// Query latency over DDS loopback (issue 8): a store of 2,000 observations and 100,000 objects
// (20 rooms x 100 observations x 50 objects, 1,000 tracks of 100 sightings, synthetic rows
// written through the Store API), the query service on a private domain, and a client asking
// for trajectories and object pages while a writer thread keeps committing observations (the
// daemon ingesting). Prints p50 / p99 / max per query kind and the load average before and
// after.
//
// The client runs in a child process (forked before any DDS entity exists) with its own
// participant, as metaroomctl does, so requests and replies really cross the loopback
// interface; --in-process puts it on the service's participant instead (Cyclone then delivers
// locally, without the network: the first session's figures were measured that way).
//
// --realtime P runs the query path (both processes' DDS threads, the service, the client) at
// SCHED_FIFO priority P, as a robot would run a latency-critical service, while the simulated
// ingest stays at normal priority: it separates what the service costs from what waiting for a
// CPU among other processes costs (needs CAP_SYS_NICE).
//
// --config FILE runs the service exactly as metaroomd configures it from that metaroomd.toml
// (daemon::query_service_options: [query] realtime_priority, the [change_report] navigation, and
// the Cyclone XML of [dds] config_file, empty = embedded), with the client at normal priority as
// metaroomctl would be. --cyclone FILE gives both processes that Cyclone XML instead (transport
// variants). The service process's threads (name, policy, priority) and the UDP datagrams sent
// on this host during the run (/proc/net/snmp, includes any other DDS traffic) are printed.
//
// --client-realtime P runs the client process (its thread and its Cyclone threads) at SCHED_FIFO
// P: a real-time client of the daemon, as opposed to metaroomctl at normal priority.
//
// --service-thread-only (with --config) creates the service's DDS domain plainly, so that only
// the query service thread gets the configured priority and Cyclone's threads do not (the
// daemon's open_daemon_domain gives them the priority too): does their priority matter?
//
// --tree-json makes the service build each reply's JSON tree and dump it (the session-2 path)
// instead of writing object pages and trajectories as text from the rows (the same bytes).
//
// --without-page-indices drops schema 3's object-page indices from the store first (the plans
// of schema 2, for comparison; the store is then no longer as the daemon writes it).
//
// Where the time goes (session 4): every query is timed on both sides with CLOCK_MONOTONIC
// (steady_clock, one clock for both processes): client write, service take, service's last
// reply write, client take, client parse; the service thread's own CPU time, minor faults and
// context switches during the engine's answer; whether a writer commit overlapped. The
// breakdown prints medians for all queries, those over 5 ms and those at or over the p99;
// --trace FILE.csv writes one row per query.
//
// --workers N adds N CPU-bound threads (sorting 1 M floats over and over) in the daemon's worker
// scheduling class (daemon::apply_worker_scheduling: --worker-policy other|batch|idle,
// --worker-nice K, default other at 10), as the pipeline's workers are while sweeps arrive.
// --no-writer leaves the ingest writer out (is it the commits?). --mmap BYTES sets the
// service's PRAGMA mmap_size (QueryServiceOptions::mmap_bytes; 0: read with pread).
//
// Session 5: the service answers trajectories and object pages from the read model
// (client/read_model.hpp) as metaroomd's does, and the writer refreshes the model after each
// commit on its own connection, as metaroomd's pipeline workers do. --no-read-model: SQLite only.
//
//   query_bench [--store PATH] [--queries N] [--keep] [--in-process] [--domain D] [--realtime P]
//               [--client-realtime P] [--config metaroomd.toml] [--cyclone cyclonedds.xml]
//               [--tree-json] [--service-thread-only] [--without-page-indices] [--trace CSV]
//               [--no-writer] [--no-read-model] [--json-replies] [--waitset] [--mmap BYTES]
//               [--no-reply-hold]
//               [--workers N [--worker-policy P] [--worker-nice K]]
// Session 6: the client asks for typed rows (QueryClient::query_rows: IDL sequences that Cyclone
// deserialises, no JSON parse of the rows), as a robot node would; --json-replies asks for the
// JSON text and parses it into a tree (sessions 1-5). The service answers the quick kinds in the
// request reader's listener, on Cyclone's receive thread (QueryServiceOptions::
// answer_in_listener); --waitset wakes the service thread through a waitset instead (sessions
// 1-5). --no-reply-hold answers at once even when the client's reply reader is not matched yet
// (QueryServiceOptions::reply_match_wait_ms 0, before session 17: what the hold check costs).
// The profile's "typed rows" lines time the
// service's run_rows and the client's conversion of the rows without DDS.
//
// A plain harness (not Google Benchmark): the figures are latency percentiles.

#include "client/query_client.hpp"
#include "daemon/config.hpp"
#include "daemon/query_service.hpp"
#include "daemon/service.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

using namespace metaroom;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kRooms = 20, kObsPerRoom = 100, kObjectsPerObs = 50;
constexpr std::int64_t kT0 = 1796112000LL * 1000000000LL, kMinute = 60LL * 1000000000LL;

PointCloud small_cloud(std::mt19937& rng, int n, double cx, double cy) {
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud c;
  for (int i = 0; i < n; ++i)
    c.xyz.emplace_back(static_cast<float>(cx) + u(rng), static_cast<float>(cy) + u(rng),
                       0.3f + u(rng));
  return c;
}

storage::ObservationCommit make_commit(std::mt19937& rng, storage::Id room, std::int64_t t,
                                       const std::vector<storage::Id>& track_ids, bool metaroom) {
  storage::ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = t;
  c.observation.cloud = small_cloud(rng, 200, 2, 2);
  if (metaroom) c.metaroom = storage::MetaroomUpdate{small_cloud(rng, 2000, 2, 2), false};
  std::uniform_real_distribution<double> u(0.0, 5.0);
  for (int k = 0; k < kObjectsPerObs; ++k) {
    storage::ObjectRecord o;
    o.stamp_ns = t;
    const double x = u(rng), y = u(rng);
    o.cloud = small_cloud(rng, 20, x, y);
    o.centroid = {x, y, 0.3};
    o.box.center = o.centroid;
    o.box.extents = {0.4, 0.4, 0.4};
    o.object_class = static_cast<storage::ObjectClass>(1 + k % 3);
    o.kind = k % 2 ? "chair" : "box";
    o.point_count = 20;
    c.objects.push_back(o);
    storage::TrackUpdate tu;
    tu.track.id = track_ids.empty() ? 0 : track_ids[static_cast<std::size_t>(k)];
    tu.track.room_id = room;
    tu.track.object_class = o.object_class;
    tu.track.kind = o.kind;
    tu.track.first_seen_ns = kT0;
    tu.track.last_seen_ns = t;
    tu.object_indices = {static_cast<std::size_t>(k)};
    c.tracks.push_back(tu);
  }
  return c;
}

struct Percentiles {
  double p50, p99, max;
};
Percentiles percentiles(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  auto at = [&](double q) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(q * ms.size()))];
  };
  return {at(0.50), at(0.99), ms.back()};
}

/// This process's resident set (VmRSS of /proc/self/status) [kB], or 0.
long rss_kb() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return 0;
}

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

/// UDP datagrams sent (OutDatagrams of /proc/net/snmp), or -1.
long long udp_out_datagrams() {
  std::ifstream in("/proc/net/snmp");
  std::string header, values;
  while (std::getline(in, header) && std::getline(in, values)) {
    if (header.rfind("Udp:", 0) != 0) continue;
    std::istringstream h(header), v(values);
    std::string name, value;
    while (h >> name && v >> value)
      if (name == "OutDatagrams") return std::stoll(value);
  }
  return -1;
}

/// This process's threads as "name policy/priority" (from /proc/self/task/*/stat).
std::string thread_policies() {
  std::string out;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream in(task.path() / "stat");
    std::string stat;
    std::getline(in, stat);
    const auto open = stat.find('('), close = stat.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    std::vector<std::string> f((std::istream_iterator<std::string>(rest)),
                               std::istream_iterator<std::string>());
    // Fields from 3 (state) on: rt_priority is field 40, policy 41.
    if (f.size() < 39) continue;
    const int policy = std::stoi(f[38]);
    out += " " + stat.substr(open + 1, close - open - 1) + ":" +
           (policy == SCHED_FIFO ? "FIFO/" + f[37]
            : policy == SCHED_RR ? "RR/" + f[37]
                                 : "OTHER");
  }
  return out;
}

/// Where the service's time goes, without DDS and without the writer: the store read alone, the
/// engine (store read + JSON building), the JSON text (dump), and the engine's direct text path
/// (run_text, what the service uses: store read + text), per query kind.
void profile_engine(const std::string& path, std::int64_t tracks,
                    const std::vector<storage::Id>& room_ids, int n) {
  auto store = storage::Store::open_read_only(path);
  store.database().exec("PRAGMA mmap_size=1073741824");
  query::QueryEngine engine(store);
  auto model_store = storage::Store::open_read_only(path);
  const query::ReadModel model(model_store);
  query::QueryEngine model_engine(model_store);
  model_engine.use_read_model(&model);
  std::vector<double> model_traj, model_obj, rows_obj;
  int rows_differ = 0;
  int model_differs = 0;
  std::mt19937 rng(11);
  std::uniform_int_distribution<std::int64_t> pick_track(1, tracks);
  std::uniform_int_distribution<std::size_t> pick_room(0, room_ids.size() - 1);
  std::vector<double> read_t, engine_t, dump_t, read_o, engine_o, dump_o, text_traj, text_obj,
      parse_o;
  auto ms_since = [](Clock::time_point a) {
    return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
  };
  for (int i = 0; i < n; ++i) {
    const std::int64_t track = pick_track(rng);
    auto a = Clock::now();
    const auto points = store.trajectory(track);
    read_t.push_back(ms_since(a));
    a = Clock::now();
    const auto r = engine.run("trajectory", nlohmann::json{{"track", track}});
    engine_t.push_back(ms_since(a));
    a = Clock::now();
    const std::string text = r.results.dump();
    dump_t.push_back(ms_since(a));
    a = Clock::now();
    const auto rt = engine.run_text("trajectory", nlohmann::json{{"track", track}}.dump());
    text_traj.push_back(ms_since(a));
    if (rt.results_text != text) std::fprintf(stderr, "profile: run_text differs (trajectory)\n");
    a = Clock::now();
    const auto mt = model_engine.run_text("trajectory", nlohmann::json{{"track", track}}.dump());
    model_traj.push_back(ms_since(a));
    model_differs += mt.results_text != text;

    const std::size_t room = pick_room(rng);
    storage::ObjectQuery q;
    q.room_id = room_ids[room];
    q.object_class = static_cast<storage::ObjectClass>(1 + i % 3);
    q.limit = 101;
    a = Clock::now();
    const auto object_rows = store.objects(q);
    read_o.push_back(ms_since(a));
    const char* classes[] = {"static", "semi_dynamic", "dynamic"};
    a = Clock::now();
    const auto ro = engine.run("objects", nlohmann::json{{"room", "room" + std::to_string(room)},
                                                         {"class", classes[i % 3]},
                                                         {"limit", 100}});
    engine_o.push_back(ms_since(a));
    a = Clock::now();
    const std::string text_o = ro.results.dump();
    dump_o.push_back(ms_since(a));
    a = Clock::now();
    const auto rto =
        engine.run_text("objects", nlohmann::json{{"room", "room" + std::to_string(room)},
                                                  {"class", classes[i % 3]},
                                                  {"limit", 100}}
                                       .dump());
    text_obj.push_back(ms_since(a));
    a = Clock::now();
    const auto mo =
        model_engine.run_text("objects", nlohmann::json{{"room", "room" + std::to_string(room)},
                                                        {"class", classes[i % 3]},
                                                        {"limit", 100}}
                                             .dump());
    model_obj.push_back(ms_since(a));
    model_differs += mo.results_text != rto.results_text;
    a = Clock::now();
    const auto rows =
        model_engine.run_rows("objects", nlohmann::json{{"room", "room" + std::to_string(room)},
                                                        {"class", classes[i % 3]},
                                                        {"limit", 100}}
                                             .dump());
    rows_obj.push_back(ms_since(a));
    rows_differ += query::results_tree(rows) != ro.results;
    a = Clock::now();
    const auto parsed = nlohmann::json::parse(rto.results_text);  // what the client does
    parse_o.push_back(ms_since(a));
    if (rto.results_text != text_o) std::fprintf(stderr, "profile: run_text differs (objects)\n");
    if (points.empty() || object_rows.empty() || text.empty() || text_o.empty() || parsed.empty())
      std::fprintf(stderr, "profile: empty answer\n");
  }
  auto line = [](const char* what, const std::vector<double>& v) {
    const auto p = percentiles(v);
    std::printf("  %-34s p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", what, p.p50, p.p99, p.max);
  };
  std::printf("engine alone (no DDS, no writer), %d queries each:\n", n);
  line("trajectory: store.trajectory()", read_t);
  line("trajectory: engine.run()", engine_t);
  line("trajectory: results.dump()", dump_t);
  line("trajectory: engine.run_text()", text_traj);
  line("objects room+class: store.objects()", read_o);
  line("objects room+class: engine.run()", engine_o);
  line("objects room+class: results.dump()", dump_o);
  line("objects room+class: run_text()", text_obj);
  line("objects room+class: json::parse", parse_o);
  line("trajectory: run_text(), read model", model_traj);
  line("objects room+class: run_text(), model", model_obj);
  line("objects room+class: run_rows(), model", rows_obj);
  if (rows_differ != 0)
    std::printf("  typed rows differing from the tree: %d (should be 0)\n", rows_differ);
  if (model_differs != 0)
    std::printf("  read model answers differing from SQL: %d (should be 0)\n", model_differs);
  std::fflush(stdout);
}

std::int64_t ns_of(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

/// One query as the client saw it (steady_clock ns, comparable with the service's AnswerTime),
/// with the client thread's minor page faults and context switches during it.
struct ClientRecord {
  std::uint64_t request_id = 0;
  int kind = 0;  // 0 trajectory, 1 objects room+class, 2 objects by track
  std::int64_t start_ns = 0, sent_ns = 0, received_ns = 0, decoded_ns = 0;
  long minflt = 0, nvcsw = 0, nivcsw = 0;
};

/// The client's side: `queries` rounds of a trajectory, an objects-by-room+class page and an
/// objects-by-track page; prints the percentiles and writes one ClientRecord per query to
/// `records_path` (for the parent's breakdown).
int run_client(const dds::Domain& domain, int queries, std::int64_t tracks, std::size_t rooms,
               const std::string& records_path, bool json_replies) {
  client::QueryClient client(domain);
  // Typed rows (QueryClient::query_rows, what a robot node calls) unless --json-replies: the
  // JSON text of results_json parsed into a tree (sessions 1-5).
  client.set_typed_replies(!json_replies);
  if (!client.wait_for_service(std::chrono::seconds(20))) {
    std::fprintf(stderr, "query service not matched\n");
    return 1;
  }
  std::mt19937 rng(8);
  std::uniform_int_distribution<std::int64_t> pick_track(1, tracks);
  std::uniform_int_distribution<std::size_t> pick_room(0, rooms - 1);
  const char* classes[] = {"static", "semi_dynamic", "dynamic"};
  std::vector<double> traj_ms, obj_ms, obj_track_ms;
  std::size_t traj_points = 0, obj_rows = 0;
  int failures = 0;
  std::vector<ClientRecord> records;
  records.reserve(3 * static_cast<std::size_t>(queries));
  auto timed = [&](const char* kind, const nlohmann::json& p, std::vector<double>& out) {
    rusage u0{}, u1{};
    getrusage(RUSAGE_THREAD, &u0);
    const auto a = Clock::now();
    const auto r = json_replies ? client.query(kind, p, std::chrono::seconds(10))
                                : client.query_rows(kind, p, std::chrono::seconds(10));
    const auto b = Clock::now();
    getrusage(RUSAGE_THREAD, &u1);
    out.push_back(std::chrono::duration<double, std::milli>(b - a).count());
    const auto& t = client.last_timing();
    records.push_back({t.request_id,
                       &out == &traj_ms  ? 0
                       : &out == &obj_ms ? 1
                                         : 2,
                       ns_of(a), ns_of(t.sent), ns_of(t.received), ns_of(b),
                       u1.ru_minflt - u0.ru_minflt, u1.ru_nvcsw - u0.ru_nvcsw,
                       u1.ru_nivcsw - u0.ru_nivcsw});
    if (r.status != query::Status::ok) {
      ++failures;
      std::fprintf(stderr, "%s failed: %s\n", kind, r.error.c_str());
    }
    // Rows received, from the tree or the typed rows.
    if (r.rows.present) return r.rows.trajectory ? r.rows.points.size() : r.rows.objects.size();
    const char* key = std::strcmp(kind, "trajectory") == 0 ? "points" : "objects";
    return r.results.contains(key) ? r.results[key].size() : std::size_t{0};
  };
  for (int i = 0; i < 20; ++i)
    client.query("rooms", nlohmann::json::object(), std::chrono::seconds(10));  // warm-up
  for (int i = 0; i < queries; ++i) {
    traj_points += timed("trajectory", {{"track", pick_track(rng)}}, traj_ms);
    const std::string room = "room" + std::to_string(pick_room(rng));
    obj_rows +=
        timed("objects", {{"room", room}, {"class", classes[i % 3]}, {"limit", 100}}, obj_ms);
    timed("objects", {{"track", pick_track(rng)}, {"limit", 100}}, obj_track_ms);
  }
  const auto t = percentiles(traj_ms), o = percentiles(obj_ms), ot = percentiles(obj_track_ms);
  std::printf("trajectory (avg %.0f points)          n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              static_cast<double>(traj_points) / queries, traj_ms.size(), t.p50, t.p99, t.max);
  std::printf("objects by room+class (avg %.0f rows) n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              static_cast<double>(obj_rows) / queries, obj_ms.size(), o.p50, o.p99, o.max);
  std::printf("objects by track (limit 100)         n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
              obj_track_ms.size(), ot.p50, ot.p99, ot.max);
  std::fflush(stdout);
  if (!records_path.empty()) {
    std::ofstream f(records_path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(records.data()),
            static_cast<std::streamsize>(records.size() * sizeof(ClientRecord)));
  }
  return failures == 0 ? 0 : 1;
}

struct Window {
  std::int64_t begin_ns, end_ns;
};

/// Where the slow round trips went: each client record joined with the service's answer of the
/// same request id, split into request transit (client write returned -> service took it),
/// service (took -> last reply written), reply transit (written -> client's take returned, which
/// includes waking the client), client decode (-> parsed) and client send (start -> write
/// returned); and whether a writer commit or a heavy worker burst overlapped it.
void breakdown(const std::vector<ClientRecord>& client,
               const std::vector<daemon::AnswerTime>& service, const std::vector<Window>& commits,
               const std::string& trace_path) {
  std::unordered_map<std::uint64_t, const daemon::AnswerTime*> by_id;
  for (const auto& a : service) by_id[a.request_id] = &a;
  struct Row {
    double total, send, req, svc, engine, rep, decode;
    bool commit;
    long minflt, nivcsw;
    double engine_cpu;
    long s_minflt, s_nvcsw, s_nivcsw;
  };
  std::vector<Row> rows;
  std::ofstream trace;
  if (!trace_path.empty()) {
    trace.open(trace_path);
    trace << "request_id,kind,start_ns,taken_ns,total_ms,send_ms,request_ms,service_ms,engine_ms,"
             "reply_ms,decode_ms,"
             "commit_overlap,client_minflt,client_nvcsw,client_nivcsw,engine_cpu_ms,service_minflt,"
             "service_nvcsw,service_nivcsw\n";
  }
  auto ms = [](std::int64_t a, std::int64_t b) { return (b - a) / 1e6; };
  for (const auto& c : client) {
    const auto it = by_id.find(c.request_id);
    if (it == by_id.end()) continue;
    const auto& a = *it->second;
    bool overlap = false;
    for (const auto& w : commits)
      if (w.begin_ns < c.decoded_ns && w.end_ns > c.start_ns) overlap = true;
    Row r{ms(c.start_ns, c.decoded_ns),
          ms(c.start_ns, c.sent_ns),
          ms(c.sent_ns, a.taken_ns),
          ms(a.taken_ns, a.written_ns),
          a.engine_ms,
          ms(a.written_ns, c.received_ns),
          ms(c.received_ns, c.decoded_ns),
          overlap,
          c.minflt,
          c.nivcsw,
          a.engine_cpu_ms,
          a.minflt,
          a.nvcsw,
          a.nivcsw};
    rows.push_back(r);
    if (trace)
      trace << c.request_id << ',' << c.kind << ',' << c.start_ns << ',' << a.taken_ns << ','
            << r.total << ',' << r.send << ',' << r.req << ',' << r.svc << ',' << r.engine << ','
            << r.rep << ',' << r.decode << ',' << overlap << ',' << c.minflt << ',' << c.nvcsw
            << ',' << c.nivcsw << ',' << a.engine_cpu_ms << ',' << a.minflt << ',' << a.nvcsw << ','
            << a.nivcsw << '\n';
  }
  if (trace) {
    std::ofstream w(trace_path + ".commits.csv");
    w << "begin_ns,end_ns\n";
    for (const auto& c : commits) w << c.begin_ns << ',' << c.end_ns << '\n';
  }
  if (rows.empty()) return;
  auto summary = [&](const char* what, const std::vector<const Row*>& sel) {
    if (sel.empty()) return;
    std::vector<double> t, sd, rq, sv, en, rp, dc, cpu;
    int commit = 0;
    long flt = 0, ivc = 0, sflt = 0, svc_v = 0, svc_iv = 0;
    for (const Row* r : sel) {
      cpu.push_back(r->engine_cpu);
      sflt += r->s_minflt;
      svc_v += r->s_nvcsw;
      svc_iv += r->s_nivcsw;
      t.push_back(r->total);
      sd.push_back(r->send);
      rq.push_back(r->req);
      sv.push_back(r->svc);
      en.push_back(r->engine);
      rp.push_back(r->rep);
      dc.push_back(r->decode);
      commit += r->commit;
      flt += r->minflt;
      ivc += r->nivcsw;
    }
    auto med = [](std::vector<double> v) { return percentiles(std::move(v)).p50; };
    auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return s / static_cast<double>(v.size());
    };
    std::printf(
        "  %-22s n=%-5zu total %.2f | send %.2f  request %.2f  service %.2f (engine %.2f)  reply "
        "%.2f  decode %.2f ms (median; mean %.2f: %.2f %.2f %.2f %.2f %.2f)  commit overlap %.0f %%"
        "  client minflt %.1f  involuntary switches %.2f per query\n",
        what, sel.size(), med(t), med(sd), med(rq), med(sv), med(en), med(rp), med(dc), mean(t),
        mean(sd), mean(rq), mean(sv), mean(rp), mean(dc), 100.0 * commit / sel.size(),
        static_cast<double>(flt) / sel.size(), static_cast<double>(ivc) / sel.size());
    const double n = static_cast<double>(sel.size());
    std::printf(
        "  %-22s engine CPU %.2f ms (median; mean %.2f, engine wall mean %.2f); service thread "
        "per query: minflt %.1f, blocked %.2f, preempted %.2f\n",
        "", med(cpu), mean(cpu), mean(en), sflt / n, svc_v / n, svc_iv / n);
  };
  std::vector<const Row*> all, slow, top;
  std::vector<double> totals;
  for (const auto& r : rows) totals.push_back(r.total);
  const double p99 = percentiles(totals).p99;
  for (const auto& r : rows) {
    all.push_back(&r);
    if (r.total >= 5.0) slow.push_back(&r);
    if (r.total >= p99) top.push_back(&r);
  }
  std::printf(
      "round trip breakdown (all three kinds; commits: %zu, %.1f %% of the run's time):\n",
      commits.size(), commits.empty() ? 0.0 : [&] {
        double busy = 0;
        for (const auto& w : commits) busy += (w.end_ns - w.begin_ns);
        return 100.0 * busy / static_cast<double>(commits.back().end_ns - commits.front().begin_ns);
      }());
  summary("all", all);
  summary(">= 5 ms", slow);
  summary(">= p99", top);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = (std::filesystem::temp_directory_path() / "query_bench.db").string();
  int queries = 2000, domain_id = 213, realtime = 0, client_realtime = 0;
  bool keep = false, in_process = false, drop_indices = false, tree_json = false,
       service_thread_only = false;
  std::string config_path, cyclone_path, trace_path;
  int busy_workers = 0;
  bool no_writer = false, no_read_model = false, json_replies = false, waitset = false,
       no_reply_hold = false;
  long long mmap_bytes = -1;  // --mmap: the service's PRAGMA mmap_size (-1: its default)
  daemon::ProcessingParams worker_sched;  // --worker-policy / --worker-nice of --workers
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--store") && i + 1 < argc)
      path = argv[++i];
    else if (!std::strcmp(argv[i], "--queries") && i + 1 < argc)
      queries = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--domain") && i + 1 < argc)
      domain_id = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--keep"))
      keep = true;
    else if (!std::strcmp(argv[i], "--in-process"))
      in_process = true;
    else if (!std::strcmp(argv[i], "--service-thread-only"))
      service_thread_only = true;
    else if (!std::strcmp(argv[i], "--tree-json"))
      tree_json = true;
    else if (!std::strcmp(argv[i], "--without-page-indices"))
      drop_indices = true;
    else if (!std::strcmp(argv[i], "--realtime") && i + 1 < argc)
      realtime = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--client-realtime") && i + 1 < argc)
      client_realtime = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--config") && i + 1 < argc)
      config_path = argv[++i];
    else if (!std::strcmp(argv[i], "--cyclone") && i + 1 < argc)
      cyclone_path = argv[++i];
    else if (!std::strcmp(argv[i], "--mmap") && i + 1 < argc)
      mmap_bytes = std::atoll(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-writer"))
      no_writer = true;
    else if (!std::strcmp(argv[i], "--no-read-model"))
      no_read_model = true;
    else if (!std::strcmp(argv[i], "--json-replies"))
      json_replies = true;
    else if (!std::strcmp(argv[i], "--waitset"))
      waitset = true;
    else if (!std::strcmp(argv[i], "--no-reply-hold"))
      no_reply_hold = true;
    else if (!std::strcmp(argv[i], "--trace") && i + 1 < argc)
      trace_path = argv[++i];
    else if (!std::strcmp(argv[i], "--workers") && i + 1 < argc)
      busy_workers = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--worker-policy") && i + 1 < argc)
      worker_sched.worker_policy = argv[++i];
    else if (!std::strcmp(argv[i], "--worker-nice") && i + 1 < argc)
      worker_sched.worker_nice = std::atoi(argv[++i]);
    else {
      std::fprintf(
          stderr,
          "usage: query_bench [--store PATH] [--queries N] [--keep] [--in-process] "
          "[--domain D] [--realtime P] [--client-realtime P] [--config metaroomd.toml] "
          "[--cyclone cyclonedds.xml] "
          "[--tree-json] [--service-thread-only] [--without-page-indices] [--trace "
          "FILE.csv] [--no-writer] [--no-read-model] [--json-replies] [--waitset] "
          "[--no-reply-hold] [--workers N [--worker-policy other|batch|idle] [--worker-nice K]]\n");
      return 64;
    }
  }
  // The service as the daemon would run it (--config), and the Cyclone XML of each side.
  daemon::QueryServiceOptions service_options;
  std::string service_xml, client_xml;
  try {
    if (!config_path.empty()) {
      const daemon::DaemonConfig config = daemon::load_config(config_path);
      service_options = daemon::query_service_options(config);
      service_xml = dds::load_cyclone_config(config.dds.config_file);
      std::printf("service configured from %s: realtime_priority %d, Cyclone XML %s\n",
                  config_path.c_str(), service_options.realtime_priority,
                  config.dds.config_file.empty() ? "embedded" : config.dds.config_file.c_str());
    }
    if (!cyclone_path.empty()) {
      service_xml = client_xml = dds::load_cyclone_config(cyclone_path);
      std::printf("Cyclone XML of both processes: %s\n", cyclone_path.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 64;
  }
  std::mt19937 rng(8);
  std::vector<storage::Id> rooms;
  if (!std::filesystem::exists(path)) {
    const auto t0 = Clock::now();
    storage::StoreOptions bulk;
    bulk.bulk_load = true;
    bulk.zstd_level = 1;
    auto store = storage::Store::open(path, bulk);
    for (int r = 0; r < kRooms; ++r) {
      const auto room = store.ensure_room("room" + std::to_string(r), "", kT0);
      std::vector<storage::Id> tracks;
      for (int o = 0; o < kObsPerRoom; ++o) {
        const auto res = store.commit_observation(
            make_commit(rng, room, kT0 + (r * kObsPerRoom + o) * kMinute, tracks, o == 0));
        if (o == 0) tracks = res.track_ids;
      }
    }
    const auto s = store.stats();
    std::printf("built %s: %lld observations, %lld objects, %lld tracks, %.1f MB in %.1f s\n",
                path.c_str(), static_cast<long long>(s.observations),
                static_cast<long long>(s.objects), static_cast<long long>(s.tracks),
                s.file_bytes / 1e6, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  {
    auto w = storage::Store::open(path);  // migrates a store built by an older build
    if (drop_indices) {
      w.database().exec(
          "DROP INDEX IF EXISTS objects_room; DROP INDEX IF EXISTS objects_room_class; DROP INDEX "
          "IF EXISTS objects_track_page");
      std::printf("schema 3 object-page indices dropped (schema 2 plans)\n");
    }
  }
  for (const auto& r : storage::Store::open_read_only(path).rooms()) rooms.push_back(r.id);
  const auto stats = storage::Store::open_read_only(path).stats();

  std::printf("load average before: %s\n", loadavg().c_str());
  std::fflush(stdout);
  profile_engine(path, stats.tracks, rooms, std::min(queries, 1000));
  if (realtime > 0) {
    // Threads created from here on (DDS, service, the child's) inherit the policy.
    sched_param sp{};
    sp.sched_priority = realtime;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "--realtime: SCHED_FIFO %d refused (needs CAP_SYS_NICE)\n", realtime);
      return 1;
    }
    std::printf("query path at SCHED_FIFO priority %d, simulated ingest at SCHED_OTHER\n",
                realtime);
    std::fflush(stdout);
  }

  // The client process, forked before this process has any DDS entity or thread.
  const std::string records_path = (std::filesystem::temp_directory_path() /
                                    ("query_bench_client_" + std::to_string(getpid()) + ".bin"))
                                       .string();
  pid_t child = -1;
  if (!in_process) {
    child = fork();
    if (child == 0) {
      if (client_realtime > 0) {  // before the domain: its threads inherit the policy
        sched_param sp{};
        sp.sched_priority = client_realtime;
        if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
          std::fprintf(stderr, "--client-realtime: SCHED_FIFO %d refused\n", client_realtime);
          std::_Exit(1);
        }
        std::printf("client process at SCHED_FIFO priority %d\n", client_realtime);
        std::fflush(stdout);
      }
      dds::Domain client_domain(static_cast<dds_domainid_t>(domain_id), client_xml);
      std::_Exit(run_client(client_domain, queries, stats.tracks, rooms.size(), records_path,
                            json_replies));
    }
  }
  const long long udp_before = udp_out_datagrams();
  // With --config, the domain is opened as metaroomd opens it (its Cyclone threads at the
  // query priority); --cyclone still overrides the XML.
  std::unique_ptr<dds::Domain> domain_owner;
  if (!config_path.empty() && !service_thread_only) {
    daemon::DaemonConfig config = daemon::load_config(config_path);
    config.dds.domain_id = domain_id;
    if (!cyclone_path.empty()) config.dds.config_file = cyclone_path;
    std::string warning;
    domain_owner = daemon::open_daemon_domain(config, warning);
    if (!warning.empty()) std::printf("warning: %s\n", warning.c_str());
  } else {
    domain_owner =
        std::make_unique<dds::Domain>(static_cast<dds_domainid_t>(domain_id), service_xml);
  }
  dds::Domain& domain = *domain_owner;
  service_options.text_rows = !tree_json;
  if (mmap_bytes >= 0) {
    service_options.mmap_bytes = mmap_bytes;
    std::printf("service: PRAGMA mmap_size=%lld (--mmap)\n", mmap_bytes);
  }
  if (tree_json) std::printf("service: JSON tree then dump (--tree-json)\n");
  service_options.answer_in_listener = !waitset;
  if (no_reply_hold) {
    service_options.reply_match_wait_ms = 0;
    std::printf("service: no reply hold (--no-reply-hold, before session 17)\n");
  }
  std::printf("service answers on %s; client asks for %s\n",
              waitset ? "its own thread (--waitset)" : "Cyclone's receive thread (listener)",
              json_replies ? "JSON text (--json-replies)" : "typed rows");
  // The read model as metaroomd has it (client/read_model.hpp): loaded before the service,
  // refreshed by the writer after each commit on the writer's own connection, as a pipeline
  // worker does. --no-read-model: every answer from SQLite (sessions 1-4).
  std::shared_ptr<query::ReadModel> model;
  if (!no_read_model) {
    const long rss0 = rss_kb();
    const auto t0 = Clock::now();
    auto reader = storage::Store::open_read_only(path);
    model = std::make_shared<query::ReadModel>(reader);
    const auto m = model->stats();
    std::printf(
        "read model: %zu objects, %zu tracks, %zu rooms, ~%.1f MB estimated, RSS +%.1f MB, "
        "loaded in %.2f s\n",
        m.objects, m.tracks, m.rooms, m.bytes / 1e6, (rss_kb() - rss0) / 1e3,
        std::chrono::duration<double>(Clock::now() - t0).count());
  } else {
    std::printf("service: no read model (--no-read-model), every answer from SQLite\n");
  }
  daemon::QueryService service(domain, storage::Store::open_read_only(path), {}, service_options,
                               model);
  service.start();
  if (!service.priority_warning().empty())
    std::printf("warning: %s\n", service.priority_warning().c_str());

  // The daemon ingesting meanwhile: one observation with 50 objects every 100 ms.
  std::atomic<bool> stop{false};
  std::atomic<int> ingested{0};
  std::vector<Window> commits;     // the writer's only, read after join
  std::vector<double> refresh_ms;  // the writer's read model refreshes [ms], read after join
  std::thread writer([&] {
    sched_param normal{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
    auto w = storage::Store::open(path);
    std::mt19937 wrng(9);
    std::int64_t t = kT0 + 10 * 24 * 60 * kMinute;
    while (!stop && !no_writer) {
      const auto c0 = Clock::now();
      const auto res = w.commit_observation(
          make_commit(wrng, rooms[static_cast<std::size_t>(ingested % kRooms)], t, {}, false));
      const auto c1 = Clock::now();
      if (model) model->refresh(w, res.track_ids);  // what a metaroomd worker does next
      commits.push_back({ns_of(c0), ns_of(Clock::now())});
      if (model)
        refresh_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - c1).count());
      t += kMinute;
      ++ingested;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });

  // Processing meanwhile (--workers): CPU-bound threads in the daemon's worker scheduling
  // class (daemon::apply_worker_scheduling), each sorting 1 M floats over and over, as the
  // pipeline's workers keep both cores busy while sweeps arrive.
  std::vector<std::thread> workers;
  std::atomic<long> worker_rounds{0};
  if (busy_workers > 0)
    std::printf("%d busy worker thread(s) at worker_policy %s, worker_nice %d\n", busy_workers,
                worker_sched.worker_policy.c_str(), worker_sched.worker_nice);
  for (int k = 0; k < busy_workers; ++k)
    workers.emplace_back([&, k] {
      sched_param normal{};
      pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
      const std::string w = daemon::apply_worker_scheduling(worker_sched);
      if (!w.empty()) std::fprintf(stderr, "worker: %s\n", w.c_str());
      std::mt19937 r(static_cast<unsigned>(100 + k));
      std::uniform_real_distribution<float> u(0.f, 1.f);
      std::vector<float> v(1 << 20);
      while (!stop) {
        for (float& x : v) x = u(r);
        std::sort(v.begin(), v.end());
        ++worker_rounds;
      }
    });

  int rc = 0;
  if (in_process) {
    rc = run_client(domain, queries, stats.tracks, rooms.size(), records_path, json_replies);
  } else {
    int status = 0;
    waitpid(child, &status, 0);
    rc = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  }
  const long long udp_after = udp_out_datagrams();
  const std::string threads = thread_policies();
  stop = true;
  writer.join();
  for (auto& w : workers) w.join();
  service.stop();
  if (busy_workers > 0) std::printf("busy workers: %ld sort rounds\n", worker_rounds.load());
  if (!refresh_ms.empty()) {
    const auto p = percentiles(refresh_ms);
    const auto m = model->stats();
    std::printf(
        "read model refresh after each commit (writer thread): n=%zu p50 %.3f ms  p99 %.3f ms  "
        "max %.3f ms; now %zu objects, %zu tracks, ~%.1f MB\n",
        refresh_ms.size(), p.p50, p.p99, p.max, m.objects, m.tracks, m.bytes / 1e6);
  }

  std::printf(
      "store: %lld observations, %lld objects, %lld tracks; %d observations ingested during the "
      "run; client %s\n",
      static_cast<long long>(stats.observations), static_cast<long long>(stats.objects),
      static_cast<long long>(stats.tracks), ingested.load(),
      in_process ? "in process (same participant)" : "in a child process (loopback)");
  std::printf("UDP datagrams sent on this host during the run: %lld (%.1f per query)\n",
              udp_after - udp_before,
              static_cast<double>(udp_after - udp_before) / (3.0 * queries + 20));
  std::printf("service process threads:%s\n", threads.c_str());
  // The service's own share of the round trip (engine + reply writes, in its thread).
  for (const char* kind : {"trajectory", "objects"}) {
    std::vector<double> ms, engine_ms;
    for (const auto& a : service.answer_times())
      if (a.kind == kind) {
        ms.push_back(a.ms);
        engine_ms.push_back(a.engine_ms);
      }
    if (ms.empty()) continue;
    const auto p = percentiles(ms), e = percentiles(engine_ms);
    std::printf("service side: %-10s n=%zu p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", kind,
                ms.size(), p.p50, p.p99, p.max);
    std::printf("  of which engine + JSON text       p50 %.3f ms  p99 %.3f ms  max %.3f ms\n",
                e.p50, e.p99, e.max);
  }
  {
    std::vector<ClientRecord> records;
    std::ifstream f(records_path, std::ios::binary);
    ClientRecord r;
    while (f.read(reinterpret_cast<char*>(&r), sizeof r)) records.push_back(r);
    std::filesystem::remove(records_path);
    breakdown(records, service.answer_times(), commits, trace_path);
  }
  std::printf("load average after: %s\n", loadavg().c_str());
  if (!keep) {
    std::filesystem::remove(path);
    std::filesystem::remove(path + "-wal");
    std::filesystem::remove(path + "-shm");
  }
  return rc;
}
