#pragma once
// Validation of received frames and their conversion to core types. Everything from the wire is
// checked here before it reaches the store: a failed check yields a reason for the `rejected`
// SweepAck, never an exception.
//
// Threading: free functions without shared state; safe to call from any thread.

#include "core/sweep.hpp"
#include "daemon/config.hpp"
#include "daemon/ingest_frame.hpp"

#include <string>

namespace metaroom::daemon {

/// Why `frame` is unusable, or "" when it is fine. Checks ids (non-empty, printable, at most 128
/// bytes), frame index/count (count in [1, max_frames], index < count), the pose (finite, rigid:
/// orthonormal rotation with det +1, last row 0 0 0 1, translation within 10 km), odometry the same
/// way, intrinsics (finite, positive focal lengths, size equal to the frame's), the frame size
/// ([1, max_width] x [1, max_height]), the encoding and the payload sizes it implies, detections
/// (finite score in [0, 1], box inside the image).
std::string validate_frame(const FrameMessage& frame, const IngestParams& limits);

/// Why `m` is not a rigid transform ("" when it is). `what` names it in the reason.
std::string check_rigid(const std::array<double, 16>& m, const char* what);

/// Row-major 4x4 -> isometry (call after check_rigid).
Eigen::Isometry3d to_isometry(const std::array<double, 16>& m);

/// Isometry -> row-major 4x4.
std::array<double, 16> to_row_major(const Eigen::Isometry3d& T);

/// A validated frame -> core frame: depth16_mm is back-projected with the intrinsics (0 mm ->
/// NaN point), pointcloud2 points are copied (non-finite -> NaN); RGB is packed 0x00RRGGBB.
Frame to_core_frame(const FrameMessage& frame);

}  // namespace metaroom::daemon
