#pragma once
// SweepFrame_ and SweepAck_ samples <-> plain C++ (ingest_frame.hpp), and core frames ->
// SweepFrame messages for publishers (metaroomctl publish, metaroom-sim patrol, tests).
//
// Threading: free functions without shared state.

#include "core/sweep.hpp"
#include "daemon/ingest_frame.hpp"
#include "topics.h"

#include <dds/dds.h>

#include <cstdint>
#include <string>

namespace metaroom::dds {

/// A copy of a received sample (the loan can be returned right after).
daemon::FrameMessage from_sample(const metaroom_msgs_msg_dds__SweepFrame_& s);

/// Writes `frame` on `writer` (no copy of the payload: the sample points into `frame`).
/// Blocks while the keep-all history is full, up to the reliability max_blocking_time.
dds_return_t write_frame(dds_entity_t writer, const daemon::FrameMessage& frame);

enum class FrameEncoding { depth16_mm, pointcloud2 };

/// Core frame `f` (organized cloud in the camera frame) -> message. depth16_mm keeps z rounded to
/// the millimetre (NaN or z <= 0 -> 0) plus RGB when the cloud has it: it is exact only for clouds
/// back-projected from a pinhole with `f.intrinsics`, as RGB-D sensors and the simulator make them;
/// pointcloud2 keeps every coordinate (x, y, z FLOAT32 and rgb UINT32 when present).
daemon::FrameMessage to_message(const Sweep& sweep, const Frame& f, std::uint32_t index,
                                FrameEncoding encoding = FrameEncoding::depth16_mm);

/// A SweepAck_ as plain C++.
struct AckMessage {
  std::string robot;
  std::string sweep_id;
  std::uint8_t status = METAROOM_ACK_STORED;
  std::string reason;
  std::int64_t observation_id = 0;
  std::int64_t metaroom_version = 0;
  std::int64_t stamp_ns = 0;
};

AckMessage from_sample(const metaroom_msgs_msg_dds__SweepAck_& s);
dds_return_t write_ack(dds_entity_t writer, const AckMessage& ack);

/// "stored", "rejected", "processed", "failed" (or "status N").
std::string ack_status_name(std::uint8_t status);

/// Nanoseconds <-> builtin_interfaces/Time.
metaroom_msgs_msg_dds__Time_ to_time(std::int64_t ns);
std::int64_t from_time(const metaroom_msgs_msg_dds__Time_& t);

/// Now, in ns since the Unix epoch.
std::int64_t now_ns();

}  // namespace metaroom::dds
