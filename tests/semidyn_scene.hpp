#pragma once
// Hand-built geometry for the semi-dynamic tests: axis-aligned boxes in the map frame (z up),
// ray-cast exactly into organized camera frames (optical: x right, y down, z forward). Each
// box's points carry its id as label, so tests know the truth of every pixel.

#include "core/sweep.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace metaroom::testing {

struct SceneBox {
  Eigen::Vector3d min;
  Eigen::Vector3d max;
  std::uint32_t id = 0;
};

/// A camera looking along map +x from `position` (optical frame axes in the map).
inline Eigen::Isometry3d camera_looking_along_x(const Eigen::Vector3d& position, double yaw = 0.0) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);  // camera x (right)
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // camera y (down)
  R.col(2) = Eigen::Vector3d(1, 0, 0);   // camera z (forward)
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
  T.translation() = position;
  return T;
}

inline Intrinsics small_intrinsics(int width = 160, int height = 120) {
  Intrinsics in;
  in.width = width;
  in.height = height;
  in.fx = in.fy = 0.5 * width / std::tan(29.0 * M_PI / 180.0);  // 58 degrees across
  in.cx = 0.5 * (width - 1);
  in.cy = 0.5 * (height - 1);
  return in;
}

/// Ray-casts `boxes` from `T_map_camera`; no return (NaN) beyond `max_range`. Gaussian noise of
/// `noise` [m] along the ray when non-zero (seeded).
inline Frame render(const std::vector<SceneBox>& boxes, const Eigen::Isometry3d& T_map_camera,
                    const Intrinsics& in, double max_range = 8.0, double noise = 0.0,
                    std::uint64_t seed = 1) {
  Frame f;
  f.width = in.width;
  f.height = in.height;
  f.intrinsics = in;
  f.T_map_camera = T_map_camera;
  const std::size_t n = static_cast<std::size_t>(in.width) * static_cast<std::size_t>(in.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  f.cloud_camera.xyz.assign(n, Eigen::Vector3f(nan, nan, nan));
  f.cloud_camera.label.assign(n, 0);
  f.cloud_camera.rgb.assign(n, 0x808080);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Matrix3d R = T_map_camera.rotation();
  const Eigen::Vector3d o = T_map_camera.translation();
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const Eigen::Vector3d d_cam((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
      const Eigen::Vector3d d = R * d_cam;
      double best = std::numeric_limits<double>::infinity();
      std::uint32_t label = 0;
      for (const SceneBox& b : boxes) {
        double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
        bool hit = true;
        for (int a = 0; a < 3 && hit; ++a) {
          if (std::abs(d[a]) < 1e-12) {
            hit = o[a] >= b.min[a] && o[a] <= b.max[a];
            continue;
          }
          double ta = (b.min[a] - o[a]) / d[a], tb = (b.max[a] - o[a]) / d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          hit = t0 <= t1;
        }
        if (hit && t0 > 1e-9 && t0 < best) {
          best = t0;
          label = b.id;
        }
      }
      const Eigen::Vector3d p = best * d_cam;  // d_cam has z = 1: the depth is best
      if (!std::isfinite(best) || p.norm() > max_range) continue;
      const double scale = noise > 0.0 ? 1.0 + noise * gauss(rng) / p.norm() : 1.0;
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(in.width) +
                            static_cast<std::size_t>(u);
      f.cloud_camera.xyz[i] = (p * scale).cast<float>();
      f.cloud_camera.label[i] = label;
    }
  }
  return f;
}

/// The pixel box around every pixel of `label` in `frame`, grown by `margin` pixels; a box with
/// x_min > x_max when the label is not visible.
inline Detection detection_of(const Frame& frame, std::uint32_t label, const std::string& cls,
                              int margin = 2, double score = 0.9) {
  Detection d;
  d.class_name = cls;
  d.score = score;
  d.x_min = frame.width;
  d.y_min = frame.height;
  d.x_max = -1;
  d.y_max = -1;
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(frame.width) +
                            static_cast<std::size_t>(u);
      if (frame.cloud_camera.label[i] != label || !frame.cloud_camera.xyz[i].allFinite()) continue;
      d.x_min = std::min(d.x_min, u);
      d.y_min = std::min(d.y_min, v);
      d.x_max = std::max(d.x_max, u);
      d.y_max = std::max(d.y_max, v);
    }
  }
  if (d.x_max >= 0) {
    d.x_min = std::max(0, d.x_min - margin);
    d.y_min = std::max(0, d.y_min - margin);
    d.x_max = std::min(frame.width - 1, d.x_max + margin);
    d.y_max = std::min(frame.height - 1, d.y_max + margin);
  }
  return d;
}

/// Pixels of `frame` with `label` (finite only).
inline std::vector<std::size_t> pixels_of(const Frame& frame, std::uint32_t label) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < frame.cloud_camera.size(); ++i) {
    if (frame.cloud_camera.label[i] == label && frame.cloud_camera.xyz[i].allFinite())
      out.push_back(i);
  }
  return out;
}

// Ids used by the scenes below.
constexpr std::uint32_t kFloor = 1, kWallLeft = 2, kWallRight = 3, kEnd = 4, kDoor = 5;
constexpr std::uint32_t kBoxA = 10, kBoxB = 11, kCarried = 12, kPerson = 20;

/// A corridor along x (2 m wide, walls at y = +-1, floor at z = 0, 2.5 m high walls, an end wall
/// at x = 12) with a door recess frame on the left, two boxes on the floor, and a person (a tall
/// box) at `person_x` carrying a box in front of them (touching them) at chest height.
inline std::vector<SceneBox> corridor(double person_x, bool with_person = true,
                                      bool with_carried = true) {
  std::vector<SceneBox> s = {
      {{-2, -1.2, -0.1}, {14, 1.2, 0.0}, kFloor},     {{-2, 1.0, 0.0}, {14, 1.2, 2.5}, kWallLeft},
      {{-2, -1.2, 0.0}, {14, -1.0, 2.5}, kWallRight}, {{12, -1.2, 0.0}, {12.2, 1.2, 2.5}, kEnd},
      {{5.0, 0.9, 0.0}, {5.1, 1.0, 2.1}, kDoor},  // door frame post sticking out of the wall
      {{3.0, 0.3, 0.0}, {3.4, 0.7, 0.4}, kBoxA},      {{7.0, -0.7, 0.0}, {7.5, -0.2, 0.5}, kBoxB},
  };
  if (with_person) s.push_back({{person_x, -0.45, 0.0}, {person_x + 0.3, -0.05, 1.75}, kPerson});
  if (with_carried) {
    s.push_back({{person_x - 0.4, -0.5, 0.8}, {person_x, 0.0, 1.2}, kCarried});  // held: touching
  }
  return s;
}

}  // namespace metaroom::testing
