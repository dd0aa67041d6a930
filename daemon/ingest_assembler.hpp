#pragma once
// Assembles the frames of each sweep, keyed by (robot, sweep id), into one metaroom::Sweep.
// A sweep is complete when all frame_count frames have arrived; it is rejected when a frame is
// invalid (ingest_validate.hpp), when its frames disagree about room or frame_count, when an
// index arrives twice with different content, when it is still incomplete after
// `sweep_timeout`, or when more than `max_pending_sweeps` sweeps are being assembled at once.
// Frames that arrive for a sweep rejected in the last `sweep_timeout` are dropped silently (the
// robot already has its `rejected` ack); after that a resend is assembled afresh.
// A frame that repeats an index with the same stamp is a resend and is ignored.
//
// Threading: not thread-safe; one ingest thread owns the assembler.

#include "core/sweep.hpp"
#include "daemon/config.hpp"
#include "daemon/ingest_frame.hpp"

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace metaroom::daemon {

struct SweepKey {
  std::string robot;
  std::string sweep_id;
  bool operator<(const SweepKey& o) const {
    return std::tie(robot, sweep_id) < std::tie(o.robot, o.sweep_id);
  }
};

/// What became of a frame (or of a timed-out sweep).
struct AssemblyEvent {
  enum class Kind {
    pending,   ///< frame kept, sweep not complete yet
    complete,  ///< `sweep` holds every frame in index order
    rejected,  ///< `reason` says why; the sweep's frames are dropped
    ignored,   ///< a resent frame, or a frame of a recently rejected sweep
  };
  Kind kind = Kind::pending;
  SweepKey key;
  std::string reason;
  std::optional<Sweep> sweep;
};

class SweepAssembler {
 public:
  using Clock = std::chrono::steady_clock;

  explicit SweepAssembler(IngestParams limits) : limits_(std::move(limits)) {}

  /// Adds one received frame at time `now`.
  AssemblyEvent add(FrameMessage frame, Clock::time_point now);

  /// Rejects sweeps that have been incomplete for longer than sweep_timeout; forgets old
  /// rejections. Call it periodically.
  std::vector<AssemblyEvent> expire(Clock::time_point now);

  std::size_t pending() const { return pending_.size(); }
  /// Payload bytes held by incomplete sweeps.
  std::size_t pending_bytes() const { return pending_bytes_; }

 private:
  struct Pending {
    std::string room;
    std::uint32_t frame_count = 0;
    Clock::time_point first_seen;
    std::map<std::uint32_t, FrameMessage> frames;
    std::size_t bytes = 0;
  };

  AssemblyEvent reject(const SweepKey& key, std::string reason, Clock::time_point now);

  IngestParams limits_;
  std::map<SweepKey, Pending> pending_;
  std::map<SweepKey, Clock::time_point> rejected_;  // when it was rejected
  std::size_t pending_bytes_ = 0;
};

/// Frames (validated, in index order) -> core sweep. start_ns is the earliest frame stamp.
Sweep to_core_sweep(const std::string& robot, const std::string& room, const std::string& sweep_id,
                    const std::vector<FrameMessage>& frames);

}  // namespace metaroom::daemon
