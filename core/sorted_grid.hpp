#pragma once
// A cubic cell grid whose points are sorted by cell key, shared by the difference operator and
// the clustering (an internal helper of core/, not a public stage).
//
// Why sorted and not hashed: keys are lexicographic (x, then y, then z), so a query point's 27
// neighbour cells form 9 runs of consecutive keys (one per (dx, dy) column, z-1..z+1). When the
// query points are visited in key order too, the start of each run only moves forward: nine
// monotone cursors walk the sorted array like a merge join, with sequential memory access and
// no hash probes. That is what makes the operators an order of magnitude faster than a kd-tree.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom::detail {

/// Squared distance in float, summed x, y, z in that order: the arithmetic of FLANN's L2_Simple,
/// so that our comparisons agree with PCL's bit for bit.
inline float squared_distance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const float dx = a.x() - b.x();
  const float dy = a.y() - b.y();
  const float dz = a.z() - b.z();
  float s = dx * dx;
  s += dy * dy;
  s += dz * dz;
  return s;
}

/// The key space: cells of side `cell` from `origin`, `n` cells per axis, key = (ix*ny + iy)*nz +
/// iz.
struct GridFrame {
  double cell = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::int64_t nx = 0, ny = 0, nz = 0;

  /// Frames the finite points of `xyz` with two empty cells of padding on every side (so a
  /// neighbour key of a point inside never leaves the key space). Fails (returns false with a
  /// reason) when the extent does not fit 62-bit keys.
  bool frame(const std::vector<Eigen::Vector3f>& xyz, double cell_size, std::string& failure);
  /// Cell coordinates of `p`; false when they lie outside [1, n-2] (then no framed point is in
  /// a neighbouring cell).
  bool cell_of(const Eigen::Vector3f& p, std::int64_t& ix, std::int64_t& iy,
               std::int64_t& iz) const;
  std::uint64_t key(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
    return static_cast<std::uint64_t>((ix * ny + iy) * nz + iz);
  }
  /// Key offset of the column (dx, dy) at the same z.
  std::int64_t column_offset(int dx, int dy) const { return (dx * ny + dy) * nz; }
  /// Bits needed for the largest key.
  int key_bits() const;
};

/// Points sorted by cell key. `keys[i]`, `xyz[i]` and `index[i]` (the original index) belong to
/// the same point.
struct SortedPoints {
  std::vector<std::uint64_t> keys;
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::uint32_t> index;
};

/// Sorts the finite points of `xyz` that lie inside `frame` by key (LSD radix sort, stable, so
/// equal keys keep their original order). `outside` receives the indices of finite points
/// outside the frame, `non_finite` counts NaN/Inf points.
SortedPoints sort_points(const std::vector<Eigen::Vector3f>& xyz, const GridFrame& frame,
                         std::vector<std::size_t>* outside, std::size_t* non_finite);

/// The cell side used for a neighbour radius r: a hair larger than r, so that float rounding in
/// the distance test can never make a pair within r fall two cells apart.
inline double cell_for_radius(double r) { return r * (1.0 + 1e-5); }

}  // namespace metaroom::detail
