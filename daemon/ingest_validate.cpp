#include "daemon/ingest_validate.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

namespace metaroom::daemon {
namespace {

constexpr std::size_t kMaxIdLength = 128;
constexpr double kMaxTranslation = 10000.0;  // [m]: beyond any building
constexpr double kRigidTolerance = 1e-3;     // |R^T R - I| and |det R - 1|
constexpr std::uint8_t kFloat32 = 7;
constexpr std::uint8_t kUint32 = 6;

std::string check_id(const std::string& id, const char* what) {
  if (id.empty()) return std::string(what) + " is empty";
  if (id.size() > kMaxIdLength)
    return std::string(what) + " is " + std::to_string(id.size()) + " bytes, at most " +
           std::to_string(kMaxIdLength);
  for (unsigned char c : id)
    if (c < 0x20 || c == 0x7f) return std::string(what) + " contains a control character";
  return "";
}

const PointFieldMessage* find_field(const FrameMessage& f, const char* name) {
  for (const auto& field : f.fields)
    if (field.name == name) return &field;
  return nullptr;
}

std::string check_pointcloud2(const FrameMessage& f) {
  if (f.is_bigendian) return "pointcloud2: big-endian data is not supported";
  if (f.point_step == 0) return "pointcloud2: point_step is 0";
  for (const char* axis : {"x", "y", "z"}) {
    const PointFieldMessage* field = find_field(f, axis);
    if (!field) return std::string("pointcloud2: field '") + axis + "' is missing";
    if (field->datatype != kFloat32)
      return std::string("pointcloud2: field '") + axis + "' has datatype " +
             std::to_string(field->datatype) + ", FLOAT32 (7) is required";
    if (std::uint64_t{field->offset} + 4 > f.point_step)
      return std::string("pointcloud2: field '") + axis + "' lies beyond point_step";
  }
  if (const PointFieldMessage* rgb = find_field(f, "rgb")) {
    if (rgb->datatype != kFloat32 && rgb->datatype != kUint32)
      return "pointcloud2: field 'rgb' must be FLOAT32 or UINT32";
    if (std::uint64_t{rgb->offset} + 4 > f.point_step)
      return "pointcloud2: field 'rgb' lies beyond point_step";
  }
  const std::uint64_t row = std::uint64_t{f.point_step} * f.width;
  if (f.row_step < row)
    return "pointcloud2: row_step " + std::to_string(f.row_step) + " < point_step * width " +
           std::to_string(row);
  const std::uint64_t need = std::uint64_t{f.row_step} * f.height;
  if (f.data.size() != need)
    return "pointcloud2: data has " + std::to_string(f.data.size()) +
           " bytes, row_step * height is " + std::to_string(need);
  return "";
}

}  // namespace

std::string check_rigid(const std::array<double, 16>& m, const char* what) {
  for (double v : m)
    if (!std::isfinite(v)) return std::string(what) + " has a NaN or Inf element";
  if (m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0)
    return std::string(what) + " last row is not 0 0 0 1";
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > kRigidTolerance) {
    std::ostringstream os;
    os << what << " is not rigid: rotation is not orthonormal (|R^T R - I| = " << orth << ")";
    return os.str();
  }
  if (std::abs(R.determinant() - 1.0) > kRigidTolerance)
    return std::string(what) + " is not rigid: rotation has determinant -1 (a reflection)";
  const Eigen::Vector3d t(m[3], m[7], m[11]);
  if (t.norm() > kMaxTranslation) return std::string(what) + " translation is beyond 10 km";
  return "";
}

Eigen::Isometry3d to_isometry(const std::array<double, 16>& m) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[static_cast<std::size_t>(r * 4 + c)];
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = M.topLeftCorner<3, 3>();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

std::array<double, 16> to_row_major(const Eigen::Isometry3d& T) {
  std::array<double, 16> m{};
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = M(r, c);
  return m;
}

