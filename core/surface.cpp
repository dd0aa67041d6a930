#include "core/surface.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>

namespace metaroom {
namespace {

/// 21 bits per axis of a cubic cell index (+-10 km at 1 cm cells).
std::uint64_t cell_key(std::int64_t x, std::int64_t y, std::int64_t z) {
  auto c = [](std::int64_t v) {
    return static_cast<std::uint64_t>(v + (std::int64_t{1} << 20)) & 0x1fffffull;
  };
  return (c(x) << 42) | (c(y) << 21) | c(z);
}

}  // namespace

SurfaceProjectionResult project_onto_local_planes(const PointCloud& reference, PointCloud& cloud,
                                                  const std::vector<std::size_t>& which,
                                                  const SurfaceProjectionParams& params,
                                                  std::vector<char>* projected) {
  SurfaceProjectionResult r;
  if (projected) projected->assign(cloud.size(), 0);
  if (!(params.radius > 0.0) || !std::isfinite(params.radius)) {
    r.failure = "surface radius must be > 0";
    return r;
  }
  for (std::size_t i : which)
    if (i >= cloud.size()) {
      r.failure = "a point index is outside the cloud";
      return r;
    }
  r.ok = true;
  if (which.empty() || reference.empty()) return r;

  // Reference points bucketed by cubic cells of side `radius`: a query's neighbours lie in its
  // cell's 27-cell block. Cells are visited in key order so that each block is gathered once.
  const double cell = params.radius;
  auto idx = [&](float v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> ref;
  ref.reserve(reference.size());
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const Eigen::Vector3f& p = reference.xyz[i];
    if (!p.allFinite()) continue;
    ref.emplace_back(cell_key(idx(p.x()), idx(p.y()), idx(p.z())), static_cast<std::uint32_t>(i));
  }
  std::sort(ref.begin(), ref.end());
  std::unordered_map<std::uint64_t, std::pair<std::size_t, std::size_t>> run;  // key -> [b, e)
  run.reserve(ref.size() / 4 + 1);
  for (std::size_t b = 0; b < ref.size();) {
    std::size_t e = b;
    while (e < ref.size() && ref[e].first == ref[b].first) ++e;
    run.emplace(ref[b].first, std::make_pair(b, e));
    b = e;
  }

  std::vector<std::pair<std::uint64_t, std::size_t>> queries;  // (cell key, index into cloud)
  queries.reserve(which.size());
  for (std::size_t i : which) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    queries.emplace_back(cell_key(idx(p.x()), idx(p.y()), idx(p.z())), i);
  }
  std::sort(queries.begin(), queries.end());

  const float r2 = static_cast<float>(params.radius * params.radius);
  const std::size_t need = static_cast<std::size_t>(std::max(1, params.min_neighbours));
  std::vector<std::pair<std::size_t, Eigen::Vector3f>> moved;
  moved.reserve(queries.size());
  std::vector<Eigen::Vector3f> block;
  double shift_sum = 0.0;
  for (std::size_t q = 0; q < queries.size();) {
    std::size_t qe = q;
    while (qe < queries.size() && queries[qe].first == queries[q].first) ++qe;
    // The 27-cell block around this cell.
    block.clear();
    const Eigen::Vector3f& p0 = cloud.xyz[queries[q].second];
    const std::int64_t cx = idx(p0.x()), cy = idx(p0.y()), cz = idx(p0.z());
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = run.find(cell_key(cx + dx, cy + dy, cz + dz));
          if (it == run.end()) continue;
          for (std::size_t k = it->second.first; k < it->second.second; ++k)
            block.push_back(reference.xyz[ref[k].second]);
        }
    for (; q < qe; ++q) {
      const std::size_t i = queries[q].second;
      const Eigen::Vector3f p = cloud.xyz[i];
      // Moments relative to p (well conditioned in float-sized coordinates).
      std::size_t n = 0;
      Eigen::Vector3d s = Eigen::Vector3d::Zero();
      Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3f& x : block) {
        const Eigen::Vector3f d = x - p;
        if (d.squaredNorm() > r2) continue;
        const Eigen::Vector3d dd = d.cast<double>();
        ++n;
        s += dd;
        ss += dd * dd.transpose();
      }
      if (n < need) {
        ++r.sparse;
        continue;
      }
      const Eigen::Vector3d mean = s / static_cast<double>(n);
      const Eigen::Matrix3d cov = ss / static_cast<double>(n) - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(0.0);  // ascending
      const double total = lambda.sum();
      if (!(total > 0.0) || lambda.x() / total > params.max_curvature) {
        ++r.edge;
        continue;
      }
      const Eigen::Vector3d normal = eig.eigenvectors().col(0);
      const double offset = normal.dot(-mean);  // signed distance of p from the plane
      if (std::abs(offset) > params.max_shift) {
        ++r.far;
        continue;
      }
      moved.emplace_back(i, (p.cast<double>() - offset * normal).cast<float>());
      shift_sum += std::abs(offset);
    }
  }
  // Only now, after every plane is fitted: `reference` may be `cloud` itself.
  for (const auto& [i, x] : moved) {
    cloud.xyz[i] = x;
    if (projected) (*projected)[i] = 1;
  }
  r.projected = moved.size();
  r.mean_shift = moved.empty() ? 0.0 : shift_sum / static_cast<double>(moved.size());
  return r;
}

PointCloud bridge_samples(const PointCloud& cloud, double length, double step, int max_pairs) {
  PointCloud out;
  if (!(length > 0.0) || !(step > 0.0) || max_pairs < 1 || cloud.empty()) return out;
  const double cell = length;
  auto idx = [](float v, double c) { return static_cast<std::int64_t>(std::floor(v / c)); };
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> grid;
  grid.reserve(cloud.size() / 4 + 1);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    grid[cell_key(idx(p.x(), cell), idx(p.y(), cell), idx(p.z(), cell))].push_back(
        static_cast<std::uint32_t>(i));
  }
  const float lo2 = static_cast<float>(2.25 * step * step),
              hi2 = static_cast<float>(length * length);
  std::unordered_map<std::uint64_t, char> taken;  // cubes of side `step` already holding a point
  std::vector<std::pair<float, std::uint32_t>> near;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    near.clear();
    const std::int64_t cx = idx(p.x(), cell), cy = idx(p.y(), cell), cz = idx(p.z(), cell);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(cell_key(cx + dx, cy + dy, cz + dz));
          if (it == grid.end()) continue;
          for (std::uint32_t j : it->second) {
            if (j <= i) continue;  // each pair once
            const float d2 = (cloud.xyz[j] - p).squaredNorm();
            if (d2 >= lo2 && d2 <= hi2) near.emplace_back(d2, j);
          }
        }
    const std::size_t k = std::min(near.size(), static_cast<std::size_t>(max_pairs));
    std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k), near.end());
    for (std::size_t n = 0; n < k; ++n) {
      const Eigen::Vector3f q = cloud.xyz[near[n].second];
      const float d = std::sqrt(near[n].first);
      const int steps = static_cast<int>(std::floor(d / step));
      for (int s = 1; s <= steps; ++s) {
        const Eigen::Vector3f x =
            p + (q - p) * (static_cast<float>(s) * static_cast<float>(step) / d);
        if ((q - x).norm() < 0.5f * static_cast<float>(step)) break;  // next to the far end
        const std::uint64_t key = cell_key(idx(x.x(), step), idx(x.y(), step), idx(x.z(), step));
        if (!taken.emplace(key, 1).second) continue;
        out.push_from(cloud, i);
        out.xyz.back() = x;
      }
    }
  }
  return out;
}

}  // namespace metaroom
