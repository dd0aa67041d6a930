#pragma once
// Stage 1 (paper V): the frames of a sweep -> one registered, voxelized room observation in the
// map frame. Each frame is range-filtered and voxelized, refined by ICP from the robot's pose
// estimate against what is already merged (falling back to the estimate when ICP fails or the
// correction is implausible), merged, voxelized again and cleaned of statistical outliers.
// The label channel is carried through untouched (simulator ground truth); no algorithm reads it.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/sweep.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

/// One room observation: what the rest of the pipeline consumes.
struct Observation {
  PointCloud cloud;  ///< map frame, voxelized, outliers removed; cloud.sensor_origin = sweep origin
  std::int64_t stamp_ns = 0;  ///< [ns since the Unix epoch, UTC]
  /// The angular size of one camera pixel, 1 / sqrt(fx fy) of the first usable frame: where the
  /// camera's samples become sparser than the voxel grid (DynamicClusterParams::
  /// range_scaled_min_points). 0: unknown (a cloud registered elsewhere) [rad]
  double pixel_pitch = 0.0;
};

/// How one frame's pose was refined.
struct FrameRefinement {
  bool converged = false;               ///< ICP converged with acceptable fitness
  double fitness = 0.0;                 ///< ICP mean squared residual [m^2]
  double correction_translation = 0.0;  ///< |t| of the ICP correction of the prior [m]
  double correction_rotation = 0.0;     ///< angle of the ICP correction of the prior [rad]
  bool used_prior = true;               ///< true: the robot's estimate was kept
  std::size_t points = 0;               ///< points after range filter and voxel grid [count]
  std::string note;                     ///< why the prior was kept (empty when refined or first)
  Eigen::Isometry3d T_map_camera = Eigen::Isometry3d::Identity();  ///< the pose used
};

struct ObservationResult {
  bool ok = false;
  std::string failure;  ///< why not ok (empty when ok)
  Observation observation;
  std::vector<FrameRefinement> frames;
  std::size_t input_points = 0;      ///< finite points in all frames [count]
  std::size_t range_dropped = 0;     ///< dropped by the range filter [count]
  std::size_t merged_points = 0;     ///< after merging and the final voxel grid [count]
  std::size_t outliers_removed = 0;  ///< removed by statistical outlier removal [count]
  std::size_t frames_refined = 0;    ///< frames whose ICP correction was applied [count]
  double seconds_filter = 0.0;       ///< range filter + per-frame voxel grid [s]
  double seconds_icp = 0.0;          ///< frame refinement [s]
  double seconds_merge = 0.0;        ///< merged voxel grid [s]
  double seconds_outliers = 0.0;     ///< statistical outlier removal [s]
  double seconds_total = 0.0;        ///< [s]
};

/// Frames -> observation. The sweep origin is the mean camera position of the used poses.
/// Frames whose cloud is empty, inconsistent or whose pose is not finite are reported (ok=false
/// when no frame is usable).
ObservationResult build_observation(const Sweep& sweep, const ObservationParams& params);

/// A cloud already registered in the map frame (e.g. a PCD with VIEWPOINT) -> observation.
/// `cloud_map.sensor_origin` is the sensor position; the range filter is applied around it.
ObservationResult observation_from_cloud(const PointCloud& cloud_map, std::int64_t stamp_ns,
                                         const ObservationParams& params);

/// Statistical outlier removal (pcl::StatisticalOutlierRemoval) keeping channels.
/// Returns the kept points; `removed` receives how many were dropped.
PointCloud remove_statistical_outliers(const PointCloud& cloud, int mean_k, double stddev,
                                       std::size_t* removed = nullptr);

/// Statistical outlier removal for a range camera whose pixels are `pitch` [rad] wide, seen from
/// `origin`, after a voxel grid of `leaf` [m]: the mean distance to the mean_k nearest neighbours
/// is measured in sample spacings at the point's range, and a point is removed only when it is
/// above SOR's mean + stddev sigma of that AND sparser than any surface the camera samples (up to
/// 85 deg incidence). Plain SOR cuts its sigma tail even when nothing is an outlier: on
/// office-week that is 30-40 % of the far walls' returns (BENCHMARKS.md issue 4, session 7
/// (conv)). Not used by build_observation yet (measured there, not made the default).
PointCloud remove_range_scaled_outliers(const PointCloud& cloud, const Eigen::Vector3f& origin,
                                        double pitch, double leaf, int mean_k, double stddev,
                                        std::size_t* removed = nullptr);

}  // namespace metaroom
