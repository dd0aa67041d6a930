#pragma once
// The meta-room (paper IV) and its update: ONE function, update_metaroom(), that reads like the
// paper. Initialise with the first observation (IV-A: it becomes the meta-room, and the room's
// bounding primitives are found once and kept); then for every new observation (IV-B,
// Algorithm 1, IV-C):
//   register  -> difference both ways -> cluster both -> occlusion check -> apply toRemove/toAdd
//   -> sliding window re-add -> dynamic clusters of observation (-) updated meta-room.
// A failed registration leaves the meta-room untouched and says why.
//
// Threading: a MetaRoom is plain data; update_metaroom() mutates it and must not run
// concurrently with anything else touching the same MetaRoom (the daemon serialises per room).

#include "core/cloud.hpp"
#include "core/dynamic_clusters.hpp"
#include "core/observation.hpp"
#include "core/occlusion.hpp"
#include "core/params.hpp"
#include "core/registration.hpp"
#include "core/room_bounds.hpp"
#include "core/sliding_window.hpp"
#include "core/surface.hpp"

#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <unordered_map>
#include <vector>

namespace metaroom {

/// OcclusionParams::shell_layer_voxel: shell samples kept apart from the core, one per cube of a
/// fixed map-frame grid; a cube's sample is published once enough observations saw the cube.
struct ShellLayer {
  PointCloud points;                ///< published: cubes seen by enough observations
  PointCloud candidates;            ///< one sample per cube seen so far (the first)
  std::vector<std::uint32_t> seen;  ///< per candidate: observations with a sample in it
  std::vector<std::uint64_t> last;  ///< per candidate: meta-room version that last counted it
  std::vector<char> entered;        ///< per candidate: its sample is in `points`
  std::unordered_map<std::uint64_t, std::size_t> cube;  ///< cube key -> candidate index
  /// OcclusionParams::shell_layer_view_cell: per cell of that side, the observations with a
  /// shell sample in it and the version that last counted it. Not stored by the daemon: after a
  /// restart the counts start again (a share over fewer views: a few more cubes enter).
  struct Views {
    std::uint32_t observations = 0;
    std::uint64_t last = 0;
  };
  std::unordered_map<std::uint64_t, Views> views;
};

/// OcclusionParams::surface_fill_min_observations / surface_fill_min_fraction: what the
/// observations so far said about each spot of the surface, on fixed map-frame grids (the same
/// for every order of the observations). Not stored by the daemon: after a restart the counts
/// start again, which only delays the gaps' fill.
struct FillEvidence {
  struct Count {
    std::uint32_t observations = 0;  ///< observations counted here
    std::uint64_t last = 0;          ///< meta-room version that last counted it
  };
  std::unordered_map<std::uint64_t, Count> gap;   ///< cube (side surface_fill) -> gap samples
  std::unordered_map<std::uint64_t, Count> seen;  ///< cell (side surface_radius) -> shell samples
};

struct MetaRoom {
  bool initialised = false;
  PointCloud cloud;           ///< the static structure, meta-room (= map) frame
  RoomBounds bounds;          ///< found at initialisation (paper IV-A)
  std::uint64_t version = 0;  ///< 1 after initialisation, +1 per applied update
  /// The last observations registered into the meta-room frame and cropped, oldest first: the
  /// sliding window of paper IV-C (at most SlidingWindowParams::window kept). With
  /// SlidingWindowParams::stamp_order the newest by stamp, in stamp order, and the observation
  /// merged last at the end whatever its stamp (the daemon stores that one from here).
  std::deque<PointCloud> history;
  /// Per `history` entry: its observation's stamp [ns since the Unix epoch, UTC]. With
  /// SlidingWindowParams::stamp_order the entries before the last are in stamp order (the last is
  /// the observation merged last); when this does not match `history` in length no entry counts as
  /// newer than an observation.
  std::deque<std::int64_t> history_stamp_ns;
  /// What the occlusion rule removed (things that left their place), newest last: the sliding
  /// window adds no candidate that matches one (docs/metaroom.md "Movers").
  std::vector<Mover> movers;
  /// Where dynamic clusters were seen arriving (an earlier view of the window saw free space
  /// there), any size or shape, one per shape and place, newest last (at most
  /// SlidingWindowParams::mover_memory): change evidence for
  /// DynamicClusterParams::need_change_evidence only (a cup that arrived, then stands still).
  /// Filled only with that flag on; not persisted (a restarted daemon keeps fewer clusters).
  /// Also the window candidates a later view found only part of (min_share_after_whole).
  std::vector<Mover> arrivals;
  /// Shell samples apart from `cloud` (registration's target stays `cloud`); empty when off.
  ShellLayer shell_layer;
  FillEvidence fill_evidence;  ///< empty unless the fill needs evidence
};

/// The meta-room as published and stored: the core `cloud` plus the shell layer's points; with
/// `publish.surface_radius` > 0, every one of them moved onto the PCA plane of its neighbourhood
/// in that cloud (project_onto_local_planes, planes fitted to the cloud as it is: the same for
/// any order of the points). The update and its registration never see it: they keep the core.
/// `result`, when given, gets the projection's counts (ok with nothing moved when off).
PointCloud published_cloud(const MetaRoom& room, const PublishParams& publish,
                           SurfaceProjectionResult* result = nullptr);

/// One publication as published_cloud_incremental() keeps it for the next: what was projected
/// (core + shell layer positions) and where each point was published. Positions only.
struct Publication {
  std::uint64_t version = 0;               ///< the meta-room version published (0: none yet)
  PublishParams publish;                   ///< published with these
  std::vector<Eigen::Vector3f> raw;        ///< core + shell layer, as projected
  std::vector<Eigen::Vector3f> published;  ///< per raw point: where it was published
};

/// published_cloud(room, publish, result), the same cloud bit for bit, computed from `last` (the
/// previous publication of this room, or an empty one) with PublishParams::incremental: only the
/// points within surface_radius of a core or layer point added or removed since are fitted again
/// (project_onto_local_planes_incremental). `last` is then replaced by this publication (cleared
/// when surface_radius is 0). The full path runs (result->incremental false, result->note why)
/// for the first publication, another room's or params' `last`, or too many changes.
PointCloud published_cloud_incremental(const MetaRoom& room, const PublishParams& publish,
                                       Publication& last,
                                       SurfaceProjectionResult* result = nullptr);

/// Rebuilds a shell layer from what the daemon's store keeps of it: each cube's sample, its
/// observation count and whether it is published (`voxel` = OcclusionParams::shell_layer_voxel).
/// Returns false (and leaves `layer` empty) when the three do not match or voxel is not > 0.
bool restore_shell_layer(ShellLayer& layer, PointCloud candidates, std::vector<std::uint32_t> seen,
                         const std::vector<std::uint8_t>& entered, double voxel);

/// The fill's evidence rule (OcclusionParams::surface_fill_min_observations, _min_fraction) for
/// one update, meta-room version `version`: counts this observation's shell samples `seen` (any
/// position near the surface) into the cells of side `cell` and its gap samples `gaps` (already
/// on the surface, each with no meta-room point within the fill spacing) into the cubes of side
/// `cube`, each cell and cube at most once per version, and returns one flag per gap sample: 1
/// when its cube now holds gap samples of at least `min_observations` observations and of at
/// least `min_fraction` of the observations that put a shell sample into its cell.
std::vector<char> admit_fill_samples(FillEvidence& evidence, const PointCloud& seen,
                                     const PointCloud& gaps, double cube, double cell,
                                     int min_observations, double min_fraction,
                                     std::uint64_t version);

/// Wall time of each stage [s].
struct UpdateSeconds {
  double room_bounds = 0, crop = 0, registration = 0, difference = 0, clustering = 0, occlusion = 0,
         apply = 0, sliding_window = 0, dynamic_clusters = 0, total = 0;
  double surface = 0;  ///< projecting the added points onto their local planes (in total)
  /// The dynamic clusters' report after the update: colour splits, edges grown, pieces joined
  /// (in total) [s]
  double report = 0;
};

struct UpdateResult {
  bool ok = false;            ///< the observation was used (initialised or updated the meta-room)
  bool initialised = false;   ///< this observation initialised the meta-room
  std::string failure;        ///< why not ok; the meta-room is then untouched
  std::uint64_t version = 0;  ///< the meta-room version after this call

