#include "daemon/dds_sweep_publisher.hpp"

#include "topics.h"

#include <algorithm>

namespace metaroom::dds {

using Clock = std::chrono::steady_clock;

SweepPublisher::SweepPublisher(const Domain& domain, std::string robot)
    : robot_(std::move(robot)), domain_(domain) {
  frames_writer_ = create_writer(
      domain,
      create_topic(domain, &metaroom_msgs_msg_dds__SweepFrame__desc, METAROOM_TOPIC_SWEEP_FRAMES),
      TopicKind::sweep_frames);
  acks_reader_ = create_reader(
      domain,
      create_topic(domain, &metaroom_msgs_msg_dds__SweepAck__desc, METAROOM_TOPIC_SWEEP_ACKS),
      TopicKind::sweep_acks);
  collector_ = std::thread([this] { collect(); });
}

SweepPublisher::~SweepPublisher() {
  stop_.store(true);
  collector_.join();
}

void SweepPublisher::collect() {
  Entity waitset(dds_create_waitset(domain_.participant()));
  const dds_entity_t cond = dds_create_readcondition(acks_reader_.get(), DDS_ANY_STATE);
  dds_waitset_attach(waitset.get(), cond, 0);
  while (!stop_.load()) {
    dds_waitset_wait(waitset.get(), nullptr, 0, DDS_MSECS(100));
    for (;;) {
      void* samples[16] = {nullptr};
      dds_sample_info_t info[16];
      const dds_return_t n = dds_take(acks_reader_.get(), samples, info, 16, 16);
      if (n <= 0) break;
      std::vector<AckMessage> got;
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data)
          got.push_back(from_sample(*static_cast<metaroom_msgs_msg_dds__SweepAck_*>(samples[i])));
      dds_return_loan(acks_reader_.get(), samples, n);
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& a : got) {
        if (a.robot != robot_) continue;  // the ack topic carries every robot's acks
        ack_time_[a.sweep_id][a.status] = Clock::now();
        acks_[a.sweep_id][a.status] = std::move(a);
      }
      changed_.notify_all();
    }
  }
  dds_delete(cond);
}

bool SweepPublisher::wait_for_daemon(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  if (!wait_for_readers(frames_writer_.get(), 1, std::chrono::nanoseconds(timeout).count()))
    return false;
  while (Clock::now() < deadline) {
    dds_subscription_matched_status_t st{};
    dds_get_subscription_matched_status(acks_reader_.get(), &st);
    if (st.current_count > 0) {
      // Our side has matched the daemon's endpoints; the daemon's reader may match our writer
      // a moment later, and a volatile reader does not receive what was written before it
      // matched. Give discovery a moment (a lost first send is still recovered by the resend).
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

void SweepPublisher::send(const Sweep& sweep, FrameEncoding encoding) {
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    daemon::FrameMessage m =
        to_message(sweep, sweep.frames[i], static_cast<std::uint32_t>(i), encoding);
    m.robot = robot_;
    check(write_frame(frames_writer_.get(), m), "dds_write SweepFrame");
  }
}

void SweepPublisher::send_messages(const std::vector<daemon::FrameMessage>& frames) {
  for (const auto& m : frames) check(write_frame(frames_writer_.get(), m), "dds_write SweepFrame");
}

std::optional<AckMessage> SweepPublisher::wait_ack(const std::string& sweep_id,
                                                   const std::vector<std::uint8_t>& statuses,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  std::optional<AckMessage> found;
  changed_.wait_for(lock, timeout, [&] {
    auto it = acks_.find(sweep_id);
    if (it == acks_.end()) return false;
    for (std::uint8_t s : statuses)
      if (auto a = it->second.find(s); a != it->second.end()) {
        found = a->second;
        return true;
      }
    return false;
  });
  return found;
}

PublishResult SweepPublisher::publish(const Sweep& sweep, const PublishOptions& o) {
  PublishResult r;
  const auto ack_timeout =
      std::chrono::milliseconds(static_cast<std::int64_t>(o.ack_timeout * 1000));
  Clock::time_point sent;
  for (r.attempts = 1; r.attempts <= std::max(1, o.max_attempts); ++r.attempts) {
    send(sweep, o.encoding);
    sent = Clock::now();
    auto ack = wait_ack(sweep.sweep_id, {METAROOM_ACK_STORED, METAROOM_ACK_REJECTED}, ack_timeout);
    if (!ack) continue;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      r.seconds_last_frame_to_stored =
          std::chrono::duration<double>(ack_time_[sweep.sweep_id][ack->status] - sent).count();
    }
    if (ack->status == METAROOM_ACK_REJECTED) {
      r.rejected = true;
      r.reason = ack->reason;
      return r;
    }
    r.stored = true;
    break;
  }
  if (r.attempts > o.max_attempts) r.attempts = o.max_attempts;
  if (!r.stored || !o.wait_processed) return r;
  auto done =
      wait_ack(sweep.sweep_id, {METAROOM_ACK_PROCESSED, METAROOM_ACK_FAILED},
               std::chrono::milliseconds(static_cast<std::int64_t>(o.processed_timeout * 1000)));
  if (!done) return r;
  r.processed = done->status == METAROOM_ACK_PROCESSED;
  r.failed = done->status == METAROOM_ACK_FAILED;
  if (r.failed) r.reason = done->reason;
  r.observation_id = done->observation_id;
  r.metaroom_version = done->metaroom_version;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    r.seconds_to_processed =
        std::chrono::duration<double>(ack_time_[sweep.sweep_id][done->status] - sent).count();
  }
  return r;
}

}  // namespace metaroom::dds
