#pragma once
// Crash-loop protection: a marker file per sweep being processed (DIR/<sweep row id>, holding
// how many times processing started). A sweep whose processing crashed the daemon (an abort in a
// library, an OOM kill) would otherwise be retried at every restart, forever, under
// Restart=on-failure. At start the service gives up on sweeps whose marker says they were
// started `max_attempts` times without finishing, and stores them as rejected observations.
//
// Threading: begin/end/abandon on different sweep ids may run concurrently (one file each); on
// one id they must not overlap. The journal is a path only, so copies share the directory.

#include <cstdint>
#include <filesystem>

namespace metaroom::daemon {

class InflightJournal {
 public:
  /// Creates `dir` when missing. Throws std::filesystem::filesystem_error when it cannot.
  explicit InflightJournal(std::filesystem::path dir);

  /// Records one more start of `sweep_id`; returns the number of starts including this one.
  int begin(std::int64_t sweep_id);
  /// Processing of `sweep_id` finished (or was abandoned cleanly): forget it.
  void end(std::int64_t sweep_id);
  /// This start of `sweep_id` was cut short by a shutdown, not a crash: takes it back (the
  /// count goes down by one, the marker goes at zero), so restarts alone never give a sweep up.
  void abandon(std::int64_t sweep_id);
  /// Starts recorded for `sweep_id` that never ended (0 when none).
  int starts(std::int64_t sweep_id) const;

 private:
  std::filesystem::path file(std::int64_t sweep_id) const;
  std::filesystem::path dir_;
};

}  // namespace metaroom::daemon
