#pragma once
// Cubic cells of a fixed side, keyed in 64 bits, and an open-addressing set of such keys: the
// neighbourhood tests of core/surface.cpp and indices_near() (core/cloud.hpp) look a cell up once
// per point of a million-point meta-room, where std::unordered_set's node per key costs a cache
// miss each.
//
// Threading: CellSet is a plain value; concurrent reads are safe, a write must not overlap any
// other call on the same set.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace metaroom {

/// 21 bits per axis of a cubic cell index (+-10 km at 1 cm cells). Indices 2^21 apart share a
/// key; never all ones (CellSet's empty slot).
inline std::uint64_t cell_key(std::int64_t x, std::int64_t y, std::int64_t z) {
  auto c = [](std::int64_t v) {
    return static_cast<std::uint64_t>(v + (std::int64_t{1} << 20)) & 0x1fffffull;
  };
  return (c(x) << 42) | (c(y) << 21) | c(z);
}

/// A set of cell keys (cell_key), open addressing with linear probing, sized once for the
/// expected number of keys (it holds more, only slower; never more than its capacity - 1).
class CellSet {
 public:
  explicit CellSet(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < 2 * expected + 16) cap *= 2;
    shift_ = 64;
    for (std::size_t c = cap; c > 1; c /= 2) --shift_;
    slots_.assign(cap, kEmpty);
  }
  /// Inserts `k`; returns true when it was not there yet. The set must have a free slot.
  bool insert(std::uint64_t k) {
    for (std::size_t s = slot(k);; s = (s + 1) & (slots_.size() - 1)) {
      if (slots_[s] == k) return false;
      if (slots_[s] == kEmpty) {
        slots_[s] = k;
        return true;
      }
    }
  }
  bool contains(std::uint64_t k) const {
    for (std::size_t s = slot(k);; s = (s + 1) & (slots_.size() - 1)) {
      if (slots_[s] == k) return true;
      if (slots_[s] == kEmpty) return false;
    }
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  std::size_t slot(std::uint64_t k) const {
    return static_cast<std::size_t>((k * 0x9e3779b97f4a7c15ull) >> shift_);
  }
  int shift_ = 60;
  std::vector<std::uint64_t> slots_;
};

}  // namespace metaroom
