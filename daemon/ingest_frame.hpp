#pragma once
// One received SweepFrame as plain C++ (a copy of the DDS sample, proto/metaroom_msgs.idl), so
// that validation and assembly are testable without DDS and the DDS loan is returned at once.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace metaroom::daemon {

/// sensor_msgs/PointField.
struct PointFieldMessage {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;  ///< 7 = FLOAT32, 6 = UINT32, ... (sensor_msgs/PointField)
  std::uint32_t count = 1;
};

struct DetectionMessage {
  std::string class_name;
  std::int32_t x_min = 0, y_min = 0, x_max = 0, y_max = 0;
  double score = 0.0;
};

struct OdometryMessage {
  std::array<double, 16> t_odom_base{};  ///< row-major 4x4
  std::int64_t stamp_ns = 0;
};

struct IntrinsicsMessage {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::uint32_t width = 0, height = 0;
};

inline constexpr const char* kEncodingDepth16 = "depth16_mm";
inline constexpr const char* kEncodingPointCloud2 = "pointcloud2";

struct FrameMessage {
  std::string robot;
  std::string room;
  std::string sweep_id;
  std::uint32_t frame_index = 0;
  std::uint32_t frame_count = 0;
  std::int64_t stamp_ns = 0;              ///< [ns since the Unix epoch, UTC]
  std::array<double, 16> t_map_camera{};  ///< row-major 4x4
  std::optional<OdometryMessage> odometry;
  IntrinsicsMessage intrinsics;
  std::string encoding;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<std::uint16_t> depth_mm;    ///< depth16_mm
  std::vector<std::uint8_t> rgb;          ///< depth16_mm: empty or width*height*3
  std::vector<PointFieldMessage> fields;  ///< pointcloud2
  bool is_bigendian = false;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  std::vector<std::uint8_t> data;
  bool is_dense = false;
  std::vector<DetectionMessage> detections;

  /// Bytes of payload held (for memory limits).
  std::size_t payload_bytes() const { return depth_mm.size() * 2 + rgb.size() + data.size(); }
};

}  // namespace metaroom::daemon
