#include "core/sorted_grid.hpp"

#include <cmath>
#include <limits>

namespace metaroom::detail {

bool GridFrame::frame(const std::vector<Eigen::Vector3f>& xyz, double cell_size,
                      std::string& failure) {
  cell = cell_size;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  bool any = false;
  for (const auto& p : xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d d = p.cast<double>();
    lo = lo.cwiseMin(d);
    hi = hi.cwiseMax(d);
    any = true;
  }
  if (!any) {
    lo = hi = Eigen::Vector3d::Zero();
  }
  origin = lo - Eigen::Vector3d::Constant(2.0 * cell);
  const Eigen::Vector3d span = (hi - origin) / cell;
  // Each axis needs floor(span)+3 cells: the points' cells plus two padding cells above.
  const double limit = std::ldexp(1.0, 62);
  const double cx = std::floor(span.x()) + 3.0;
  const double cy = std::floor(span.y()) + 3.0;
  const double cz = std::floor(span.z()) + 3.0;
  if (!(cx * cy * cz < limit)) {
    failure = "cloud extent too large for a grid at this distance (" + std::to_string(cx) + " x " +
              std::to_string(cy) + " x " + std::to_string(cz) + " cells)";
    return false;
  }
  nx = static_cast<std::int64_t>(cx);
  ny = static_cast<std::int64_t>(cy);
  nz = static_cast<std::int64_t>(cz);
  return true;
}

bool GridFrame::cell_of(const Eigen::Vector3f& p, std::int64_t& ix, std::int64_t& iy,
                        std::int64_t& iz) const {
  const double fx = std::floor((static_cast<double>(p.x()) - origin.x()) / cell);
  const double fy = std::floor((static_cast<double>(p.y()) - origin.y()) / cell);
  const double fz = std::floor((static_cast<double>(p.z()) - origin.z()) / cell);
  if (!(fx >= 1.0 && fy >= 1.0 && fz >= 1.0 && fx <= static_cast<double>(nx - 2) &&
        fy <= static_cast<double>(ny - 2) && fz <= static_cast<double>(nz - 2))) {
    return false;
  }
  ix = static_cast<std::int64_t>(fx);
  iy = static_cast<std::int64_t>(fy);
  iz = static_cast<std::int64_t>(fz);
  return true;
}

int GridFrame::key_bits() const {
  const std::uint64_t max_key = key(nx - 1, ny - 1, nz - 1);
  int bits = 1;
  while (bits < 64 && (max_key >> bits) != 0) ++bits;
  return bits;
}

SortedPoints sort_points(const std::vector<Eigen::Vector3f>& xyz, const GridFrame& frame,
                         std::vector<std::size_t>* outside, std::size_t* non_finite) {
  std::vector<std::uint64_t> keys;
  std::vector<std::uint32_t> index;
  keys.reserve(xyz.size());
  index.reserve(xyz.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    const auto& p = xyz[i];
    if (!p.allFinite()) {
      ++bad;
      continue;
    }
    std::int64_t ix = 0, iy = 0, iz = 0;
    if (!frame.cell_of(p, ix, iy, iz)) {
      if (outside != nullptr) outside->push_back(i);
      continue;
    }
    keys.push_back(frame.key(ix, iy, iz));
    index.push_back(static_cast<std::uint32_t>(i));
  }
  if (non_finite != nullptr) *non_finite = bad;

  // LSD radix sort of (key, index) by key, 11 bits per pass, only as many passes as key bits.
  constexpr int kDigit = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigit;
  const int passes = (frame.key_bits() + kDigit - 1) / kDigit;
  const std::size_t n = keys.size();
  std::vector<std::uint64_t> keys_tmp(n);
  std::vector<std::uint32_t> index_tmp(n);
  std::vector<std::size_t> count(kBuckets);
  for (int pass = 0; pass < passes; ++pass) {
    const int shift = pass * kDigit;
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t i = 0; i < n; ++i) ++count[(keys[i] >> shift) & (kBuckets - 1)];
    std::size_t sum = 0;
    for (auto& c : count) {
      const std::size_t here = c;
      c = sum;
      sum += here;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t slot = count[(keys[i] >> shift) & (kBuckets - 1)]++;
      keys_tmp[slot] = keys[i];
      index_tmp[slot] = index[i];
    }
    keys.swap(keys_tmp);
    index.swap(index_tmp);
  }

  SortedPoints out;
  out.xyz.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.xyz[i] = xyz[index[i]];
  out.keys = std::move(keys);
  out.index = std::move(index);
  return out;
}

}  // namespace metaroom::detail
