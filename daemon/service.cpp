#include "daemon/service.hpp"

#include "daemon/dds_entity.hpp"
#include "daemon/dds_sweep_frame.hpp"
#include "daemon/event_publisher.hpp"
#include "daemon/inflight.hpp"
#include "daemon/ingest_assembler.hpp"
#include "daemon/logging.hpp"
#include "daemon/pipeline.hpp"
#include "daemon/query_service.hpp"
#include "daemon/room_queue.hpp"
#include "storage/store.hpp"
#include "topics.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/syscall.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <set>
#include <thread>
#include <vector>

namespace metaroom::daemon {
namespace {

using Clock = std::chrono::steady_clock;

// A sweep whose processing was started this often without finishing is given up (inflight.hpp).
constexpr int kMaxProcessingStarts = 2;

std::int64_t mono_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now().time_since_epoch())
      .count();
}

// Progress reports of one thread for the watchdog: `beat` is updated whenever the thread is
// idle-waiting or between steps; `busy_since` is set while it works on one item.
struct Heartbeat {
  std::atomic<std::int64_t> beat{0};
  void touch() { beat.store(mono_ms()); }
};

struct Shared {
  const DaemonConfig& config;
  dds::Domain& domain;
  dds_entity_t ack_writer = 0;
  EventPublisher& events;
  RoomQueue& queue;
  InflightJournal& inflight;
  std::atomic<bool>& stop;
  std::atomic<std::int64_t>& last_processed_ns;  ///< wall clock of the last `processed` [ns]
  /// The site's tracks, shared by the workers (track_cache.hpp: its lock rule).
  std::shared_ptr<TrackCache> tracks = std::make_shared<TrackCache>();
  /// The rooms' last publications, shared by the workers (pipeline.hpp PublicationCache).
  std::shared_ptr<PublicationCache> publications = std::make_shared<PublicationCache>();
  /// The query service's read model; each worker refreshes it after its commits.
  std::shared_ptr<query::ReadModel> read_model = nullptr;
};

/// After a worker's commit (its own connection, pages warm): the query service's read model takes
/// the committed rows (client/read_model.hpp, threading rule). A failure costs the model its
/// freshness, never the sweep: the next refresh reads every object since the last one it holds.
void refresh_read_model(const Shared& s, storage::Store& store,
                        const std::vector<storage::Id>& touched_tracks, bool all_tracks) {
  if (!s.read_model) return;
  try {
    s.read_model->refresh(store, touched_tracks);
    if (all_tracks) s.read_model->refresh_all_tracks(store);
  } catch (const std::exception& e) {
    spdlog::warn("query read model: refresh failed: {}", e.what());
  }
}

storage::StoreOptions store_options(const DaemonConfig& c) {
  storage::StoreOptions o;
  o.busy_timeout_ms = c.store.busy_timeout_ms;
  o.bulk_load = false;
  return o;
}

void send_ack(const Shared& s, dds::AckMessage ack) {
  ack.stamp_ns = dds::now_ns();
  const dds_return_t rc = dds::write_ack(s.ack_writer, ack);
  if (rc != DDS_RETCODE_OK)
    spdlog::warn("ack {} for {}/{} not sent: {}", dds::ack_status_name(ack.status), ack.robot,
                 ack.sweep_id, dds_strretcode(rc));
}

// ---- ingest thread ------------------------------------------------------------------------

class Ingest {
 public:
  Ingest(const Shared& s, Heartbeat& hb) : s_(s), hb_(hb), assembler_(s.config.ingest) {}

  void run() {
    store_ = std::make_unique<storage::Store>(
        storage::Store::open(s_.config.store.path, store_options(s_.config)));
    requeue_pending();
    const dds_entity_t topic = dds::create_topic(
        s_.domain, &metaroom_msgs_msg_dds__SweepFrame__desc, METAROOM_TOPIC_SWEEP_FRAMES);
    reader_ = dds::create_reader(s_.domain, topic, dds::TopicKind::sweep_frames);
    dds::Entity waitset(dds::check(dds_create_waitset(s_.domain.participant()), "waitset"));
    const dds_entity_t cond =
        dds::check(dds_create_readcondition(reader_.get(), DDS_ANY_STATE), "readcondition");
    dds::check(dds_waitset_attach(waitset.get(), cond, 0), "waitset_attach");
    ready_ = true;
    auto last_expire = Clock::now();
    while (!s_.stop.load()) {
      hb_.touch();
      dds_waitset_wait(waitset.get(), nullptr, 0, DDS_MSECS(200));
      take_all();
      if (Clock::now() - last_expire > std::chrono::milliseconds(500)) {
        last_expire = Clock::now();
        for (const AssemblyEvent& e : assembler_.expire(Clock::now())) on_event(e);
      }
    }
    dds_delete(cond);
  }

