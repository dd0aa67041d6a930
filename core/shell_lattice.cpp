#include "core/shell_lattice.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace metaroom {
namespace {

/// One plane's lattice: origin `a` on the plane, in-plane axes `u`, `v`, normal `n`; a point's
/// offset from the plane is n.(p - a).
struct PlaneFrame {
  Eigen::Vector3d a, u, v, n;
};

/// The floor's or the ceiling's frame at height z: the polygon edge nearest +x (the same corner
/// of the room in every order's map frame, which differ by the first view's localisation error).
PlaneFrame horizontal_frame(const std::vector<Eigen::Vector2d>& poly, double z) {
  std::size_t best = 0;
  double best_x = -2.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d d = (poly[(i + 1) % poly.size()] - poly[i]).normalized();
    if (d.x() > best_x) best_x = d.x(), best = i;
  }
  const Eigen::Vector2d d = (poly[(best + 1) % poly.size()] - poly[best]).normalized();
  PlaneFrame f;
  f.a = Eigen::Vector3d(poly[best].x(), poly[best].y(), z);
  f.u = Eigen::Vector3d(d.x(), d.y(), 0.0);
  f.v = Eigen::Vector3d(-d.y(), d.x(), 0.0);
  f.n = Eigen::Vector3d::UnitZ();
  return f;
}

/// The frame of wall n.p + d = 0 at its polygon edge (starting at the edge's first vertex, on
/// the floor, v up); false when no polygon edge lies along it.
bool wall_frame(const Eigen::Vector4d& w, const std::vector<Eigen::Vector2d>& poly, double floor_z,
                PlaneFrame& f) {
  const Eigen::Vector2d n(w.x(), w.y());
  const auto on = [&](const Eigen::Vector2d& q) { return std::abs(n.dot(q) + w.w()) < 1e-3; };
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& p0 = poly[i];
    const Eigen::Vector2d& p1 = poly[(i + 1) % poly.size()];
    if (!on(p0) || !on(p1) || (p1 - p0).norm() < 1e-3) continue;
    const Eigen::Vector2d d = (p1 - p0).normalized();
    f.a = Eigen::Vector3d(p0.x(), p0.y(), floor_z);
    f.u = Eigen::Vector3d(d.x(), d.y(), 0.0);
    f.v = Eigen::Vector3d::UnitZ();
    f.n = Eigen::Vector3d(n.x(), n.y(), 0.0).normalized();
    return true;
  }
  return false;
}

/// The disc of cells within `r` cells of the centre (its offsets).
std::vector<std::pair<int, int>> disc(int r) {
  std::vector<std::pair<int, int>> d;
  for (int du = -r; du <= r; ++du)
    for (int dv = -r; dv <= r; ++dv)
      if (du * du + dv * dv <= r * r) d.emplace_back(du, dv);
  return d;
}

/// One plane's cells, dense over the extent of its points (grown by the closing's radius).
struct PlaneGrid {
  std::int64_t u0 = 0, v0 = 0;  ///< the first cell's indices
  int nu = 0, nv = 0;           ///< [cells]
  std::vector<std::uint32_t> count;
  std::vector<double> offset_sum;
  std::vector<std::size_t> nearest;  ///< per cell: its point nearest the centre (channels)
  std::vector<double> nearest_d2;
  std::size_t at(int iu, int iv) const { return static_cast<std::size_t>(iv) * nu + iu; }
};

/// `in` dilated (any cell of the disc set) or eroded (every cell of it), outside the grid unset.
std::vector<char> morph(const std::vector<char>& in, int nu, int nv,
                        const std::vector<std::pair<int, int>>& d, bool dilate) {
  std::vector<char> out(in.size(), 0);
  for (int v = 0; v < nv; ++v)
    for (int u = 0; u < nu; ++u) {
      bool any = false, all = true;
      for (const auto& [du, dv] : d) {
        const int a = u + du, b = v + dv;
        const bool set =
            a >= 0 && a < nu && b >= 0 && b < nv && in[static_cast<std::size_t>(b) * nu + a];
        any = any || set;
        all = all && set;
        if (dilate ? any : !all) break;
      }
      out[static_cast<std::size_t>(v) * nu + u] = dilate ? any : all;
    }
  return out;
}

constexpr std::size_t kMaxCells = 50'000'000;  // a plane's grid larger than this keeps its points

}  // namespace

