#pragma once
// metaroomd as a service: sweeps in over DDS, stored and acked, processed, events out.
//
// Threads (and what each may touch):
//   main     signalfd (SIGTERM/SIGINT: stop; SIGHUP: reload the log level from the config file),
//            sd_notify READY/WATCHDOG/STOPPING; pings the watchdog only while the ingest thread
//            and every worker report progress (heartbeats).
//   ingest   the only reader of rt/metaroom/sweep_frames; owns the SweepAssembler and its own
//            Store connection; stores complete sweeps (fsync'd commit), THEN acks `stored`, then
//            pushes them onto the RoomQueue (blocking when full: back-pressure). At start it
//            queues the sweeps stored but not processed before a restart.
//   workers  (processing.workers) each with its own Store and Pipeline; take work from the
//            RoomQueue (per-room FIFO, rooms in parallel), commit, publish the outbox events,
//            ack `processed` (or `failed`).
// DDS writers (acks, events) are shared: the Cyclone C API is thread-safe.
//
// Shutdown (SIGTERM/SIGINT): the ingest thread stops taking frames (incomplete sweeps are
// dropped; the robot resends what was not acked), queued work is left in the store, workers
// abandon their sweep at the next stage boundary; whatever is still computing after 4 s is
// abandoned by exiting (no transaction is open then: commits are short and atomic).

#include "daemon/config.hpp"
#include "daemon/query_service.hpp"

#include <memory>
#include <string>
#include <vector>

namespace metaroom::daemon {

/// Runs until SIGTERM/SIGINT. Returns the process exit code. `config_path` ("" = none) is
/// re-read on SIGHUP, with the command line's `overrides` (apply_overrides) over it again.
int run_service(const DaemonConfig& config, const std::string& config_path,
                const std::vector<std::string>& overrides = {});

/// The query service's options as run_service() configures them from `config` (also used by
/// bench/query_bench --config, so the bench measures the service the daemon runs).
QueryServiceOptions query_service_options(const DaemonConfig& config);

/// Puts the calling thread (a processing worker) in [processing] worker_policy's scheduling
/// class at worker_nice (SCHED_IDLE ignores the nice value). Returns "" when applied, else
/// why not (the thread then runs as it was). Also used by bench/query_bench --workers.
std::string apply_worker_scheduling(const ProcessingParams& processing);

/// The daemon's DDS domain (domain_id, config_file) as run_service() opens it. With
/// [query] realtime_priority > 0 it is created while the calling thread runs at SCHED_FIFO at
/// that priority, so that Cyclone's threads (receive, timed events, delivery: every request
/// and reply passes through them) inherit it; the calling thread then returns to its own
/// policy. Cyclone 0.10's XML cannot name its unicast receive thread ("recvUC"), hence this
/// way. When SCHED_FIFO is refused, the domain is created at normal priority and `warning`
/// says why; else `warning` is left empty.
std::unique_ptr<dds::Domain> open_daemon_domain(const DaemonConfig& config, std::string& warning);

}  // namespace metaroom::daemon