  std::atomic<bool> ready_{false};

 private:
  void requeue_pending() {
    const auto pending = store_->pending_sweeps(0, 100000);
    if (!pending.empty())
      spdlog::info("{} sweep(s) stored but not processed before the restart: queued",
                   pending.size());
    Pipeline rejecter(s_.config.core);
    for (const auto& p : pending) {
      if (s_.stop.load()) return;
      hb_.touch();
      const int starts = s_.inflight.starts(p.id);
      if (starts >= kMaxProcessingStarts) {
        const std::string reason = "processing was started " + std::to_string(starts) +
                                   " times and never finished (the daemon died each time); not "
                                   "retried: `metaroomd rebuild` re-processes it";
        spdlog::error("sweep {}/{} room {}: {}", p.robot, p.sweep_id, p.room, reason);
        try {
          const PipelineOutcome o = rejecter.reject_sweep(*store_, p.id, reason);
          send_ack(s_, {p.robot, p.sweep_id, METAROOM_ACK_FAILED, reason, o.observation_id,
                        o.metaroom_version, 0});
          s_.inflight.end(p.id);
        } catch (const std::exception& e) {
          spdlog::error("sweep {}/{}: could not be marked failed: {}", p.robot, p.sweep_id,
                        e.what());
        }
        continue;
      }
      while (!s_.queue.push({p.id, p.room, p.robot, p.sweep_id, {}}, std::chrono::seconds(1)))
        if (s_.stop.load()) return;
    }
  }

  void take_all() {
    for (;;) {
      if (s_.stop.load()) return;
      void* samples[1] = {nullptr};
      dds_sample_info_t info[1];
      const dds_return_t n = dds_take(reader_.get(), samples, info, 1, 1);
      if (n <= 0) return;
      std::optional<FrameMessage> frame;
      if (info[0].valid_data)
        frame = dds::from_sample(*static_cast<metaroom_msgs_msg_dds__SweepFrame_*>(samples[0]));
      dds_return_loan(reader_.get(), samples, n);
      if (!frame) continue;
      hb_.touch();
      last_frame_ = Clock::now();
      on_event(assembler_.add(std::move(*frame), Clock::now()));
    }
  }

  void on_event(const AssemblyEvent& e) {
    switch (e.kind) {
      case AssemblyEvent::Kind::pending:
      case AssemblyEvent::Kind::ignored:
        return;
      case AssemblyEvent::Kind::rejected:
        spdlog::warn("sweep {}/{} rejected: {}", e.key.robot, e.key.sweep_id, e.reason);
        send_ack(s_, {e.key.robot, e.key.sweep_id, METAROOM_ACK_REJECTED, e.reason, 0, 0, 0});
        return;
      case AssemblyEvent::Kind::complete:
        store(*e.sweep);
        return;
    }
  }

