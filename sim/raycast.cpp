#include "sim/raycast.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace metaroom::sim {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kTile = 16;
}  // namespace

RayCaster::RayCaster(const std::vector<SceneObject>& objects) {
  for (const SceneObject& o : objects) {
    for (const GtPart& part : o.parts) {
      const Eigen::Isometry3d T_map_part = o.T_map_object * part.T_object_part;
      Primitive p;
      p.shape = part.shape;
      p.R_part_map = T_map_part.linear().transpose().cast<float>();
      p.center = T_map_part.translation().cast<float>();
      p.half = (0.5 * part.size).cast<float>();
      switch (part.shape) {
        case Shape::Box:
          p.bound_radius = p.half.norm();
          break;
        case Shape::Cylinder:
          p.bound_radius = std::sqrt(p.half.x() * p.half.x() + p.half.z() * p.half.z());
          break;
        case Shape::Sphere:
          p.bound_radius = p.half.x();
          break;
      }
      p.bound_radius *= 1.0001f;
      p.bound_radius += 1e-4f;
      p.label = o.id;
      p.rgb = part.rgb;
      prims_.push_back(p);
    }
  }
}

bool intersect(const Primitive& p, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float t_min,
               float& t, Eigen::Vector3f& normal_map) {
  const Eigen::Vector3f ol = p.R_part_map * (o - p.center);
  const Eigen::Vector3f dl = p.R_part_map * d;
  Eigen::Vector3f nl = Eigen::Vector3f::Zero();
  float best = kInf;
  switch (p.shape) {
    case Shape::Box: {
      // Slab test; the entering slab gives the normal. Rays starting inside a box see nothing
      // of it (the camera is never inside furniture).
      float t0 = -kInf, t1 = kInf;
      int axis = -1;
      float sign = 0.0f;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(dl[a]) < 1e-12f) {
          if (ol[a] < -p.half[a] || ol[a] > p.half[a]) return false;
          continue;
        }
        const float inv = 1.0f / dl[a];
        float ta = (-p.half[a] - ol[a]) * inv, tb = (p.half[a] - ol[a]) * inv;
        float s = -1.0f;
        if (ta > tb) {
          std::swap(ta, tb);
          s = 1.0f;
        }
        if (ta > t0) {
          t0 = ta;
          axis = a;
          sign = s;
        }
        t1 = std::min(t1, tb);
        if (t0 > t1) return false;
      }
      if (axis < 0 || t0 <= t_min) return false;
      best = t0;
      nl[axis] = sign;
      break;
    }
    case Shape::Cylinder: {
      const float r = p.half.x(), h = p.half.z();
      const float a = dl.x() * dl.x() + dl.y() * dl.y();
      if (a > 1e-12f) {
        const float b = ol.x() * dl.x() + ol.y() * dl.y();
        const float c = ol.x() * ol.x() + ol.y() * ol.y() - r * r;
        const float disc = b * b - a * c;
        if (disc >= 0.0f) {
          const float ts = (-b - std::sqrt(disc)) / a;
          const float z = ol.z() + ts * dl.z();
          if (ts > t_min && z >= -h && z <= h) {
            best = ts;
            nl = Eigen::Vector3f(ol.x() + ts * dl.x(), ol.y() + ts * dl.y(), 0.0f) / r;
          }
        }
      }
      if (std::abs(dl.z()) > 1e-12f) {
        for (float cap : {-h, h}) {
          const float tc = (cap - ol.z()) / dl.z();
          if (tc > t_min && tc < best) {
            const float x = ol.x() + tc * dl.x(), y = ol.y() + tc * dl.y();
            if (x * x + y * y <= r * r) {
              best = tc;
              nl = Eigen::Vector3f(0.0f, 0.0f, cap > 0.0f ? 1.0f : -1.0f);
            }
          }
        }
      }
      if (best == kInf) return false;
      break;
    }
    case Shape::Sphere: {
      const float r = p.half.x();
      const float a = dl.squaredNorm();
      const float b = ol.dot(dl);
      const float c = ol.squaredNorm() - r * r;
      const float disc = b * b - a * c;
      if (disc < 0.0f) return false;
      const float ts = (-b - std::sqrt(disc)) / a;
      if (ts <= t_min) return false;
      best = ts;
      nl = (ol + ts * dl) / r;
      break;
    }
  }
  t = best;
  normal_map = p.R_part_map.transpose() * nl;
  return true;
}

Hit RayCaster::cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_max) const {
  Hit h;
  float best = t_max;
  Eigen::Vector3f n_best = Eigen::Vector3f::UnitZ();
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    float t;
    Eigen::Vector3f n;
    if (intersect(prims_[i], origin, dir, 0.0f, t, n) && t <= best && (t < best || !h.hit())) {
      best = t;
      n_best = n;
      h.primitive = static_cast<int>(i);
    }
  }
  if (h.hit()) {
    const Primitive& p = prims_[static_cast<std::size_t>(h.primitive)];
    h.t = best;
    h.label = p.label;
    h.rgb = p.rgb;
    h.cos_incidence = std::abs(n_best.dot(dir)) / dir.norm();
  }
  return h;
}