  RoomBoundsResult room_bounds;  ///< at initialisation only
  RegistrationResult registration;
  /// The shell polish (RegistrationParams::shell_refine_distance): converged when it was kept
  /// (then `registration.T_target_source` is its result); failure says why not. Empty (not
  /// converged, no failure) when it did not run.
  RegistrationResult shell_refine;

  std::size_t observation_points = 0;  ///< [count]
  std::size_t cropped_outside = 0;     ///< observation points outside the room bounds [count]
  std::size_t metaroom_points_before = 0, metaroom_points_after = 0;  ///< [count]
  std::size_t points_added = 0;    ///< occlusion adds + sliding-window adds (paper Fig. 10)
  std::size_t points_removed = 0;  ///< occlusion removals (paper Fig. 10)

  std::size_t s1_points = 0;                      ///< |meta-room (-) room| [count]
  std::size_t s2_points = 0;                      ///< |room (-) meta-room| [count]
  std::size_t c1_clusters = 0, c1_too_small = 0;  ///< clusters of S1 kept / dropped as noise
  std::size_t c2_clusters = 0, c2_too_small = 0;  ///< clusters of S2 kept / dropped as noise
  OcclusionResult occlusion;                      ///< every cluster's verdict and bin counts
  std::size_t points_removed_occlusion = 0, points_added_occlusion = 0;  ///< [count]
  SlidingWindowResult sliding_window;   ///< its to_add is moved into the meta-room (left empty)
  std::size_t points_added_window = 0;  ///< [count]
  std::size_t movers_remembered = 0;    ///< removed clusters remembered as movers [count]
  std::size_t movers_from_dynamic = 0;  ///< of those, dynamic clusters (mover_from_dynamic) [count]
  /// Of those, sightings of an arrival, no mover (mover_needs_seen_elsewhere: nothing of its
  /// shape was seen elsewhere before) [count]
  std::size_t sightings_arrived = 0;
  std::size_t occlusion_mover_rejected = 0;  ///< C2 additions undone: they match a mover [count]
  /// SlidingWindowParams::stamp_order, for an observation older than a window view: C1 removals
  /// undone (a newer view holds the content), C2 and window additions undone (a newer view saw
  /// free space through them), and the window views newer than it [count]
  std::size_t out_of_order_kept = 0, out_of_order_refused = 0, points_out_of_order_refused = 0;
  std::size_t newer_views = 0;
  /// C1 clusters removed on missing returns where one was due
  /// (OcclusionParams::no_return_seen_through) [count]
  std::size_t no_return_removed = 0;
  std::size_t points_added_structure = 0;  ///< holes in the room's shell filled [count]
  /// Occlusion and window additions left out as the shell's noise band
  /// (OcclusionParams::structure_band) [count]
  std::size_t points_shell_band = 0;
  /// Window clusters refused as the shell's band (OcclusionParams::window_band_share) and their
  /// points [count]
  std::size_t window_band_clusters = 0, points_window_band = 0;
  /// C2 clusters the occlusion rule did not add as the shell's band
  /// (OcclusionParams::occlusion_band_share) and their points [count]
  std::size_t occlusion_band_clusters = 0, points_occlusion_band = 0;
  /// Shell points the occlusion rule's removals kept (OcclusionParams::removal_keeps_shell)
  /// [count]
  std::size_t points_shell_kept = 0;
  /// Window clusters refused as band the shell layer holds (OcclusionParams::window_layer_band)
  /// and their points [count]
  std::size_t window_layer_band_clusters = 0, points_window_layer_band = 0;
  /// OcclusionParams::window_layer_band: every window cluster the rule judged, for diagnostics
  /// (bench/metaroom_accuracy --verbose).
  struct WindowBandCluster {
    std::size_t points = 0;
    std::uint32_t label = 0;  ///< the majority label (0 without labels)
    double range = 0.0;       ///< mean distance from this observation's sensor [m]
    double on_shell = 0.0;    ///< share within structure_distance of the shell [0,1]
    double band = 0.0;        ///< share on the shell with a core point within the band [0,1]
    double in_layer = 0.0;    ///< share with a published layer point within the distance [0,1]
    double band_layer = 0.0;  ///< share in the band, the layer and a seen spot: the rule's [0,1]
    double beyond = 0.0;      ///< share outside the nearest bounding plane (behind the wall) [0,1]
    bool refused = false;
  };
  std::vector<WindowBandCluster> window_band_trace;
  DynamicClustersResult dynamic;  ///< of observation (-) updated meta-room
  /// Shell samples added after the dynamic clusters (OcclusionParams::structure_densify) [count]
  std::size_t points_added_densify = 0;
  /// Shell-layer points published by this update (OcclusionParams::shell_layer_voxel) [count]
  std::size_t points_added_layer = 0;
  std::size_t layer_points_before = 0;  ///< shell-layer points before this update [count]
  /// The added points projected onto their local planes (OcclusionParams::surface_radius)
  SurfaceProjectionResult surface;
  /// Shell samples added into the surface's gaps (OcclusionParams::surface_fill) [count]
  std::size_t points_added_fill = 0;
  /// Furniture-face samples added into lateral holes of the faces (OcclusionParams::
  /// furniture_hole) [count]
  std::size_t points_added_furniture_hole = 0;
  /// of points_added: this view's patches coplanar with a held face beside them
  /// (OcclusionParams::coplanar_patch) [count]
  std::size_t points_added_coplanar_patch = 0;
  /// Gap samples not (yet) added: their cube lacks evidence (surface_fill_min_*) [count]
  std::size_t fill_gaps_held = 0;
  UpdateSeconds seconds;
};

/// Initialises `room` from `observation` or updates it. `T_map_observation_guess` is the prior
/// for the registration (identity when the observation is already in the map frame).
UpdateResult update_metaroom(
    MetaRoom& room, const Observation& observation, const CoreParams& params,
    const Eigen::Isometry3d& T_map_observation_guess = Eigen::Isometry3d::Identity());

}  // namespace metaroom