  void store(const Sweep& sweep) {
    const auto t0 = Clock::now();
    storage::StoreSweepResult r;
    try {
      r = store_->store_sweep(sweep, dds::now_ns());
    } catch (const storage::StoreError& x) {
      spdlog::warn("sweep {}/{} rejected by the store: {}", sweep.robot, sweep.sweep_id, x.what());
      send_ack(s_, {sweep.robot, sweep.sweep_id, METAROOM_ACK_REJECTED, x.what(), 0, 0, 0});
      return;
    } catch (const std::exception& x) {
      // Not the robot's fault (disk, database): no ack, so the robot resends later.
      spdlog::error("sweep {}/{} could not be stored: {}", sweep.robot, sweep.sweep_id, x.what());
      return;
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    send_ack(s_, {sweep.robot, sweep.sweep_id, METAROOM_ACK_STORED,
                  r.inserted ? "" : "already stored", 0, 0, 0});
    spdlog::info("sweep {}/{} room {}: {} frames {} (store {:.0f} ms)", sweep.robot, sweep.sweep_id,
                 sweep.room, sweep.frames.size(),
                 r.inserted ? "stored" : "already stored, acked again", ms);
    bool queue_it = r.inserted;
    if (!r.inserted && !s_.queue.contains(r.sweep_id)) {
      for (const auto& p : store_->pending_sweeps(0, 100000))
        if (p.id == r.sweep_id) queue_it = true;
      // Processed before (e.g. before a restart the robot did not see): say so again.
      if (!queue_it) ack_processed_again(sweep, r.sweep_id);
    }
    if (!queue_it) return;
    // Blocks while the queue is full: frames stay in DDS and the robot's writer slows down.
    while (!s_.queue.push({r.sweep_id, sweep.room, sweep.robot, sweep.sweep_id, {}},
                          std::chrono::milliseconds(500))) {
      hb_.touch();
      if (s_.stop.load()) return;
    }
  }

  void ack_processed_again(const Sweep& sweep, storage::Id sweep_row) {
    const auto room = store_->room(sweep.room);
    if (!room) return;
    for (const auto& o :
         store_->observations(room->id, sweep.start_ns, sweep.start_ns + 1, 100, false)) {
      if (o.sweep_id != sweep_row || o.generation != 0) continue;
      std::int64_t version = 0;
      for (const auto& v : store_->history(room->id))
        if (v.observation_id != 0 && v.observation_id <= o.id) version = v.version;
      if (o.status == storage::ObservationStatus::processed)
        send_ack(s_, {sweep.robot, sweep.sweep_id, METAROOM_ACK_PROCESSED, "", o.id, version, 0});
      else
        send_ack(s_,
                 {sweep.robot, sweep.sweep_id, METAROOM_ACK_FAILED, o.reason, o.id, version, 0});
    }
  }

  const Shared& s_;
  Heartbeat& hb_;
  SweepAssembler assembler_;
  std::unique_ptr<storage::Store> store_;
  dds::Entity reader_;
  Clock::time_point last_frame_;
};

// ---- workers -------------------------------------------------------------------------------

// `current_sweep` holds the sweep id being processed (0 when idle), for a forced shutdown to take
// its inflight start back (abandon_unfinished).
void worker_main(const Shared& s, Heartbeat& hb, std::atomic<std::int64_t>& busy_since,
                 std::atomic<std::int64_t>& current_sweep, int index) {
  try {
    // Processing yields the cores to ingest and queries: the `stored` ack is what the robot
    // waits for, a query answer what a node waits for.
    if (const std::string w = apply_worker_scheduling(s.config.processing); !w.empty())
      spdlog::warn("worker {}: {}", index, w);
    storage::Store store = storage::Store::open(s.config.store.path, store_options(s.config));
    Pipeline pipeline(s.config.core, 0, false, s.tracks, s.publications);
    auto cancelled = [&] { return s.stop.load(); };
    while (!s.stop.load()) {
      hb.touch();
      std::optional<WorkItem> item = s.queue.pop(std::chrono::milliseconds(500));
      if (!item) continue;
      busy_since.store(mono_ms());
      const double waited = std::chrono::duration<double>(Clock::now() - item->enqueued).count();
      current_sweep.store(item->sweep_id);
      s.inflight.begin(item->sweep_id);
      try {
        PipelineOutcome out = pipeline.process_sweep(store, item->sweep_id, cancelled);
        refresh_read_model(s, store, out.track_ids, false);  // before the ack: a robot that
                                                             // reads its result finds it
        std::vector<storage::OutboxEvent> mine;
        for (auto& ev : store.pending_events(1000))
          if (std::find(out.event_ids.begin(), out.event_ids.end(), ev.id) != out.event_ids.end())
            mine.push_back(std::move(ev));
        s.events.publish(store, mine);
        if (!out.state_note.empty())
          spdlog::warn("worker {}: room {}: {}", index, item->room, out.state_note);
        if (out.processed) {
          spdlog::info(
              "worker {}: sweep {}/{} room {} -> observation {}, meta-room version {} "
              "(+{} -{} points, {} objects; {:.2f} s, queued {:.2f} s){}{}",
              index, item->robot, item->sweep_uid, item->room, out.observation_id,
              out.metaroom_version, out.points_added, out.points_removed, out.objects,
              out.seconds_total, waited, out.publish_path.empty() ? "" : "; published ",
              out.publish_path);
          send_ack(s, {item->robot, item->sweep_uid, METAROOM_ACK_PROCESSED, "", out.observation_id,
                       out.metaroom_version, 0});
          s.last_processed_ns.store(dds::now_ns());
        } else {
          spdlog::warn("worker {}: sweep {}/{} room {} not processed: {}", index, item->robot,
                       item->sweep_uid, item->room, out.failure);
          send_ack(s, {item->robot, item->sweep_uid, METAROOM_ACK_FAILED, out.failure,
                       out.observation_id, out.metaroom_version, 0});
        }
      } catch (const Cancelled&) {
        spdlog::info(
            "worker {}: sweep {}/{} abandoned for shutdown; it is processed after the "
            "restart",
            index, item->robot, item->sweep_uid);
      } catch (const std::exception& e) {
        // Left pending in the store: processed again after a restart (or by `rebuild`).
        refresh_read_model(s, store, {}, true);  // in case it failed after its commit
        spdlog::error("worker {}: sweep {}/{} room {}: {}", index, item->robot, item->sweep_uid,
                      item->room, e.what());
        send_ack(s, {item->robot, item->sweep_uid, METAROOM_ACK_FAILED,
                     std::string("internal error: ") + e.what(), 0, 0, 0});
      }
      s.inflight.end(item->sweep_id);  // finished, failed cleanly or abandoned cleanly
      current_sweep.store(0);
      busy_since.store(0);
      s.queue.done(item->room);
    }
  } catch (const std::exception& e) {
    spdlog::critical("worker {}: {}", index, e.what());
    s.stop.store(true);
  }
}

// A shutdown that cannot wait for a worker (a long library call with no cancellation point)
// exits with the sweep unfinished: that start was not a crash, so it is taken back and restarts
// alone never give a sweep up as a crash loop (inflight.hpp).
// Each id is taken (exchanged to 0), so the shutdown guard and the forced exit of run_service,
// which may both get here, never take one start back twice.
void abandon_unfinished(InflightJournal journal,
                        std::vector<std::atomic<std::int64_t>>& current_sweeps) {
  for (auto& c : current_sweeps)
    if (const std::int64_t id = c.exchange(0); id != 0) {
      journal.abandon(id);
      spdlog::info("sweep {} abandoned unfinished at shutdown; it is processed after the restart",
                   id);
    }
}

}  // namespace

