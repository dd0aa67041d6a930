#pragma once
// Stage 6: occlusion reasoning between the two difference cluster sets (paper Algorithm 1).
//
// The paper's pseudo-code tests occluded(c1, c2) for every pair and adds/removes inside the pair
// loop, which taken literally removes a cluster as soon as ONE c2 does not occlude it. We define
// the rule per cluster, on a spherical range image around the NEW observation's sensor origin o
// (bins of `angular_bin` in azimuth and polar angle: 720 x 360 at 0.5 deg, as the reference's
// 720 x 720 binning), with m = `range_margin`:
//
// C1 (meta-room (-) room; "should it be removed?"), tested against the WHOLE new observation R.
//   For each bin b the cluster occupies, with cmin(b)/cmax(b) its nearest/farthest point range
//   and rmin(b) the nearest return of R in b:
//     unobserved  R has no return in b                        -> no evidence, counts against
//     occluded    rmin(b) < cmin(b) - m (something in front)  -> no evidence, not counted
//     free        rmin(b) > cmax(b) + m: every ray of R in b passed beyond the cluster
//     present     otherwise (a surface at about the cluster's range: it may still be there)
//   REMOVE iff free > 0 and free >= min_free_fraction * (free + present + unobserved): most
//   directions not hidden behind something nearer show free space. Else keep. (Counting the
//   unobserved bins keeps a huge cluster from being dropped on the evidence of a few bins, as
//   happens with sparse laser scans; a cluster with only unobserved/occluded bins is
//   undecidable.)
//   (Testing against all of R, not just the room difference as the reference does, means free
//   space seen through a wall patch already in the meta-room counts too.)
//
// C2 (room (-) meta-room; "was it occluded before, should it be added?"), tested against S1,
//   the meta-room content the new observation no longer has. With c2min(b) the cluster's
//   nearest range and smin(b) the nearest S1 point in b:
//     undecided   no S1 point in b                            -> not counted
//     behind      c2min(b) > smin(b) + m: meta-room content stood in front of it
//     not behind  otherwise
//   ADD iff behind > 0 and behind >= min_free_fraction * (behind + not behind). Else keep out
//   (a new object in the open is for the sliding window to judge, paper IV-C).
//   Unknown directions (when the meta-room is given and unknown_fraction > 0): a C2 cluster not
//   added above is added when at least unknown_fraction of its bins hold NO meta-room point at
//   any range: surface seen for the first time where the meta-room knows nothing (dropouts,
//   views past furniture). An object standing in front of known content is not added.
//
// Undecidable clusters (no counted bins) keep the status quo: C1 stays, C2 stays out.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

/// Per-cluster bin tallies (see the rule above).
struct OcclusionBins {
  std::size_t free_or_behind = 0;  ///< C1: free bins; C2: behind bins
  std::size_t present = 0;         ///< C1: present bins; C2: not-behind bins
  std::size_t occluded = 0;        ///< C1 only: bins with something in front
  std::size_t unobserved = 0;      ///< C1: no return; C2: no S1 point
  std::size_t unknown = 0;         ///< C2 only: no meta-room point at all in the bin
};

struct OcclusionResult {
  bool ok = false;
  std::string failure;
  std::vector<char> remove;  ///< per C1 cluster: remove from the meta-room
  std::vector<char> add;     ///< per C2 cluster: add to the meta-room
  std::vector<OcclusionBins> c1_bins, c2_bins;
  std::size_t c1_removed = 0;            ///< [count]
  std::size_t c1_kept_present = 0;       ///< decidable, not enough free space seen [count]
  std::size_t c1_kept_undecidable = 0;   ///< no counted bin [count]
  std::size_t c2_added = 0;              ///< [count] (behind or unknown)
  std::size_t c2_added_unknown = 0;      ///< of those, added as unknown directions [count]
  std::size_t c2_kept_not_behind = 0;    ///< decidable, not behind meta-room content [count]
  std::size_t c2_kept_undecidable = 0;   ///< no counted bin [count]
  int azimuth_bins = 0, polar_bins = 0;  ///< the range image [count]
  double seconds = 0.0;                  ///< [s]
};

/// Decides which C1 clusters to remove and which C2 clusters to add.
/// `s1`: meta-room (-) room, `c1`: its clusters (indices into s1); `s2`, `c2` likewise for room
/// (-) meta-room; `room`: the whole new observation; `origin`: its sensor origin. All in the
/// meta-room frame.
OcclusionResult check_occlusions(const PointCloud& s1,
                                 const std::vector<std::vector<std::size_t>>& c1,
                                 const PointCloud& s2,
                                 const std::vector<std::vector<std::size_t>>& c2,
                                 const PointCloud& room, const Eigen::Vector3f& origin,
                                 const OcclusionParams& params,
                                 const PointCloud* metaroom = nullptr);

/// A spherical range image around an origin: the nearest range per bin (+inf when empty).
class SphericalRangeImage {
 public:
  SphericalRangeImage(const Eigen::Vector3f& origin, double angular_bin);
  /// Bin of `p` and its range from the origin; false for a point at the origin or non-finite.
  bool bin_of(const Eigen::Vector3f& p, std::uint32_t& bin, float& range) const;
  void insert(const PointCloud& cloud);
  float nearest(std::uint32_t bin) const { return nearest_[bin]; }
  int azimuth_bins() const { return n_az_; }
  int polar_bins() const { return n_pol_; }

 private:
  Eigen::Vector3f origin_;
  double bin_;
  int n_az_, n_pol_;
  std::vector<float> nearest_;
};

}  // namespace metaroom
