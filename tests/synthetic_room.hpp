#pragma once
// Synthetic rooms for the observation / room bounds / registration tests (engineer B's tests):
// an axis-aligned box room with furniture boxes, optionally a door opening with an outside wall
// behind it, sampled as surface points or rendered into organized RGB-D frames by ray casting.
// Deterministic for a given seed. Labels: 1 structure (floor, ceiling, walls), 2 furniture,
// 3 outside the room.

#include "core/cloud.hpp"
#include "core/sweep.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace metaroom::testing {

constexpr std::uint32_t kStructure = 1;
constexpr std::uint32_t kFurniture = 2;
constexpr std::uint32_t kOutside = 3;

struct Box {
  Eigen::Vector3d min, max;
};

struct RoomSpec {
  Eigen::Vector3d min{-3.0, -2.5, 0.0};  ///< room interior [m]
  Eigen::Vector3d max{3.5, 2.5, 2.8};
  std::vector<Box> furniture{
      {{1.5, 1.2, 0.0}, {3.4, 2.4, 0.9}},     // a cupboard against a corner
      {{-1.0, -0.8, 0.0}, {0.2, 0.0, 0.75}},  // a table (solid, for simplicity)
      {{-2.9, 0.5, 0.0}, {-2.4, 1.7, 1.9}},   // a shelf
  };
  bool door = true;      ///< an opening in the +x wall, y in [-1.5, -0.5], z in [0, 2.1]
  double outside = 2.0;  ///< a wall this far beyond the door [m]
};

inline bool in_door(const RoomSpec& s, const Eigen::Vector3d& p) {
  return s.door && p.y() > -1.5 && p.y() < -0.5 && p.z() < 2.1;
}