std::string apply_worker_scheduling(const ProcessingParams& processing) {
  const int policy = processing.worker_policy == "idle"    ? SCHED_IDLE
                     : processing.worker_policy == "batch" ? SCHED_BATCH
                                                           : SCHED_OTHER;
  sched_param sp{};  // priority 0: the only one of these three classes
  if (const int err = pthread_setschedparam(pthread_self(), policy, &sp); err != 0)
    return "could not set scheduling class " + processing.worker_policy + ": " + std::strerror(err);
  // Linux nice values are per thread (setpriority on the thread id).
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), processing.worker_nice) !=
      0)
    return "could not set nice " + std::to_string(processing.worker_nice) + ": " +
           std::strerror(errno);
  return "";
}

QueryServiceOptions query_service_options(const DaemonConfig& config) {
  QueryServiceOptions options;
  options.navigation = config.core.change_report;
  options.realtime_priority = config.query.realtime_priority;
  options.labels = true;  // metaroomctl label over DDS: the daemon writes it
  return options;
}

std::unique_ptr<dds::Domain> open_daemon_domain(const DaemonConfig& config, std::string& warning) {
  warning.clear();
  const std::string xml = dds::load_cyclone_config(config.dds.config_file);
  const int priority = config.query.realtime_priority;
  if (priority <= 0) return std::make_unique<dds::Domain>(config.dds.domain_id, xml);
  int old_policy = SCHED_OTHER;
  sched_param old_param{};
  pthread_getschedparam(pthread_self(), &old_policy, &old_param);
  sched_param rt{};
  rt.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &rt);
  if (err != 0)
    warning = "DDS threads: SCHED_FIFO priority " + std::to_string(priority) + " refused (" +
              std::strerror(err) + "): Cyclone's threads run at normal priority";
  // Threads created now (Cyclone's, by default inheriting) take the policy; restore ours after.
  struct Restore {
    bool on;
    int policy;
    sched_param param;
    ~Restore() {
      if (on) pthread_setschedparam(pthread_self(), policy, &param);
    }
  } restore{err == 0, old_policy, old_param};
  return std::make_unique<dds::Domain>(config.dds.domain_id, xml);
}

