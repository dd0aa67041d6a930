#include "daemon/dds_sweep_frame.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

namespace metaroom::dds {

using daemon::FrameMessage;

namespace {

std::string str(const char* s) { return s ? std::string(s) : std::string(); }
char* cstr(const std::string& s) { return const_cast<char*>(s.c_str()); }

template <class T, class Seq>
std::vector<T> copy_seq(const Seq& seq) {
  if (!seq._buffer || seq._length == 0) return {};
  return std::vector<T>(seq._buffer, seq._buffer + seq._length);
}

// A sequence view into caller-owned memory (never released by DDS: _release = false).
template <class Seq, class T>
Seq view(const T* data, std::size_t n) {
  Seq seq{};
  seq._maximum = static_cast<std::uint32_t>(n);
  seq._length = static_cast<std::uint32_t>(n);
  seq._buffer = const_cast<T*>(data);
  seq._release = false;
  return seq;
}

}  // namespace

metaroom_msgs_msg_dds__Time_ to_time(std::int64_t ns) {
  metaroom_msgs_msg_dds__Time_ t{};
  std::int64_t sec = ns / 1000000000;
  std::int64_t rem = ns % 1000000000;
  if (rem < 0) {
    rem += 1000000000;
    --sec;
  }
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(rem);
  return t;
}

std::int64_t from_time(const metaroom_msgs_msg_dds__Time_& t) {
  return std::int64_t{t.sec} * 1000000000 + std::int64_t{t.nanosec};
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

FrameMessage from_sample(const metaroom_msgs_msg_dds__SweepFrame_& s) {
  FrameMessage f;
  f.robot = str(s.robot);
  f.room = str(s.room);
  f.sweep_id = str(s.sweep_id);
  f.frame_index = s.frame_index;
  f.frame_count = s.frame_count;
  f.stamp_ns = from_time(s.stamp);
  std::memcpy(f.t_map_camera.data(), s.t_map_camera, sizeof s.t_map_camera);
  if (s.odometry._length > 0 && s.odometry._buffer) {
    daemon::OdometryMessage o;
    std::memcpy(o.t_odom_base.data(), s.odometry._buffer[0].t_odom_base, sizeof(double) * 16);
    o.stamp_ns = from_time(s.odometry._buffer[0].stamp);
    f.odometry = o;
  }
  f.intrinsics = {s.intrinsics.fx, s.intrinsics.fy,    s.intrinsics.cx,
                  s.intrinsics.cy, s.intrinsics.width, s.intrinsics.height};
  f.encoding = str(s.encoding);
  f.width = s.width;
  f.height = s.height;
  f.depth_mm = copy_seq<std::uint16_t>(s.depth_mm);
  f.rgb = copy_seq<std::uint8_t>(s.rgb);
  for (std::uint32_t i = 0; i < s.fields._length && s.fields._buffer; ++i) {
    const auto& pf = s.fields._buffer[i];
    f.fields.push_back({str(pf.name), pf.offset, pf.datatype, pf.count});
  }
  f.is_bigendian = s.is_bigendian;
  f.point_step = s.point_step;
  f.row_step = s.row_step;
  f.data = copy_seq<std::uint8_t>(s.data);
  f.is_dense = s.is_dense;
  for (std::uint32_t i = 0; i < s.detections._length && s.detections._buffer; ++i) {
    const auto& d = s.detections._buffer[i];
    f.detections.push_back({str(d.class_name), d.x_min, d.y_min, d.x_max, d.y_max, d.score});
  }
  return f;
}

dds_return_t write_frame(dds_entity_t writer, const FrameMessage& f) {
  metaroom_msgs_msg_dds__SweepFrame_ s{};
  s.robot = cstr(f.robot);
  s.room = cstr(f.room);
  s.sweep_id = cstr(f.sweep_id);
  s.frame_index = f.frame_index;
  s.frame_count = f.frame_count;
  s.stamp = to_time(f.stamp_ns);
  std::memcpy(s.t_map_camera, f.t_map_camera.data(), sizeof s.t_map_camera);
  metaroom_msgs_msg_dds__Odometry_ odom{};
  if (f.odometry) {
    std::memcpy(odom.t_odom_base, f.odometry->t_odom_base.data(), sizeof odom.t_odom_base);
    odom.stamp = to_time(f.odometry->stamp_ns);
    s.odometry = view<dds_sequence_metaroom_msgs_msg_dds__Odometry_>(&odom, 1);
  }
  s.intrinsics = {f.intrinsics.fx, f.intrinsics.fy,    f.intrinsics.cx,
                  f.intrinsics.cy, f.intrinsics.width, f.intrinsics.height};
  s.encoding = cstr(f.encoding);
  s.width = f.width;
  s.height = f.height;
  s.depth_mm = view<dds_sequence_uint16>(f.depth_mm.data(), f.depth_mm.size());
  s.rgb = view<dds_sequence_uint8>(f.rgb.data(), f.rgb.size());
  std::vector<metaroom_msgs_msg_dds__PointField_> fields;
  for (const auto& pf : f.fields)
    fields.push_back({cstr(pf.name), pf.offset, pf.datatype, pf.count});
  s.fields = view<dds_sequence_metaroom_msgs_msg_dds__PointField_>(fields.data(), fields.size());
  s.is_bigendian = f.is_bigendian;
  s.point_step = f.point_step;
  s.row_step = f.row_step;
  s.data = view<dds_sequence_uint8>(f.data.data(), f.data.size());
  s.is_dense = f.is_dense;
  std::vector<metaroom_msgs_msg_dds__Detection_> dets;
  for (const auto& d : f.detections)
    dets.push_back({cstr(d.class_name), d.x_min, d.y_min, d.x_max, d.y_max, d.score});
  s.detections = view<dds_sequence_metaroom_msgs_msg_dds__Detection_>(dets.data(), dets.size());
  return dds_write(writer, &s);
}

FrameMessage to_message(const Sweep& sweep, const Frame& fr, std::uint32_t index,
                        FrameEncoding encoding) {
  FrameMessage m;
  m.robot = sweep.robot;
  m.room = sweep.room;
  m.sweep_id = sweep.sweep_id;
  m.frame_index = index;
  m.frame_count = static_cast<std::uint32_t>(sweep.frames.size());
  m.stamp_ns = fr.stamp_ns;
  const Eigen::Matrix4d M = fr.T_map_camera.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.t_map_camera[static_cast<std::size_t>(r * 4 + c)] = M(r, c);
  if (fr.odometry) {
    daemon::OdometryMessage o;
    const Eigen::Matrix4d O = fr.odometry->T_odom_base.matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) o.t_odom_base[static_cast<std::size_t>(r * 4 + c)] = O(r, c);
    o.stamp_ns = fr.odometry->stamp_ns;
    m.odometry = o;
  }
  m.intrinsics = {fr.intrinsics.fx,
                  fr.intrinsics.fy,
                  fr.intrinsics.cx,
                  fr.intrinsics.cy,
                  static_cast<std::uint32_t>(fr.intrinsics.width),
                  static_cast<std::uint32_t>(fr.intrinsics.height)};
  m.width = static_cast<std::uint32_t>(fr.width);
  m.height = static_cast<std::uint32_t>(fr.height);
  for (const auto& d : fr.detections)
    m.detections.push_back({d.class_name, d.x_min, d.y_min, d.x_max, d.y_max, d.score});
  const PointCloud& c = fr.cloud_camera;
  const std::size_t n = c.size();
  if (encoding == FrameEncoding::depth16_mm) {
    m.encoding = daemon::kEncodingDepth16;
    m.depth_mm.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const float z = c.xyz[i].z();
      const bool ok = std::isfinite(z) && z > 0.0f && z < 65.535f && c.xyz[i].allFinite();
      m.depth_mm[i] = ok ? static_cast<std::uint16_t>(std::lround(z * 1000.0f)) : 0;
    }
    if (c.has_rgb()) {
      m.rgb.resize(n * 3);
      for (std::size_t i = 0; i < n; ++i) {
        m.rgb[3 * i] = static_cast<std::uint8_t>((c.rgb[i] >> 16) & 0xff);
        m.rgb[3 * i + 1] = static_cast<std::uint8_t>((c.rgb[i] >> 8) & 0xff);
        m.rgb[3 * i + 2] = static_cast<std::uint8_t>(c.rgb[i] & 0xff);
      }
    }
  } else {
    m.encoding = daemon::kEncodingPointCloud2;
    m.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}};
    m.point_step = 12;
    if (c.has_rgb()) {
      m.fields.push_back({"rgb", 12, 6, 1});
      m.point_step = 16;
    }
    m.row_step = m.point_step * m.width;
    m.data.resize(std::size_t{m.row_step} * m.height);
    bool dense = true;
    for (std::size_t i = 0; i < n; ++i) {
      std::uint8_t* p = m.data.data() + i * m.point_step;
      std::memcpy(p, c.xyz[i].data(), 12);
      if (!c.xyz[i].allFinite()) dense = false;
      if (c.has_rgb()) std::memcpy(p + 12, &c.rgb[i], 4);
    }
    m.is_dense = dense;
  }
  return m;
}

AckMessage from_sample(const metaroom_msgs_msg_dds__SweepAck_& s) {
  return AckMessage{str(s.robot),     str(s.sweep_id),    s.status,          str(s.reason),
                    s.observation_id, s.metaroom_version, from_time(s.stamp)};
}

dds_return_t write_ack(dds_entity_t writer, const AckMessage& a) {
  metaroom_msgs_msg_dds__SweepAck_ s{};
  s.robot = cstr(a.robot);
  s.sweep_id = cstr(a.sweep_id);
  s.status = a.status;
  s.reason = cstr(a.reason);
  s.observation_id = a.observation_id;
  s.metaroom_version = a.metaroom_version;
  s.stamp = to_time(a.stamp_ns);
  return dds_write(writer, &s);
}

std::string ack_status_name(std::uint8_t status) {
  switch (status) {
    case METAROOM_ACK_STORED:
      return "stored";
    case METAROOM_ACK_REJECTED:
      return "rejected";
    case METAROOM_ACK_PROCESSED:
      return "processed";
    case METAROOM_ACK_FAILED:
      return "failed";
    default:
      return "status " + std::to_string(status);
  }
}

}  // namespace metaroom::dds
