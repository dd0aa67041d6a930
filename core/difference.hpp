#pragma once
// Stage 4: the difference operator of the meta-rooms paper, eq. (1):
//   S = P (-) Q = { p in P : for all q in Q, ||p - q|| > d }
// with d a TRUE Euclidean distance (the reference code handed PCL a squared threshold of 0.001,
// an effective 3.2 cm; see DESIGN.md).
//
// Exactness: the comparison is the one pcl::SegmentDifferences makes when given d*d: the squared
// distance is computed in float (x, y, z summed in order, as FLANN does) and p is kept when it is
// greater than d*d (double) for every q. Non-finite points of P are never in S and non-finite
// points of Q match nothing, again as in PCL. Tests check the result against brute force.
//
// Speed: Q is sorted into cells of side d (core/sorted_grid.hpp), P is visited in cell order and
// nine monotone cursors find the 27 neighbour cells (merge-join style), so there are no tree
// descents and no hash probes.
//
// Threading: pure function, no shared state; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

struct DifferenceResult {
  bool ok = false;                   ///< false: bad parameters or input, see `failure`
  std::string failure;               ///< why not ok (empty when ok)
  std::vector<std::size_t> indices;  ///< indices into P of S, ascending
  std::size_t p_points = 0;          ///< points in P [count]
  std::size_t q_points = 0;          ///< points in Q [count]
  std::size_t p_non_finite = 0;      ///< NaN/Inf points of P (never in S) [count]
  std::size_t q_non_finite = 0;      ///< NaN/Inf points of Q (ignored) [count]
  double seconds = 0.0;              ///< wall time [s]
};

/// S = P (-) Q (paper eq. 1) as indices into `p`.
DifferenceResult difference(const PointCloud& p, const PointCloud& q,
                            const DifferenceParams& params);

/// S = { p in P : ||p - q|| > t(p) for all q in Q } with t(p) = max(d, c * |p - origin|^2): the
/// difference with a threshold that grows with the square of the range from the sensor at
/// `origin`, as the axial depth noise of an RGB-D camera does (Khoshelham and Elberink 2012;
/// Nguyen, Izadi, Lovell 2012: sigma(z) ~ z^2). Two noisy samplings of a wall 4 m away are
/// centimetres apart in depth, so at a fixed 1 cm they differ everywhere (issue 4 accuracy
/// bench). d = params.distance, c = `range_coefficient` [1/m]; c <= 0 is difference(). Same
/// arithmetic as difference() (float squared distance against t^2 in double), exact per point.
DifferenceResult difference_range_scaled(const PointCloud& p, const PointCloud& q,
                                         const DifferenceParams& params, double range_coefficient,
                                         const Eigen::Vector3f& origin);

/// The points of S with their channels (empty when the difference failed; check the result).
PointCloud difference_cloud(const PointCloud& p, const PointCloud& q,
                            const DifferenceParams& params, DifferenceResult* result = nullptr);

}  // namespace metaroom
