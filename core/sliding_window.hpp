#pragma once
// Stage 7: the sliding-window analyser (paper IV-C). Static clusters left out of the meta-room
// (new furniture, or parts lost to a misalignment) show up again and again in the differences
// observation (-) meta-room. Over the last N observations (the window, newest last):
//   1. D_i = O_i (-) M for each window observation, clustered; clusters below min_points ignored;
//   2. each cluster of the NEWEST difference is a candidate; in every older D_j it is supported
//      when some cluster's centroid lies within centroid_distance (nanoflann kd-tree on D_j's
//      centroids) AND its VFH (core/vfh.hpp) is within max_vfh_distance;
//      or (min_overlap > 0) when at least min_overlap of the smaller cluster's points lie within
//      centroid_distance of the other's: the same surface seen from another viewpoint (the
//      centroid and the VFH of a large cluster move with what is visible); with
//      min_candidate_overlap > 0 that overlap must also cover at least that share of the
//      candidate's own points (a small older patch does not support a whole slipped wall);
//   2b. Whole, then part (SlidingWindowParams::min_share_after_whole): for an object-sized
//      candidate (off the shell, at most mover_max_extent across, not planar), after a view that
//      matched it by centroid + VFH and covers at least that share of its points, a later view
//      covering less does not support it (the rest left: a person gone from the chair);
//   3. a candidate seen in at least ceil(min_fraction * window) observations (itself included)
//      is added to the meta-room (its points from the newest observation).
// The count is against the configured window N, not the history held so far: early on, when
// fewer than that many observations exist, nothing is added yet.
//   4. Movers: a candidate that reaches the support but matches a remembered mover (a cluster
//      the occlusion rule removed earlier: something that left its place) is NOT added. IV-C
//      cannot tell a chair that stood still for 3 observations from a new cupboard; a thing that
//      has moved before is dynamic (issue 4), a new cupboard never moved, so it is still added.
//      Match (matches_any_mover): the candidate is not planar (or a small plane within the
//      mover's footprint), its top (z up) is within mover_tolerance of the
//      mover's and its horizontal extent is at most the mover's + mover_tolerance (a view of it
//      may be partial); anywhere in the room, because movers move. With a seen_empty test
//      (SlidingWindowParams::mover_needs_seen_empty) only where its place was seen empty: a
//      mover of its shape remembered there, or an earlier observation saw free space through
//      it; a candidate whose place was never seen empty has always been there and is added.
//   4b. Part of a mover here (SlidingWindowParams::mover_part_here, with `standing`): a candidate
//      that fits in a mover seen standing at its place within the window (top not above it, not
//      wider, within its footprint; a plane only standing on the floor) is a partial view of it
//      and is NOT added.
//   4c. A mover arrived here (SlidingWindowParams::mover_arrived_here, with `arrivals`): a
//      candidate (off the shell; a plane at most mover_planar_extent long) that fits in
//      something of a moved mover's shape seen arriving at its place (MetaRoom::arrivals: a
//      dynamic cluster where an earlier view saw free space) is NOT added: the arrival is rule
//      4's "seen empty", remembered beyond the window. With mover_arrival_seen_before only the
//      arrivals first seen no later than the oldest view that found the candidate, not wholly
//      above it: a part seen before something arrived there, or below it, is not what arrived.
//   5. Came and went (SlidingWindowParams::refuse_came_and_went, with a seen_through test): a
//      candidate is refused when a window observation after its first supporting one does not
//      support it and saw free space through its points. IV-C's support counts sightings, not
//      their order: a chair that stood still in 3 of 5 observations reaches it as a new
//      cupboard does, but the cupboard, once arrived, is in every later view of its place.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/room_bounds.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

