#pragma once
// metaroomd's configuration: a TOML file mapped one to one onto per-stage parameter structs.
// Every key has a default in its struct, so an empty file (or none) is a valid config.
// config/metaroomd.toml documents every key with its default and unit.

#include "core/params.hpp"

#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace metaroom::daemon {

/// [log]
struct LogParams {
  std::string level = "info";  ///< trace, debug, info, warn, error, critical, off
};

/// [store]
struct StoreParams {
  std::string path = "var/metaroom.db";  ///< SQLite database file; relative to the working dir
  std::string synchronous = "full";  ///< "full" (fsync per commit: acks are durable) or "normal"
  int busy_timeout_ms = 5000;        ///< readers and writer wait this long for a lock [ms]
};

/// [dds]
struct DdsParams {
  int domain_id = 0;             ///< DDS domain [0, 232]
  std::string config_file = "";  ///< Cyclone DDS XML; empty: the embedded loopback config
};

/// [ingest]
struct IngestParams {
  double sweep_timeout = 60.0;  ///< an incomplete sweep is dropped after this [s]
  int max_frames = 64;          ///< frames per sweep at most [count]
  int max_width = 1920;         ///< frame width at most [px]
  int max_height = 1080;        ///< frame height at most [px]
  int max_pending_sweeps = 8;   ///< sweeps being assembled at once at most [count]
  /// A frame stamped more than this ahead of this machine's clock is refused: with
  /// sliding_window.stamp_order a sweep from the future would stay the window's newest view and
  /// overrule every later one (a robot whose clock is wrong). 0: off [s]
  double max_stamp_lead = 3600.0;
};

/// [processing]
struct ProcessingParams {
  int queue_capacity = 16;  ///< stored sweeps waiting for processing at most [count]
  int workers = 2;          ///< processing threads; one room is never processed by two [count]
  int worker_nice = 10;     ///< nice value of processing threads, so ingest and acks come first [-]
  /// Linux scheduling class of the processing threads: "other" (SCHED_OTHER at worker_nice),
  /// "batch" (SCHED_BATCH at worker_nice: never preempts on wake-up) or "idle" (SCHED_IDLE: any
  /// normal thread of the daemon, as the query service and ingest, preempts it at once on
  /// wake-up). docs/operations.md, "Query latency".
  std::string worker_policy = "other";
};

/// [query]
struct QueryParams {
  /// SCHED_FIFO priority of the query service's thread (trajectories, object pages), [0, 99];
  /// 0: normal scheduling. Refused without CAP_SYS_NICE or LimitRTPRIO= (a warning; it still
  /// answers). docs/operations.md, "Query latency".
  int realtime_priority = 0;
};

struct DaemonConfig {
  LogParams log;
  StoreParams store;
  DdsParams dds;
  IngestParams ingest;
  ProcessingParams processing;
  QueryParams query;
  CoreParams core;
};

/// A config error that names the key (dotted, "store.path") and its line (0 when unknown).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string key, int line, const std::string& message);
  const std::string& key() const { return key_; }
  int line() const { return line_; }

 private:
  std::string key_;
  int line_;
};

/// Parses TOML text; `source` names it in errors. Throws ConfigError.
DaemonConfig parse_config(std::string_view toml_text, std::string_view source = "<config>");

/// Reads and parses a file. Throws ConfigError (also when the file cannot be read).
DaemonConfig load_config(const std::string& path);

/// Applies "section.key=value" assignments (from a command line: experiments, one-off runs) over
/// `config`, checked against the same key list and ranges as a file. Each value is read as a TOML
/// value (`0.01`, `true`, `"icp"`); a bare word that is not one is taken as a string, and 0 / 1
/// stand for false / true. A later assignment of a key wins. Errors name the assignment by its
/// position: "<source>:2: occlusion.foo unknown key". Throws ConfigError.
DaemonConfig apply_overrides(DaemonConfig config, const std::vector<std::string>& assignments,
                             std::string_view source = "<overrides>");

/// Every resolved value as ("section.key", "value"), in file order, for the start-up log.
std::vector<std::pair<std::string, std::string>> describe(const DaemonConfig& config);

}  // namespace metaroom::daemon
