#pragma once
// Hand-built test scenes for the meta-room stages: axis-aligned boxes inside a box-shaped room,
// surfaces sampled on a regular grid, and a visibility test from a sensor origin (a surface
// point is observed when the segment from the origin to it crosses no other box). Deterministic.

#include "core/cloud.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace metaroom::test {

struct Box {
  Eigen::Vector3f lo, hi;
  std::uint32_t label = 0;
};

/// Entry distance of the ray o + t*dir (|dir| = 1) into box b, within (eps, tmax); false if none.
inline bool ray_hits(const Box& b, const Eigen::Vector3f& o, const Eigen::Vector3f& dir,
                     float tmax) {
  float t0 = 1e-4f, t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12f) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return false;
      continue;
    }
    float ta = (b.lo[a] - o[a]) / dir[a], tb = (b.hi[a] - o[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// Points on the faces of `b` on a grid of `step` [m].
inline void sample_box(const Box& b, float step, std::vector<Eigen::Vector3f>& pts,
                       std::vector<std::uint32_t>& labels) {
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (float side : {b.lo[axis], b.hi[axis]}) {
      for (float a = b.lo[u]; a <= b.hi[u] + 1e-6f; a += step)
        for (float c = b.lo[v]; c <= b.hi[v] + 1e-6f; c += step) {
          Eigen::Vector3f p;
          p[axis] = side;
          p[u] = a;
          p[v] = c;
          pts.push_back(p);
          labels.push_back(b.label);
        }
    }
  }
}

/// What a sensor at `origin` sees of the room (inside faces of `room`) and the boxes: surface
/// samples not hidden by any box. Label 0 is the room.
inline PointCloud observe(const Box& room, const std::vector<Box>& boxes,
                          const Eigen::Vector3f& origin, float step) {
  std::vector<Eigen::Vector3f> pts;
  std::vector<std::uint32_t> labels;
  sample_box(room, step, pts, labels);
  for (const auto& b : boxes) sample_box(b, step, pts, labels);
  PointCloud out;
  out.sensor_origin = origin;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f d = pts[i] - origin;
    const float r = d.norm();
    const Eigen::Vector3f dir = d / r;
    bool hidden = false;
    for (const auto& b : boxes) {
      // A box hides the point when the ray enters it clearly before reaching the point.
      if (ray_hits(b, origin, dir, r - 0.005f)) {
        hidden = true;
        break;
      }
    }
    if (hidden) continue;
    out.xyz.push_back(pts[i]);
    out.label.push_back(labels[i]);
  }
  return out;
}

}  // namespace metaroom::test