PointCloud shell_on_lattice(const PointCloud& cloud, const RoomBounds& bounds,
                            const ShellLatticeParams& params, ShellLatticeResult* result) {
  if (result) *result = ShellLatticeResult{};
  if (!(params.spacing > 0.0) || !bounds.from_walls || bounds.polygon.size() < 3) return cloud;
  std::vector<PlaneFrame> frames = {horizontal_frame(bounds.polygon, bounds.floor_z),
                                    horizontal_frame(bounds.polygon, bounds.ceiling_z)};
  std::vector<char> has_frame = {1, 1};
  for (const Eigen::Vector4d& w : bounds.walls) {
    PlaneFrame f;
    has_frame.push_back(wall_frame(w, bounds.polygon, bounds.floor_z, f));
    frames.push_back(f);
  }
  const double h = params.spacing;
  const int r = std::max(0, static_cast<int>(std::lround(params.gap / (2.0 * h))));

  // Each point to its nearest plane within the distance, with its cell and offset.
  struct Sample {
    std::size_t index;
    std::int64_t iu, iv;
    double offset, d2;
  };
  std::vector<std::vector<Sample>> on(frames.size());
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    std::size_t plane = frames.size();
    double best = params.distance;
    for (std::size_t k = 0; k < frames.size() && p.allFinite(); ++k) {
      const double off = std::abs(frames[k].n.dot(p - frames[k].a));
      if (off < best) best = off, plane = k;
    }
    if (plane == frames.size() || !has_frame[plane]) {
      kept.push_back(i);
      continue;
    }
    const PlaneFrame& f = frames[plane];
    const Eigen::Vector3d q = p - f.a;
    const double u = f.u.dot(q) / h, v = f.v.dot(q) / h;
    const auto iu = static_cast<std::int64_t>(std::floor(u));
    const auto iv = static_cast<std::int64_t>(std::floor(v));
    const double du = u - (static_cast<double>(iu) + 0.5), dv = v - (static_cast<double>(iv) + 0.5);
    on[plane].push_back({i, iu, iv, f.n.dot(q), du * du + dv * dv});
  }

  PointCloud out;
  out.sensor_origin = cloud.sensor_origin;
  const auto push = [&](const Eigen::Vector3f& p, std::size_t channels_of) {
    out.xyz.push_back(p);
    if (cloud.has_rgb()) out.rgb.push_back(cloud.rgb[channels_of]);
    if (cloud.has_label()) out.label.push_back(cloud.label[channels_of]);
  };
  // A plane whose grid would be too large keeps its points (appended to `kept`, in order).
  std::vector<PlaneGrid> grids(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (on[k].empty()) continue;
    std::int64_t u_lo = on[k][0].iu, u_hi = u_lo, v_lo = on[k][0].iv, v_hi = v_lo;
    for (const Sample& s : on[k]) {
      u_lo = std::min(u_lo, s.iu), u_hi = std::max(u_hi, s.iu);
      v_lo = std::min(v_lo, s.iv), v_hi = std::max(v_hi, s.iv);
    }
    const std::int64_t nu = u_hi - u_lo + 1 + 2 * r, nv = v_hi - v_lo + 1 + 2 * r;
    if (static_cast<double>(nu) * static_cast<double>(nv) > static_cast<double>(kMaxCells)) {
      for (const Sample& s : on[k]) kept.push_back(s.index);
      on[k].clear();
      continue;
    }
    PlaneGrid& g = grids[k];
    g.u0 = u_lo - r, g.v0 = v_lo - r, g.nu = static_cast<int>(nu), g.nv = static_cast<int>(nv);
    const std::size_t n = static_cast<std::size_t>(nu * nv);
    g.count.assign(n, 0);
    g.offset_sum.assign(n, 0.0);
    g.nearest.assign(n, 0);
    g.nearest_d2.assign(n, std::numeric_limits<double>::infinity());
    for (const Sample& s : on[k]) {
      const std::size_t c = g.at(static_cast<int>(s.iu - g.u0), static_cast<int>(s.iv - g.v0));
      ++g.count[c];
      g.offset_sum[c] += s.offset;
      if (s.d2 < g.nearest_d2[c] || (s.d2 == g.nearest_d2[c] && s.index < g.nearest[c]))
        g.nearest_d2[c] = s.d2, g.nearest[c] = s.index;
    }
  }
  std::sort(kept.begin(), kept.end());
  out.reserve(cloud.size());
  for (std::size_t i : kept) push(cloud.xyz[i], i);

  // Per plane: the closing of its sampled cells (gaps narrower than `gap` filled, no edge grown),
  // each published cell at its centre, offset as its points (or its sampled neighbours) are.
  const std::vector<std::pair<int, int>> d = disc(r);
  std::size_t replaced = 0, samples = 0, filled = 0, planes = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    planes += has_frame[k] != 0;
    if (on[k].empty()) continue;
    replaced += on[k].size();
    const PlaneGrid& g = grids[k];
    std::vector<char> occ(g.count.size());
    for (std::size_t c = 0; c < occ.size(); ++c) occ[c] = g.count[c] > 0;
    const std::vector<char> closed = morph(morph(occ, g.nu, g.nv, d, true), g.nu, g.nv, d, false);
    const PlaneFrame& f = frames[k];
    for (int v = 0; v < g.nv; ++v)
      for (int u = 0; u < g.nu; ++u) {
        const std::size_t c = g.at(u, v);
        if (!closed[c] && !occ[c]) continue;
        double offset = 0.0;
        std::size_t channels_of = 0;
        if (occ[c]) {
          offset = g.offset_sum[c] / g.count[c];
          channels_of = g.nearest[c];
        } else {  // a filled gap: its sampled neighbours within the disc
          std::uint32_t n = 0;
          for (const auto& [du, dv] : d) {
            const int a = u + du, b = v + dv;
            if (a < 0 || a >= g.nu || b < 0 || b >= g.nv || !occ[g.at(a, b)]) continue;
            const std::size_t e = g.at(a, b);
            if (n == 0) channels_of = g.nearest[e];
            offset += g.offset_sum[e] / g.count[e];
            ++n;
          }
          if (n == 0) continue;  // (cannot happen: a closed cell lies within r of a sampled one)
          offset /= n;
          ++filled;
        }
        const Eigen::Vector3d p = f.a + (static_cast<double>(g.u0 + u) + 0.5) * h * f.u +
                                  (static_cast<double>(g.v0 + v) + 0.5) * h * f.v + offset * f.n;
        push(p.cast<float>(), channels_of);
        ++samples;
      }
  }
  if (result) {
    result->planes = planes;
    result->shell_points = replaced;
    result->samples = samples;
    result->filled = filled;
  }
  return out;
}

}  // namespace metaroom