/// Ray-box slab intersection: entry and exit distances, false when missed.
inline bool ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& b, double* t_in,
                    double* t_out) {
  double t0 = -std::numeric_limits<double>::infinity();
  double t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.min[a] || o[a] > b.max[a]) return false;
      continue;
    }
    double ta = (b.min[a] - o[a]) / d[a];
    double tb = (b.max[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return false;
  *t_in = t0;
  *t_out = t1;
  return true;
}

/// Casts one ray from inside the room: distance and label of the first surface, or false.
inline bool cast(const RoomSpec& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t,
                 std::uint32_t* label) {
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t lab = 0;
  double tin = 0, tout = 0;
  for (const auto& f : s.furniture) {
    if (ray_box(o, d, f, &tin, &tout) && tin > 1e-6 && tin < best) {
      best = tin;
      lab = kFurniture;
    }
  }
  if (ray_box(o, d, Box{s.min, s.max}, &tin, &tout) && tout < best) {
    const Eigen::Vector3d hit = o + tout * d;
    if (std::abs(hit.x() - s.max.x()) < 1e-9 && in_door(s, hit)) {
      // Through the door: the outside wall at max.x + outside (and its floor/ceiling).
      Box out{{s.max.x(), s.min.y() - 3.0, s.min.z()},
              {s.max.x() + s.outside, s.max.y() + 3.0, s.max.z()}};
      if (ray_box(o, d, out, &tin, &tout) && tout < best) {
        best = tout;
        lab = kOutside;
      }
    } else {
      best = tout;
      lab = kStructure;
    }
  }
  if (!std::isfinite(best)) return false;
  *t = best;
  *label = lab;
  return true;
}

/// Camera optical frame (x right, y down, z forward) at `position`, looking along yaw/pitch
/// (pitch > 0 looks down), in the map frame (z up).
inline Eigen::Isometry3d camera_pose(const Eigen::Vector3d& position, double yaw, double pitch) {
  // Optical -> body (x forward, y left, z up): z_opt = x_body, x_opt = -y_body, y_opt = -z_body.
  Eigen::Matrix3d R_body_opt;
  R_body_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d R_map_body = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                         .toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_map_body * R_body_opt;
  T.translation() = position;
  return T;
}

/// Renders one organized frame (NaN where nothing is hit) with depth noise sigma [m].
inline Frame render_frame(const RoomSpec& s, const Eigen::Isometry3d& T_map_camera,
                          const Intrinsics& K, double sigma, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  Frame f;
  f.width = K.width;
  f.height = K.height;
  f.intrinsics = K;
  f.T_map_camera = T_map_camera;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  f.cloud_camera.xyz.assign(static_cast<std::size_t>(K.width * K.height),
                            Eigen::Vector3f(nan, nan, nan));
  f.cloud_camera.label.assign(f.cloud_camera.xyz.size(), 0);
  const Eigen::Vector3d o = T_map_camera.translation();
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_cam((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d d = (T_map_camera.linear() * ray_cam).normalized();
      double t = 0;
      std::uint32_t lab = 0;
      if (!cast(s, o, d, &t, &lab)) continue;
      // Depth noise along the optical axis, like a structured-light sensor.
      const Eigen::Vector3d p_map = o + t * d;
      Eigen::Vector3d p_cam = T_map_camera.inverse() * p_map;
      if (p_cam.z() <= 0) continue;
      p_cam *= (p_cam.z() + noise(rng)) / p_cam.z();
      const std::size_t i = static_cast<std::size_t>(v * K.width + u);
      f.cloud_camera.xyz[i] = p_cam.cast<float>();
      f.cloud_camera.label[i] = lab;
    }
  }
  return f;
}

/// A pan-tilt sweep at `position`: `pans` x `tilts` frames, like the paper's 28 positions.
inline Sweep render_sweep(const RoomSpec& s, const Eigen::Vector3d& position, int pans,
                          const std::vector<double>& tilts, const Intrinsics& K, double sigma,
                          std::uint32_t seed) {
  std::mt19937 rng(seed);
  Sweep sw;
  sw.room = "synthetic";
  sw.sweep_id = "synthetic-" + std::to_string(seed);
  for (double tilt : tilts) {
    for (int i = 0; i < pans; ++i) {
      const double yaw = 2.0 * M_PI * i / pans;
      sw.frames.push_back(render_frame(s, camera_pose(position, yaw, tilt), K, sigma, rng));
      sw.frames.back().stamp_ns = static_cast<std::int64_t>(sw.frames.size()) * 1000000;
    }
  }
  return sw;
}

/// Uniform random surface samples of the room (density per m^2), in the map frame.
inline PointCloud sample_room(const RoomSpec& s, double density, double sigma, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma);
  PointCloud c;
  auto face = [&](const Eigen::Vector3d& corner, const Eigen::Vector3d& e1,
                  const Eigen::Vector3d& e2, std::uint32_t lab, bool skip_door) {
    const double area = e1.cross(e2).norm();
    const auto n = static_cast<std::size_t>(area * density);
    const Eigen::Vector3d normal = e1.cross(e2).normalized();
    for (std::size_t k = 0; k < n; ++k) {
      Eigen::Vector3d p = corner + uni(rng) * e1 + uni(rng) * e2;
      if (skip_door && in_door(s, p)) continue;
      p += noise(rng) * normal;
      c.xyz.push_back(p.cast<float>());
      c.label.push_back(lab);
    }
  };
  auto box_faces = [&](const Box& b, std::uint32_t lab, bool room) {
    const Eigen::Vector3d e = b.max - b.min;
    const Eigen::Vector3d X(e.x(), 0, 0), Y(0, e.y(), 0), Z(0, 0, e.z());
    face(b.min, X, Y, lab, false);      // bottom
    face(b.min + Z, X, Y, lab, false);  // top
    face(b.min, X, Z, lab, false);      // -y
    face(b.min + Y, X, Z, lab, false);  // +y
    face(b.min, Y, Z, lab, false);      // -x
    face(b.min + X, Y, Z, lab, room);   // +x (door)
  };
  box_faces(Box{s.min, s.max}, kStructure, true);
  for (const auto& f : s.furniture) box_faces(f, kFurniture, false);
  if (s.door) {
    // What is seen through the door: a patch of the outside wall behind it.
    face(Eigen::Vector3d(s.max.x() + s.outside, -2.5, 0.0), Eigen::Vector3d(0, 3.0, 0),
         Eigen::Vector3d(0, 0, 2.1), kOutside, false);
  }
  return c;
}

}  // namespace metaroom::testing

namespace metaroom::testing {

/// Distance from p to the surface of box b [m].
inline double box_surface_distance(const Box& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = p.cwiseMax(b.min).cwiseMin(b.max);
  if ((c - p).norm() > 0) return (c - p).norm();
  const Eigen::Vector3d lo = p - b.min, hi = b.max - p;
  return std::min(lo.minCoeff(), hi.minCoeff());
}

/// Distance from p to the nearest surface of the scene (room, furniture, outside wall) [m].
inline double surface_distance(const RoomSpec& s, const Eigen::Vector3d& p) {
  double d = box_surface_distance(Box{s.min, s.max}, p);
  for (const auto& f : s.furniture) d = std::min(d, box_surface_distance(f, p));
  if (s.door) {
    const Box out{{s.max.x(), s.min.y() - 3.0, s.min.z()},
                  {s.max.x() + s.outside, s.max.y() + 3.0, s.max.z()}};
    d = std::min(d, box_surface_distance(out, p));
  }
  return d;
}

}  // namespace metaroom::testing
