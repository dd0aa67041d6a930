#include "daemon/room_queue.hpp"

#include <algorithm>

namespace metaroom::daemon {

bool RoomQueue::push(WorkItem item, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!not_full_.wait_for(lock, timeout, [&] { return closed_ || items_.size() < capacity_; }))
    return false;
  if (closed_) return false;
  item.enqueued = std::chrono::steady_clock::now();
  items_.push_back(std::move(item));
  changed_.notify_all();
  return true;
}

std::optional<WorkItem> RoomQueue::pop(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  auto runnable = [&] {
    return std::find_if(items_.begin(), items_.end(),
                        [&](const WorkItem& w) { return !busy_.count(w.room); });
  };
  std::deque<WorkItem>::iterator it;
  const bool got = changed_.wait_for(lock, timeout, [&] {
    it = runnable();
    return it != items_.end() || closed_;
  });
  if (!got) return std::nullopt;
  it = runnable();
  if (it == items_.end()) return std::nullopt;
  WorkItem w = std::move(*it);
  items_.erase(it);
  busy_.insert(w.room);
  not_full_.notify_all();
  return w;
}

void RoomQueue::done(const std::string& room) {
  std::lock_guard<std::mutex> lock(mutex_);
  busy_.erase(room);
  changed_.notify_all();
}

void RoomQueue::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  not_full_.notify_all();
  changed_.notify_all();
}

void RoomQueue::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  items_.clear();
  not_full_.notify_all();
}

bool RoomQueue::contains(std::int64_t sweep_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return std::any_of(items_.begin(), items_.end(),
                     [&](const WorkItem& w) { return w.sweep_id == sweep_id; });
}

std::size_t RoomQueue::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return items_.size();
}

std::size_t RoomQueue::busy_rooms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return busy_.size();
}

}  // namespace metaroom::daemon