void RayCaster::cast_image(const Intrinsics& k, const Eigen::Isometry3d& T_map_camera,
                           float max_depth, std::vector<Hit>& hits, bool accelerate) const {
  const int W = k.width, H = k.height;
  hits.assign(static_cast<std::size_t>(W) * static_cast<std::size_t>(H), Hit{});
  const Eigen::Matrix3f R = T_map_camera.linear().cast<float>();
  const Eigen::Vector3f o = T_map_camera.translation().cast<float>();
  const float fx = static_cast<float>(k.fx), fy = static_cast<float>(k.fy);
  const float cx = static_cast<float>(k.cx), cy = static_cast<float>(k.cy);
  auto ray = [&](int u, int v) {
    return Eigen::Vector3f((static_cast<float>(u) - cx) / fx, (static_cast<float>(v) - cy) / fy,
                           1.0f);
  };

  if (!accelerate) {
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector3f d = R * ray(u, v);
        hits[static_cast<std::size_t>(v) * W + u] = cast(o, d, max_depth);
      }
    }
    return;
  }

  // Bounding spheres in the camera frame.
  struct Cand {
    Eigen::Vector3f c;  // sphere centre, camera frame
    float r;
    float near;  // distance from the camera to the sphere (0 when inside)
    int index;
  };
  const Eigen::Matrix3f Rt = R.transpose();
  // Side planes of a pixel range [u0, u1] x [v0, v1] (rays through the outer pixel edges).
  auto inside_planes = [&](const Eigen::Vector3f& c, float r, float u0, float u1, float v0,
                           float v1) {
    const float a0 = (u0 - 0.5f - cx) / fx, a1 = (u1 + 0.5f - cx) / fx;
    const float b0 = (v0 - 0.5f - cy) / fy, b1 = (v1 + 0.5f - cy) / fy;
    // Inside: x - a0 z >= 0, a1 z - x >= 0, y - b0 z >= 0, b1 z - y >= 0.
    if ((c.x() - a0 * c.z()) < -r * std::sqrt(1.0f + a0 * a0)) return false;
    if ((a1 * c.z() - c.x()) < -r * std::sqrt(1.0f + a1 * a1)) return false;
    if ((c.y() - b0 * c.z()) < -r * std::sqrt(1.0f + b0 * b0)) return false;
    if ((b1 * c.z() - c.y()) < -r * std::sqrt(1.0f + b1 * b1)) return false;
    return true;
  };
  std::vector<Cand> frame_cands;
  for (std::size_t i = 0; i < prims_.size(); ++i) {
    const Primitive& p = prims_[i];
    const Eigen::Vector3f c = Rt * (p.center - o);
    const float r = p.bound_radius;
    if (c.z() + r <= 0.0f || c.z() - r > max_depth) continue;  // behind or beyond the depth limit
    if (!inside_planes(c, r, 0.0f, static_cast<float>(W - 1), 0.0f, static_cast<float>(H - 1))) {
      continue;
    }
    frame_cands.push_back({c, r, std::max(0.0f, c.norm() - r), static_cast<int>(i)});
  }
  // Sorted by the near distance, ties by index, so each tile's list is sorted too.
  std::sort(frame_cands.begin(), frame_cands.end(), [](const Cand& a, const Cand& b) {
    return a.near < b.near || (a.near == b.near && a.index < b.index);
  });

  std::vector<const Cand*> tile;
  for (int v0 = 0; v0 < H; v0 += kTile) {
    const int v1 = std::min(H, v0 + kTile) - 1;
    for (int u0 = 0; u0 < W; u0 += kTile) {
      const int u1 = std::min(W, u0 + kTile) - 1;
      tile.clear();
      for (const Cand& c : frame_cands) {
        if (inside_planes(c.c, c.r, static_cast<float>(u0), static_cast<float>(u1),
                          static_cast<float>(v0), static_cast<float>(v1))) {
          tile.push_back(&c);
        }
      }
      for (int v = v0; v <= v1; ++v) {
        for (int u = u0; u <= u1; ++u) {
          const Eigen::Vector3f dc = ray(u, v);
          const float dn = dc.norm();
          const Eigen::Vector3f d = R * dc;
          Hit h;
          float best = max_depth;
          Eigen::Vector3f n_best = Eigen::Vector3f::UnitZ();
          for (const Cand* c : tile) {
            // Spheres farther than the current hit cannot hold a nearer one (t is depth, the
            // Euclidean distance is t |d|). Equal distances still test, for the index tie-break.
            if (h.hit() && c->near > best * dn) break;
            float t;
            Eigen::Vector3f n;
            if (intersect(prims_[static_cast<std::size_t>(c->index)], o, d, 0.0f, t, n) &&
                t <= best && (t < best || !h.hit() || c->index < h.primitive)) {
              best = t;
              n_best = n;
              h.primitive = c->index;
            }
          }
          if (h.hit()) {
            const Primitive& p = prims_[static_cast<std::size_t>(h.primitive)];
            h.t = best;
            h.label = p.label;
            h.rgb = p.rgb;
            h.cos_incidence = std::abs(n_best.dot(d)) / dn;
          }
          hits[static_cast<std::size_t>(v) * W + u] = h;
        }
      }
    }
  }
}

}  // namespace metaroom::sim
