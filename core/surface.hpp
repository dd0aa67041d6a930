#pragma once
// A denoised surface for the points the meta-room update adds (OcclusionParams::surface_radius):
// each point is projected onto the PCA plane of its neighbourhood, so that a far wall's 1-2 cm
// band of depth noise (5-7 mm per sample at 3-5 m) becomes a sheet at about the true offset,
// whatever observation supplied its samples (paper Table I: two orders' meta-rooms otherwise
// differ by two samplings of that band at 1 cm; BENCHMARKS.md issue 4, sessions 4-6).
// Edges and corners (a non-planar neighbourhood) and sparse neighbourhoods are left alone.

#include "core/cloud.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

struct SurfaceProjectionParams {
  double radius = 0.04;         ///< neighbourhood radius of the plane fit [m]
  double max_curvature = 0.08;  ///< lambda_min / (sum of lambdas) above which it is an edge [0,1/3]
  int min_neighbours = 10;      ///< fewer neighbours (the point included): left alone [count]
  double max_shift = 0.02;      ///< a point farther than this from its plane is left alone [m]
};

struct SurfaceProjectionResult {
  bool ok = false;
  std::string failure;
  std::size_t projected = 0;  ///< points moved onto their plane [count]
  std::size_t edge = 0;       ///< left alone: neighbourhood not planar [count]
  std::size_t sparse = 0;     ///< left alone: fewer than min_neighbours [count]
  std::size_t far = 0;        ///< left alone: farther than max_shift from the plane [count]
  double mean_shift = 0.0;    ///< mean |move| of the projected points [m]
  /// project_onto_local_planes_incremental() only: the previous projection was reused where
  /// nothing within the radius changed (false: every point was fitted, `note` says why).
  bool incremental = false;
  std::size_t changed = 0;      ///< points added or removed since the previous cloud [count]
  std::size_t reprojected = 0;  ///< points fitted again (a change within the radius) [count]
  std::size_t reused = 0;       ///< points given their previous projected position [count]
  std::string note;             ///< why the full path ran (empty: incremental)
};

/// Moves `cloud.xyz[i]` for every i in `which` onto the PCA plane of the points of `reference`
/// within `radius` of it (the plane through their centroid, normal = least eigenvector). All
/// planes are fitted to `reference` as given, so the result does not depend on the order of
/// `which`. `reference` may be `cloud` itself (every move is applied after every plane is
/// fitted), so a cloud can be denoised in place without a copy. When
/// `projected` is given it gets one flag per cloud point: 1 where the point was moved.
SurfaceProjectionResult project_onto_local_planes(const PointCloud& reference, PointCloud& cloud,
                                                  const std::vector<std::size_t>& which,
                                                  const SurfaceProjectionParams& params,
                                                  std::vector<char>* projected = nullptr);

/// project_onto_local_planes(cloud, cloud, every point, params) of `cloud`, computed from a
/// previous cloud `previous` (positions) and its projection `previous_projected` (the same call
/// with the same params): a point's projection depends only on itself and the points within
/// `radius` of it (their positions, not their order: the planes' moments are summed in a fixed
/// order of position), so a point whose position was in `previous` and within `radius` of which
/// no point was added or removed (positions matched as a multiset, bit for bit) takes its
/// previous projected position; only the others are fitted again, to the points around them.
/// The result equals the full projection bit for bit. Falls back to the full projection (and
/// says why in `note`) when there is no previous projection or more than
/// `max_changed_fraction` of the points changed. `projected`, `edge`, `sparse`, `far` and
/// `mean_shift` then count the fitted points, and `projected` also the reused points whose
/// previous projection moved them.
SurfaceProjectionResult project_onto_local_planes_incremental(
    const std::vector<Eigen::Vector3f>& previous,
    const std::vector<Eigen::Vector3f>& previous_projected, PointCloud& cloud,
    const SurfaceProjectionParams& params, double max_changed_fraction = 0.5);

/// Points every `step` along the segment between each sample of `cloud` (one view's samples on
/// the surface) and each of its `max_pairs` nearest other samples between 1.5 `step` and `length`
/// away, endpoints excluded, one per cube of side `step` (a fixed grid; the first generated,
/// samples in index order). Two samples of one view on one plane a few cm apart (the far floor
/// at a grazing angle: 4-5 cm between rows at 4 m) saw the surface between them, so the points
/// between are surface too; this is what lets one view fill a sparse spot at once instead of
/// a few samples per view (BENCHMARKS.md issue 4, session 9 (cons)). Channels are the first
/// endpoint's.
PointCloud bridge_samples(const PointCloud& cloud, double length, double step, int max_pairs);

}  // namespace metaroom
