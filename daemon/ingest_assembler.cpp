#include "daemon/ingest_assembler.hpp"

#include "daemon/ingest_validate.hpp"

#include <algorithm>

namespace metaroom::daemon {
namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(s * 1e9));
}

}  // namespace

AssemblyEvent SweepAssembler::reject(const SweepKey& key, std::string reason,
                                     Clock::time_point now) {
  auto it = pending_.find(key);
  if (it != pending_.end()) {
    pending_bytes_ -= it->second.bytes;
    pending_.erase(it);
  }
  rejected_[key] = now;
  AssemblyEvent e;
  e.kind = AssemblyEvent::Kind::rejected;
  e.key = key;
  e.reason = std::move(reason);
  return e;
}

AssemblyEvent SweepAssembler::add(FrameMessage frame, Clock::time_point now) {
  SweepKey key{frame.robot, frame.sweep_id};
  AssemblyEvent ignored;
  ignored.kind = AssemblyEvent::Kind::ignored;
  ignored.key = key;

  if (auto r = rejected_.find(key); r != rejected_.end()) {
    if (now - r->second < seconds(limits_.sweep_timeout)) return ignored;
    rejected_.erase(r);
  }
  std::string reason = validate_frame(frame, limits_);
  if (!reason.empty())
    return reject(key, "frame " + std::to_string(frame.frame_index) + ": " + reason, now);

  auto it = pending_.find(key);
  if (it == pending_.end()) {
    if (pending_.size() >= static_cast<std::size_t>(limits_.max_pending_sweeps))
      return reject(key,
                    "too many sweeps being assembled at once (limit " +
                        std::to_string(limits_.max_pending_sweeps) + "); resend later",
                    now);
    Pending p;
    p.room = frame.room;
    p.frame_count = frame.frame_count;
    p.first_seen = now;
    it = pending_.emplace(key, std::move(p)).first;
  }
  Pending& p = it->second;
  if (frame.frame_count != p.frame_count)
    return reject(key,
                  "frame count mismatch: frame " + std::to_string(frame.frame_index) + " says " +
                      std::to_string(frame.frame_count) + ", earlier frames said " +
                      std::to_string(p.frame_count),
                  now);
  if (frame.room != p.room)
    return reject(key,
                  "room mismatch: frame " + std::to_string(frame.frame_index) + " says '" +
                      frame.room + "', earlier frames said '" + p.room + "'",
                  now);
  if (auto f = p.frames.find(frame.frame_index); f != p.frames.end()) {
    if (f->second.stamp_ns == frame.stamp_ns && f->second.payload_bytes() == frame.payload_bytes())
      return ignored;  // the same frame resent
    return reject(
        key,
        "duplicate frame index " + std::to_string(frame.frame_index) + " with different content",
        now);
  }
  const std::size_t bytes = frame.payload_bytes();
  p.bytes += bytes;
  pending_bytes_ += bytes;
  const std::uint32_t index = frame.frame_index;
  p.frames.emplace(index, std::move(frame));
  if (p.frames.size() < p.frame_count) {
    AssemblyEvent e;
    e.kind = AssemblyEvent::Kind::pending;
    e.key = key;
    return e;
  }
  std::vector<FrameMessage> frames;
  frames.reserve(p.frames.size());
  for (auto& [i, fm] : p.frames) frames.push_back(std::move(fm));
  AssemblyEvent e;
  e.kind = AssemblyEvent::Kind::complete;
  e.key = key;
  e.sweep = to_core_sweep(key.robot, p.room, key.sweep_id, frames);
  pending_bytes_ -= p.bytes;
  pending_.erase(it);
  return e;
}

std::vector<AssemblyEvent> SweepAssembler::expire(Clock::time_point now) {
  std::vector<AssemblyEvent> out;
  const auto timeout = seconds(limits_.sweep_timeout);
  std::vector<SweepKey> expired;
  for (const auto& [key, p] : pending_)
    if (now - p.first_seen >= timeout) expired.push_back(key);
  for (const auto& key : expired) {
    const Pending& p = pending_.at(key);
    std::string reason = "incomplete: " + std::to_string(p.frames.size()) + " of " +
                         std::to_string(p.frame_count) + " frames arrived within " +
                         std::to_string(static_cast<int>(limits_.sweep_timeout)) + " s";
    out.push_back(reject(key, std::move(reason), now));
  }
  for (auto it = rejected_.begin(); it != rejected_.end();) {
    if (now - it->second >= timeout)
      it = rejected_.erase(it);
    else
      ++it;
  }
  return out;
}

Sweep to_core_sweep(const std::string& robot, const std::string& room, const std::string& sweep_id,
                    const std::vector<FrameMessage>& frames) {
  Sweep s;
  s.robot = robot;
  s.room = room;
  s.sweep_id = sweep_id;
  s.start_ns = frames.empty() ? 0 : frames.front().stamp_ns;
  for (const auto& f : frames) {
    s.start_ns = std::min(s.start_ns, f.stamp_ns);
    s.frames.push_back(to_core_frame(f));
  }
  return s;
}

}  // namespace metaroom::daemon
