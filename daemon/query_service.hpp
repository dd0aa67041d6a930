#pragma once
// The DDS query service (docs/dds.md, "Query API"): reads QueryRequest_ samples on
// rt/metaroom/query_requests, answers each with the QueryEngine (client/query_engine.hpp) over a
// read-only store connection, and writes QueryReply_ samples on rt/metaroom/query_replies carrying
// the request's client_id and request_id. Every request gets a reply: bad JSON, unknown kinds,
// unknown rooms or ids and internal errors come back as an error status with a text; a request
// without a client_id is answered with the error addressed to client_id "" (and logged nowhere
// else: the service links no logger). A result carrying a cloud is split into chunks of
// `chunk_bytes` (chunk_index 0..chunk_count-1, results_json in chunk 0 only); results_json over
// `max_results_bytes` is refused with a bad_request error asking for a smaller page.
//
// Threading: with answer_in_listener (the default) the quick kinds (listings, trajectories,
// single rows: a few ms at most) are answered in the request reader's listener, on the Cyclone
// receive thread that delivered them, and start()'s service thread only writes the replies that
// listener could not write without blocking (or could not answer because the service thread held
// the engine: the receive thread never waits for it, since it also delivers the acknowledgements
// that thread's blocking write waits for); without it, the service thread takes every request
// from DDS through a waitset and answers the quick kinds itself. Also,
// with `slow_lane` (the default), a second thread with its own read-only store and engine for
// the kinds that can take long (clouds, change reports with their navigation goals, status with
// its table counts), so that one client's cloud export never holds up another's trajectory.
// stop() (or the destructor) wakes both through a guard condition / condition variable and joins
// them within one query's time; requests still queued for the slow lane are dropped (their
// clients time out). The daemon-status callback is called on either thread, so it must be
// thread-safe (read atomics). start/stop are called from one controlling thread.
// A request whose client's reply reader the reply writer has not matched yet (a new client the
// service is still discovering) is held by the service thread until it is (reply_match_wait_ms):
// a volatile reply written before would never reach that reader.

#include "client/query_engine.hpp"
#include "daemon/dds_entity.hpp"
#include "storage/store.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace metaroom::daemon {

struct QueryServiceOptions {
  std::size_t chunk_bytes = 1 << 20;         ///< payload bytes per reply sample [bytes]
  std::size_t max_results_bytes = 16 << 20;  ///< results_json larger than this is refused [bytes]
  ChangeReportParams navigation;             ///< plans the `changes` kind's navigation goals
  /// SQLite memory-maps this much of the store (PRAGMA mmap_size) [bytes]; 0 (the default)
  /// leaves SQLite's default, no mapping: pages are read with pread. After every writer commit
  /// a WAL reader's next transaction resets its page cache and, when mapped, also unmaps the
  /// whole file (SQLite pagerBeginReadTransaction), so each commit costs the mapped reader a
  /// munmap and a fault per page touched again; with the ingest committing, the mapped store
  /// had 2-5x more slow (>= 2 ms) engine answers (bench/BENCHMARKS.md, "Query API", session 4).
  std::int64_t mmap_bytes = 0;
  /// Answer clouds, change reports and status on a second thread with its own connection.
  bool slow_lane = true;
  /// SCHED_FIFO priority of the service thread that answers trajectories, object pages and the
  /// other quick kinds (with answer_in_listener: the replies the listener hands over; the
  /// answers run on Cyclone's receive thread, which metaroomd creates at the same priority,
  /// daemon::open_daemon_domain), in [1, 99]; 0 leaves it at normal scheduling. On a loaded machine
  /// the query's tail is waiting for a CPU (bench/BENCHMARKS.md, "Query API"), which only a
  /// real-time class removes. The slow lane stays at normal priority: a cloud export or change
  /// report at SCHED_FIFO would hold a core away from ingest for a long time. Needs CAP_SYS_NICE
  /// or RLIMIT_RTPRIO >= the priority (systemd: LimitRTPRIO=); when refused, the thread runs at
  /// normal priority and priority_warning() says why.
  int realtime_priority = 0;
  /// Object pages and trajectories written as JSON text straight from the rows
  /// (QueryEngine::run_text); false builds the JSON tree and dumps it, the same bytes slower
  /// (the session-2 path, kept for query_bench --tree-json).
  bool text_rows = true;
  /// Answer the `label` kind (`metaroomctl label` over DDS): the slow lane writes the label
  /// through a writable connection of its own (query::add_label), opened on the first label.
  /// false (a read-only deployment, the benchmarks): label requests get a bad_request reply.
  bool labels = false;
  /// Answer the quick kinds in the request reader's data-available listener, i.e. on Cyclone's
  /// receive thread that delivered the request, instead of waking the service thread through a
  /// waitset: one thread hand-off fewer per round trip (bench/BENCHMARKS.md, "Query API",
  /// session 6). The reply is written there with a writer that never blocks (max_blocking_time
  /// 0): when its history is full (a client that stopped acknowledging) the request is handed to
  /// the service thread, which answers it with the blocking writer, so the receive thread never
  /// waits for acknowledgements it would itself have to receive. false: the session-5 path
  /// (waitset, every quick answer on the service thread).
  bool answer_in_listener = true;
  /// How long a reply may wait for the requester's reply reader to be matched by the reply
  /// writer [ms]. A new client's request can arrive before the service has discovered that
  /// client's reply reader (its request writer and reply reader are announced separately, and
  /// the client only checks its own side of the match): a volatile reply written then is lost
  /// to that reader for good and the client times out (bench/BENCHMARKS.md, "Query API",
  /// session 17). Such a request is held (off the receive thread) until the reader is matched,
  /// its client is gone, or this much time has passed since it was taken; then it is answered.
  /// The service thread polls the held requests every 1 ms and answers the others meanwhile
  /// (with or without answer_in_listener; before session 19 it waited for each inline without
  /// it); every matched reader is looked through, however many. 0: answer at once, as before
  /// session 17.
  int reply_match_wait_ms = 5000;
};

