#pragma once
// Parameters of every core stage, one struct per stage, defaults from the meta-rooms paper
// (seeds/000, sections IV-V) unless a comment says why not. Units are in the doc comments.
// The daemon's TOML config maps onto these structs one to one (daemon/config.cpp, and
// config/metaroomd.toml documents each key): a field added here must be added there too,
// which tests/config_test.cpp checks.

#include <string>

namespace metaroom {

/// Stage 1: frames of a sweep -> one registered room observation (paper V).
struct ObservationParams {
  double voxel_leaf = 0.01;              ///< per-frame and merged voxel grid leaf [m]
  double min_range = 0.5;                ///< returns closer than this are dropped [m]
  double max_range = 4.5;                ///< returns farther than this are dropped [m]
  double icp_max_correspondence = 0.05;  ///< ICP correspondence distance for frame refinement [m]
  int icp_max_iterations = 30;           ///< ICP iterations per frame [count]
  double icp_max_translation = 0.10;     ///< larger corrections are implausible: keep the prior [m]
  double icp_max_rotation =
      0.0873;  ///< larger corrections are implausible: keep the prior [rad] (5 deg)
  double icp_max_fitness = 0.0004;  ///< mean squared residual above which ICP is rejected [m^2]
  double icp_voxel = 0.03;          ///< frame and merged clouds are downsampled to this for ICP [m]
  double icp_min_overlap = 0.3;     ///< share of frame points within icp_max_correspondence [0,1]
  int outlier_mean_k = 30;          ///< statistical outlier removal neighbours [count]
  double outlier_stddev = 1.0;      ///< statistical outlier removal threshold [sigma]
  /// build_observation's outlier removal measured in the camera's sample spacings at each
  /// point's range (remove_range_scaled_outliers: pitch 1 / sqrt(fx fy) of the first frame),
  /// removing a point only when it is also sparser than a surface at 85 deg incidence. Plain SOR
  /// (false) cuts its sigma tail although nothing is an outlier: 30-40 % of the far walls'
  /// returns at 3.5-4.5 m, a different part in every observation (seed 3's quiet updates over
  /// 1 %; BENCHMARKS.md issue 4, session 7/8 (conv)). observation_from_cloud has no camera
  /// model and keeps plain SOR. Off: with the session-9 dynamic-cluster defaults it meets more
  /// chronological targets, but in some random orders the meta-room then keeps the far walls'
  /// noisy returns 2-3 cm off the surface (seed 1: 14.91 % consistency against 4.22 %;
  /// BENCHMARKS.md issue 4, "Session 9 (lead)"). false: plain SOR
  bool outlier_range_scaled = false;
};

/// Stage 2: floor, ceiling and walls; a convex room polygon that crops outside points (paper IV-A).
struct RoomBoundsParams {
  double height_bin = 0.02;       ///< height histogram bin [m]
  double plane_distance = 0.03;   ///< RANSAC inlier distance for wall planes [m]
  int max_walls = 12;             ///< wall candidates extracted at most [count]
  int min_wall_points = 2000;     ///< a wall candidate needs this many inliers [count]
  double max_wall_tilt = 0.1745;  ///< walls are within this of vertical [rad] (10 deg)
  double crop_margin = 0.10;      ///< points this far beyond a bounding wall are still inside [m]
  double fallback_range = 4.5;    ///< horizontal range cut-off when walls are not found [m]
  /// After every update floor, ceiling and walls are refit to the meta-room's points within this
  /// of them (refine_room_bounds), so they do not depend on the first observation. Off: at 0.03
  /// seed 1's consistency 6.82 -> 5.96 %, seed 2's unchanged with a 42 mm registration slip
  /// (BENCHMARKS.md issue 4, session 4). 0: off [m]
  double refine_distance = 0.0;
};

/// Stage 3: registration of an observation to the meta-room (paper IV-B).
struct RegistrationParams {
  std::string method = "ndt";   ///< "ndt", "gicp" or "icp_plane"
  double source_voxel = 0.2;    ///< source downsampling before registration [m]
  double target_voxel = 0.05;   ///< target downsampling before registration and fitness [m]
  double ndt_resolution = 0.5;  ///< NDT cell size [m]
  double ndt_step = 0.1;        ///< NDT line-search step [m]
  double epsilon = 0.0001;      ///< NDT stops when a step moves less than this [m] (the reference's
                            ///< 0.01 stopped 1-8 cm short on office-week: BENCHMARKS.md issue 4)
  double icp_epsilon = 0.0001;       ///< ICP/GICP stop when a step moves less than this [m]
  int max_iterations = 100;          ///< iterations at most [count]
  double max_correspondence = 0.10;  ///< ICP/GICP correspondence distance [m]
  double max_fitness = 0.01;         ///< mean squared residual above which it failed [m^2]
  double max_translation = 0.5;      ///< larger corrections of the prior are rejected [m]
  double max_rotation = 0.35;        ///< larger corrections of the prior are rejected [rad]
  double min_inlier_fraction = 0.6;  ///< share of source points within max_correspondence [0,1]
  /// A result whose fitness is above this is re-tried from the guess shifted by retry_offset
  /// along +-x and +-y of the target frame, and the start whose result fits best is kept: NDT
  /// stopped 9 cm short of the truth in a local minimum, reported converged, at 17.6 cm^2 where
  /// good results fit at 3.5-8.8 cm^2 (BENCHMARKS.md issue 4, session 5). 0: off [m^2]
  double retry_fitness = 0.001;
  double retry_offset = 0.1;  ///< shift of the guess for each re-try [m]
  /// With NDT a fit above retry_fitness is also re-run coarse to fine: NDT at this cell size
  /// from the guess, then at ndt_resolution from its result, kept when it fits best. A guess
  /// off by more than about ndt_resolution is out of NDT's reach: room_scan2's guess, 0.68 m off,
  /// stayed 0.63 m off at 0.5 m cells (BENCHMARKS.md issue 4, session 6 (real)). 0: off [m]
  double ndt_coarse_resolution = 1.0;
  /// After the method and its re-tries, point-to-plane ICP (pairs within this) runs from the
  /// result and is kept when it converged less than this far from it: NDT's 0.5 m cells stop
  /// a few mm to cm short under retry_fitness (random orders at 640x480: 7 of 120 updates
  /// 5-8 mm off on seed 2, one 21.5 mm on seed 3; BENCHMARKS.md issue 4, session 12 (cons)),
  /// and point-to-plane pairs pull each plane of the observation onto its own (the fitness
  /// gate cannot rank poses a few mm apart: docs/observation.md). On since session 12: it fixes
  /// seed 3's slip and changes no other figure on seeds 1-2 (BENCHMARKS.md). 0: off [m]
  double refine_correspondence = 0.05;
  /// The polish is kept only when it moves the result at least this far: a smaller move cannot
  /// take a surface across the 1 cm difference threshold (eq. 1), and at 640x480 every such
  /// polish only re-sampled the walls (consistency 1.35 -> 1.39 %, 2.74 -> 2.85 % on seeds 1 and
  /// 2), while the one it should fix is a 21.5 mm slip (seed 3). 0: keep every polish [m]
  double refine_min_correction = 0.01;
  /// After the method and the polish, point-to-plane ICP on the room's shell alone: the
  /// observation's and the meta-room's points within this of the floor, the ceiling or a
  /// bounding wall (at the pose found; pairs within refine_correspondence, the observation at
  /// shell_refine_voxel and the meta-room at target_voxel, its normals its planes'). Furniture
  /// moves between the views (a desk moved, a cupboard came) and pulls a fit over every point a few
  /// mm off; the shell does not move. Runs only when the observation's shell holds the floor and
  /// two walls that are not parallel (at least shell_refine_min_points each), so that it fixes
  /// every degree of freedom; kept when it converged within refine_correspondence of the result
  /// (update_metaroom). 0: off; on since session 21 (docs/observation.md "Shell polish") [m]
  double shell_refine_distance = 0.05;
  int shell_refine_min_points = 500;  ///< ... points on the floor and on each of two walls [count]
  double shell_refine_voxel = 0.05;   ///< ... the observation's shell downsampled at this [m]
  /// ... the meta-room's normals are its planes' (the bounds); false: PCA normals of its 15
  /// nearest shell points [bool]
  bool shell_refine_plane_normals = true;
};

/// Stage 4: the difference operator S = P (-) Q, eq. (1).
struct DifferenceParams {
  double distance = 0.01;  ///< true Euclidean threshold d [m] (not squared: see DESIGN.md)
};

/// Stage 5: connected components of a difference cloud.
struct ClusteringParams {
  double tolerance = 0.02;   ///< points closer than this are connected [m]
  int min_points = 20;       ///< smaller components are noise [count]
  int max_points = 2000000;  ///< larger components are split no further but kept [count]
};

/// Stage 6: occlusion reasoning between the two difference cluster sets (Algorithm 1).
struct OcclusionParams {
  double angular_bin = 0.00873;  ///< spherical bin size around the sensor [rad] (0.5 deg)
  double range_margin = 0.05;    ///< a ray must pass this far beyond a point to see through it [m]
  double min_free_fraction =
      0.5;  ///< share of a cluster's observed bins that must be seen through [0,1]
  /// A C2 cluster not added as "behind" is added when at least this share of its bins hold no
  /// meta-room point at all: surface seen where the meta-room knows nothing (docs/metaroom.md,
  /// coverage). 0: off (measured: covers more, absorbs dynamic objects; BENCHMARKS.md) [0,1]
  double unknown_fraction = 0.0;
  /// Structure holes: an S2 point within structure_distance of the room's floor, ceiling or a
  /// bounding wall (paper IV-A: the bounding primitives are static) with no meta-room point
  /// within structure_hole is added: it fills a hole in the room's shell. 0: off [m]
  double structure_distance = 0.02;
  double structure_hole = 0.03;  ///< see structure_distance [m]
  /// Shell band: an occlusion (C2) or sliding-window addition within structure_distance of the
  /// room's shell (static, paper IV-A) with a meta-room point within this is not added: it is
  /// the shell seen again in its 1-3 cm depth noise, not content the meta-room lacks (the
  /// structure-hole rule's "far only" for the other two stages). Without it a far corner's band
  /// joined at a quiet update (office-week seed 3 obs 10: 5,819 wall points, BENCHMARKS.md
  /// issue 4, "Session 13 (quiet)"). 0: off [m]
  double structure_band = 0.0;
  /// Shell densification: after the dynamic clusters, an observation point within
  /// structure_distance of the shell, in no dynamic cluster, with no meta-room point within this
  /// is added, so every meta-room holds the shell's samples of every observation (up to this
  /// spacing) whatever the order (paper Table I: 1 cm differences are sampling). Off: at 0.008
  /// consistency 6.8 -> 2.1 % but registration errors up to 2-4 cm and > 1 % change per update
  /// (BENCHMARKS.md issue 4, session 4). 0: off [m]
  double structure_densify = 0.0;
  /// Shell layer: the same shell samples (this far from every core point), kept in a layer
  /// APART from the core: registration and the difference stages see only the core, the stored
  /// meta-room is core + layer. One sample per shell_layer_voxel cube of a fixed map-frame grid;
  /// a cube enters only once shell_layer_min_observations observations put a sample in it, so
  /// the noise band of the far walls saturates instead of growing (docs/metaroom.md). On since
  /// session 10 (paper Table I: 6 orders at 640x480, BENCHMARKS.md "Session 10 (lead)"). 0: off [m]
  double shell_layer_voxel = 0.01;
  double shell_layer_distance = 0.008;  ///< samples closer than this to the core are not needed [m]
  int shell_layer_min_observations = 2;  ///< observations with a sample in a cube to enter [count]
  /// ... and at least this share of the observations merged so far: a cube at the edge of a far
  /// wall's noise band (hit by few observations) then never enters, so the layer stops growing
  /// instead of gaining the band's tail at every update (BENCHMARKS.md issue 4, session 6). [ratio]
  double shell_layer_min_fraction = 0.4;
  /// ... the share counted over the observations that saw the cube's spot (a shell sample of
  /// theirs outside the dynamic clusters, at any distance from the core, in the cube's cell of
  /// this side on a fixed map-frame grid), not over all observations merged so far. A spot that
  /// only a few views reach (the far floor past the furniture, 3-5 m out) then enters in every
  /// order once enough of those views sampled it, not only in the orders that merged them first
  /// (issue 4, Table I; BENCHMARKS.md issue 4, session 13 (hole): consistency better on every
  /// seed at 640x480, every met target kept). 0: off (the share of all merged) [m]
  double shell_layer_view_cell = 0.05;
  /// Denoised surface: every point the update adds to the meta-room (the first observation, the
  /// occlusion, hole and window additions) is projected onto the PCA plane of the updated
  /// meta-room's points within this radius, when that neighbourhood is planar: a far wall is
  /// then a sheet at about its true offset, not its 1-2 cm noise band, whatever the order of the
  /// observations (paper Table I; core/surface.hpp). Measured at 0.04 with surface_fill 0.008
  /// (BENCHMARKS.md issue 4, session 7 (cons)); off until the lead switches it. 0: off [m]
  double surface_radius = 0.0;
  double surface_max_curvature =
      0.08;                         ///< lambda_min / sum above this: an edge, left alone [ratio]
  int surface_min_neighbours = 10;  ///< fewer points within the radius: left alone [count]
  double surface_max_shift = 0.02;  ///< a point farther from its plane is left alone [m]
  /// Surface gaps: after the dynamic clusters, the observation's shell samples (in no dynamic
  /// cluster) are projected onto the meta-room's local planes (surface_radius) and those that
  /// then lie this far or more from every meta-room point are added: the surface is filled to
  /// this spacing, so two orders' surfaces hold samples within it of each other. Saturates,
  /// unlike structure_densify: the test is along the sheet, not across the noise band. 0: off [m]
  double surface_fill = 0.0;
  /// Fill evidence: a gap sample is added only once its cube (side surface_fill, a fixed
  /// map-frame grid, the same for every order) got a gap sample from at least this many
  /// observations ... 1: at once (as before) [count]
  int surface_fill_min_observations = 1;
  /// ... and from at least this share of the observations that saw the spot (those with a shell
  /// sample in its cell of side surface_radius): a gap that only some views sample (the sparse
  /// far floor and walls) stops filling once the share settles below it, so the fill saturates
  /// instead of adding a few thousand samples at every update (docs/metaroom.md "Surface gaps";
  /// BENCHMARKS.md issue 4, session 8 (cons)). 0: off [ratio]
  double surface_fill_min_fraction = 0.0;
  /// Fill beyond the shell: the fill takes every sample of the observation outside the dynamic
  /// clusters, not the shell's alone, so the faces of furniture (cupboards, shelves, desks) are
  /// filled like the walls. A sample is still added only where it lies on a planar neighbourhood
  /// of the meta-room (surface_radius, surface_max_shift): it densifies what the meta-room holds
  /// and adds no new object (BENCHMARKS.md issue 4, session 9 (cons)). false: the shell only
  bool surface_fill_beyond_shell = false;
  /// Fill bridges: the fill also takes points every surface_fill along the segments between two
  /// of the view's own candidate samples at most this far apart (each with its 8 nearest such
  /// neighbours, core/surface.hpp bridge_samples), kept where they land on the meta-room's
  /// local plane (within surface_fill / 2 of it). A view then fills a sparse spot (the far
  /// floor at a grazing angle, 4-5 cm between rows) at once, not a few samples per view, so the
  /// fill saturates sooner and every order's sheet is dense where any view saw it (Table I;
  /// BENCHMARKS.md issue 4, session 9 (cons)). 0: off [m]
  double surface_fill_bridge = 0.0;
  /// Window band clusters: a cluster the sliding window adds is refused when at least this
  /// share of its points lie within structure_distance of the room's shell with a meta-room
  /// point within band_cluster_distance: the shell (static, paper IV-A, already held) seen again
  /// in its depth noise, which recurs at every view of a far wall (office-week seed 3 obs 10: a
  /// 6,713-point corner and a floor cluster, wholly shell). Whole clusters only: a furniture
  /// face on a wall is band-shaped too, and point by point (structure_band) held back part of a
  /// new cupboard (BENCHMARKS.md issue 4, "Session 13 (quiet)"). 0: off [0,1]
  double window_band_share = 0.0;
  /// The same for the occlusion rule's additions: a C2 cluster flagged "behind" with at least
  /// this share of its points in the shell's band is not added (seed 1 with the window's rule:
  /// obs 11 added 8,182 band points of a wall behind a box that left). 0: off [0,1]
  double occlusion_band_share = 0.0;
  double band_cluster_distance = 0.03;  ///< the band of both: a meta-room point within this [m]
  /// Removals keep the shell: the occlusion rule never removes a meta-room point within
  /// structure_distance of the floor, ceiling or a bounding wall (static by definition, paper
  /// IV-A) with the C1 cluster it belongs to: a box that leaves takes the floor it touched with
  /// it, and later views re-add that floor (seed 3 obs 12 / 15: 8,767 / 9,322 points). On since
  /// session 17, with furniture_hole: a moved desk's filled faces bridge its cluster to the floor
  /// and the wall behind it (seed 2 obs 13: 8,068 shell points removed, re-added at obs 16;
  /// BENCHMARKS.md issue 4, "Session 17 (lead)"). false: off
  bool removal_keeps_shell = true;
  /// No return where one was due: a C1 cluster the rule above keeps is removed when it passes
  /// the rule counting, as seen through, its bins with no return at all whose points lie within
  /// observation.max_range - range_margin of the view's origin, off the room's shell, not grazing,
  /// inside the view's polar span, with no return short of them in the bins within 2 (1 degree):
  /// the sensor looked, and a surface there would have returned. None counts when more than a
  /// quarter of the empty bins within 2 of the cluster's own hold meta-room surface within that
  /// depth: a dropout region leaves the meta-room's surfaces around without returns too. Without it
  /// an object in the first observation with nothing within range behind it (a person at 4.3 m
  /// before a far corner) is undecidable in every later view and stays for good in the orders that
  /// start with it (office-week seed 2: person 1025 at 4.3 m; six orders' consistency 0.69 -> 0.50
  /// %, BENCHMARKS.md issue 4, "Session 23 (lead)"). On since session 23. false: off
  bool no_return_seen_through = true;
  /// Shell-layer holes: a layer candidate of this update that the count and share rules hold
  /// back enters at once when it lies a lateral hole of the published sheet: this far or more
  /// from every core and layer point both as sampled and once moved onto the published cloud's
  /// local plane (PublishParams). An order's core holds the first view's sampling of a spot
  /// unconditionally while another order's layer held the same view's samples back (paper
  /// Table I; BENCHMARKS.md issue 4, "Session 13 (hole)": 0.75-1.07 points of seed 2's mean);
  /// with this every order's published sheet has a sample within this distance wherever any view
  /// sampled it, and the noise band across the sheet stays out (on the plane it is no hole). On
  /// since session 14: consistency better on every seed at 640x480, every met target kept
  /// (BENCHMARKS.md issue 4, "Session 14 (hole)"). 0: off [m]
  double shell_layer_hole = 0.01;
  /// Window band the layer holds: a cluster the sliding window adds is refused when at least
  /// window_layer_band_share of its points lie in the shell's band (within structure_distance of
  /// the shell, a core point within band_cluster_distance) with a published shell-layer point
  /// within this, at a spot (shell_layer_view_cell) that at least SlidingWindowParams::window
  /// earlier views had seen: the published meta-room (core + layer) holds that spot of the shell
  /// (static, paper IV-A) and the core had a whole window's views to take its band, so the
  /// window's recurring cluster there is the far wall's depth noise seen again (office-week seed
  /// 3 obs 10: a far corner's 6,713 points at a quiet update, BENCHMARKS.md issue 4, "Session 15
  /// (band)"). Unlike window_band_share, a spot seen by fewer views, or one the layer lacks,
  /// still takes the band into the core, which keeps later views' noise within the difference
  /// threshold. On since session 15 (seed 3's obs 10 1.19 -> 0.86 %, no met target lost). 0: off
  /// [m]
  double window_layer_band = 0.02;
  /// ... the share (see window_layer_band); above 1 every cluster is judged (traced) and none
  /// refused [ratio]
  double window_layer_band_share = 0.9;
  /// Furniture-face holes: after the shell layer, the samples of this view off the shell and in
  /// no dynamic cluster that lie this far or more from every core and layer point, both as
  /// sampled and once moved onto the published cloud's local plane (PublishParams), but within
  /// furniture_hole_reach of a core point, join the core: a lateral hole of a face the meta-room
  /// holds. The core keeps the first view's sampling of a face (a view's samples within the
  /// difference distance are "present"), so two orders publish a furniture face sampled by two
  /// views, 1-3 cm apart at 2-4 m (BENCHMARKS.md issue 4, "Session 15 (furniture)": 0.17-0.20
  /// points of seeds 1 and 3's mean). The core, not the layer: furniture moves, and the
  /// occlusion rule removes the core's points with it. On since session 17 (0.01 with
  /// furniture_hole_min_size 1.2 and removal_keeps_shell: BENCHMARKS.md issue 4, "Session 17
  /// (lead)"). 0: off [m]
  double furniture_hole = 0.01;
  double furniture_hole_reach = 0.03;  ///< ... a core point within this: the face is held [m]
  /// ... and only where every core component next to the sample (core points off the shell,
  /// joined through touching cubes of furniture_hole_join) spans this or more, horizontally
  /// (diagonal) or vertically: the faces of static furniture (desks 1.3-1.5 m long, cupboards
  /// and shelves 1.8 m high), not of a chair, bin, box or person the core absorbed (0.5-1 m),
  /// whose filled faces would stay where it stood or hide it when it comes back (BENCHMARKS.md
  /// issue 4, "Session 16 (furniture)"; 1.2 since session 17). 0: every held face [m]
  double furniture_hole_min_size = 1.2;
  /// ... the side of those cubes (measured: 0.03; a desk top seen at a grazing angle has rows
  /// 2-4 cm apart at 2-4 m, which such cubes may cut into pieces) [m]
  double furniture_hole_join = 0.03;
  /// Coplanar patches: after the furniture holes, a component of this view's samples off the
  /// shell, in no dynamic cluster and beyond the difference distance of every core and layer
  /// point, whose share coplanar_patch_share lies within this of the plane of the core points
  /// within coplanar_patch_reach of it (a RANSAC plane holding that share of them), joins the
  /// core where it is a lateral hole of the published cloud: a desk top sampled by each view in
  /// its own patch (BENCHMARKS.md issue 4, "Session 16 (patches)"). 0: off [m]
  double coplanar_patch = 0.0;
  double coplanar_patch_reach = 0.05;  ///< ... the held face: core points this near the patch [m]
  double coplanar_patch_share = 0.9;   ///< ... share of the component on the plane [ratio]
  int coplanar_patch_min_points = 50;  ///< ... smaller components and faces are left out [count]
  /// ... share of the held face on its RANSAC plane: the core's desk top seen at a grazing angle
  /// lies only 71-81 % on one plane at 1 cm within the reach (BENCHMARKS.md issue 4, "Session 16
  /// (patches)"), so 0.9 refuses most patches beside it [ratio]
  double coplanar_patch_face_share = 0.9;
};

/// Stage 7: the sliding-window analyser for static clusters left out (paper IV-C).
struct SlidingWindowParams {
  int window = 5;  ///< past observations considered [count]
  /// Out-of-order observations (docs/metaroom.md "Out of order"): the window is the newest
  /// `window` views by acquisition time (Observation::stamp_ns), the one being merged last; and an
  /// observation older than views of the window does not overrule them: no C1 removal of content
  /// that as many newer views hold as the window needs to add a cluster (ceil(min_fraction *
  /// window); half its points within stamp_order_hold_distance of each), no occlusion or window
  /// addition that a newer view saw free space through. Observations that arrive in time order
  /// are merged exactly as without it (no view is newer). The merged
  /// meta-room then follows the room's latest state whatever the order of arrival (paper Table I:
  /// a new cupboard is in every order's meta-room, a moved desk at its new place only). false:
  /// the window is the last `window` merged, every observation judged as the newest. On since
  /// session 22: six orders' consistency 1.23 / 2.45 -> 0.69 / 1.08 % on seed 2 (BENCHMARKS.md
  /// issue 4, "Session 22 (lead)")
  bool stamp_order = true;
  /// ... a newer view holds a C1 cluster when half the cluster's points lie within this of its
  /// points: the same surface in another view's depth noise (at 1 cm a desk top seen at a
  /// grazing angle was held by too few newer views: seed 1's moved desk, six orders 0.63 -> 0.54
  /// %). 0: the difference distance [m]
  double stamp_order_hold_distance = 0.03;
  double min_fraction = 0.6;        ///< share of the window a cluster must recur in [0,1]
  double centroid_distance = 0.05;  ///< recurring clusters' centroids are this close [m]
  double max_vfh_distance =
      0.25;              ///< VFH histograms this close (normalised L1) look the same [0,2]
  int min_points = 100;  ///< smaller clusters are not considered [count]
  /// Movers (docs/metaroom.md "Movers"): clusters the occlusion rule removed are remembered and
  /// no window candidate that matches one is added. Newest kept; 0: no memory [count]
  int mover_memory = 64;
  double mover_max_extent = 1.0;  ///< removed clusters wider (horizontal diagonal) are furniture
                                  ///< or structure, not remembered [m]
  double mover_tolerance = 0.1;   ///< a candidate matches a mover when its top is this close to
                                  ///< the mover's and it is at most this much wider [m]
  double mover_max_planar_fraction = 0.9;  ///< more planar clusters are surfaces, never movers
  double mover_plane_distance = 0.02;      ///< RANSAC distance for that planarity test [m]
  /// An older cluster also supports a candidate when this share of the smaller one's points lie
  /// within centroid_distance of the other: the same surface re-seen from another viewpoint,
  /// whose centroid and VFH move with what is visible (a new cupboard). 0: off (office-week:
  /// with session 5's mover rules for planes it meets the new-cupboard target, BENCHMARKS.md
  /// "Session 5 (dyn)") [0,1]
  double min_overlap = 0.5;
  /// The overlap support (min_overlap) must also hold on the candidate's side: at least this
  /// share of the candidate's own points lie within centroid_distance of the older cluster.
  /// Measured on the smaller side alone, a small older patch supports a candidate of any size:
  /// an observation registered a few cm off differs from the meta-room along whole walls, and
  /// any earlier cluster lying on such a wall supported all of it (0.3-0.6 M ghost points at
  /// once, BENCHMARKS.md issue 4, "Session 10 (thick)"). 0: off, the smaller side only [0,1]
  double min_candidate_overlap = 0.0;
  /// Dynamic clusters (>= min_points, at most mover_max_extent across, not planar) are
  /// remembered as movers too: a chair that arrived is not absorbed where it then stands still.
  bool mover_from_dynamic = true;
  /// Planar candidates are surfaces (walls, furniture faces) and exempt from the mover rule only
  /// when their longest oriented-box side exceeds this: a cardboard box seen face-on is one plane
  /// too (office-week seed 2, obs 20), and so is a chair seen from behind (0.94 m tall). 0:
  /// every planar candidate exempt [m]
  double mover_planar_extent = 1.05;
  /// A dynamic cluster is remembered as a mover (mover_from_dynamic) only with evidence that it
  /// moved there: an earlier observation of the window saw free space where it now stands (its
  /// rays passed beyond the cluster in at least occlusion.min_free_fraction of the bins it could
  /// judge, occlusion.range_margin as the margin). A static face the meta-room lacks was seen
  /// there before, so one false cluster of it does not make a mover. false: every such cluster
  bool mover_needs_free_space = true;
  /// The movers rule (4) refuses a window candidate only where something could have moved: an
  /// earlier observation of the window saw free space through the candidate (the same test as
  /// mover_needs_free_space). A candidate whose place was never seen empty has always been
  /// there (a shelf's lower boards the meta-room lacks), whatever mover it looks like
  /// (office-week precision 84.0 / 89.5 / 92.2 -> 90.1 / 89.7 / 92.3 %, BENCHMARKS.md issue 4,
  /// session 7). false: every candidate that matches a mover is refused
  bool mover_needs_seen_empty = true;
  /// Movers of the same shape at different places are kept apart (remember_mover): the places
  /// are the evidence that something moved there (mover_needs_seen_empty; without it two bins
  /// share one entry and the older bin, still past the history, is absorbed). false: one entry
  /// per shape, the newest place
  bool mover_per_place = true;
  /// A dynamic cluster is a mover (mover_from_dynamic) only when something of its shape was seen
  /// at another place before: a remembered entry (a C1 removal or an earlier dynamic cluster)
  /// that it matches (matches_mover) and whose footprint does not hold it, or a mover of its
  /// shape already there. Otherwise it is kept as a sighting (Mover::moved false), evidence for a
  /// later sighting elsewhere but ignored by the movers rules: an arrival shows free space before
  /// it whether it is a chair or a new cupboard, and issue 4 counts a semi-dynamic object as
  /// dynamic once it has moved (seen at another pose before). false: every such cluster
  bool mover_needs_seen_elsewhere = true;
  /// A candidate that came and went is not static (issue 4): it is refused when some window
  /// observation after its first supporting one does not support it and saw free space through
  /// its points (the seen_empty test per ray: occlusion.min_free_fraction of the bins that view
  /// could judge, occlusion.range_margin). A new cupboard, once arrived, is in every later view
  /// of its place; a chair or person that sat still in 3 of 5 observations was seen through in
  /// the others. Views before its first sighting are its arrival, as without the rule. false: off
  bool refuse_came_and_went = false;
  /// Small planes are movers too (mover_from_dynamic): a dynamic cluster more planar than
  /// mover_max_planar_fraction is remembered when its longest oriented-box side is at most
  /// mover_planar_extent, the planes rule 4 matches at a seen-standing mover's footprint. A chair
  /// seen from behind is one plane (back and rear legs, 0.94 m tall): office-week seed 2 chair
  /// 1017 at obs 11-12 and seed 1 chair 1016 at obs 12 were planar dynamic clusters only, so
  /// nothing was remembered where they stood and the window absorbed them (BENCHMARKS.md issue 4,
  /// "Session 12 (dyn)"). mover_needs_free_space holds as for the others, and a plane is kept
  /// only once it moved (mover_needs_seen_elsewhere: the chair's other views are the sightings
  /// elsewhere; a plane that only arrived would take a place in the mover_memory that a thing
  /// standing still since it moved needs), and only standing on the floor (its lowest point
  /// within mover_tolerance of it, as a chair's rear legs are): a plane off the floor is a
  /// furniture face or rail (a desk's rail at 0.3 m matched a box's shape and stayed out of the
  /// meta-room). Needs mover_planar_extent > 0. false: planar clusters are never movers
  bool mover_from_small_planes = false;
  /// Rule 4b: a window candidate that fits in a mover seen standing at its place is a part of
  /// that mover and is not added: its top (without the room's shell) at most mover_tolerance above
  /// the mover's, at most mover_tolerance wider, within the mover's footprint, and the mover moved
  /// (Mover::moved) and was seen standing there (a dynamic cluster) within the last `window`
  /// updates. Rule 4 compares tops, so a partial view (a chair's seat and legs, top 0.50 m, where
  /// the whole chair, top 0.94 m, was a dynamic cluster the updates before) matched nothing
  /// (office-week seed 1, chair 1016 at obs 20). A planar candidate is asked only standing on
  /// the floor (as mover_from_small_planes: a desk's rail above a chair tucked under it is not a
  /// part of the chair); candidates wholly on the shell are not asked. false: off
  bool mover_part_here = false;
  /// A mover stays in the memory while it stands where it moved: a dynamic cluster of its shape
  /// within its footprint (matches_mover, within_footprint) makes that entry the newest again
  /// (its version this update), though no earlier window view saw free space there any more
  /// (mover_needs_free_space holds only for new entries). The memory keeps the newest
  /// mover_memory entries, so a bin that moved at obs 6 and stood still was dropped once enough
  /// newer entries came (office-week seed 1, bin 1018, absorbed at obs 20 when the rules above
  /// added entries). false: entries age from when they were remembered
  bool mover_refresh_standing = false;
  /// Rule 5 (refuse_came_and_went) also reads a view's missing returns: a bin with no return is
  /// seen through when the candidate's points in it (off the room's shell) lie range_margin
  /// (occlusion) inside observation.max_range of the view's origin, within the polar span of its
  /// returns (its sweep's tilts), and no bin within 2 of it has a return short of them: a surface
  /// there would have returned; not where the ray meets the local surface beyond 70 deg. Without
  /// it such a bin is no evidence, and a person sitting at 4.2-4.4 m in 3 of 5 views, whose place
  /// the other views saw empty up to the 4.5 m depth range, was absorbed (office-week seed 2,
  /// person 1025 on chair 1015 at obs 20, 4,488 points; BENCHMARKS.md issue 4, "Session 13
  /// (dyn)"; seen_free_or_no_return_in in core/metaroom.cpp). false: empty bins are no evidence
  bool went_no_return = false;
  /// Rule 2b (support_after_whole in core/sliding_window.cpp), for object-sized candidates (off
  /// the shell, at most mover_max_extent across, not planar): after a view that matched one by
  /// centroid + VFH and covers at least this share of its points (within centroid_distance), a
  /// later view supports it only covering this share too: it found part of what was there, the
  /// rest left. Person 1025 sat on chair 1015 in view 18 and was gone in view 19, where the chair
  /// alone (14 % of the 4,488-point candidate) counted as support (office-week seed 2, obs 20;
  /// BENCHMARKS.md issue 4, "Session 14 (window)"). A surface revealed as the robot moves grows
  /// from view to view, and its earlier partial views still count (unlike min_candidate_overlap).
  /// A candidate refused so is change evidence at its place (MetaRoom::arrivals): no later view
  /// saw free space behind the person at the depth range's edge, and need_change_evidence
  /// dropped its dynamic cluster as a surface seen there before. On since session 14: dynamic
  /// accuracy on seed 2 80.47 -> 94.35 %, nothing else moved beyond noise. 0: off [0,1]
  double min_share_after_whole = 0.5;
  /// Rule 4c (arrived_mover_here in core/sliding_window.cpp): a window candidate (at least
  /// min_points off the room's shell; a plane at most mover_planar_extent long) is not added when
  /// it fits in something that was seen arriving at its place and has a moved mover's shape: an
  /// entry of MetaRoom::arrivals (a dynamic cluster where an earlier view saw free space) whose
  /// top is at most mover_tolerance below the candidate's, at most mover_tolerance narrower,
  /// whose footprint holds it, and that matches a Mover::moved entry (matches_mover: a chair is a
  /// chair wherever it stands). The arrival is rule 4's "seen empty" kept beyond the window,
  /// whose views no longer reach back to before the chair came once it stood still through them,
  /// and it holds where rule 4's shape test does not: a partial view has a lower top (office-week
  /// seed 3, chair 1018: arrived at obs 5 seen whole, absorbed at obs 6 in part, top 0.63 m; seed
  /// 2, chairs 1017 / 1018 seen from behind, one plane, arrived at obs 11 / 16, absorbed at obs
  /// 13 / 18; seed 1, chair 1016's seat at obs 20). A new cupboard arrives too, but nothing of
  /// its shape ever moved. Default on since session 18 (BENCHMARKS.md issue 4, "Session 17
  /// (lead)": with mover_arrival_object_sized, the quiet maximum met on every seed). false: off
  bool mover_arrived_here = true;
  /// Rule 4c asks "fits in" in height too: the candidate's bottom (1st percentile of z off the
  /// room's shell) at most mover_tolerance below the arrival's (Mover::z_min). A chair's seat or
  /// back lies within the chair that arrived; a desk's front under a laptop that arrived on the
  /// desk lies below it, and was there before (office-week seed 2, desk 1009 under laptop 1028:
  /// BENCHMARKS.md issue 4, "Session 15 (movers)"). false: 4c's footprint and top only
  bool mover_arrival_span = false;
  /// Rule 4c asks a plane only standing on the floor (a chair's back with its rear legs, seen
  /// from behind) or lying flat (normal within 45 deg of vertical: a seat), not an upright plane
  /// off the floor (a desk's rail beside a box that arrived; "Session 15 (movers)" variant D).
  /// false: every plane up to mover_planar_extent
  bool mover_arrival_planes_standing = false;
  /// Rule 4c asks only arrivals that could have brought the candidate: first seen (Mover::since)
  /// no later than the oldest window view that supported it with half its points, and not wholly
  /// above it (bottom not above its top). A chair's parts came with it and lie within it; seed 2's
  /// desk 1009 front (4.3 m) lies below laptop 1028, and its sliver was remembered as an arrival a
  /// view after the window found it (BENCHMARKS.md issue 4, "Session 17 (movers)": seed 3's chair
  /// 1018 has that timeline too, so off). false: every arrival, as plain 4c
  bool mover_arrival_seen_before = false;
  /// Rule 4c asks only arrivals at least mover_tolerance across (horizontal extent) and not wholly
  /// above the candidate (their bottom not above its top): a mover is object-sized, a 6 cm sliver
  /// of a far desk panel remembered as an arrival is not, and a desk's front lies below a laptop
  /// that arrived on it (office-week seed 2, desk 1009 and laptop 1028 moved at obs 13; chair
  /// arrivals are 0.16-0.76 m across; BENCHMARKS.md issue 4, "Session 17 (movers)"). false: every
  /// arrival, as plain 4c. Default on since session 18, with mover_arrived_here
  bool mover_arrival_object_sized = true;
};

/// Stage 8: dynamic clusters of observation (-) meta-room.
struct DynamicClusterParams {
  double tolerance = 0.03;  ///< Euclidean clustering tolerance [m]
  int min_points = 50;  ///< below this a cluster is noise [count] (reference: 500; cups need less)
  int max_points = 100000;  ///< above this it is not an object [count]
  /// clusters whose centroid is farther from the sensor are dropped: the sensor's 4.5 m depth
  /// range (before session 9: 4 m, which left far corners unjudged) [m]
  double max_range = 4.5;
  double max_planar_fraction = 0.9;  ///< clusters more planar than this are wall slivers [0,1]
  double plane_distance = 0.02;      ///< RANSAC distance for the planarity test [m]
  /// The difference threshold grows to range_coefficient * r^2 at range r from the sensor (never
  /// below difference.distance): 3 sigma of two depth samples' difference, sigma = 0.0019 z^2 /
  /// sqrt(15) (Kinect axial noise, Nguyen et al. 2012; 15 frames averaged as in the paper's
  /// sweeps). 0: the plain 1 cm difference, which calls noisy far walls dynamic [1/m]
  double range_coefficient = 0.002;
  /// A planar cluster is rejected only when it is larger than this (largest box side) or lies
  /// within planar_bound_distance of the room's floor, ceiling or a bounding wall: a wall or
  /// floor sliver. Smaller planar clusters inside the room (a screen, a chair's back and rear
  /// legs, 0.94 m tall) are kept. 0 (or no room bounds): every planar cluster is rejected [m]
  double planar_keep_extent = 1.05;
  double planar_bound_distance = 0.05;  ///< "on a room bound" (see above) [m]
  double planar_min_width = 0.05;    ///< kept planar clusters are patches: second side >= this [m]
  double planar_max_normal_z = 0.7;  ///< ... and not horizontal: |normal z| <= this (a screen,
                                     ///< not a table or shelf top) [0,1]
  /// A planar cluster on the floor (but off the walls and the ceiling) that passes the tests
  /// above and matches a mover seen standing there (its shape, sliding_window.mover_tolerance,
  /// and its footprint) is kept: a box seen face-on where it stood before, not a floor sliver.
  bool planar_mover_keep = true;
  /// A small upright planar cluster (the tests above) may touch the floor: a chair seen from
  /// behind is its back and rear legs in one plane, standing on the floor. false: floor
  /// contact makes it a sliver (unless planar_mover_keep keeps it)
  bool planar_floor_keep = true;
  /// A difference is a change only with evidence that something changed there (paper IV: the
  /// meta-room lacks what no view has confirmed yet, so obs (-) meta-room also holds static
  /// surfaces it never absorbed). A cluster is dropped when an earlier observation of the window
  /// saw its surface there (present in at least occlusion.min_free_fraction of the bins that view
  /// could see: free, present or occluded), none saw free space through it (the
  /// mover_needs_free_space test) and no mover or arrival (MetaRoom::arrivals) stood there
  /// (its footprint, any shape: a chair back, a cup where it arrived). A place no earlier
  /// view saw keeps its cluster (no evidence either way). false: every cluster is kept
  bool need_change_evidence = true;
  /// need_change_evidence's arrivals (MetaRoom::arrivals) also take a dynamic cluster (at least
  /// sliding_window.min_points) at a place no earlier view of the window had a return in (its
  /// free and present shares both unknown) when it has the shape of a moved mover
  /// (matches_mover with a Mover::moved entry): a chair that came to a corner the window never
  /// saw. Without it the next update's views see it "present", nothing says it came, and it is
  /// dropped as a surface the meta-room lacks, then absorbed by the window (office-week seed 2,
  /// chair 1015 at (-2.6 -2.7), 3.9 m: found at obs 12, dropped at obs 13, absorbed at obs 14,
  /// held by the meta-room at obs 16 and 17). A new cupboard has no moved mover's shape. false:
  /// only clusters seen arriving (free space seen there). On since session 19 (six orders:
  /// consistency unchanged on every seed, recall met on seed 2) [bool]
  bool arrival_where_unseen = true;
  /// With need_change_evidence: a cluster within the footprint of meta-room content the
  /// occlusion rule removed this update (a C1 cluster of at least min_points, Algorithm 1) is a
  /// change: an earlier view's "present" there was that content, and it has gone (a jacket that
  /// moved a little since the only earlier view). false: removals are no change evidence
  bool change_from_removal = true;
  /// min_points holds up to the full-density range of the observation's camera, voxel leaf /
  /// pixel pitch (1 cm x 289 px = 2.9 m for 320 px over 58 deg, 5.8 m at 640 px): nearer, the
  /// voxel grid caps an object's samples; beyond it the camera's samples on a surface are sparser
  /// than the grid and an object gives returns in proportion to its solid angle, so the gate
  /// falls as min_points * (full density range / r)^2 (an 8 cm cup at 3.6 m keeps 50-59 points
  /// at 320 px). Needs Observation::pixel_pitch (observations built from sweeps; a registered
  /// cloud has none: min_points everywhere). false: min_points at every range
  bool range_scaled_min_points = true;
  /// A horizontal planar patch inside the room (small_and_inside but for planar_max_normal_z: a
  /// chair's seat seen from above, 0.6 x 0.6 m with 90-95 % of its points on the seat plane) is
  /// kept when an earlier observation of the window saw free space where it now is (the
  /// mover_needs_free_space test): something arrived there. A table or shelf top the meta-room
  /// lacks was seen there before and never through, so it stays rejected. false: every
  /// horizontal planar cluster is a sliver
  bool planar_top_needs_free = false;
  /// A horizontal planar patch inside the room (as planar_top_needs_free selects it) is kept
  /// when it fits in something of a moved mover's shape seen arriving at its place in an
  /// earlier update (rule 4c's arrival_of_a_mover, asked of MetaRoom::arrivals as earlier
  /// updates left them; others stay slivers): a chair's seat seen from above where
  /// the chair arrived whole. The window's views stop reaching back to before the chair came once
  /// it stands still through them, so the free-space test holds one view at most; the arrival is
  /// remembered beyond them (office-week seed 3, chair 1018: arrived at obs 3, seen whole at obs
  /// 5, its seat 92-95 % planar at obs 6, 7, 9, 10 refused as a table top). A desk top the
  /// meta-room lacks has no arrival of a mover's shape at its place. With planar_top_needs_free
  /// too, either evidence keeps it. false: off. On since session 19 (six orders: consistency
  /// unchanged on every seed, recall met on seed 3) [bool]
  bool planar_top_in_arrival = true;
  /// planar_top_in_arrival: a top that continues a horizontal face the meta-room holds around
  /// it (at least min_points meta-room points within this of the top's box and within
  /// plane_distance of the top's plane, on three sides of it at least) is that face, not an
  /// arrival's top: a desk top uncovered where a laptop stood, which fits in the laptop's
  /// footprint. A chair's seat stands at no held face's height, but a chair that moved a little
  /// can have its old seat, still held, on every side (office-week seed 3, chair 1015: quiet
  /// target lost), so it is off. 0: no such test; measured at 0.05 [m]
  double planar_top_held_face_reach = 0.0;
  /// need_change_evidence's "present": an earlier view's return at most this far beyond the
  /// cluster (along its ray) is the cluster's surface seen before; one farther (but within
  /// occlusion.range_margin) is a surface the cluster now covers (a jacket laid on a chair
  /// seat), no evidence that it stood there. < 0: occlusion.range_margin (every such return) [m]
  double present_margin = 0.02;
  /// One cluster where two objects touch (a jacket on a chair, a person sitting, a laptop on a
  /// desk) is split where the colour changes: region growing over the cluster's neighbours
  /// (tolerance) that joins a point only while its chromaticity (r, g) / (r + g + b) lies within
  /// this distance of the region's mean. Chromaticity, not RGB: Lambertian shading scales a
  /// surface's intensity with the incidence angle, not its hue. Regions of at least min_points
  /// are the parts; the other points join the nearest part; fewer than two parts: the cluster
  /// stays whole. A report step after the meta-room's update (the meta-room is unchanged).
  /// Alone (colour_split_history_share 0) it splits the real Kinect frame of five people
  /// (data/real/five_people.pcd) into 43 parts (heads, shirts, trousers; the simulator paints
  /// each object one colour): on only with the history rule, which keeps them five (BENCHMARKS.md
  /// issue 4, "Session 11 (recall)", "Session 12 (split)"). 0: no split [chromaticity, 0-1.41]
  double colour_split_distance = 0.05;
  /// With colour_split_distance: two touching colour parts are cut apart only where their
  /// history differs, one part "here before" and the other not in some earlier view of the
  /// window (at least this share of the bins that view could judge show the part's own surface
  /// there, within present_margin; at most 1 - share for the other: the view saw through it or
  /// a surface behind it). Objects that arrive together (a person's head, shirt and trousers)
  /// share their history and are re-joined; a jacket put on a chair that stood there is cut.
  /// No earlier view (a single frame): nothing is cut. 0.7 (set once) raises office-week recall
  /// at 640 on every seed, precision held or better (BENCHMARKS.md issue 4, "Session 12
  /// (split)"). 0: every colour boundary is cut [0-1]
  double colour_split_history_share = 0.7;
  /// The size gate of a component under it also counts the observation's points within
  /// tolerance of the component (not in the difference) that lie farther than this from the
  /// meta-room: the object's part the range-scaled difference threshold hid near the surface it
  /// stands on (an 8 cm cup on a desk at 3.5 m: its lowest 2.5 cm, 26-39 % of its points, are
  /// within 0.002 r^2 of the desk). The component itself is unchanged. difference.distance
  /// (0.01, the threshold the range scaling raised) is the natural value. 0: the difference's
  /// points only [m]
  double gate_near_distance = 0.0;
  /// A component under the size gate that stands off the meta-room (at most half of its points
  /// within tolerance of it) needs only this fraction of the gate: an object in front of the
  /// room, of which the range-scaled threshold hid the part near the surface it stands on (an
  /// 8 cm cup on a desk at 2.5-2.9 m keeps 32-44 of its 50-59 points at 640 px); a sliver of a
  /// surface the meta-room holds slightly off (a cupboard face re-seen 1-3 cm out) lies within
  /// tolerance of it and keeps the full gate. Such a component is kept only when an earlier
  /// view of the window saw free space where it is (update_metaroom, as planar_top_needs_free):
  /// a face of a shelf the meta-room lacks was seen there and never through. The other tests
  /// (planar, far) follow as for any component. 0.5 (set once) raises seed 1's cups at 640 from
  /// 10/14 to 12/14, every other figure held or better on all three seeds (BENCHMARKS.md
  /// issue 4, "Session 13 (recall)"). 0: the full gate for every component [0-1]
  double protruding_gate_fraction = 0.5;
  /// A component rejected as a planar sliver (a desk top the meta-room holds a little off) may
  /// carry an object standing on it, one 3 cm component with it (a cup on that desk top, 10 %
  /// of the sliver's points or less): its points off the sliver's plane (farther than
  /// plane_distance), clustered at tolerance, are each judged as a component (the size gate at
  /// their range, the planar test) and kept as clusters of their own. false: the sliver is
  /// dropped whole (the behaviour before session 13)
  bool objects_on_slivers = true;
  /// A reported cluster's edge: the observation's points within this distance of the cluster
  /// that the difference left out, lying within its (range-scaled) distance of the meta-room
  /// (an object's foot on the floor, its side next to a desk), join the cluster where the
  /// cluster's own local surface explains them better than the meta-room's: each such point's
  /// distance to the plane fitted to the cluster's points within this + tolerance of it is,
  /// in that fit's spread, smaller than its distance to the plane of the meta-room's points
  /// within tolerance, in that one's (spreads clamped to the depth noise there; at most two of
  /// the cluster's; no growth where the cluster's fit is no plane): a floor point lies on the
  /// floor's plane, so it stays static (grow_into_edges). Judged against the clusters as extracted
  /// (order-free), a report step after the meta-room's update (the meta-room is unchanged).
  /// 0.03 (set once, the clustering tolerance) raises office-week's dynamic accuracy at 640 on
  /// every seed, every other figure held (BENCHMARKS.md issue 4, "Session 14 (edges)"). 0: off [m]
  double edge_grow_distance = 0.03;
  /// A component the size gate or the planar test refused is a piece of a found object when its
  /// nearest point lies within this distance of a reported cluster (an object the difference
  /// broke: a chair's leg, 2-3 cm wide, a strip of its own component 4-6 cm from its seat) and
  /// it does not lie along a meta-room surface (piece_surface_reach: a wall or desk-top sliver
  /// re-seen a little off): it joins the nearest cluster, unless that cluster's pieces hold more
  /// than half as many points as it (a cup among desk slivers). Judged against the clusters as
  /// reported (order-free); a report step after edge_grow_distance (the meta-room is
  /// unchanged). Measured at 0.15 (set once, three times the clustering tolerance): it raises
  /// office-week's dynamic accuracy at 640 on every seed (seed 1 to 95 %), every other figure
  /// held (BENCHMARKS.md issue 4, "Session 15 (pieces)"). 0: off [m]
  double piece_join_distance = 0.15;
  /// piece_join_distance's "along a meta-room surface": more than half of the piece's points
  /// lie within this of the meta-room (a sliver re-seen off a wall or desk top; a chair's leg
  /// touches the floor with its foot only). 0: no piece does [m]
  double piece_surface_reach = 0.05;
};

/// Objects 1: re-identification of dynamic clusters into tracks (meta-rooms paper, end of VI;
/// issue 7). Each cue is a cost normalised so that 1 is "one tolerance off"; the total is a
/// weighted sum, and the assignment per observation is global (Hungarian).
struct ReidParams {
  double proximity_radius = 1.0;   ///< centroid distance that costs 1 (paper: 1 m radius) [m]
  double max_distance = 3.0;       ///< same-room candidates farther than this never match [m]
  double height_tolerance = 0.15;  ///< top-above-floor difference that costs 1 [m]
  double width_tolerance = 0.20;   ///< horizontal-width difference that costs 1 [m]
  double count_tolerance = 1.5;    ///< |ln(n_view / n_model)| that costs 1 [-]
  double weight_proximity = 1.0;   ///< weight of the proximity cue [-]
  double weight_height = 1.0;      ///< weight of the height cue [-]
  double weight_width = 0.5;       ///< weight of the width cue [-]
  double weight_count = 0.25;      ///< weight of the point-count cue [-]
  double weight_colour = 2.0;      ///< weight of the colour histogram (Bhattacharyya) [-]
  double weight_vfh = 0.0;         ///< weight of the VFH shape cue (0: VFH not computed) [-]
  double new_track_cost = 3.0;     ///< a cluster starts a new track when matches cost more [-]
  double other_room_cost = 1.5;    ///< replaces the proximity cue for tracks of other rooms [-]
  int close_after_misses = 10;     ///< unseen in this many observations of its room: closed [count]
  double close_after_seconds = 1209600.0;  ///< or unseen this long: closed [s] (14 days)
  int model_views = 8;              ///< views a track's model (meta-object) keeps at most [count]
  double presence_distance = 0.03;  ///< an unmatched track's points this close to the observation
                                    ///< count as still there (absorbed into the structure) [m]
  double presence_fraction = 0.7;   ///< share of its points that must be there [0,1]
  double stay_radius = 0.3;         ///< a view this close to a track's last place is it staying [m]
  double move_radius = 2.0;         ///< a track that left its place moves this far cheaply [m]
  double weight_move = 0.5;  ///< proximity cost of a move_radius move of a track that left [-]
  double left_place_fraction = 0.3;  ///< at most this share of a track's last points still in
                                     ///< place: it left its place (moved or gone) [0,1]
  double stay_shape_cap = 0.5;  ///< shape cues (height, width, count) of a view within stay_radius
                                ///< and inside the last footprint (or the reverse) cost at most
                                ///< this: the object seen partly where it stood [-]
  double presence_angular_bin = 0.00873;  ///< spherical bin of the presence test's range image
                                          ///< around the sensor (about a pixel at 160x120) [rad]
  double presence_range_margin = 0.05;    ///< a last point is seen through when every return in
                                          ///< its 3x3 bins lies this far behind it [m]
  double presence_min_observed = 0.1;     ///< share of the last points that must be observed (there
                                       ///< or seen through, not hidden) for the presence share to
                                       ///< leave the hidden ones out; else all count [0,1]
  double kind_mismatch_cost = 3.0;  ///< added when the view's detector class and the track's kind
                                    ///< are both known and differ [-]
};

/// Objects 2: static / semi_dynamic / dynamic from a track's history (semi-dynamic paper's
/// classes, learned; docs/objects.md states the rule).
struct ObjectClassParams {
  int min_visits = 3;              ///< fewer observations of its room: prior or unknown [count]
  double move_distance = 0.25;     ///< a centroid shift beyond this between sightings is a move [m]
  double dynamic_presence = 0.35;  ///< presence rate below this: dynamic [0,1]
  double static_presence = 0.6;    ///< never moved and present at least this often: static [0,1]
  double dynamic_move_rate = 0.8;  ///< moved at least this often between sightings: dynamic [0,1]
  std::string dynamic_kinds = "person,people,human";  ///< detector classes with a dynamic prior
  std::string semi_dynamic_kinds =
      "chair,box,bag,backpack,bicycle,cart,laptop,monitor,cup,bottle";  ///< semi_dynamic prior
  std::string static_kinds = "table,desk,shelf,cupboard,cabinet,sofa,couch";  ///< static prior
};

/// Objects 3: pick up or leave (object-identification paper, seeds/002 section 6): logistic
/// regression on the ten oriented-box features, batch gradient descent on standardised features.
struct PickupParams {
  double learning_rate = 0.5;  ///< gradient step on the mean log-loss [-]
  int iterations = 3000;       ///< batch gradient descent iterations [count]
  double l2 = 0.001;           ///< L2 penalty on the weights, not the bias [-]
  double threshold = 0.5;      ///< probability at or above which the object is picked up [0,1]
};

/// Objects 4: change report between two observations of a room (seeds/002 sections 4-5) and the
/// navigation goal for each new or moved object.
struct ChangeReportParams {
  double difference_distance = 0.04;  ///< one-way background subtraction (paper: 4 cm) [m]
  double cluster_tolerance = 0.03;    ///< single-linkage clustering distance (paper: 3 cm) [m]
  int min_points = 50;  ///< smaller clusters are noise [count] (paper: 400 for 680k-point laser
                        ///< scans; 50 at 1 cm voxels of RGB-D sweeps: BENCHMARKS.md issue 7)
  int max_points = 2000000;     ///< larger clusters are not objects [count]
  double moved_distance = 3.0;  ///< a vanished cluster this close with a similar box: "moved" [m]
  double moved_box_tolerance = 0.25;  ///< relative side-length difference still "similar" [-]
  double standoff = 0.5;              ///< goal distance from the object's box edge [m]
  double robot_radius = 0.3;          ///< footprint radius kept clear of obstacles [m]
  double grid_resolution = 0.05;      ///< 2D occupancy cell [m]
  double obstacle_min_height = 0.05;  ///< points higher above the floor are obstacles [m]
  double obstacle_max_height = 1.8;   ///< points higher than this do not block the robot [m]
  int goal_headings = 36;             ///< candidate goal directions around the object [count]
  double angular_bin = 0.00873;       ///< bins of the before scan's range image [rad]; 0: no check
  double range_margin = 0.05;  ///< the before scan must have seen this far behind a point [m]
  double min_seen_free = 0.5;  ///< share of a cluster whose place the before scan saw empty [0,1]
};

/// Objects 5: anomalies: (a) part of a converged meta-room removed with strong evidence,
/// (b) an object where its history gives it low likelihood.
struct AnomalyParams {
  int min_metaroom_observations = 5;  ///< (a) the meta-room is converged after this many [count]
  double removed_tolerance = 0.05;    ///< (a) clustering of the missing meta-room points; above
                                      ///< the sweeps' point spacing (3 cm at 4 m at 160x120) [m]
  int removed_min_points = 300;       ///< (a) smaller missing parts are not reported [count]
  double removed_min_seen_through = 0.6;  ///< (a) share of the part's observed points (seen
                                          ///< through or still there; hidden ones left out)
                                          ///< that the sweep saw through [0,1]
  int removed_min_seen_points = 150;      ///< (a) and at least this many seen through [count]
  double removed_min_observed = 0.2;      ///< (a) and the sweep observed (saw through or saw
                                          ///< still there) at least this share of the part's
                                          ///< points: a part it barely looked at is no evidence
                                          ///< [0,1]
  double angular_bin = 0.00873;           ///< (a) spherical bin around the sensor [rad]
  double range_margin = 0.05;             ///< (a) a ray must pass this far beyond a point [m]
  double missing_distance = 0.04;         ///< (a) a meta-room point with no observation point this
                                          ///< close is missing [m]
  int min_history = 8;                  ///< (b) sightings needed before a place is unusual [count]
  double place_radius = 1.0;            ///< (b) sightings within this radius share a place [m]
  double min_room_probability = 0.10;   ///< (b) smoothed p(room | object) below this: anomaly [0,1]
  double min_place_probability = 0.05;  ///< (b) smoothed p(place | object, room) below this [0,1]
  double min_kind_probability = 0.1;    ///< (b) smoothed p(kind | room) of a kind never seen in
                                        ///< the room, below this: unusual_kind [0,1]
  double part_merge_distance = 0.1;     ///< (a) missing parts whose footprints are this close
                                        ///< are one object (a shelf's boards) [m]
  int removed_min_piece_points = 10;    ///< (a) smaller missing clusters are dropped before
                                        ///< they are joined into parts [count]
};

/// Semi-dynamic paper (seeds/001) II-B: detector class -> category. Comma-separated class
/// names, compared case-insensitively; a class in none of the lists is ignored.
struct SemanticClassParams {
  std::string static_classes = "door";                  ///< never move: registration and map
  std::string semi_dynamic_classes = "box,chair,cart";  ///< registration only, never the map
  std::string dynamic_classes = "person";               ///< removed from registration and map
};

/// Semi-dynamic paper II-D: an object's points from its 2D box in an organized frame.
struct DetectionPointsParams {
  double min_score = 0.3;           ///< detections with a lower score are ignored [0,1]
  double voxel_leaf = 0.03;         ///< downsampling before clustering [m]
  double cluster_tolerance = 0.06;  ///< Euclidean clustering distance [m]
  int min_cluster_points = 5;       ///< smaller clusters (downsampled) are noise [count]
  double central_fraction =
      0.5;  ///< the box's central region the object must reach (share of width/height) [0,1]
  double floor_margin =
      0.03;  ///< points this close above the frame's floor are not the object [m]; 0 disables
};

/// Semi-dynamic paper II-E: the lambda rule.
struct SemiDynamicParams {
  double lambda = 1.0;  ///< a semi-dynamic centroid this close to a dynamic one is dynamic [m]
  /// Moving sequences: "lambda" (the paper's rule alone) or "lambda_motion" (ours: an object the
  /// lambda rule takes for carried stays semi-dynamic when an adjacent frame saw it in place, by
  /// its detections or its depth image, under the odometry prior: it did not move)
  std::string carried_rule = "lambda_motion";
  double carried_min_motion = 0.3;  ///< lambda_motion: an object that moved less is resting [m]
  /// Moving sequences: a person or carried box found in adjacent frames but missed in frame k is
  /// predicted there (constant velocity from its centroids, or held) and frame k's cluster in
  /// the predicted region is taken as it (semi_dynamic.hpp predict_missed_detections())
  bool predict_missed = true;
  double predict_margin = 0.3;    ///< the predicted region: the object's box grown by this [m]
  double predict_max_step = 1.5;  ///< one object's centroids in adjacent frames: closer [m]
  double predict_match_distance =
      0.6;  ///< a found object this close to a prediction: not missed [m]
  /// A missed carried object whose carrier (the nearest dynamic object within lambda in the
  /// adjacent frame) is found in frame k is predicted at the carrier's centroid there plus its
  /// offset from the carrier in the adjacent frame: both measured in one frame each, so the
  /// odometry prior's step error does not enter (false: constant velocity only, before session 9)
  bool predict_from_carrier = true;
  /// A prediction's candidates are clustered over its region's whole image window first; a
  /// cluster lying mostly inside the region and nowhere more than predict_margin beyond it is
  /// the object's, whole (its near face just outside the region too), the others (a wall or
  /// the corridor's end reaching into it: larger than the object can be) are background; the
  /// object is every such cluster. (false: the region cuts the candidates and the nearest
  /// cluster with its parts is the object, before session 9)
  bool predict_whole_clusters = true;
  /// A predicted object's place is occupied when an adjacent frame meets its points at their
  /// depth; returns of that frame this high above its floor plane at most are no answer (the
  /// floor behind a person's feet along a grazing ray is within carried_min_motion of them).
  /// 0: the floor answers too (before session 8) [m]
  double occupied_floor_band = 0.05;
};

/// The semi-dynamic selection over a whole sweep before its observation is built
/// (core/sweep_semantics.hpp): detected objects leave the map and feed object tracking.
struct SweepSemanticsParams {
  bool enabled = true;          ///< false: detections are ignored by the pipeline
  double merge_distance = 0.3;  ///< one class's objects of two frames this close in x-y: one [m]
  double voxel = 0.01;          ///< voxel leaf of a detected object's merged points [m]
  int min_points = 30;          ///< fewer points (after the voxel grid): not an object [count]
};

/// Semi-dynamic paper III-A: sequential ICP from the wheel-odometry prior.
struct SequentialRegistrationParams {
  std::string selection = "semi_dynamic";  ///< "all", "remove_dynamic" or "semi_dynamic"
  /// "icp_planar" (point-to-plane in x, y and yaw, overlap-gated, degeneracy-aware: the corridor
  /// experiment's best, bench/BENCHMARKS.md), "icp_plane" (PCL point-to-plane, 6 DOF) or "icp"
  /// (PCL point-to-point, as the paper)
  std::string method = "icp_planar";
  int local_map_frames = 1;  ///< target: this many previous frames (1: frame to frame) [count]
  double voxel_leaf = 0.05;  ///< source and target downsampling [m]
  double max_range = 8.0;    ///< farther returns are not registered [m]
  double max_correspondence = 0.3;    ///< ICP correspondence distance, coarse stage [m]
  double fine_correspondence = 0.08;  ///< ICP correspondence distance, fine stage and fitness [m]
  int max_iterations = 100;           ///< ICP iterations per stage at most [count]
  double epsilon = 1e-6;              ///< transformation epsilon for convergence [m]
  double max_fitness = 0.01;  ///< mean squared residual (fine stage) above which ICP failed [m^2]
  double max_correction_translation = 0.3;  ///< a larger correction of the odometry: fall back [m]
  double max_correction_rotation =
      0.1745;               ///< a larger correction of the odometry: fall back [rad]
  double map_voxel = 0.02;  ///< voxel leaf of the map built from the registered frames [m]
  /// icp_planar: an eigen-direction of the pairs' normal equations with less information than
  /// this (sum of squared normal components along it, about that many pairs facing it) keeps
  /// the odometry prior (solution remapping) [count]
  double min_constraint = 0.5;
  /// icp_planar: only points some frame of the target could see are paired (else they pull the
  /// estimate towards zero motion along a corridor)
  bool overlap_gating = true;
  /// Free-space evidence across the sequence's frames: a map point that another frame, at its
  /// estimated pose, saw clearly past (every pixel around its projection returned from farther
  /// behind it) was not there then: a moving person or carried box, detected or not; dropped
  bool free_space_filter = true;
  double free_space_margin = 0.1;  ///< seen past: the return lies this much behind it, at least [m]
  /// ... plus this times the viewing frame's depth squared (a Kinect's noise grows so) [1/m]
  double free_space_margin_quadratic = 0.01;
  int free_space_window = 1;  ///< every pixel this close to the projection must see past [px]
  /// > 0: a window with no return at all counts as seen past when the point lies nearer than
  /// this to the other frame (a sensor's range limit: a ray with nothing within it); 0: no return
  /// is no evidence [m]
  double free_space_no_return_range = 0.0;
  /// icp_planar, selection semi_dynamic: a pair whose source point lies on a detected static
  /// object (door) or a resting semi-dynamic object (box) weighs this much against 1 for the rest
  /// (the semantic knowledge of what is static, seeds/001 III-B; those faces fix the motion along
  /// a corridor) [1]
  double object_weight = 1.0;
  /// Multi-view confirmation of the map (ours): a map point enters the map only if some other
  /// frame returned at its depth there (confirmed_by_another_frame()), judged by the frames with
  /// a return around its projection ("returned") or by every frame that could have seen it
  /// ("viewable"); "all": unjudged points are dropped too; "off"
  std::string map_confirmation = "viewable";
  int confirmation_window = 1;  ///< a return this close to the projection confirms [px]
  /// icp_planar: the odometry step's standard deviation in x and y; with odometry_sigma_rotation
  /// > 0 the prior is fused with the pairs by information instead of min_constraint's hard
  /// projection; 0: off [m]
  double odometry_sigma_translation = 0.0;
  double odometry_sigma_rotation = 0.0;  ///< icp_planar: the odometry step's yaw deviation [rad]
  /// icp_planar, > 0: after the frame-to-frame pass frame k is also registered on its own to
  /// frames k-2 .. k-1-skip_edges (skip edges, each with the fallback rule), and every frame's
  /// pose is solved again from all edges together (a planar pose graph, each edge weighted by
  /// its pairs' normal equations); 0: off (the frame-to-frame estimates stand) [count]
  int skip_edges = 0;
  /// Constant-velocity motion model (ours, as KISS-ICP predicts each scan from the last
  /// registered motion): > 0, frame k's prior step is the information-weighted mean of the
  /// odometry step and the previous registered step (scaled by the frames' time intervals),
  /// this being the predicted step's standard deviation in translation: how much a robot's
  /// speed varies between frames, plus the previous step's own error; 0: off (the odometry step
  /// alone). ICP then starts there, and the directions its pairs do not observe (min_constraint)
  /// keep it [m]
  double motion_model_sigma_translation = 0.0;
  /// The predicted step's yaw deviation; 0: the yaw step is the odometry's alone [rad]
  double motion_model_sigma_rotation = 0.0;
  /// The odometry step's standard deviation the motion model is weighed against (the
  /// simulator's wheel odometry: 0.08 m along the step, 2 degrees; a robot's from calibration)
  /// [m]
  double motion_model_odometry_sigma_translation = 0.08;
  double motion_model_odometry_sigma_rotation = 0.035;  ///< the same for the yaw step [rad]
};

/// Moving sequences (issue 9): a sweep recorded while the robot drove is registered frame to
/// frame first (SequentialRegistrationParams), then processed as any observation.
struct MovingSequenceParams {
  bool enabled = true;      ///< false: every sweep is taken as recorded standing still
  double min_travel = 0.2;  ///< frames' odometry positions spread farther: a moving sequence [m]
};

/// A meta-room update that would remove most of the meta-room is a registration that converged
/// to a wrong pose (every point then differs by more than the difference threshold), not a room
/// that changed: the pipeline keeps the meta-room and says so.
struct UpdateGuardParams {
  double max_removed_fraction = 0.3;  ///< an update removing more of the meta-room is refused [0,1]
};

/// The meta-room as published (stored version, queries, exports, DDS): the core plus the shell
/// layer, every point projected onto the PCA plane of its neighbourhood in that cloud, so a far
/// wall's 1-2 cm depth-noise band (mostly the first observation's samples, which two orders keep
/// differently: paper Table I) is published as a sheet. The update and its registration keep
/// the raw core (NDT against a sheet slips: BENCHMARKS.md issue 4, session 10 (cons)); the store
/// keeps that core apart from the published version (docs/storage.md, metaroom_cores).
struct PublishParams {
  /// Neighbourhood radius of the plane fit; planes are fitted to the published cloud as it is,
  /// so the result does not depend on the order of the observations. On since session 11:
  /// consistency better on every seed at 640x480 and 320x240, every other figure kept
  /// (BENCHMARKS.md issue 4, "Session 11 (pub)"). 0: off (core + layer as they are) [m]
  double surface_radius = 0.04;
  double surface_max_curvature =
      0.08;                         ///< lambda_min / sum above this: an edge, left alone [ratio]
  int surface_min_neighbours = 10;  ///< fewer points within the radius: left alone [count]
  double surface_max_shift = 0.02;  ///< a point farther from its plane is left alone [m]
  /// Publish incrementally: a point with no core or layer point added or removed within
  /// surface_radius keeps its previously published position, only the others are fitted again
  /// (published_cloud_incremental: the same cloud bit for bit, BENCHMARKS.md issue 4, "Session
  /// 12 (incpub)"). The first publication, and one after a restart, fit every point. [bool]
  bool incremental = true;
  /// After the projection, the shell's points (within shell_lattice_distance of the floor, the
  /// ceiling or a bounding wall) are published as the cells of a lattice of this side on their
  /// plane, anchored at the room polygon's corners (core/shell_lattice.hpp): every order samples
  /// a wall alike where it saw it. 0: off [m]
  double shell_lattice = 0.0;
  double shell_lattice_distance = 0.02;  ///< ... points this near a plane are its shell [m]
  double shell_lattice_gap = 0.04;  ///< ... gaps between sampled cells narrower than this fill [m]
};

/// Every core stage's parameters together, as the pipeline takes them.
struct CoreParams {
  ObservationParams observation;
  RoomBoundsParams room_bounds;
  RegistrationParams registration;
  DifferenceParams difference;
  ClusteringParams clustering;
  OcclusionParams occlusion;
  SlidingWindowParams sliding_window;
  DynamicClusterParams dynamic_clusters;
  SemanticClassParams semantic_classes;
  DetectionPointsParams detection_points;
  SemiDynamicParams semi_dynamic;
  SweepSemanticsParams sweep_semantics;
  SequentialRegistrationParams sequential_registration;
  MovingSequenceParams moving_sequence;
  UpdateGuardParams update_guard;
  PublishParams publish;
  ReidParams reid;
  ObjectClassParams object_class;
  PickupParams pickup;
  ChangeReportParams change_report;
  AnomalyParams anomaly;
};

}  // namespace metaroom
