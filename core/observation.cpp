// Stage 1 (paper V): "The data acquired at each individual position is first filtered (and
// downsampled) through a voxel grid with a leaf size of 1 cm ... and then registered together
// using the ICP algorithm. The robot position ... gives a good initial estimate for the pose of
// each individual scan ... we run a statistical outlier removal procedure [21]."
// GCC 12 at -O3 reports false positives inside PCL's search templates: silenced for this file.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"

#include "core/observation.hpp"

#include "core/pcl_adapters.hpp"
#include "core/registration.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/filters/statistical_outlier_removal.h>

#include <chrono>
#include <cmath>

namespace metaroom {
namespace {

using Clock = std::chrono::steady_clock;

// A frame's ICP correction is applied only when it lowers the mean squared residual to this
// share of the prior's, or raises the overlap by this much.
constexpr double kMinImprovement = 0.8;
constexpr double kMinOverlapGain = 0.05;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string check_params(const ObservationParams& p) {
  if (!(p.voxel_leaf > 0.0) || !std::isfinite(p.voxel_leaf)) return "voxel_leaf must be positive";
  if (!(p.min_range >= 0.0) || !(p.max_range > p.min_range)) {
    return "min_range must be >= 0 and below max_range";
  }
  if (p.icp_max_iterations < 0 || p.outlier_mean_k < 0) return "counts must not be negative";
  if (p.icp_max_iterations > 0 && (!(p.icp_voxel > 0.0) || !(p.icp_max_correspondence > 0.0))) {
    return "icp_voxel and icp_max_correspondence must be positive";
  }
  return {};
}

/// Finite points within [min_range, max_range] of `origin`, channels kept.
PointCloud range_filter(const PointCloud& cloud, const Eigen::Vector3f& origin, double min_range,
                        double max_range, std::size_t* finite, std::size_t* dropped) {
  const float lo2 = static_cast<float>(min_range * min_range);
  const float hi2 = static_cast<float>(max_range * max_range);
  std::vector<std::size_t> keep;
  keep.reserve(cloud.size());
  std::size_t n_finite = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    ++n_finite;
    const float r2 = (p - origin).squaredNorm();
    if (r2 >= lo2 && r2 <= hi2) keep.push_back(i);
  }
  *finite += n_finite;
  *dropped += n_finite - keep.size();
  return select(cloud, keep);
}

/// The points of `cloud` inside the box [lo, hi].
PointCloud crop_box(const PointCloud& cloud, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) keep.push_back(i);
  }
  return select(cloud, keep);
}

/// Merged voxel grid, then outlier removal: the tail both entry points share.
void finish(PointCloud merged, const ObservationParams& params, ObservationResult& r) {
  auto t = Clock::now();
  PointCloud voxelized = voxel_downsample(merged, params.voxel_leaf);
  merged.clear();
  r.merged_points = voxelized.size();
  r.seconds_merge = seconds_since(t);
  t = Clock::now();
  if (params.outlier_mean_k > 0) {
    voxelized = remove_statistical_outliers(voxelized, params.outlier_mean_k, params.outlier_stddev,
                                            &r.outliers_removed);
  }
  r.seconds_outliers = seconds_since(t);
  r.observation.cloud = std::move(voxelized);
  if (r.observation.cloud.empty()) {
    r.ok = false;
    r.failure = "no points left after filtering";
  } else {
    r.ok = true;
  }
}

}  // namespace

PointCloud remove_statistical_outliers(const PointCloud& cloud, int mean_k, double stddev,
                                       std::size_t* removed) {
  if (removed) *removed = 0;
  if (mean_k <= 0 || cloud.size() <= static_cast<std::size_t>(mean_k)) return cloud;
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(to_pcl_xyz(cloud));
  sor.setMeanK(mean_k);
  sor.setStddevMulThresh(stddev);
  pcl::Indices kept;
  sor.filter(kept);
  std::vector<std::size_t> idx(kept.begin(), kept.end());
  if (removed) *removed = cloud.size() - idx.size();
  return select(cloud, idx);
}