/// How long the service took for one request: engine and reply writes, in the service thread.
struct AnswerTime {
  std::string kind;
  double ms = 0.0;         ///< request taken to last reply sample written [ms]
  double engine_ms = 0.0;  ///< of which the engine's answer and its JSON text [ms]
  std::uint64_t request_id = 0;
  /// steady_clock (CLOCK_MONOTONIC, comparable across processes on one host) when the request
  /// was taken from DDS and when its last reply sample was written [ns]: a benchmark lines them
  /// up with the client's send and receive times.
  std::int64_t taken_ns = 0, written_ns = 0;
  /// The service thread's own during the engine's answer: CPU time [ms] (wall engine_ms much
  /// above it: the thread waited, for a CPU or a lock or I/O), minor page faults, voluntary
  /// (blocked) and involuntary (preempted) context switches.
  double engine_cpu_ms = 0.0;
  long minflt = 0, nvcsw = 0, nivcsw = 0;
  /// Taken to the requester's reply reader matched, when the request was held for it (0 when
  /// the reader was matched on arrival) [ms]; included in neither ms nor engine_ms.
  double match_wait_ms = 0.0;
};

class QueryService {
 public:
  /// `domain` must outlive the service. `store` should be a read-only connection
  /// (Store::open_read_only); the service thread becomes its only user. The slow lane opens its
  /// own read-only connection to the same file.
  /// `read_model` (optional; shared with the pipeline, which refreshes it after each commit):
  /// both engines answer trajectories and object pages from it (client/read_model.hpp).
  QueryService(const dds::Domain& domain, storage::Store store,
               std::function<query::DaemonStatus()> daemon_status = {},
               QueryServiceOptions options = {},
               std::shared_ptr<const query::ReadModel> read_model = nullptr);
  ~QueryService();
  QueryService(const QueryService&) = delete;
  QueryService& operator=(const QueryService&) = delete;

  /// Starts the threads; returns once the service thread has applied (or failed to apply)
  /// `realtime_priority`. Throws std::invalid_argument when it is outside [0, 99].
  void start();
  void stop();
  /// Empty when `realtime_priority` is 0 or was applied; else why it was not (valid after
  /// start()). The service answers either way.
  const std::string& priority_warning() const { return priority_warning_; }
  /// Requests answered so far (for status and tests).
  std::uint64_t served() const { return served_.load(); }
  /// The service-side time of the last (up to 65,536) answers, oldest first (benchmarks: what
  /// the round trip spends outside the service is transport and scheduling).
  std::vector<AnswerTime> answer_times() const;
  /// True for the kinds the slow lane answers (when enabled).
  static bool is_slow(const std::string& kind, const std::string& params_json);
  /// Requests held because their reply reader was not matched yet on arrival (for tests and
  /// benchmarks: a discovery race that would have lost the reply before session 17).
  std::uint64_t held_for_match() const { return held_for_match_.load(); }

