#include "core/clustering.hpp"

#include "core/sorted_grid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

namespace metaroom {
namespace {

/// Union-find over sorted positions, union by size, path halving.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), 0u);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
  }

 private:
  std::vector<std::uint32_t> parent_;
  std::vector<std::uint32_t> size_;
};

}  // namespace

ClusteringResult cluster_euclidean(const PointCloud& cloud, double tolerance, int min_points,
                                   int max_points) {
  const auto t0 = std::chrono::steady_clock::now();
  ClusteringResult r;
  r.points = cloud.size();
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    r.failure = "clustering tolerance must be a positive finite number of metres, got " +
                std::to_string(tolerance);
    return r;
  }
  if (min_points < 1 || max_points < min_points) {
    r.failure = "clustering needs 1 <= min_points <= max_points, got " +
                std::to_string(min_points) + " and " + std::to_string(max_points);
    return r;
  }
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) {
    r.failure = "clouds of 2^32-1 points or more are not supported";
    return r;
  }

  detail::GridFrame frame;
  if (!frame.frame(cloud.xyz, detail::cell_for_radius(tolerance), r.failure)) return r;
  const detail::SortedPoints sp = detail::sort_points(cloud.xyz, frame, nullptr, &r.non_finite);
  const std::size_t n = sp.keys.size();

  // PCL's test: FLANN radius search with radius float(tol^2), tolerance first cast to float.
  const double tol_f = static_cast<double>(static_cast<float>(tolerance));
  const float thr = static_cast<float>(tol_f * tol_f);

  // Forward half of the neighbourhood: own column from the next point on (cells z, z+1), and the
  // columns (0,+1), (+1,-1), (+1,0), (+1,+1) over z-1..z+1. Every neighbouring pair of cells is
  // visited exactly once.
  const int fwd[4][2] = {{0, 1}, {1, -1}, {1, 0}, {1, 1}};
  std::int64_t off[4];
  for (int c = 0; c < 4; ++c) off[c] = frame.column_offset(fwd[c][0], fwd[c][1]);
  std::size_t cursor[4] = {0, 0, 0, 0};

  DisjointSets sets(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t k = static_cast<std::int64_t>(sp.keys[i]);
    const Eigen::Vector3f& p = sp.xyz[i];
    const auto own_hi = static_cast<std::uint64_t>(k + 1);
    for (std::size_t j = i + 1; j < n && sp.keys[j] <= own_hi; ++j) {
      if (detail::squared_distance(p, sp.xyz[j]) < thr)
        sets.unite(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
    }
    for (int c = 0; c < 4; ++c) {
      const auto lo = static_cast<std::uint64_t>(k + off[c] - 1);
      const auto hi = static_cast<std::uint64_t>(k + off[c] + 1);
      std::size_t j = cursor[c];
      while (j < n && sp.keys[j] < lo) ++j;
      cursor[c] = j;
      for (; j < n && sp.keys[j] <= hi; ++j) {
        if (detail::squared_distance(p, sp.xyz[j]) < thr)
          sets.unite(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j));
      }
    }
  }

  // Components in original index order: label each root by first appearance.
  std::vector<std::uint32_t> root_of_original(cloud.size(),
                                              std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = 0; i < n; ++i)
    root_of_original[sp.index[i]] = sets.find(static_cast<std::uint32_t>(i));
  std::vector<std::uint32_t> slot(n, std::numeric_limits<std::uint32_t>::max());
  std::vector<std::vector<std::size_t>> comps;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t root = root_of_original[i];
    if (root == std::numeric_limits<std::uint32_t>::max()) continue;
    if (slot[root] == std::numeric_limits<std::uint32_t>::max()) {
      slot[root] = static_cast<std::uint32_t>(comps.size());
      comps.emplace_back();
    }
    comps[slot[root]].push_back(i);
  }
  r.components = comps.size();
  for (auto& c : comps) {
    if (c.size() < static_cast<std::size_t>(min_points)) {
      ++r.too_small;
    } else if (c.size() > static_cast<std::size_t>(max_points)) {
      ++r.too_large;
    } else {
      r.clusters.push_back(std::move(c));
    }
  }
  std::stable_sort(r.clusters.begin(), r.clusters.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  r.ok = true;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace metaroom
