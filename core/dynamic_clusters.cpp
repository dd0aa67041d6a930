#include "core/dynamic_clusters.hpp"

#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/pcl_adapters.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace metaroom {
namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
/// A planar cluster that is no wall or floor sliver: small, and (bounds given) no point near the
/// floor, the ceiling or a bounding wall plane.
bool small_and_inside(const DynamicCluster& c, const DynamicClusterParams& p,
                      const RoomBounds* bounds, bool floor_allowed = false,
                      bool horizontal_allowed = false) {
  if (!(p.planar_keep_extent > 0.0)) return false;
  if (static_cast<double>(c.box.sides.maxCoeff()) > p.planar_keep_extent) return false;
  // A strip is the edge of a board or a desk re-seen; a horizontal patch a table or shelf top.
  if (static_cast<double>(c.box.sides[1]) < p.planar_min_width) return false;
  if (!horizontal_allowed &&
      std::abs(static_cast<double>(c.box.axes.col(2).z())) > p.planar_max_normal_z)
    return false;
  if (!bounds) return false;  // without the bounds a poster on a wall looks like a screen
  const double d = p.planar_bound_distance;
  for (const auto& q : c.points.xyz) {
    const Eigen::Vector3d x = q.cast<double>();
    if ((!floor_allowed && x.z() < bounds->floor_z + d) || x.z() > bounds->ceiling_z - d)
      return false;
    if (bounds->from_walls)
      for (const Eigen::Vector4d& w : bounds->walls)
        if (std::abs(w.head<3>().dot(x) + w.w()) < d) return false;
  }
  return true;
}

/// The size gate of one component: min_points, or beyond full_range (the camera's full-density
/// range) the returns an object of that size gives there (falling with the square of the range
/// once the sensor's samples are sparser than the voxel grid).
std::size_t min_points_at(const PointCloud& d, const std::vector<std::size_t>& c,
                          const Eigen::Vector3f& origin, const DynamicClusterParams& p,
                          double full_range) {
  const auto full = static_cast<std::size_t>(std::max(0, p.min_points));
  if (!p.range_scaled_min_points || !(full_range > 0.0) || c.size() >= full || c.empty())
    return full;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i : c) sum += d.xyz[i].cast<double>();
  const double range = (sum / static_cast<double>(c.size()) - origin.cast<double>()).norm();
  if (range <= full_range) return full;
  const double k = full_range / range;
  return static_cast<std::size_t>(std::ceil(static_cast<double>(full) * k * k));
}

}  // namespace

double full_density_range(double pixel_pitch, double voxel_leaf) {
  if (!(pixel_pitch > 0.0) || !(voxel_leaf > 0.0) || !std::isfinite(pixel_pitch)) return 0.0;
  return voxel_leaf / pixel_pitch;
}

double planar_fraction(const PointCloud& cloud, double distance) {
  if (cloud.size() < 3) return 1.0;  // degenerate: a point or a pair is "planar"
  auto pc = to_pcl_xyz(cloud);
  pcl::SACSegmentation<pcl::PointXYZ> seg(false);  // false: fixed seed, deterministic
  seg.setOptimizeCoefficients(false);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(distance);
  seg.setMaxIterations(200);
  seg.setInputCloud(pc);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeffs;
  seg.segment(inliers, coeffs);
  return static_cast<double>(inliers.indices.size()) / static_cast<double>(cloud.size());
}