ObservationResult build_observation(const Sweep& sweep, const ObservationParams& params) {
  const auto t0 = Clock::now();
  ObservationResult r;
  r.observation.stamp_ns = sweep.start_ns;
  if (std::string why = check_params(params); !why.empty()) {
    r.failure = "invalid observation parameters: " + why;
    return r;
  }
  if (sweep.frames.empty()) {
    r.failure = "the sweep has no frames";
    return r;
  }

  RegistrationParams icp;
  icp.method = "icp_plane";
  icp.source_voxel = params.icp_voxel;
  icp.target_voxel = params.icp_voxel;
  icp.max_correspondence = params.icp_max_correspondence;
  icp.max_iterations = params.icp_max_iterations;
  icp.max_fitness = params.icp_max_fitness;
  icp.max_translation = params.icp_max_translation;
  icp.max_rotation = params.icp_max_rotation;
  icp.min_inlier_fraction = params.icp_min_overlap;

  PointCloud merged;      // full resolution (per-frame voxelized), map frame
  PointCloud merged_icp;  // at icp_voxel: the ICP target
  Eigen::Vector3d origin_sum = Eigen::Vector3d::Zero();
  std::size_t used = 0;
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    const Frame& frame = sweep.frames[f];
    FrameRefinement fr;
    fr.T_map_camera = frame.T_map_camera;
    auto unusable = [&](std::string why) {
      fr.note = "frame " + std::to_string(f) + " skipped: " + why;
      r.frames.push_back(fr);
    };
    if (!frame.cloud_camera.consistent()) {
      unusable("channel lengths differ from the point count");
      continue;
    }
    if (!frame.T_map_camera.matrix().allFinite()) {
      unusable("T_map_camera is not finite");
      continue;
    }
    auto t = Clock::now();
    PointCloud cam = range_filter(frame.cloud_camera, Eigen::Vector3f::Zero(), params.min_range,
                                  params.max_range, &r.input_points, &r.range_dropped);
    cam = voxel_downsample(cam, params.voxel_leaf);
    cam.sensor_origin = Eigen::Vector3f::Zero();
    r.seconds_filter += seconds_since(t);
    fr.points = cam.size();
    if (cam.empty()) {
      unusable("no returns within range");
      continue;
    }

    PointCloud map = transformed(cam, frame.T_map_camera);
    if (!merged.empty() && params.icp_max_iterations > 0) {
      t = Clock::now();
      const PointCloud source = voxel_downsample(map, params.icp_voxel);
      // Only the merged points near this frame can correspond: a local target is much smaller.
      const Bounds b = bounds(source);
      const Eigen::Vector3f grow =
          Eigen::Vector3f::Constant(static_cast<float>(2.0 * params.icp_max_correspondence));
      const PointCloud target = crop_box(merged_icp, b.min - grow, b.max + grow);
      const RegistrationResult reg =
          register_clouds(source, target, Eigen::Isometry3d::Identity(), icp);
      fr.fitness = reg.fitness;
      fr.correction_translation = reg.correction_translation;
      fr.correction_rotation = reg.correction_rotation;
      // Point-to-plane ICP on frames that overlap little can slide along walls without
      // improving anything: a correction must also explain the data better than the prior.
      const bool improves = reg.fitness < kMinImprovement * reg.initial_fitness ||
                            reg.inlier_fraction > reg.initial_inlier_fraction + kMinOverlapGain;
      if (reg.converged && !improves) {
        fr.note = "prior kept: the ICP correction does not improve the fit (fitness " +
                  std::to_string(reg.initial_fitness) + " -> " + std::to_string(reg.fitness) +
                  " m^2)";
      } else if (reg.converged) {
        fr.converged = true;
        fr.used_prior = false;
        fr.T_map_camera = reg.T_target_source * frame.T_map_camera;
        map = transformed(cam, fr.T_map_camera);
        ++r.frames_refined;
      } else {
        fr.note = "prior kept: " + reg.failure;
      }
      r.seconds_icp += seconds_since(t);
    }
    origin_sum += fr.T_map_camera.translation();
    ++used;
    append(merged_icp, voxel_downsample(map, params.icp_voxel));
    append(merged, map);
    r.frames.push_back(fr);
  }
  if (used == 0) {
    r.failure = "no usable frame in the sweep";
    for (const auto& fr : r.frames) r.failure += "; " + fr.note;
    r.seconds_total = seconds_since(t0);
    return r;
  }
  merged_icp.clear();
  finish(std::move(merged), params, r);
  r.observation.cloud.sensor_origin = (origin_sum / static_cast<double>(used)).cast<float>();
  r.seconds_total = seconds_since(t0);
  return r;
}

ObservationResult observation_from_cloud(const PointCloud& cloud_map, std::int64_t stamp_ns,
                                         const ObservationParams& params) {
  const auto t0 = Clock::now();
  ObservationResult r;
  r.observation.stamp_ns = stamp_ns;
  if (std::string why = check_params(params); !why.empty()) {
    r.failure = "invalid observation parameters: " + why;
    return r;
  }
  if (!cloud_map.consistent()) {
    r.failure = "channel lengths differ from the point count";
    return r;
  }
  if (!cloud_map.sensor_origin.allFinite()) {
    r.failure = "the sensor origin is not finite";
    return r;
  }
  auto t = Clock::now();
  PointCloud kept = range_filter(cloud_map, cloud_map.sensor_origin, params.min_range,
                                 params.max_range, &r.input_points, &r.range_dropped);
  r.seconds_filter = seconds_since(t);
  if (kept.empty()) {
    r.failure = r.input_points == 0 ? "the cloud has no finite points"
                                    : "no points within the range limits";
    r.seconds_total = seconds_since(t0);
    return r;
  }
  finish(std::move(kept), params, r);
  r.observation.cloud.sensor_origin = cloud_map.sensor_origin;
  r.seconds_total = seconds_since(t0);
  return r;
}

}  // namespace metaroom
