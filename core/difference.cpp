#include "core/difference.hpp"

#include "core/sorted_grid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>

namespace metaroom {
namespace {

using detail::GridFrame;
using detail::SortedPoints;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

DifferenceResult difference(const PointCloud& p, const PointCloud& q,
                            const DifferenceParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  DifferenceResult r;
  r.p_points = p.size();
  r.q_points = q.size();
  const double d = params.distance;
  if (!(d > 0.0) || !std::isfinite(d)) {
    r.failure =
        "difference distance must be a positive finite number of metres, got " + std::to_string(d);
    return r;
  }
  constexpr std::size_t kMaxPoints = std::numeric_limits<std::uint32_t>::max();
  if (p.size() > kMaxPoints || q.size() > kMaxPoints) {
    r.failure = "clouds of more than 2^32-1 points are not supported";
    return r;
  }

  GridFrame frame;
  if (!frame.frame(q.xyz, detail::cell_for_radius(d), r.failure)) return r;
  const SortedPoints sq = detail::sort_points(q.xyz, frame, nullptr, &r.q_non_finite);
  std::vector<std::size_t> outside;  // finite points of P far from every cell of Q: in S
  const SortedPoints sp = detail::sort_points(p.xyz, frame, &outside, &r.p_non_finite);

  const double d2 = d * d;  // compared in double against the float squared distance, as PCL does
  const std::size_t nq = sq.keys.size();
  // The nine (dx, dy) columns, own column first: most matches are found there.
  int cols[9][2];
  {
    int c = 0;
    cols[c][0] = 0;
    cols[c][1] = 0;
    ++c;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        if (dx != 0 || dy != 0) {
          cols[c][0] = dx;
          cols[c][1] = dy;
          ++c;
        }
  }
  std::int64_t col_off[9];
  for (int c = 0; c < 9; ++c) col_off[c] = frame.column_offset(cols[c][0], cols[c][1]);
  std::size_t cursor[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};

  std::vector<char> in_s(p.size(), 0);
  for (std::size_t i : outside) in_s[i] = 1;
  for (std::size_t i = 0; i < sp.keys.size(); ++i) {
    const std::int64_t k = static_cast<std::int64_t>(sp.keys[i]);
    const Eigen::Vector3f& pt = sp.xyz[i];
    bool matched = false;
    for (int c = 0; c < 9 && !matched; ++c) {
      const auto lo = static_cast<std::uint64_t>(k + col_off[c] - 1);
      const auto hi = static_cast<std::uint64_t>(k + col_off[c] + 1);
      std::size_t j = cursor[c];
      while (j < nq && sq.keys[j] < lo) ++j;
      cursor[c] = j;
      for (; j < nq && sq.keys[j] <= hi; ++j) {
        if (static_cast<double>(detail::squared_distance(pt, sq.xyz[j])) <= d2) {
          matched = true;
          break;
        }
      }
    }
    if (!matched) in_s[sp.index[i]] = 1;
  }
  for (std::size_t i = 0; i < p.size(); ++i)
    if (in_s[i]) r.indices.push_back(i);
  r.ok = true;
  r.seconds = seconds_since(t0);
  return r;
}

DifferenceResult difference_range_scaled(const PointCloud& p, const PointCloud& q,
                                         const DifferenceParams& params, double range_coefficient,
                                         const Eigen::Vector3f& origin) {
  const auto t0 = std::chrono::steady_clock::now();
  // Every point of S is in S at the smallest threshold d, so the fixed-d difference gives the
  // candidates; only those whose own threshold is larger are tested again.
  DifferenceResult r = difference(p, q, params);
  if (!r.ok || !(range_coefficient > 0.0)) return r;
  if (!std::isfinite(range_coefficient) || !origin.allFinite()) {
    r.ok = false;
    r.indices.clear();
    r.failure = "range-scaled difference needs a finite coefficient and sensor origin";
    return r;
  }
  const double d = params.distance;
  std::vector<std::size_t> kept, recheck;
  std::vector<double> t2;  // squared thresholds of the rechecked points
  double t_max = d;
  for (std::size_t i : r.indices) {
    const double range2 = static_cast<double>((p.xyz[i] - origin).squaredNorm());
    const double t = std::max(d, range_coefficient * range2);
    if (t <= d) {
      kept.push_back(i);
    } else {
      recheck.push_back(i);
      t2.push_back(t * t);
      t_max = std::max(t_max, t);
    }
  }
  if (!recheck.empty()) {
    GridFrame frame;
    if (!frame.frame(q.xyz, detail::cell_for_radius(t_max), r.failure)) {
      r.ok = false;
      r.indices.clear();
      return r;
    }
    std::size_t q_non_finite = 0, p_non_finite = 0;
    const SortedPoints sq = detail::sort_points(q.xyz, frame, nullptr, &q_non_finite);
    std::vector<Eigen::Vector3f> cand;
    cand.reserve(recheck.size());
    for (std::size_t i : recheck) cand.push_back(p.xyz[i]);
    std::vector<std::size_t> outside;  // far from every cell of Q: in S
    const SortedPoints sp = detail::sort_points(cand, frame, &outside, &p_non_finite);
    std::vector<char> in_s(cand.size(), 0);
    for (std::size_t j : outside) in_s[j] = 1;
    // Cells of side t_max: every q within a point's own t <= t_max lies in its 27 neighbours.
    // Sorted keys of P and Q walk forward together (as in difference()), one cursor per column.
    std::int64_t col_off[9];
    {
      int c = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) col_off[c++] = frame.column_offset(dx, dy);
    }
    std::size_t cursor[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    const std::size_t nq = sq.keys.size();
    for (std::size_t i = 0; i < sp.keys.size(); ++i) {
      const std::int64_t k = static_cast<std::int64_t>(sp.keys[i]);
      const Eigen::Vector3f& pt = sp.xyz[i];
      const double limit = t2[sp.index[i]];
      bool matched = false;
      for (int c = 0; c < 9; ++c) {
        const auto lo = static_cast<std::uint64_t>(k + col_off[c] - 1);
        const auto hi = static_cast<std::uint64_t>(k + col_off[c] + 1);
        std::size_t j = cursor[c];
        while (j < nq && sq.keys[j] < lo) ++j;
        cursor[c] = j;
        for (; !matched && j < nq && sq.keys[j] <= hi; ++j)
          matched = static_cast<double>(detail::squared_distance(pt, sq.xyz[j])) <= limit;
      }
      if (!matched) in_s[sp.index[i]] = 1;
    }
    for (std::size_t j = 0; j < recheck.size(); ++j)
      if (in_s[j]) kept.push_back(recheck[j]);
    std::sort(kept.begin(), kept.end());
  }
  r.indices = std::move(kept);
  r.seconds = seconds_since(t0);
  return r;
}

PointCloud difference_cloud(const PointCloud& p, const PointCloud& q,
                            const DifferenceParams& params, DifferenceResult* result) {
  DifferenceResult r = difference(p, q, params);
  PointCloud out;
  if (r.ok) out = select(p, r.indices);
  out.sensor_origin = p.sensor_origin;
  if (result != nullptr) *result = std::move(r);
  return out;
}

}  // namespace metaroom