int run_service(const DaemonConfig& config, const std::string& config_path,
                const std::vector<std::string>& overrides) {
  // Signals: blocked in every thread (threads inherit the mask), read from a signalfd here.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  const int sfd = signalfd(-1, &mask, SFD_CLOEXEC);
  spdlog::flush_every(std::chrono::seconds(1));
  if (sfd < 0) throw std::runtime_error("signalfd failed");

  const std::filesystem::path db(config.store.path);
  if (db.has_parent_path()) std::filesystem::create_directories(db.parent_path());
  {
    // Opens (creates, migrates) once before any thread uses the file; publishes what the outbox
    // still holds after a crash once DDS is up (below).
    storage::Store::open(config.store.path, store_options(config));
  }
  spdlog::info("store: {}", config.store.path);

  std::string dds_priority_warning;
  const std::unique_ptr<dds::Domain> domain_owner =
      open_daemon_domain(config, dds_priority_warning);
  dds::Domain& domain = *domain_owner;
  if (!dds_priority_warning.empty()) spdlog::warn("{}", dds_priority_warning);
  const dds_entity_t ack_topic =
      dds::create_topic(domain, &metaroom_msgs_msg_dds__SweepAck__desc, METAROOM_TOPIC_SWEEP_ACKS);
  dds::Entity ack_writer = dds::create_writer(domain, ack_topic, dds::TopicKind::sweep_acks);
  EventPublisher events(domain);
  RoomQueue queue(static_cast<std::size_t>(config.processing.queue_capacity));
  std::atomic<bool> stop{false};
  InflightJournal inflight(config.store.path + ".inflight");
  std::atomic<std::int64_t> last_processed_ns{0};
  Shared shared{config, domain, ack_writer.get(), events, queue, inflight, stop, last_processed_ns};
  spdlog::info(
      "DDS: domain {}, {}", config.dds.domain_id,
      config.dds.config_file.empty() ? "embedded loopback config" : config.dds.config_file);

  {
    storage::Store store = storage::Store::open(config.store.path, store_options(config));
    const std::size_t n = events.publish_pending(store);
    if (n > 0) spdlog::info("published {} event(s) left in the outbox", n);
  }

  // Query API (issue 8, docs/dds.md): its own thread and read-only connection (WAL: readers never
  // block the writers), on this participant. Status comes from atomics and the queue's mutex.
  const auto started = Clock::now();
  const QueryServiceOptions query_options = query_service_options(config);
  {
    const auto t0 = Clock::now();
    storage::Store reader = storage::Store::open_read_only(config.store.path);
    shared.read_model = std::make_shared<query::ReadModel>(reader);
    const query::ReadModelStats m = shared.read_model->stats();
    spdlog::info(
        "query read model: {} objects, {} tracks, {} rooms, ~{:.1f} MB, loaded in {:.2f} s",
        m.objects, m.tracks, m.rooms, m.bytes / 1e6,
        std::chrono::duration<double>(Clock::now() - t0).count());
  }
  QueryService queries(
      domain, storage::Store::open_read_only(config.store.path),
      [&] {
        return query::DaemonStatus{static_cast<std::int64_t>(queue.size()),
                                   last_processed_ns.load(),
                                   std::chrono::duration<double>(Clock::now() - started).count(),
                                   static_cast<std::int64_t>(queue.busy_rooms())};
      },
      query_options, shared.read_model);
  queries.start();
  if (!queries.priority_warning().empty())
    spdlog::warn("{}", queries.priority_warning());
  else if (query_options.realtime_priority > 0)
    spdlog::info("query service thread at SCHED_FIFO priority {}", query_options.realtime_priority);

  Heartbeat ingest_hb;
  Ingest ingest(shared, ingest_hb);
  std::thread ingest_thread([&] {
    try {
      ingest.run();
    } catch (const std::exception& e) {
      spdlog::critical("ingest: {}", e.what());
      stop.store(true);
    }
  });
  const int nworkers = std::max(1, config.processing.workers);
  std::vector<Heartbeat> worker_hb(static_cast<std::size_t>(nworkers));
  std::vector<std::atomic<std::int64_t>> busy(static_cast<std::size_t>(nworkers));
  // Shared with the detached shutdown guard, which may outlive this frame by a moment.
  auto current_sweeps =
      std::make_shared<std::vector<std::atomic<std::int64_t>>>(static_cast<std::size_t>(nworkers));
  std::vector<std::thread> workers;
  std::atomic<int> workers_running{nworkers};
  for (int i = 0; i < nworkers; ++i) {
    workers.emplace_back([&, i] {
      const auto k = static_cast<std::size_t>(i);
      worker_main(shared, worker_hb[k], busy[k], (*current_sweeps)[k], i);
      workers_running.fetch_sub(1);
    });
  }

  // READY once DDS and the store are up (the reader exists).
  for (int i = 0; i < 500 && !ingest.ready_.load() && !stop.load(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  sd_notify(0, "READY=1\nSTATUS=ingesting");
  spdlog::info("ready: {} worker(s), queue capacity {}{}", nworkers,
               config.processing.queue_capacity,
               watchdog ? fmt::format(", watchdog {} ms", watchdog_usec / 1000) : "");

  int exit_code = 0;
  const std::int64_t stale_ms = watchdog ? static_cast<std::int64_t>(watchdog_usec / 1000) : 30000;
  // One sweep may compute for a long time; a worker is stuck only after this long on one item.
  constexpr std::int64_t kMaxItemMs = 10 * 60 * 1000;
  std::string last_status;
  while (!stop.load()) {
    pollfd p{sfd, POLLIN, 0};
    const int timeout_ms = watchdog ? static_cast<int>(watchdog_usec / 1000 / 3) : 1000;
    if (poll(&p, 1, std::max(timeout_ms, 50)) > 0) {
      signalfd_siginfo si{};
      if (read(sfd, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
        if (si.ssi_signo == SIGHUP) {
          sd_notify(0, "RELOADING=1");
          if (config_path.empty()) {
            spdlog::info("SIGHUP: no config file to reload");
          } else {
            try {
              const DaemonConfig fresh =
                  apply_overrides(load_config(config_path), overrides, "--set");
              set_log_level(fresh.log.level);
              spdlog::info("SIGHUP: reloaded {}: log.level = {} (other keys need a restart)",
                           config_path, fresh.log.level);
            } catch (const std::exception& e) {
              spdlog::error("SIGHUP: reload failed, keeping the running config: {}", e.what());
            }
          }
          sd_notify(0, "READY=1");
        } else {
          spdlog::info("{}: stopping", strsignal(static_cast<int>(si.ssi_signo)));
          break;
        }
      }
    }
    if (watchdog) {
      const std::int64_t now = mono_ms();
      bool alive = now - ingest_hb.beat.load() < stale_ms;
      for (int i = 0; i < nworkers; ++i) {
        const auto k = static_cast<std::size_t>(i);
        const std::int64_t b = busy[k].load();
        const bool fresh = now - worker_hb[k].beat.load() < stale_ms;
        if (!fresh && !(b != 0 && now - b < kMaxItemMs)) alive = false;
      }
      if (alive)
        sd_notify(0, "WATCHDOG=1");
      else
        spdlog::warn("watchdog: a thread made no progress; not pinging");
    }
    // STATUS only when it changed: sd_notify blocks when the receiver does not read.
    std::string status =
        fmt::format("STATUS=queue {} busy rooms {}", queue.size(), queue.busy_rooms());
    if (status != last_status) {
      sd_notify(0, status.c_str());
      last_status = std::move(status);
    }
  }
  if (stop.load()) exit_code = 1;  // set only by a fatal error in a thread (logged there)

  sd_notify(0, "STOPPING=1");
  // The 5 s promise holds whatever hangs below (a busy ingest commit, DDS teardown waiting for
  // peers): after 4.5 s the process exits. Safe, since SQLite commits are atomic and nothing
  // acked depends on a clean DDS teardown.
  std::thread([exit_code, journal = inflight, current_sweeps] {
    std::this_thread::sleep_for(std::chrono::milliseconds(4500));
    spdlog::warn("shutdown took over 4.5 s: exiting now (pending work is redone at start)");
    abandon_unfinished(journal, *current_sweeps);
    spdlog::default_logger()->flush();
    std::_Exit(exit_code);
  }).detach();
  const auto t_stop = Clock::now();
  queries.stop();  // joins within one query's time (the exit guard above covers a stuck write)
  spdlog::info(
      "query service: {} requests answered, {} held until their client's reply reader "
      "was matched",
      queries.served(), queries.held_for_match());
  stop.store(true);
  queue.close();
  queue.clear();
  ingest_thread.join();
  const auto deadline = Clock::now() + std::chrono::seconds(3);
  while (workers_running.load() > 0 && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (workers_running.load() > 0) {
    spdlog::warn(
        "{} worker(s) still computing after 4 s: abandoned (their sweeps stay pending "
        "and are processed after the restart)",
        workers_running.load());
    abandon_unfinished(inflight, *current_sweeps);
    spdlog::default_logger()->flush();
    std::_Exit(exit_code);
  }
  for (auto& t : workers) t.join();
  close(sfd);
  spdlog::info("stopped ({:.2f} s after the signal)",
               std::chrono::duration<double>(Clock::now() - t_stop).count());
  spdlog::default_logger()->flush();
  return exit_code;
}

}  // namespace metaroom::daemon
