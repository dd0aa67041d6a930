#pragma once
// The processing queue: stored sweeps waiting to be processed, bounded, FIFO per room. Workers
// take the oldest item whose room nobody is processing, so one room's sweeps are processed in
// arrival order, one at a time, while different rooms run in parallel on several workers.
// push() blocks while the queue is full: that is the back-pressure that reaches the robot
// (the ingest thread stops taking frames, the DDS reader fills, the robot's writer blocks).
//
// Threading: every method may be called from any thread concurrently.

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <set>
#include <string>

namespace metaroom::daemon {

struct WorkItem {
  std::int64_t sweep_id = 0;  ///< store row id of the raw sweep
  std::string room;
  std::string robot;
  std::string sweep_uid;  ///< the robot's sweep id (for the ack)
  std::chrono::steady_clock::time_point enqueued;
};

class RoomQueue {
 public:
  explicit RoomQueue(std::size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

  /// Adds an item; waits while the queue is full. False when closed (item dropped) or when
  /// `timeout` passed first.
  bool push(WorkItem item, std::chrono::milliseconds timeout = std::chrono::hours(24));

  /// The oldest item whose room is idle; its room becomes busy until done(room). Waits up to
  /// `timeout`; nullopt on timeout or when closed and drained of runnable items.
  std::optional<WorkItem> pop(std::chrono::milliseconds timeout);

  /// The room of a popped item is idle again.
  void done(const std::string& room);

  /// Wakes every waiter; push fails from now on, pop returns what is left then nullopt.
  void close();

  /// Drops every queued item (shutdown: they are still in the store and redone at start).
  void clear();

  bool contains(std::int64_t sweep_id) const;
  std::size_t size() const;
  std::size_t busy_rooms() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable not_full_;
  std::condition_variable changed_;
  std::deque<WorkItem> items_;
  std::set<std::string> busy_;
  std::size_t capacity_;
  bool closed_ = false;
};

}  // namespace metaroom::daemon
