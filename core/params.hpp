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
  int outlier_mean_k = 30;          ///< statistical outlier removal neighbours [count]
  double outlier_stddev = 1.0;      ///< statistical outlier removal threshold [sigma]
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
};

/// Stage 3: registration of an observation to the meta-room (paper IV-B).
struct RegistrationParams {
  std::string method = "ndt";        ///< "ndt", "gicp" or "icp_plane"
  double source_voxel = 0.2;         ///< source downsampling before registration [m]
  double ndt_resolution = 0.5;       ///< NDT cell size [m]
  double ndt_step = 0.1;             ///< NDT line-search step [m]
  double epsilon = 0.01;             ///< transformation epsilon for convergence [m]
  int max_iterations = 100;          ///< iterations at most [count]
  double max_correspondence = 0.10;  ///< ICP/GICP correspondence distance [m]
  double max_fitness = 0.01;         ///< mean squared residual above which it failed [m^2]
  double max_translation = 0.5;      ///< larger corrections of the prior are rejected [m]
  double max_rotation = 0.35;        ///< larger corrections of the prior are rejected [rad]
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
};

/// Stage 7: the sliding-window analyser for static clusters left out (paper IV-C).
struct SlidingWindowParams {
  int window = 5;                   ///< past observations considered [count]
  double min_fraction = 0.6;        ///< share of the window a cluster must recur in [0,1]
  double centroid_distance = 0.05;  ///< recurring clusters' centroids are this close [m]
  double max_vfh_distance =
      0.25;              ///< VFH histograms this close (normalised L1) look the same [0,2]
  int min_points = 100;  ///< smaller clusters are not considered [count]
};

/// Stage 8: dynamic clusters of observation (-) meta-room.
struct DynamicClusterParams {
  double tolerance = 0.03;  ///< Euclidean clustering tolerance [m]
  int min_points = 50;  ///< below this a cluster is noise [count] (reference: 500; cups need less)
  int max_points = 100000;  ///< above this it is not an object [count]
  double max_range = 4.0;   ///< clusters whose centroid is farther from the sensor are dropped [m]
  double max_planar_fraction = 0.9;  ///< clusters more planar than this are wall slivers [0,1]
  double plane_distance = 0.02;      ///< RANSAC distance for the planarity test [m]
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
};

}  // namespace metaroom
