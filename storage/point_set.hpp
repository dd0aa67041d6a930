#pragma once
// Meta-room versions are sets of points at the store's quantum (1 mm): a point is identified by
// its quantized position, and carries its colour and label. A PointSet is sorted by key, so two
// versions are compared, and a delta computed or applied, by one linear merge.

#include "core/cloud.hpp"

#include <cstdint>
#include <vector>

namespace metaroom::storage {

struct SetPoint {
  std::uint64_t key = 0;  ///< packed quantized position (21 bits per axis, offset 2^20)
  std::uint32_t rgb = 0;
  std::uint32_t label = 0;
  bool operator==(const SetPoint& o) const {
    return key == o.key && rgb == o.rgb && label == o.label;
  }
};

struct PointSet {
  std::vector<SetPoint> points;  ///< sorted by key, keys unique
  bool has_rgb = false;
  bool has_label = false;
  Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();
  std::size_t size() const { return points.size(); }
};

/// Quantizes `cloud` into a set. Points at the same quantized position collapse (the first one
/// given wins). Throws StoreError for non-finite points or positions beyond +-2^20 quanta
/// (+-1048 m at 1 mm) from the map origin.
PointSet to_point_set(const PointCloud& cloud, double quantum);

/// The set as a cloud (positions at the quantum, in key order).
PointCloud to_cloud(const PointSet& set, double quantum);

/// What changed from `before` to `after`: `removed` holds the keys that are gone or whose
/// colour/label changed, `added` the points that are new or changed.
struct SetDelta {
  PointSet added;
  PointSet removed;
};
SetDelta diff_sets(const PointSet& before, const PointSet& after);

/// Applies a chain of deltas to `base` in order; equal to applying them one by one, but in one
/// merge over the base (the net change of the chain is computed first).
PointSet apply_chain(const PointSet& base, const std::vector<SetDelta>& chain);

}  // namespace metaroom::storage