DynamicClustersResult extract_dynamic_clusters(const PointCloud& observation,
                                               const PointCloud& metaroom,
                                               const DifferenceParams& difference_params,
                                               const DynamicClusterParams& params,
                                               const RoomBounds* bounds,
                                               const std::vector<Mover>* movers,
                                               double mover_tolerance, double full_density_range) {
  DynamicClustersResult r;
  if (!(params.max_range > 0.0) || !(params.plane_distance > 0.0) ||
      !(params.max_planar_fraction > 0.0 && params.max_planar_fraction <= 1.0) ||
      !(params.range_coefficient >= 0.0) || !std::isfinite(params.range_coefficient) ||
      !(params.planar_keep_extent >= 0.0) || !(params.planar_bound_distance >= 0.0) ||
      !(full_density_range >= 0.0) || !std::isfinite(full_density_range)) {
    r.failure =
        "dynamic clusters need max_range > 0, plane_distance > 0, max_planar_fraction in (0, 1], "
        "range_coefficient >= 0, planar_keep_extent >= 0, planar_bound_distance >= 0, "
        "full_density_range >= 0";
    return r;
  }
  auto t0 = std::chrono::steady_clock::now();
  // Depth noise grows with the square of the range: a fixed 1 cm threshold would call most of
  // a far wall "dynamic" (docs/metaroom.md, dynamic clusters).
  const DifferenceResult diff =
      difference_range_scaled(observation, metaroom, difference_params, params.range_coefficient,
                              observation.sensor_origin);
  if (!diff.ok) {
    r.failure = "difference: " + diff.failure;
    return r;
  }
  const PointCloud d = select(observation, diff.indices);
  r.difference_points = d.size();
  r.seconds_difference = since(t0);

  t0 = std::chrono::steady_clock::now();
  // Clustering without the size filter first, so that each rejection reason is counted.
  const ClusteringResult cl =
      cluster_euclidean(d, params.tolerance, 1, std::max(1, params.max_points) + 1);
  if (!cl.ok) {
    r.failure = "clustering: " + cl.failure;
    return r;
  }
  r.seconds_clustering = since(t0);
  r.components = cl.components;
  r.too_large = cl.too_large;

  t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3f origin = observation.sensor_origin;
  for (const auto& c : cl.clusters) {
    if (c.size() < min_points_at(d, c, origin, params, full_density_range)) {
      ++r.too_small;
      continue;
    }
    if (c.size() > static_cast<std::size_t>(params.max_points)) {
      ++r.too_large;
      continue;
    }
    DynamicCluster dc;
    dc.points = select(d, c);
    dc.centroid = centroid(dc.points);
    dc.range = static_cast<double>((dc.centroid - origin).norm());
    if (dc.range > params.max_range) {
      ++r.too_far;
      continue;
    }
    dc.planar_fraction = planar_fraction(dc.points, params.plane_distance);
    dc.box = oriented_box(dc.points);
    if (dc.planar_fraction > params.max_planar_fraction) {
      // Or a patch standing on the floor shaped like something that moved before: a box seen
      // face-on (planar_mover_keep; its descriptor without the floor, as the movers').
      const auto mover_like = [&] {
        if (!params.planar_mover_keep || !movers || movers->empty() ||
            !small_and_inside(dc, params, bounds, true))
          return false;
        const Mover m =
            describe_mover(off_room_shell(dc.points, *bounds, params.planar_bound_distance));
        // ... where that mover stood (its footprint): a box stays where it was put, while
        // shelf and desk faces on the floor would match some mover's shape anywhere.
        return std::any_of(movers->begin(), movers->end(), [&](const Mover& o) {
          return o.seen_standing && matches_mover(m, o, mover_tolerance) &&
                 within_footprint(m, o, mover_tolerance);
        });
      };
      if (!small_and_inside(dc, params, bounds, params.planar_floor_keep) && !mover_like()) {
        // A horizontal patch off the floor may be a chair's seat seen from above: kept for the
        // change evidence to confirm (planar_top_needs_free), not a sliver yet.
        if (!params.planar_top_needs_free || !small_and_inside(dc, params, bounds, false, true)) {
          ++r.planar;
          continue;
        }
        dc.needs_free_before = true;
      }
      ++r.planar_kept;
    }
    dc.indices.reserve(c.size());
    for (std::size_t i : c) dc.indices.push_back(diff.indices[i]);
    dc.point_count = c.size();
    r.clusters.push_back(std::move(dc));
  }
  r.seconds_filter = since(t0);
  r.ok = true;
  return r;
}

}  // namespace metaroom