std::string validate_frame(const FrameMessage& f, const IngestParams& limits) {
  std::string e;
  if (!(e = check_id(f.robot, "robot")).empty()) return e;
  if (!(e = check_id(f.sweep_id, "sweep_id")).empty()) return e;
  if (!(e = check_id(f.room, "room")).empty()) return e;
  if (f.frame_count == 0) return "frame_count is 0";
  if (f.frame_count > static_cast<std::uint32_t>(limits.max_frames))
    return "frame_count " + std::to_string(f.frame_count) + " exceeds the limit of " +
           std::to_string(limits.max_frames);
  if (f.frame_index >= f.frame_count)
    return "frame_index " + std::to_string(f.frame_index) + " is not below frame_count " +
           std::to_string(f.frame_count);
  if (f.stamp_ns <= 0) return "stamp is not set";
  if (limits.max_stamp_lead > 0.0) {
    const double lead =
        (static_cast<double>(f.stamp_ns) -
         static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count())) *
        1e-9;
    if (lead > limits.max_stamp_lead)
      return "stamp is " + std::to_string(static_cast<long long>(lead)) +
             " s ahead of this machine's clock (ingest.max_stamp_lead " +
             std::to_string(static_cast<long long>(limits.max_stamp_lead)) + " s)";
  }
  if (!(e = check_rigid(f.t_map_camera, "t_map_camera")).empty()) return e;
  if (f.odometry && !(e = check_rigid(f.odometry->t_odom_base, "odometry t_odom_base")).empty())
    return e;
  if (f.width == 0 || f.height == 0)
    return "frame size " + std::to_string(f.width) + "x" + std::to_string(f.height) + " is empty";
  if (f.width > static_cast<std::uint32_t>(limits.max_width) ||
      f.height > static_cast<std::uint32_t>(limits.max_height))
    return "frame size " + std::to_string(f.width) + "x" + std::to_string(f.height) +
           " exceeds the limit of " + std::to_string(limits.max_width) + "x" +
           std::to_string(limits.max_height);
  const auto& in = f.intrinsics;
  if (!std::isfinite(in.fx) || !std::isfinite(in.fy) || !std::isfinite(in.cx) ||
      !std::isfinite(in.cy) || in.fx <= 0.0 || in.fy <= 0.0)
    return "intrinsics are not finite or focal lengths are not positive";
  if (in.width != f.width || in.height != f.height)
    return "intrinsics size " + std::to_string(in.width) + "x" + std::to_string(in.height) +
           " differs from the frame size " + std::to_string(f.width) + "x" +
           std::to_string(f.height);
  const std::uint64_t pixels = std::uint64_t{f.width} * f.height;
  if (f.encoding == kEncodingDepth16) {
    if (f.depth_mm.size() != pixels)
      return "depth16_mm: depth_mm has " + std::to_string(f.depth_mm.size()) +
             " values, width * height is " + std::to_string(pixels);
    if (!f.rgb.empty() && f.rgb.size() != pixels * 3)
      return "depth16_mm: rgb has " + std::to_string(f.rgb.size()) +
             " bytes, width * height * 3 is " + std::to_string(pixels * 3);
  } else if (f.encoding == kEncodingPointCloud2) {
    if (!(e = check_pointcloud2(f)).empty()) return e;
  } else {
    return "unknown encoding '" + f.encoding.substr(0, 64) +
           "' (expected depth16_mm or pointcloud2)";
  }
  for (const auto& d : f.detections) {
    if (!std::isfinite(d.score) || d.score < 0.0 || d.score > 1.0)
      return "detection '" + d.class_name.substr(0, 64) + "' score is not in [0, 1]";
    if (d.x_min < 0 || d.y_min < 0 || d.x_min > d.x_max || d.y_min > d.y_max ||
        d.x_max >= static_cast<std::int64_t>(f.width) ||
        d.y_max >= static_cast<std::int64_t>(f.height))
      return "detection '" + d.class_name.substr(0, 64) + "' box is not inside the image";
  }
  return "";
}

Frame to_core_frame(const FrameMessage& f) {
  Frame out;
  out.width = static_cast<int>(f.width);
  out.height = static_cast<int>(f.height);
  out.stamp_ns = f.stamp_ns;
  out.T_map_camera = to_isometry(f.t_map_camera);
  out.intrinsics = Intrinsics{f.intrinsics.fx,
                              f.intrinsics.fy,
                              f.intrinsics.cx,
                              f.intrinsics.cy,
                              static_cast<int>(f.intrinsics.width),
                              static_cast<int>(f.intrinsics.height)};
  for (const auto& d : f.detections)
    out.detections.push_back(Detection{d.class_name, d.x_min, d.y_min, d.x_max, d.y_max, d.score});
  if (f.odometry)
    out.odometry = Odometry{to_isometry(f.odometry->t_odom_base), f.odometry->stamp_ns};

  const std::size_t n = std::size_t{f.width} * f.height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  PointCloud& cloud = out.cloud_camera;
  cloud.xyz.resize(n);
  if (f.encoding == kEncodingDepth16) {
    const float fx = static_cast<float>(f.intrinsics.fx), fy = static_cast<float>(f.intrinsics.fy);
    const float cx = static_cast<float>(f.intrinsics.cx), cy = static_cast<float>(f.intrinsics.cy);
    for (std::uint32_t v = 0; v < f.height; ++v) {
      for (std::uint32_t u = 0; u < f.width; ++u) {
        const std::size_t i = std::size_t{v} * f.width + u;
        const std::uint16_t d = f.depth_mm[i];
        if (d == 0) {
          cloud.xyz[i] = Eigen::Vector3f(nan, nan, nan);
          continue;
        }
        const float z = static_cast<float>(d) * 0.001f;
        cloud.xyz[i] = Eigen::Vector3f((static_cast<float>(u) - cx) * z / fx,
                                       (static_cast<float>(v) - cy) * z / fy, z);
      }
    }
    if (!f.rgb.empty()) {
      cloud.rgb.resize(n);
      for (std::size_t i = 0; i < n; ++i)
        cloud.rgb[i] = (std::uint32_t{f.rgb[3 * i]} << 16) |
                       (std::uint32_t{f.rgb[3 * i + 1]} << 8) | std::uint32_t{f.rgb[3 * i + 2]};
    }
  } else {
    const PointFieldMessage* fx = find_field(f, "x");
    const PointFieldMessage* fy = find_field(f, "y");
    const PointFieldMessage* fz = find_field(f, "z");
    const PointFieldMessage* frgb = find_field(f, "rgb");
    if (frgb) cloud.rgb.resize(n);
    for (std::uint32_t v = 0; v < f.height; ++v) {
      for (std::uint32_t u = 0; u < f.width; ++u) {
        const std::size_t i = std::size_t{v} * f.width + u;
        const std::uint8_t* p =
            f.data.data() + std::size_t{v} * f.row_step + std::size_t{u} * f.point_step;
        float x, y, z;
        std::memcpy(&x, p + fx->offset, 4);
        std::memcpy(&y, p + fy->offset, 4);
        std::memcpy(&z, p + fz->offset, 4);
        if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z))
          cloud.xyz[i] = Eigen::Vector3f(x, y, z);
        else
          cloud.xyz[i] = Eigen::Vector3f(nan, nan, nan);
        if (frgb) {
          std::uint32_t packed;
          std::memcpy(&packed, p + frgb->offset, 4);  // FLOAT32 rgb is the same bits (PCL)
          cloud.rgb[i] = packed & 0x00ffffffu;
        }
      }
    }
  }
  return out;
}

}  // namespace metaroom::daemon
