#pragma once
// A robot's side of the sweep protocol (docs/dds.md), shared by `metaroomctl publish`,
// `metaroom-sim patrol`, the integration tests and the benchmark: send every frame of a sweep on
// rt/metaroom/sweep_frames, wait for its `stored` (or `rejected`) SweepAck, resend the whole
// sweep when no ack came within the timeout (the daemon recognises a resend by its id and never
// stores it twice), optionally wait for `processed`.
//
// Threading: one SweepPublisher per robot; its methods may be called from one thread at a time.
// A background thread inside collects the acks addressed to this robot.

#include "core/sweep.hpp"
#include "daemon/dds_entity.hpp"
#include "daemon/dds_sweep_frame.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace metaroom::dds {

struct PublishOptions {
  FrameEncoding encoding = FrameEncoding::depth16_mm;
  double ack_timeout = 30.0;         ///< wait this long for stored/rejected before resending [s]
  int max_attempts = 3;              ///< sends of one sweep at most [count]
  bool wait_processed = false;       ///< also wait for processed/failed
  double processed_timeout = 300.0;  ///< [s]
};

struct PublishResult {
  bool stored = false;     ///< a `stored` ack arrived: safe to forget
  bool rejected = false;   ///< a `rejected` ack arrived (reason)
  bool processed = false;  ///< a `processed` ack arrived (observation id, version)
  bool failed = false;     ///< a `failed` ack arrived (reason)
  std::string reason;
  int attempts = 0;
  std::int64_t observation_id = 0;
  std::int64_t metaroom_version = 0;
  double seconds_last_frame_to_stored = 0.0;  ///< from the last frame written to the ack [s]
  double seconds_to_processed = 0.0;          ///< from the last frame written to processed [s]
};

class SweepPublisher {
 public:
  SweepPublisher(const Domain& domain, std::string robot);
  ~SweepPublisher();
  SweepPublisher(const SweepPublisher&) = delete;
  SweepPublisher& operator=(const SweepPublisher&) = delete;

  /// Waits until a daemon's reader and ack writer are matched. False on timeout.
  bool wait_for_daemon(std::chrono::milliseconds timeout);

  /// Writes every frame (blocks while the daemon applies back-pressure). Throws DdsError.
  void send(const Sweep& sweep, FrameEncoding encoding = FrameEncoding::depth16_mm);
  /// Writes raw messages as they are (for tests of bad input).
  void send_messages(const std::vector<daemon::FrameMessage>& frames);

  /// The newest ack of `sweep_id` whose status is in `statuses`, waiting up to `timeout`.
  std::optional<AckMessage> wait_ack(const std::string& sweep_id,
                                     const std::vector<std::uint8_t>& statuses,
                                     std::chrono::milliseconds timeout);

  /// send + wait + resend as PublishOptions says. `sweep.robot` must be this publisher's robot.
  PublishResult publish(const Sweep& sweep, const PublishOptions& options = {});

  const std::string& robot() const { return robot_; }

 private:
  void collect();

  std::string robot_;
  const Domain& domain_;
  Entity frames_writer_;
  Entity acks_reader_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, std::map<std::uint8_t, AckMessage>> acks_;  // sweep id -> status -> ack
  std::map<std::string, std::map<std::uint8_t, std::chrono::steady_clock::time_point>> ack_time_;
  std::thread collector_;
};

}  // namespace metaroom::dds
