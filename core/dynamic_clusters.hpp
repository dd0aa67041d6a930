#pragma once
// Stage 8: dynamic clusters = observation (-) updated meta-room, clustered (3 cm, as the
// reference), with tiny and huge clusters, far clusters (centroid over max_range, 4.5 m, from the
// sensor) and planar ones (more than 90 % RANSAC plane inliers at 2 cm) rejected when they are wall
// or floor slivers: larger than planar_keep_extent, or (when the room bounds are given) within
// planar_bound_distance of the floor, the ceiling or a bounding wall. A small planar cluster
// inside the room that is a patch (second box side >= planar_min_width) and not horizontal (a
// screen) is kept; with planar_mover_keep and `movers`, such a patch may also touch the floor
// when its shape matches a remembered mover (a box seen face-on, Mover / matches_mover with
// `mover_tolerance`). Without the bounds every planar cluster is rejected.
// Each cluster carries its points, centroid, PCA-oriented box and point count.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/occlusion.hpp"
#include "core/oriented_box.hpp"
#include "core/params.hpp"
#include "core/room_bounds.hpp"
#include "core/sliding_window.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <deque>
#include <functional>
#include <string>
#include <vector>

namespace metaroom {

struct DynamicCluster {
  PointCloud points;                                   ///< the cluster's points with their channels
  std::vector<std::size_t> indices;                    ///< indices into the observation
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< [m]
  OrientedBox box;
  std::size_t point_count = 0;   ///< [count]
  double range = 0.0;            ///< centroid distance from the sensor origin [m]
  double planar_fraction = 0.0;  ///< share of RANSAC plane inliers [0,1]
  /// Change evidence from the room's earlier observations (update_metaroom fills these; -1: no
  /// earlier observation judged it). free_before: the best share of free bins among the bins an
  /// earlier view could judge (free + present), the seen_free_before test; present_before: the
  /// best share of bins an earlier view saw the cluster's surface in, among the bins it could see
  /// (free + present + occluded; bins with no return are no evidence).
  double free_before = -1.0;     ///< [0,1]
  double present_before = -1.0;  ///< [0,1]
  bool mover_here = false;  ///< a remembered mover or arrival whose footprint holds it (any shape)
  /// A horizontal planar patch kept only if an earlier view saw free space there
  /// (DynamicClusterParams::planar_top_needs_free; update_metaroom decides)
  bool needs_free_before = false;
  /// A horizontal planar patch kept through planar_top_needs_free (needs_free_before) or
  /// planar_top_in_arrival (it fits in an arrival there)
  bool horizontal_top = false;
};

struct DynamicClustersResult {
  bool ok = false;
  std::string failure;
  std::vector<DynamicCluster> clusters;  ///< largest first
  std::size_t difference_points = 0;     ///< |observation (-) meta-room| [count]
  std::size_t components = 0;            ///< components before any rejection [count]
  std::size_t too_small = 0;             ///< [count]
  /// Under the size gate on the difference alone, through it with their near-surface part
  /// (DynamicClusterParams::gate_near_distance; before the other tests) [count]
  std::size_t near_gated = 0;
  /// Under the size gate, through it as standing off the meta-room
  /// (DynamicClusterParams::protruding_gate_fraction; before the other tests) [count]
  std::size_t protruding_gated = 0;
  std::size_t too_large = 0;    ///< [count]
  std::size_t too_far = 0;      ///< centroid beyond max_range [count]
  std::size_t planar = 0;       ///< planar slivers rejected [count]
  std::size_t planar_kept = 0;  ///< planar but small and off the bounds: kept [count]
  /// Objects standing on rejected slivers, kept as clusters of their own
  /// (DynamicClusterParams::objects_on_slivers) [count]
  std::size_t sliver_objects = 0;
  /// Dropped by DynamicClusterParams::need_change_evidence: seen there before, never seen free,
  /// no mover of its shape there (update_metaroom) [count]
  std::size_t unchanged = 0;
  /// Horizontal planar patches dropped by planar_top_needs_free: no earlier view saw free space
  /// there (update_metaroom) [count]
  std::size_t planar_top_unconfirmed = 0;
  /// Clusters split where two colours meet (split_by_colour), and the parts they gave [count]
  std::size_t colour_split = 0, colour_parts = 0;
  std::size_t colour_parts_planar = 0;  ///< parts in the room's shell, dropped [count]
  /// Observation points the clusters took at their edges (grow_into_edges) [count]
  std::size_t edge_points = 0;
  /// The components the size gate or the planar test refused, each as indices into the
  /// observation (a sliver without the objects_on_slivers parts it carried); recorded only with
  /// DynamicClusterParams::piece_join_distance > 0, for join_pieces
  std::vector<std::vector<std::size_t>> refused;
  /// Refused components that joined a cluster (join_pieces), and their points [count]
  std::size_t pieces_joined = 0, piece_points = 0;
  double seconds_difference = 0.0, seconds_clustering = 0.0, seconds_filter = 0.0;  ///< [s]
};

/// Dynamic clusters of `observation` against `metaroom` (same frame); distances are measured
/// from observation.sensor_origin. `full_density_range` [m]: beyond it the size gate falls as
/// min_points (full_density_range / r)^2 (with params.range_scaled_min_points; 0: min_points
/// at every range; full_density_range() gives it for an observation's camera). `arrived_top`
/// (DynamicClusterParams::planar_top_in_arrival): true when a horizontal planar patch's points
/// fit in something seen arriving there (update_metaroom: rule 4c's arrival_of_a_mover); such a
/// patch is kept, the others are judged as without the key (empty: none is).
DynamicClustersResult extract_dynamic_clusters(
    const PointCloud& observation, const PointCloud& metaroom, const DifferenceParams& difference,
    const DynamicClusterParams& params, const RoomBounds* bounds = nullptr,
    const std::vector<Mover>* movers = nullptr, double mover_tolerance = 0.1,
    double full_density_range = 0.0,
    const std::function<bool(const PointCloud&)>& arrived_top = {});

/// DynamicClusterParams::colour_split_distance: each cluster of `result` that holds two parts of
/// distinct chromaticity (each at least min_points) is replaced by its parts, each with its own
/// centroid, box, range (from `origin`), planar fraction and the parent's change evidence. A part
/// that alone is a planar sliver (more planar than max_planar_fraction and not a small patch
/// inside `bounds`, as extract_dynamic_clusters judges a component) is dropped when it lies in
/// the room's shell (max_planar_fraction of its points within planar_bound_distance of the
/// floor, ceiling or a wall); otherwise it joins the part most of its points are nearest to when
/// smaller than that part, and stays a part of its own when larger; with one part left and
/// nothing dropped the cluster stays whole. Without colours, or with the distance 0, nothing
/// changes.
/// With colour_split_history_share, the parts are then re-joined where their history agrees
/// (join_parts_of_one_history; `earlier`: the window's earlier views, each around its own
/// sensor origin, and `unexplained` the same views' returns the meta-room does not explain,
/// unexplained_views; `present_margin` [m] as need_change_evidence's; no views: every part
/// re-joined).
void split_by_colour(DynamicClustersResult& result, const DynamicClusterParams& params,
                     const Eigen::Vector3f& origin, const RoomBounds* bounds = nullptr,
                     const std::vector<SphericalRangeImage>* earlier = nullptr,
                     const std::vector<SphericalRangeImage>* unexplained = nullptr,
                     double present_margin = 0.02);

/// DynamicClusterParams::edge_grow_distance: each cluster of `result` (its indices into
/// `observation`) takes the observation's points outside every cluster, within
/// edge_grow_distance of it and within the difference's range-scaled distance (`difference`,
/// params.range_coefficient, from observation.sensor_origin) of `metaroom`, whose distance to
/// the PCA plane of the cluster's own points within edge_grow_distance + params.tolerance, in
/// that fit's RMS spread, is smaller than their distance to the plane of the meta-room's points
/// within params.tolerance, in that one's (each spread clamped to [0.1 mm, sigma], sigma the
/// depth noise t / (3 sqrt 2) at the point's difference distance t), at most two of the
/// cluster's spreads, where the cluster's fit spreads at most 2 sigma (at least 3 points each;
/// a point near two clusters goes to the nearer's). Every point is judged against the clusters as
/// they were (no chaining: the result does not depend on the clusters' order). Centroid, box, range
/// and planar fraction are recomputed; result.edge_points counts the points taken.
void grow_into_edges(DynamicClustersResult& result, const PointCloud& observation,
                     const PointCloud& metaroom, const DifferenceParams& difference,
                     const DynamicClusterParams& params);

/// DynamicClusterParams::piece_join_distance: each refused component of `result`
/// (result.refused) whose nearest point lies within piece_join_distance of a cluster joins the
/// nearest such cluster, unless it lies along `metaroom` (along_metaroom_surface: a sliver of a
/// surface the meta-room holds); a cluster whose pieces hold more than half as many points as
/// it takes none (it is the small thing beside them). Judged against the clusters as they are (no
/// chaining). Centroid, box, range (from observation.sensor_origin) and
/// planar fraction are recomputed; result.pieces_joined and piece_points count what joined.
void join_pieces(DynamicClustersResult& result, const PointCloud& observation,
                 const PointCloud& metaroom, const DynamicClusterParams& params);

/// Whether `piece` lies along a surface of `metaroom`: more than half of its points within
/// `reach` of it. A wall or desk-top sliver re-seen a little off lies all along the surface
/// (office-week at 640: 97-100 % of such pieces' points); a piece standing free (a chair's
/// leg, its back seen edge-on) touches the floor with its foot only (0-35 %). reach 0: no
/// piece does.
bool along_metaroom_surface(const PointCloud& piece, const PointCloud& metaroom, double reach);

/// For colour_split_history_share: range images (each around its view's sensor origin, bins of
/// `angular_bin` [rad]) of the first `count` of `views`' returns near `result`'s clusters
/// (within `margin` [m] of a cluster's axis-aligned box) that are evidence of something there
/// then: those `metaroom` does not explain (each view's own difference, range-scaled as
/// extract_dynamic_clusters, would keep them: a chair that stood there), and with
/// `furniture_bounds` also those it explains that lie off the room's shell (farther than
/// `shell_distance` [m] from the floor, ceiling and walls: the desk a laptop is now on). The
/// floor under a person's shoes is never such a return.
std::vector<SphericalRangeImage> unexplained_views(
    const std::deque<PointCloud>& views, std::size_t count, const PointCloud& metaroom,
    const DynamicClustersResult& result, const DifferenceParams& difference,
    const DynamicClusterParams& params, double angular_bin, double margin,
    const RoomBounds* furniture_bounds = nullptr, double shell_distance = 0.0);

/// DynamicClusterParams::colour_split_history_share: what each earlier view saw of one part
/// `points` (`earlier[v]` all its returns, `unexplained[v]` those the meta-room does not
/// explain): +1 here before (at least `share` of the bins it could judge hold an unexplained
/// return at the part, within `margin` of it), -1 not here (at most 1 - share: it saw through
/// the part or a surface more than `margin` behind it), 0 no evidence (no bin judged: no
/// return, something nearer hid it, or the return there was the room's) or mixed [per view].
std::vector<int> history_of_part(const PointCloud& points,
                                 const std::vector<SphericalRangeImage>& earlier,
                                 const std::vector<SphericalRangeImage>& unexplained, double share,
                                 double margin);

/// The touching colour parts of one cluster (`parts`: indices into `cluster`, as split_by_colour
/// found them) re-joined into groups that arrived together: two parts are of different
/// histories when one earlier view saw one here and the other not (history_of_part); touching
/// parts (points within `tolerance`) are joined, those in most contact first, unless the join
/// would put two parts of different histories in one group. Groups, each the sorted indices of
/// its parts' points; parts that touch no part of their history stay groups of their own.
std::vector<std::vector<std::size_t>> join_parts_of_one_history(
    const PointCloud& cluster, const std::vector<std::vector<std::size_t>>& parts,
    const std::vector<SphericalRangeImage>& earlier,
    const std::vector<SphericalRangeImage>& unexplained, double tolerance, double share,
    double margin);

/// The range up to which a camera of `pixel_pitch` [rad] samples a surface at least as densely
/// as a voxel grid of `voxel_leaf` [m]: voxel_leaf / pixel_pitch (2.9 m for 1 cm at 320 px over
/// 58 deg, 5.8 m at 640 px) [m]; 0 when the pitch is unknown (<= 0) or the leaf is not > 0.
double full_density_range(double pixel_pitch, double voxel_leaf);

/// Share of `cloud`'s points within `distance` of its best RANSAC plane (deterministic seed).
double planar_fraction(const PointCloud& cloud, double distance);

/// Indices of `cloud`'s points within `distance` of its best RANSAC plane (the plane
/// planar_fraction measures; none for fewer than 3 points).
std::vector<int> plane_inliers(const PointCloud& cloud, double distance);

}  // namespace metaroom
