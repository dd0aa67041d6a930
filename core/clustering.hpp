#pragma once
// Stage 5: Euclidean connected components of a cloud (the paper's "connectedComponents" of
// Algorithm 1, lines 4-5).
//
// Same partition as pcl::EuclideanClusterExtraction with the same tolerance / min / max: two
// points are connected when their float squared distance is below tolerance^2 (strictly, as
// FLANN's radius search tests it); components with fewer than `min_points` or more than
// `max_points` points are dropped (PCL drops both; the result counts them). Clusters come out
// largest first (ties: smallest first index), each with ascending indices.
//
// Speed: points sorted into cells of side `tolerance` (core/sorted_grid.hpp), each point tested
// only against the forward half of its 27-cell neighbourhood through monotone cursors, joined
// with a union-find. No kd-tree.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

struct ClusteringResult {
  bool ok = false;                                 ///< false: bad parameters, see `failure`
  std::string failure;                             ///< why not ok
  std::vector<std::vector<std::size_t>> clusters;  ///< kept components, indices ascending
  std::size_t points = 0;                          ///< input points [count]
  std::size_t non_finite = 0;                      ///< NaN/Inf points, in no cluster [count]
  std::size_t components = 0;                      ///< all components before the size filter
  std::size_t too_small = 0;                       ///< components dropped below min_points
  std::size_t too_large = 0;                       ///< components dropped above max_points
  double seconds = 0.0;                            ///< wall time [s]
};

/// Connected components of `cloud` with the given tolerance [m] and size limits [count].
ClusteringResult cluster_euclidean(const PointCloud& cloud, double tolerance, int min_points,
                                   int max_points);

inline ClusteringResult cluster_euclidean(const PointCloud& cloud, const ClusteringParams& params) {
  return cluster_euclidean(cloud, params.tolerance, params.min_points, params.max_points);
}

}  // namespace metaroom
