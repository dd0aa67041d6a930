#pragma once
// Stage 7: the sliding-window analyser (paper IV-C). Static clusters left out of the meta-room
// (new furniture, or parts lost to a misalignment) show up again and again in the differences
// observation (-) meta-room. Over the last N observations (the window, newest last):
//   1. D_i = O_i (-) M for each window observation, clustered; clusters below min_points ignored;
//   2. each cluster of the NEWEST difference is a candidate; in every older D_j it is supported
//      when some cluster's centroid lies within centroid_distance (nanoflann kd-tree on D_j's
//      centroids) AND its VFH (core/vfh.hpp) is within max_vfh_distance;
//   3. a candidate seen in at least ceil(min_fraction * window) observations (itself included)
//      is added to the meta-room (its points from the newest observation).
// The count is against the configured window N, not the history held so far: early on, when
// fewer than that many observations exist, nothing is added yet.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

namespace metaroom {

struct SlidingWindowResult {
  bool ok = false;
  std::string failure;
  PointCloud to_add;                 ///< points of the accepted clusters
  std::size_t window_size = 0;       ///< observations looked at [count]
  std::size_t required_support = 0;  ///< observations a cluster must recur in [count]
  std::size_t candidates = 0;        ///< clusters of the newest difference [count]
  std::size_t centroid_matches = 0;  ///< (candidate, older obs) pairs with a near centroid
  std::size_t vfh_rejected = 0;      ///< of those, rejected because VFH differed [count]
  std::size_t added_clusters = 0;    ///< [count]
  std::vector<std::size_t> support;  ///< per candidate, observations it recurs in
  double seconds = 0.0;              ///< [s]
};

/// `window`: the last observations registered into the meta-room frame, oldest first (only the
/// last params.window are used). `metaroom`: the meta-room after this update's occlusion step.
SlidingWindowResult analyse_sliding_window(const std::deque<PointCloud>& window,
                                           const PointCloud& metaroom,
                                           const DifferenceParams& difference,
                                           const ClusteringParams& clustering,
                                           const SlidingWindowParams& params);

}  // namespace metaroom
