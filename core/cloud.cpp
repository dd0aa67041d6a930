#include "core/cloud.hpp"

#include "core/cell_set.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace metaroom {

void PointCloud::clear() {
  xyz.clear();
  rgb.clear();
  label.clear();
}

void PointCloud::reserve(std::size_t n) {
  xyz.reserve(n);
  if (has_rgb()) rgb.reserve(n);
  if (has_label()) label.reserve(n);
}

bool PointCloud::consistent() const {
  return (rgb.empty() || rgb.size() == xyz.size()) && (label.empty() || label.size() == xyz.size());
}

void PointCloud::push_from(const PointCloud& other, std::size_t i) {
  // A channel is kept only while every point carries it: decide on the first point.
  const bool first = xyz.empty();
  xyz.push_back(other.xyz[i]);
  if ((first || !rgb.empty()) && other.has_rgb()) rgb.push_back(other.rgb[i]);
  if ((first || !label.empty()) && other.has_label()) label.push_back(other.label[i]);
}

PointCloud select(const PointCloud& cloud, const std::vector<std::size_t>& indices) {
  PointCloud out;
  out.sensor_origin = cloud.sensor_origin;
  out.xyz.reserve(indices.size());
  if (cloud.has_rgb()) out.rgb.reserve(indices.size());
  if (cloud.has_label()) out.label.reserve(indices.size());
  for (std::size_t i : indices) {
    out.xyz.push_back(cloud.xyz[i]);
    if (cloud.has_rgb()) out.rgb.push_back(cloud.rgb[i]);
    if (cloud.has_label()) out.label.push_back(cloud.label[i]);
  }
  return out;
}

std::vector<std::size_t> indices_near(const PointCloud& cloud, const PointCloud& around,
                                      double reach) {
  const auto every = [&cloud]() {
    std::vector<std::size_t> all(cloud.size());
    std::iota(all.begin(), all.end(), std::size_t{0});
    return all;
  };
  std::vector<std::size_t> out;
  if (!(reach > 0.0) || !std::isfinite(reach)) return every();
  // Coordinates beyond what a cell index holds (a far point at a tiny reach) would overflow the
  // cast; they only occur far outside any room: such a point of `cloud` is kept, and such a point
  // of `around` keeps every point (a superset is all that is promised).
  constexpr double kMaxCell = 1e15;
  const auto cell_of = [reach](float v, std::int64_t& c) {
    const double f = std::floor(static_cast<double>(v) / reach);
    if (!(std::abs(f) < kMaxCell)) return false;
    c = static_cast<std::int64_t>(f);
    return true;
  };
  CellSet cells(around.size());  // the cells of `around`
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  std::vector<std::array<std::int64_t, 3>> centres;
  for (const Eigen::Vector3f& p : around.xyz) {
    if (!p.allFinite()) continue;
    std::array<std::int64_t, 3> c{};
    if (!cell_of(p.x(), c[0]) || !cell_of(p.y(), c[1]) || !cell_of(p.z(), c[2])) return every();
    if (cells.insert(cell_key(c[0], c[1], c[2]))) centres.push_back(c);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (centres.empty()) return out;
  CellSet block(centres.size() * 27);  // their 27-cell blocks
  for (const auto& c : centres)
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz)
          block.insert(cell_key(c[0] + dx, c[1] + dy, c[2] + dz));
  // A box test first: most of a room lies outside the blocks' bounding box (2 reach margin).
  const float margin = static_cast<float>(2.0 * reach);
  lo.array() -= margin;
  hi.array() += margin;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
    std::array<std::int64_t, 3> c{};
    if (!cell_of(p.x(), c[0]) || !cell_of(p.y(), c[1]) || !cell_of(p.z(), c[2]) ||
        block.contains(cell_key(c[0], c[1], c[2])))
      out.push_back(i);
  }
  return out;
}

PointCloud transformed(const PointCloud& cloud_a, const Eigen::Isometry3d& T_b_a) {
  PointCloud out = cloud_a;
  const Eigen::Isometry3f T = T_b_a.cast<float>();
  for (auto& p : out.xyz) p = T * p;
  out.sensor_origin = T * cloud_a.sensor_origin;
  return out;
}

void append(PointCloud& cloud, const PointCloud& extra) {
  const bool was_empty = cloud.empty();
  const bool keep_rgb = (was_empty || cloud.has_rgb()) && (extra.has_rgb() || extra.empty());
  const bool keep_label = (was_empty || cloud.has_label()) && (extra.has_label() || extra.empty());
  cloud.xyz.insert(cloud.xyz.end(), extra.xyz.begin(), extra.xyz.end());
  if (keep_rgb) {
    cloud.rgb.insert(cloud.rgb.end(), extra.rgb.begin(), extra.rgb.end());
  } else {
    cloud.rgb.clear();
  }
  if (keep_label) {
    cloud.label.insert(cloud.label.end(), extra.label.begin(), extra.label.end());
  } else {
    cloud.label.clear();
  }
  if (was_empty) cloud.sensor_origin = extra.sensor_origin;
}

PointCloud finite_only(const PointCloud& cloud) {
  std::vector<std::size_t> keep;
  keep.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.xyz[i].allFinite()) keep.push_back(i);
  }
  return select(cloud, keep);
}

Bounds bounds(const PointCloud& cloud) {
  Bounds b;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    if (!b.valid) {
      b.min = b.max = p;
      b.valid = true;
    } else {
      b.min = b.min.cwiseMin(p);
      b.max = b.max.cwiseMax(p);
    }
  }
  return b;
}

Eigen::Vector3f centroid(const PointCloud& cloud) {
  if (cloud.empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.xyz) sum += p.cast<double>();
  return (sum / static_cast<double>(cloud.size())).cast<float>();
}

}  // namespace metaroom
