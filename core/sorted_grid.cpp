#include "core/sorted_grid.hpp"

#include <algorithm>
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
  // Multiplying by the reciprocal rounds differently from dividing, but every cloud goes through
  // this same function and cell_for_radius() leaves a 1e-5 margin: neighbours stay one cell apart.
  const double inv = 1.0 / cell;
  const double fx = std::floor((static_cast<double>(p.x()) - origin.x()) * inv);
  const double fy = std::floor((static_cast<double>(p.y()) - origin.y()) * inv);
  const double fz = std::floor((static_cast<double>(p.z()) - origin.z()) * inv);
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

  const std::size_t n = keys.size();
  const int bits = frame.key_bits();
  if (bits <= 32) {
    // Common case: (key << 32 | index) in one 64-bit word, LSD radix sort on the key half in
    // two passes (one scatter stream instead of two, half the passes of 11-bit digits).
    std::vector<std::uint64_t> packed(n), tmp(n);
    for (std::size_t i = 0; i < n; ++i) packed[i] = (keys[i] << 32) | index[i];
    const int digit = std::max(1, (bits + 1) / 2);
    const std::size_t buckets = std::size_t{1} << digit;
    for (int pass = 0; pass * digit < bits; ++pass) {
      const int shift = 32 + pass * digit;
      std::vector<std::size_t> count(buckets, 0);
      for (std::size_t i = 0; i < n; ++i) ++count[(packed[i] >> shift) & (buckets - 1)];
      std::size_t sum = 0;
      for (auto& c : count) {
        const std::size_t here = c;
        c = sum;
        sum += here;
      }
      for (std::size_t i = 0; i < n; ++i)
        tmp[count[(packed[i] >> shift) & (buckets - 1)]++] = packed[i];
      packed.swap(tmp);
    }
    for (std::size_t i = 0; i < n; ++i) {
      keys[i] = packed[i] >> 32;
      index[i] = static_cast<std::uint32_t>(packed[i] & 0xffffffffu);
    }
  } else {
    // LSD radix sort of (key, index) by key, 11 bits per pass, as many passes as key bits.
    constexpr int kDigit = 11;
    constexpr std::size_t kBuckets = std::size_t{1} << kDigit;
    const int passes = (bits + kDigit - 1) / kDigit;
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
  }

  SortedPoints out;
  out.xyz.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.xyz[i] = xyz[index[i]];
  out.keys = std::move(keys);
  out.index = std::move(index);
  return out;
}

}  // namespace metaroom::detail
