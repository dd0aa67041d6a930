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