 private:
  struct Request {
    std::string client_id;
    std::uint64_t request_id = 0;
    std::string kind, params_json;
    std::chrono::steady_clock::time_point taken;
    std::uint8_t reply_format = 0;          ///< QueryRequest_.reply_format (query::kReplyJson/Rows)
    dds_instance_handle_t publication = 0;  ///< the request writer (the reader's handle for it)
    dds_guid_t participant{};               ///< the requester's participant
    bool has_participant = false;           ///< false: its writer is no longer matched
    bool held = false;                      ///< its reply reader was not matched on arrival
    double match_wait_ms = 0.0;             ///< see AnswerTime::match_wait_ms
  };
  /// The participant of the endpoint `handle` matched by `entity` (a subscription matched by a
  /// writer, or a publication matched by a reader), cached by handle (each lookup otherwise
  /// copies the endpoint's QoS); false when it is not matched.
  bool participant_of(dds_entity_t entity, dds_instance_handle_t handle, bool subscription,
                      dds_guid_t& out) const;
  /// Whether `writer` has matched a reader of `rq`'s participant (true when that is unknown).
  bool reply_reader_matched(dds_entity_t writer, const Request& rq) const;
  /// Whether `rq` can be answered on `writer` now: its reply reader is matched, its client is
  /// gone, or it has waited reply_match_wait_ms.
  bool reply_can_go(dds_entity_t writer, Request& rq) const;
  /// Answers `rq` with the service thread's engine (under engine_mutex_) and writer.
  void dispatch(Request rq);
  void run();
  void run_handed_over();
  /// Answers (or queues for the slow lane) each of `waiting` that can go now, in order, and
  /// leaves the others; service thread only.
  void release_held(std::deque<Request>& waiting);
  void run_slow();
  /// Takes every request waiting in the reader and answers or queues each; `in_listener`: on
  /// Cyclone's receive thread (answer_in_listener).
  void take_requests(bool in_listener);
  static void on_requests(dds_entity_t reader, void* arg);
  /// Answers `rq` with `engine`, writing on `writer`; false (nothing written) when `writer`
  /// would have blocked (the non-blocking listener writer with a full history).
  bool answer(query::QueryEngine& engine, const Request& rq, dds_entity_t writer);
  query::QueryResult label(const Request& rq);

  const dds::Domain& domain_;
  QueryServiceOptions options_;
  storage::Store store_;
  std::shared_ptr<const query::ReadModel> read_model_;
  query::QueryEngine engine_;
  std::optional<storage::Store> slow_store_;
  std::optional<storage::Store> label_store_;  // writable; slow lane only, opened lazily
  std::unique_ptr<query::QueryEngine> slow_engine_;
  dds_entity_t request_topic_ = 0, reply_topic_ = 0;
  dds::Entity reader_, writer_, guard_, waitset_;
  dds::Entity listener_writer_;      // answer_in_listener: max_blocking_time 0
  std::mutex engine_mutex_;          // engine_: the listener and the service thread's hand-overs
  std::deque<Request> handed_over_;  // under slow_mutex_: listener writes that would block
  std::deque<Request> held_;  // service thread only (no listener): reply reader not matched yet
  std::condition_variable handed_cv_;
  std::atomic<int> in_listener_{0};
  std::thread thread_, slow_thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> served_{0};
  std::atomic<std::uint64_t> held_for_match_{0};
  mutable std::mutex participants_mutex_;
  mutable std::unordered_map<dds_instance_handle_t, dds_guid_t> participants_;  // by handle
  std::mutex slow_mutex_;
  std::condition_variable slow_cv_;
  std::deque<Request> slow_queue_;
  mutable std::mutex times_mutex_;
  std::vector<AnswerTime> times_;  // ring of the last answers
  std::size_t times_next_ = 0;
  std::string priority_warning_;
};

}  // namespace metaroom::daemon
