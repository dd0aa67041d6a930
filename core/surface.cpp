#include "core/surface.hpp"

#include "core/cell_set.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unordered_map>
#include <unordered_set>
#include <utility>

namespace metaroom {
namespace {

/// A reference point with its cell (see project_onto_local_planes).
struct RefPoint {
  std::uint64_t key;
  Eigen::Vector3f p;
};

/// The position's bits (x, y, z): positions are matched bit for bit.
struct Bits {
  std::uint32_t v[3];
  bool operator==(const Bits& o) const {
    return v[0] == o.v[0] && v[1] == o.v[1] && v[2] == o.v[2];
  }
};
Bits bits_of(const Eigen::Vector3f& p) {
  Bits b;
  std::memcpy(b.v, p.data(), sizeof b.v);
  return b;
}
std::uint64_t hash_of(const Bits& b) {
  std::uint64_t h = (std::uint64_t{b.v[0]} << 32) ^ (std::uint64_t{b.v[1]} << 16) ^ b.v[2];
  h ^= std::uint64_t{b.v[2]} << 40;
  h ^= h >> 33;  // splitmix-style finaliser
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ull;
  h ^= h >> 33;
  return h;
}

/// Entries (hash of the position << 32 | index) for the finite points of `xyz`, sorted by hash
/// then index (two stable 16-bit radix passes over the hash: the indices come in order).
std::vector<std::uint64_t> sorted_entries(const std::vector<Eigen::Vector3f>& xyz) {
  std::vector<std::uint64_t> e(xyz.size());
  std::size_t n = 0;
  for (std::size_t i = 0; i < xyz.size(); ++i)
    if (xyz[i].allFinite()) e[n++] = (hash_of(bits_of(xyz[i])) << 32) | i;
  e.resize(n);
  std::vector<std::uint64_t> tmp(e);
  for (int shift : {32, 48}) {
    std::vector<std::size_t> count(65537, 0);
    for (std::uint64_t v : e) ++count[((v >> shift) & 0xffffu) + 1];
    for (std::size_t d = 1; d < count.size(); ++d) count[d] += count[d - 1];
    for (std::uint64_t v : e) tmp[count[(v >> shift) & 0xffffu]++] = v;
    e.swap(tmp);
  }
  return e;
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
  // Within a cell the points are in position order, not index order: a plane's moments are then
  // summed in an order fixed by the positions alone, so the result is the same bit for bit for
  // any order (or subset holding the block) of the reference, which the incremental path needs.
  const double cell = params.radius;
  auto idx = [&](float v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
  std::vector<RefPoint> ref;
  ref.reserve(reference.size());
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const Eigen::Vector3f& p = reference.xyz[i];
    if (!p.allFinite()) continue;
    ref.push_back({cell_key(idx(p.x()), idx(p.y()), idx(p.z())), p});
  }
  std::sort(ref.begin(), ref.end(), [](const RefPoint& a, const RefPoint& b) {
    if (a.key != b.key) return a.key < b.key;
    if (a.p.x() != b.p.x()) return a.p.x() < b.p.x();
    if (a.p.y() != b.p.y()) return a.p.y() < b.p.y();
    return a.p.z() < b.p.z();
  });
  std::unordered_map<std::uint64_t, std::pair<std::size_t, std::size_t>> run;  // key -> [b, e)
  run.reserve(ref.size() / 4 + 1);
  for (std::size_t b = 0; b < ref.size();) {
    std::size_t e = b;
    while (e < ref.size() && ref[e].key == ref[b].key) ++e;
    run.emplace(ref[b].key, std::make_pair(b, e));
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
            block.push_back(ref[k].p);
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

SurfaceProjectionResult project_onto_local_planes_incremental(
    const std::vector<Eigen::Vector3f>& previous,
    const std::vector<Eigen::Vector3f>& previous_projected, PointCloud& cloud,
    const SurfaceProjectionParams& params, double max_changed_fraction) {
  auto full = [&](const std::string& why) {
    std::vector<std::size_t> all(cloud.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    SurfaceProjectionResult r = project_onto_local_planes(cloud, cloud, all, params);
    r.reprojected = r.projected + r.edge + r.sparse + r.far;
    r.note = why;
    return r;
  };
  if (!(params.radius > 0.0) || !std::isfinite(params.radius)) return full("");  // its failure
  if (previous.empty() || previous.size() != previous_projected.size())
    return full("no previous projection");

  // 1. Positions matched as multisets, bit for bit: (hash, index) sorted, then merged.
  if (previous.size() >= (std::size_t{1} << 32) || cloud.size() >= (std::size_t{1} << 32))
    return full("too many points");
  const std::vector<std::uint64_t> before = sorted_entries(previous),
                                   now = sorted_entries(cloud.xyz);
  constexpr std::uint32_t kNone = 0xffffffffu;
  auto hash = [](std::uint64_t v) { return v >> 32; };
  auto index = [](std::uint64_t v) { return static_cast<std::uint32_t>(v & 0xffffffffu); };
  std::vector<std::uint32_t> match(cloud.size(), kNone);
  std::vector<Eigen::Vector3f> changed;  // removed and added positions
  std::vector<char> used;
  for (std::size_t a = 0, b = 0; a < before.size() || b < now.size();) {
    if (b == now.size() || (a < before.size() && hash(before[a]) < hash(now[b]))) {
      changed.push_back(previous[index(before[a++])]);
      continue;
    }
    if (a == before.size() || hash(now[b]) < hash(before[a])) {
      changed.push_back(cloud.xyz[index(now[b++])]);
      continue;
    }
    // One hash: pair equal positions (a different position under the same hash stays unpaired).
    std::size_t ae = a, be = b;
    while (ae < before.size() && hash(before[ae]) == hash(before[a])) ++ae;
    while (be < now.size() && hash(now[be]) == hash(now[b])) ++be;
    used.assign(ae - a, 0);
    for (std::size_t j = b; j < be; ++j) {
      const std::uint32_t nj = index(now[j]);
      const Bits bj = bits_of(cloud.xyz[nj]);
      for (std::size_t k = a; k < ae; ++k)
        if (!used[k - a] && bits_of(previous[index(before[k])]) == bj) {
          used[k - a] = 1;
          match[nj] = index(before[k]);
          break;
        }
      if (match[nj] == kNone) changed.push_back(cloud.xyz[nj]);
    }
    for (std::size_t k = a; k < ae; ++k)
      if (!used[k - a]) changed.push_back(previous[index(before[k])]);
    a = ae;
    b = be;
  }
  if (static_cast<double>(changed.size()) >
      max_changed_fraction * static_cast<double>(std::max(cloud.size(), previous.size())))
    return full(std::to_string(changed.size()) + " of " + std::to_string(cloud.size()) +
                " points changed");

  // 2. The points to fit again: those with a changed position within the radius (with a margin
  // over the fit's float test), and the new ones. Cells of side radius, as the fit's.
  const double cell = params.radius;
  auto idx = [&](float v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
  auto key_of = [&](const Eigen::Vector3f& p) {
    return cell_key(idx(p.x()), idx(p.y()), idx(p.z()));
  };
  std::unordered_map<std::uint64_t, std::vector<Eigen::Vector3f>> changed_cells;
  changed_cells.reserve(changed.size() / 4 + 1);
  for (const Eigen::Vector3f& c : changed) changed_cells[key_of(c)].push_back(c);
  CellSet near_change(changed_cells.size() * 27);  // cells whose block holds a change
  for (const auto& [k, pts] : changed_cells) {
    const Eigen::Vector3f& p = pts.front();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          near_change.insert(cell_key(idx(p.x()) + dx, idx(p.y()) + dy, idx(p.z()) + dz));
  }
  const double reach = params.radius * (1.0 + 1e-4);
  const double reach2 = reach * reach;
  std::vector<std::uint64_t> keys(cloud.size(), 0);
  std::vector<std::size_t> which;
  std::vector<const std::vector<Eigen::Vector3f>*> block;
  std::uint64_t block_key = 0;
  bool block_valid = false;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;  // left alone, as the full projection leaves it
    const std::uint64_t k = keys[i] = key_of(p);
    if (match[i] == kNone) {
      which.push_back(i);
      continue;
    }
    if (!near_change.contains(k)) continue;
    if (!block_valid || block_key != k) {
      block.clear();
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it =
                changed_cells.find(cell_key(idx(p.x()) + dx, idx(p.y()) + dy, idx(p.z()) + dz));
            if (it != changed_cells.end()) block.push_back(&it->second);
          }
      block_key = k;
      block_valid = true;
    }
    bool near = false;
    const Eigen::Vector3d pd = p.cast<double>();
    for (const auto* pts : block) {
      for (const Eigen::Vector3f& c : *pts)
        if ((c.cast<double>() - pd).squaredNorm() <= reach2) {
          near = true;
          break;
        }
      if (near) break;
    }
    if (near) which.push_back(i);
  }

  // 3. Fit those to the points of their blocks (the same neighbours, the same sums as in the
  // full projection), and give every other point its previous projected position.
  std::unordered_set<std::uint64_t> fit_cells;
  for (std::size_t i : which) fit_cells.insert(keys[i]);
  CellSet ref_cells(fit_cells.size() * 27);
  for (std::size_t i : which) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!fit_cells.erase(keys[i])) continue;  // this cell's block is in already
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          ref_cells.insert(cell_key(idx(p.x()) + dx, idx(p.y()) + dy, idx(p.z()) + dz));
  }
  PointCloud reference;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.xyz[i].allFinite() && ref_cells.contains(keys[i]))
      reference.xyz.push_back(cloud.xyz[i]);
  SurfaceProjectionResult r = project_onto_local_planes(reference, cloud, which, params);
  if (!r.ok) return r;
  std::vector<char> fitted(cloud.size(), 0);
  for (std::size_t i : which) fitted[i] = 1;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (fitted[i] || match[i] == kNone) continue;
    const Eigen::Vector3f& was = previous_projected[match[i]];
    if (!(bits_of(was) == bits_of(previous[match[i]]))) ++r.projected;
    cloud.xyz[i] = was;
    ++r.reused;
  }
  r.incremental = true;
  r.changed = changed.size();
  r.reprojected = which.size();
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
