#include "core/voxel_grid.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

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

/// Open-addressing hash map from voxel key to slot (linear probing, power-of-two capacity, grown
/// at half load). std::unordered_map allocates a node per voxel; this is several times faster on
/// the millions of points of a sweep.
class VoxelIndex {
 public:
  explicit VoxelIndex(std::size_t expected) {
    std::size_t cap = 64;
    while (cap < 2 * expected) cap <<= 1;
    keys_.assign(cap, kEmpty);
    slots_.resize(cap);
    mask_ = cap - 1;
  }
  /// The slot of `key`, inserting `fresh_slot` when absent; `fresh` tells which.
  std::uint32_t find_or_insert(std::uint64_t key, std::uint32_t fresh_slot, bool* fresh) {
    if (2 * (size_ + 1) > keys_.size()) grow();
    std::size_t i = KeyHash{}(key)&mask_;
    while (true) {
      if (keys_[i] == key) {
        *fresh = false;
        return slots_[i];
      }
      if (keys_[i] == kEmpty) {
        keys_[i] = key;
        slots_[i] = fresh_slot;
        ++size_;
        *fresh = true;
        return fresh_slot;
      }
      i = (i + 1) & mask_;
    }
  }
  std::size_t size() const { return size_; }

 private:
  // Keys use 63 bits (3 x 21), so all ones is never a key.
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  void grow() {
    std::vector<std::uint64_t> old_keys = std::move(keys_);
    std::vector<std::uint32_t> old_slots = std::move(slots_);
    keys_.assign(old_keys.size() * 2, kEmpty);
    slots_.resize(old_keys.size() * 2);
    mask_ = keys_.size() - 1;
    for (std::size_t j = 0; j < old_keys.size(); ++j) {
      if (old_keys[j] == kEmpty) continue;
      std::size_t i = KeyHash{}(old_keys[j]) & mask_;
      while (keys_[i] != kEmpty) i = (i + 1) & mask_;
      keys_[i] = old_keys[j];
      slots_[i] = old_slots[j];
    }
  }
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> slots_;
  std::size_t mask_ = 0;
  std::size_t size_ = 0;
};

bool usable_leaf(double leaf) { return std::isfinite(leaf) && leaf > 0.0; }

}  // namespace

PointCloud voxel_downsample(const PointCloud& cloud, double leaf) {
  if (!usable_leaf(leaf)) return finite_only(cloud);
  const double inv_leaf = 1.0 / leaf;
  VoxelIndex slot_of(cloud.size() / 8 + 16);
  std::vector<Eigen::Vector3d> sum;
  std::vector<std::uint32_t> count;
  std::vector<std::size_t> first;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    bool fresh = false;
    const std::uint32_t slot = slot_of.find_or_insert(
        voxel_key(p, inv_leaf), static_cast<std::uint32_t>(sum.size()), &fresh);
    if (fresh) {
      sum.push_back(p.cast<double>());
      count.push_back(1);
      first.push_back(i);
    } else {
      sum[slot] += p.cast<double>();
      ++count[slot];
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
  VoxelIndex seen(cloud.size() / 8 + 16);
  bool fresh = false;
  for (const auto& p : cloud.xyz) {
    if (p.allFinite()) seen.find_or_insert(voxel_key(p, inv_leaf), 0, &fresh);
  }
  return seen.size();
}

}  // namespace metaroom