namespace metaroom {

/// What the occlusion rule removed from the meta-room: something that left its place (paper
/// IV-B). Kept in MetaRoom::movers (docs/metaroom.md "Movers").
struct Mover {
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< where it stood, meta-room frame [m]
  float z_max = 0.f;       ///< its top: 99th percentile of z (z is up) [m]
  float extent = 0.f;      ///< diagonal of its horizontal PCA rectangle (1st-99th percentiles) [m]
  std::size_t points = 0;  ///< [count]
  std::uint64_t version = 0;  ///< the meta-room version whose update removed it
  /// Remembered from a dynamic cluster standing there (mover_from_dynamic), not from a C1
  /// removal: it was seen as an object at that place.
  bool seen_standing = false;
  /// Evidence that it moved: a C1 removal (it left), or a dynamic cluster that matched a mover
  /// seen at another place before (SlidingWindowParams::mover_needs_seen_elsewhere). false: a
  /// sighting of something that arrived, which the movers rules ignore.
  bool moved = true;
  float z_min = 0.f;  ///< its bottom: 1st percentile of z [m] (rule 4c's mover_arrival_span)
  /// The first meta-room version it was seen at its place (remember_mover keeps the earliest of
  /// the entries it merges); 0: `version` (rule 4c's mover_arrival_seen_before)
  std::uint64_t since = 0;
};

/// The shape descriptor of a cluster (z is up). An empty cloud gives a zero mover.
Mover describe_mover(const PointCloud& cluster);

/// True when `candidate` may be the remembered `mover` seen again (rule 4 above; planarity is
/// checked by the caller).
bool matches_mover(const Mover& candidate, const Mover& mover, double tolerance);

/// True when the mover's footprint holds the candidate: their horizontal centroids are at most
/// half the mover's extent + tolerance apart.
bool within_footprint(const Mover& candidate, const Mover& mover, double tolerance);

/// Rule 4 for one cluster (its points without the room's shell): true when it matches a mover.
/// A planar cluster (more than mover_max_planar_fraction within mover_plane_distance of one
/// plane) is a surface, a wall or furniture face, and never matches, unless mover_planar_extent
/// > 0 and its longest side is at most that: then it matches a mover seen standing there
/// (seen_standing) whose footprint holds it: a cardboard box seen face-on where it stood before
/// is one plane too. (Not a C1 removal's footprint: office-week seed 2 removes a low shelf face
/// at obs 2 and 6, and that face must return.) With `planar_anywhere` such a small plane matches
/// a mover of its shape wherever it stood (the occlusion rule's additions, docs/metaroom.md).
bool matches_any_mover(const PointCloud& cluster, const std::vector<Mover>& movers,
                       const SlidingWindowParams& params, bool planar_anywhere = false);

/// Rule 4b (SlidingWindowParams::mover_part_here): true when `candidate` fits in one of
/// `standing`: its top at most `tolerance` above that mover's, its extent at most `tolerance`
/// more, and that mover's footprint holds it (within_footprint). A partial view of a thing has a
/// lower top than the whole of it, so rule 4's match on the top misses it.
bool part_of_mover_here(const Mover& candidate, const std::vector<Mover>& standing,
                        double tolerance);

/// SlidingWindowParams::mover_arrival_seen_before: the entries of `arrivals` first seen (since,
/// else version) at or before `first_seen`, the version of the oldest window view that found the
/// candidate: what arrived after it was seen there is not its arrival. All of them when
/// first_seen is 0 (no versions known).
std::vector<Mover> arrived_by(const std::vector<Mover>& arrivals, std::uint64_t first_seen);

/// Rule 4c (SlidingWindowParams::mover_arrived_here): true when `candidate` fits in one of
/// `arrivals` (top at most `tolerance` above it, at most `tolerance` wider, within its footprint)
/// whose shape is that of one of `movers` that moved (matches_mover): a view of something that
/// moves, at a place it was seen arriving. A partial view of a chair has a lower top than the
/// chair seen arriving whole; a desk's front below a laptop that arrived on it is wider. With
/// `span` (SlidingWindowParams::mover_arrival_span) it fits in height too: its bottom at most
/// `tolerance` below the arrival's (a desk's front under a laptop is not within the laptop).
bool arrived_mover_here(const Mover& candidate, const std::vector<Mover>& movers,
                        const std::vector<Mover>& arrivals, double tolerance, bool span = false);

/// Rule 4c for one candidate (SlidingWindowParams::mover_arrived_here): its points off the
/// room's shell (within `shell_distance` of it, with `bounds`; at least min_points: a floor patch
/// a chair uncovered is the room's) fit in something of a moved mover's shape that arrived at its
/// place (arrived_mover_here; with mover_arrival_object_sized only arrivals at least
/// mover_tolerance across and not wholly above it). A plane longer than mover_planar_extent is a
/// surface (a cupboard's face), never asked, as in rule 4; with mover_arrival_planes_standing,
/// nor an upright plane off the floor (a desk's rail). Also asked of horizontal planar dynamic
/// clusters (DynamicClusterParams::planar_top_in_arrival: a chair's seat seen from above).
bool arrival_of_a_mover(const PointCloud& points, const std::vector<Mover>& movers,
                        const std::vector<Mover>& arrivals, const SlidingWindowParams& params,
                        const RoomBounds* bounds, double shell_distance);

/// True when the cluster stands on the room's floor: its lowest points (1st percentile of z)
/// within `tolerance` of bounds.floor_z, as a chair's legs or a box are (not a desk's rail).
bool stands_on_floor(const PointCloud& cluster, const RoomBounds& bounds, double tolerance);

/// SlidingWindowParams::mover_refresh_standing: the newest entry of `movers` that moved, whose
/// shape `m` matches (matches_mover) and whose footprint holds it becomes the newest entry
/// again, with `version`; its shape and place are kept. False when there is none.
bool refresh_standing_mover(std::vector<Mover>& movers, const Mover& m, double tolerance,
                            std::uint64_t version);

/// Remembers `m` in `movers` (newest last, at most `memory` kept): an entry of the same shape
/// (each matches the other) is replaced, so one thing moving often holds one entry. With
/// `per_place`, only an entry whose footprint holds `m` is replaced: two bins keep two places.
void remember_mover(std::vector<Mover>& movers, const Mover& m, double tolerance, int memory,
                    bool per_place = false);

/// `cluster` without its points on the room's shell (within `d` of the floor, the ceiling or a
/// bounding wall): a mover's shape is the object's, not the object's plus the floor around it
/// (a bin that moved a little uncovers floor that joins its difference cluster). All of it when
/// nothing would remain or d <= 0.
PointCloud off_room_shell(const PointCloud& cluster, const RoomBounds& bounds, double d);

/// The views a candidate needs (paper IV-C): ceil(min_fraction * window), at least 1; counted
/// against the configured window, not the history held so far.
std::size_t window_support(const SlidingWindowParams& params);

struct SlidingWindowResult {
  bool ok = false;
  std::string failure;
  PointCloud to_add;                 ///< points of the accepted clusters
  std::size_t window_size = 0;       ///< observations looked at [count]
  std::size_t required_support = 0;  ///< observations a cluster must recur in [count]
  std::size_t candidates = 0;        ///< clusters of the newest difference [count]
  std::size_t centroid_matches = 0;  ///< (candidate, older obs) pairs with a near centroid
  std::size_t vfh_rejected = 0;      ///< of those, rejected because VFH differed [count]
  std::size_t overlap_matches = 0;   ///< pairs supported by surface overlap instead [count]
  /// (candidate, older cluster) pairs whose overlap held on the smaller side but covered less
  /// than min_candidate_overlap of the candidate [count]
  std::size_t overlap_guarded = 0;
  std::size_t added_clusters = 0;    ///< [count]
  std::size_t mover_rejected = 0;    ///< reached the support but match a remembered mover [count]
  std::size_t never_seen_empty = 0;  ///< matched a mover but added: place never seen empty [count]
  std::size_t came_and_went = 0;     ///< reached the support but were seen through later [count]
  std::size_t mover_part_rejected = 0;  ///< reached the support but fit in a mover here (4b)
  /// reached the support, but a moved mover's shape arrived at its place (4c) [count]
  std::size_t mover_arrival_rejected = 0;
  /// reached the support, but not once rule 2b dropped the views that found only part of it
  /// after an earlier view found it whole (SlidingWindowParams::min_share_after_whole) [count]
  std::size_t shrunk = 0;
  std::vector<Mover> shrunk_clusters;  ///< those candidates' shape descriptors
  std::vector<Mover> went;             ///< those clusters' shape descriptors (diagnostics)
  PointCloud went_points;              ///< ... and their points, in that order (diagnostics)
  /// With refuse_came_and_went, per added and per refused cluster (`added` then `went` order):
  /// one character per window observation, oldest first: S supports it, o saw through it,
  /// . neither (occluded, out of view, or its place seen present) (diagnostics)
  std::vector<std::string> added_pattern, went_pattern;
  std::vector<std::size_t> support;  ///< per candidate, observations it recurs in
  /// Per added, then per refused (mover, 4b, came and went) candidate that reached the support:
  /// one entry per window observation, oldest first, ' '-separated: "-" no support, "C<n>/<p>"
  /// or "O<n>/<p>" supported by centroid + VFH or by overlap from a cluster of n points lying on
  /// p % of the candidate's own points, "self" the candidate (diagnostics)
  std::vector<std::string> added_support, refused_support;
  std::vector<Mover> added;  ///< the added clusters' shape descriptors (diagnostics)
  double seconds = 0.0;      ///< [s]
};

/// `window`: the last observations registered into the meta-room frame, oldest first (only the
/// last params.window are used). `metaroom`: the meta-room after this update's occlusion step.
/// With `bounds`, candidates are compared with the movers without their points within
/// `shell_distance` of the room's shell (off_room_shell). With `seen_empty`, a candidate that
/// matches a mover is refused only when seen_empty(its points) is true (its place was seen
/// empty: SlidingWindowParams::mover_needs_seen_empty). With `seen_through` and
/// params.refuse_came_and_went, rule 5: seen_through(points, j) is true when window[j] saw free
/// space through the points. With params.mover_part_here, rule 4b against `standing` (the
/// movers seen standing within the window; the caller picks them). With
/// params.mover_arrived_here, rule 4c against `arrivals` (MetaRoom::arrivals). `version`: the
/// meta-room version of the newest window observation (window[k] is version - (n - 1 - k): one
/// version per update), which params.mover_arrival_seen_before compares with the arrivals'; 0:
/// unknown, every arrival asked.
SlidingWindowResult analyse_sliding_window(
    const std::deque<PointCloud>& window, const PointCloud& metaroom,
    const DifferenceParams& difference, const ClusteringParams& clustering,
    const SlidingWindowParams& params, const std::vector<Mover>& movers = {},
    const RoomBounds* bounds = nullptr, double shell_distance = 0.0,
    const std::function<bool(const PointCloud&)>& seen_empty = {},
    const std::function<bool(const PointCloud&, std::size_t)>& seen_through = {},
    const std::vector<Mover>& standing = {}, const std::vector<Mover>& arrivals = {},
    std::uint64_t version = 0);

/// Rule 2b for one candidate (SlidingWindowParams::min_share_after_whole): `supported[k]` tells
/// whether window observation k supports it (the last is the candidate's own), `share[k]` how
/// much of the candidate's points recur in that observation's clusters, `same_cluster[k]` whether
/// it matched by IV-C's own test (centroid + VFH: that view saw this very cluster). After such a
/// view with share >= min_share (the candidate seen whole), a supporting view with share <
/// min_share no longer supports it (its entry becomes false): it found only part of what was
/// there, so the rest left. Overlap views alone never make a view whole: they are partial views
/// by nature (a shelf's compartment seen 58 %, then 30 %, then whole, is revealed, not leaving).
/// Views before the whole view are kept: a surface revealed as the robot moves grows from view
/// to view. Returns how many were dropped; 0 and no change when min_share <= 0.
std::size_t support_after_whole(std::vector<bool>& supported, const std::vector<double>& share,
                                const std::vector<bool>& same_cluster, double min_share);

/// Rule 5 for one candidate: `supported[k]` tells whether window observation `first + k` (the
/// last one is the candidate's own) supports it. True when an observation after the first
/// supporting one does not support it and seen_through(points, first + k) is true: it came and
/// went. Observations before its first sighting are its arrival and are not asked.
bool came_and_went(const PointCloud& points, const std::vector<bool>& supported, std::size_t first,
                   const std::function<bool(const PointCloud&, std::size_t)>& seen_through);

}  // namespace metaroom
