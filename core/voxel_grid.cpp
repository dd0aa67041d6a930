#include "core/voxel_grid.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

namespace metaroom {
namespace {

// 21 bits per axis, offset to be unsigned: +-10 km at 1 cm. Points beyond that range are
// clamped into the outermost voxel rather than wrapping around.
constexpr std::int64_t kBits = 21;
constexpr std::int64_t kHalf = std::int64_t{1} << (kBits - 1);
constexpr std::int64_t kMask = (std::int64_t{1} << kBits) - 1;

std::uint64_t voxel_key(const Eigen::Vector3f& p, double inv_leaf) {
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    double c = std::floor(static_cast<double>(p[a]) * inv_leaf);
    if (c < -static_cast<double>(kHalf)) c = -static_cast<double>(kHalf);
    if (c > static_cast<double>(kHalf - 1)) c = static_cast<double>(kHalf - 1);
    const auto u = static_cast<std::uint64_t>((static_cast<std::int64_t>(c) + kHalf) & kMask);
    key |= u << (kBits * a);
  }
  return key;
}

struct KeyHash {
  std::size_t operator()(std::uint64_t k) const {
    // splitmix64 finaliser: keys of neighbouring voxels differ in few bits.
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ULL;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebULL;
    k ^= k >> 31;
    return static_cast<std::size_t>(k);
  }
};

bool usable_leaf(double leaf) { return std::isfinite(leaf) && leaf > 0.0; }

}  // namespace

PointCloud voxel_downsample(const PointCloud& cloud, double leaf) {
  if (!usable_leaf(leaf)) return finite_only(cloud);
  const double inv_leaf = 1.0 / leaf;
  std::unordered_map<std::uint64_t, std::uint32_t, KeyHash> slot_of;
  slot_of.reserve(cloud.size() / 2 + 16);
  std::vector<Eigen::Vector3d> sum;
  std::vector<std::uint32_t> count;
  std::vector<std::size_t> first;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    const auto [it, fresh] =
        slot_of.try_emplace(voxel_key(p, inv_leaf), static_cast<std::uint32_t>(sum.size()));
    if (fresh) {
      sum.push_back(p.cast<double>());
      count.push_back(1);
      first.push_back(i);
    } else {
      sum[it->second] += p.cast<double>();
      ++count[it->second];
    }
  }
  PointCloud out;
  out.sensor_origin = cloud.sensor_origin;
  out.xyz.resize(sum.size());
  for (std::size_t s = 0; s < sum.size(); ++s) {
    out.xyz[s] = (sum[s] / static_cast<double>(count[s])).cast<float>();
  }
  if (cloud.has_rgb() && cloud.consistent()) {
    out.rgb.resize(sum.size());
    for (std::size_t s = 0; s < sum.size(); ++s) out.rgb[s] = cloud.rgb[first[s]];
  }
  if (cloud.has_label() && cloud.consistent()) {
    out.label.resize(sum.size());
    for (std::size_t s = 0; s < sum.size(); ++s) out.label[s] = cloud.label[first[s]];
  }
  return out;
}

std::size_t count_voxels(const PointCloud& cloud, double leaf) {
  if (!usable_leaf(leaf)) return finite_only(cloud).size();
  const double inv_leaf = 1.0 / leaf;
  std::unordered_map<std::uint64_t, char, KeyHash> seen;
  seen.reserve(cloud.size() / 2 + 16);
  for (const auto& p : cloud.xyz) {
    if (p.allFinite()) seen.emplace(voxel_key(p, inv_leaf), 0);
  }
  return seen.size();
}

}  // namespace metaroom
