#include "core/detection_points.hpp"

#include "core/pcl_adapters.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace metaroom {

namespace {

bool finite_point(const Eigen::Vector3f& p) { return p.allFinite(); }

bool frame_is_organized(const Frame& frame) {
  return frame.width > 0 && frame.height > 0 &&
         frame.cloud_camera.size() ==
             static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height);
}

// Least-squares plane through `points`: unit normal (oriented along `up`) and offset.
bool fit_plane(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& up,
               Eigen::Vector4f* plane) {
  if (points.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  if (solver.info() != Eigen::Success) return false;
  Eigen::Vector3d n = solver.eigenvectors().col(0);  // smallest eigenvalue first
  if (n.dot(up.cast<double>()) < 0.0) n = -n;
  plane->head<3>() = n.cast<float>();
  (*plane)[3] = static_cast<float>(-n.dot(mean));
  return true;
}

}  // namespace

FloorPlane estimate_floor_plane(const Frame& frame) {
  FloorPlane floor;
  if (!frame_is_organized(frame)) {
    floor.note = "frame cloud does not match width x height";
    return floor;
  }
  if (!frame.T_map_camera.matrix().allFinite()) {
    floor.note = "T_map_camera is not finite";
    return floor;
  }
  // The map's up axis (z) seen from the camera.
  const Eigen::Vector3f up =
      (frame.T_map_camera.rotation().transpose() * Eigen::Vector3d::UnitZ()).cast<float>();
  std::vector<float> heights;
  std::vector<std::size_t> finite;
  heights.reserve(frame.cloud_camera.size());
  for (std::size_t i = 0; i < frame.cloud_camera.size(); ++i) {
    const auto& p = frame.cloud_camera.xyz[i];
    if (!finite_point(p)) continue;
    heights.push_back(up.dot(p));
    finite.push_back(i);
  }
  if (heights.size() < 100) {
    floor.note = "fewer than 100 finite points";
    return floor;
  }
  constexpr float kBin = 0.02f;   // height histogram bin [m]
  constexpr float kBand = 0.06f;  // half-width of the band the plane is first fitted to [m]
  const float lo = *std::min_element(heights.begin(), heights.end());
  const float hi = *std::max_element(heights.begin(), heights.end());
  const std::size_t bins = static_cast<std::size_t>((hi - lo) / kBin) + 1;
  std::vector<std::size_t> histogram(bins, 0);
  for (float h : heights) ++histogram[static_cast<std::size_t>((h - lo) / kBin)];
  const std::size_t needed = std::max<std::size_t>(50, heights.size() / 20);
  float band_centre = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t b = 0; b < bins; ++b) {
    std::size_t count = histogram[b];
    if (b > 0) count += histogram[b - 1];
    if (b + 1 < bins) count += histogram[b + 1];
    if (count >= needed) {
      band_centre = lo + (static_cast<float>(b) + 0.5f) * kBin;
      break;
    }
  }
  if (!std::isfinite(band_centre)) {
    floor.note = "no height band holds 5% of the points";
    return floor;
  }
  std::vector<Eigen::Vector3f> band;
  for (std::size_t k = 0; k < heights.size(); ++k) {
    if (std::abs(heights[k] - band_centre) <= kBand)
      band.push_back(frame.cloud_camera.xyz[finite[k]]);
  }
  Eigen::Vector4f plane;
  if (!fit_plane(band, up, &plane)) {
    floor.note = "plane fit failed";
    return floor;
  }
  // Refit to the points near the first plane (drops object bottoms caught in the band).
  constexpr float kInlier = 0.02f;  // [m]
  std::vector<Eigen::Vector3f> inliers;
  for (const auto& p : band) {
    if (std::abs(plane.head<3>().dot(p) + plane[3]) <= kInlier) inliers.push_back(p);
  }
  if (!fit_plane(inliers, up, &plane)) {
    floor.note = "plane refit failed";
    return floor;
  }
  const float cos_tilt = plane.head<3>().dot(up);
  if (cos_tilt < std::cos(15.0f * static_cast<float>(M_PI) / 180.0f)) {
    floor.note = "lowest plane is tilted more than 15 degrees from up";
    return floor;
  }
  floor.inliers = 0;
  for (std::size_t idx : finite) {
    const auto& p = frame.cloud_camera.xyz[idx];
    if (std::abs(plane.head<3>().dot(p) + plane[3]) <= kInlier) ++floor.inliers;
  }
  floor.coefficients_camera = plane;
  floor.valid = true;
  return floor;
}

DetectionPointsResult detection_points(const Frame& frame, const Detection& detection,
                                       const DetectionPointsParams& params, const FloorPlane* floor,
                                       const std::vector<std::uint8_t>* excluded) {
  DetectionPointsResult r;
  if (!frame_is_organized(frame)) {
    r.note = "frame cloud does not match width x height";
    return r;
  }
  if (excluded && excluded->size() != frame.cloud_camera.size()) {
    r.note = "exclusion mask does not match the frame";
    return r;
  }
  if (!(detection.score >= params.min_score)) {
    r.note = "score below min_score";
    return r;
  }
  if (detection.x_min > detection.x_max || detection.y_min > detection.y_max) {
    r.note = "inverted box";
    return r;
  }
  const int x0 = std::max(detection.x_min, 0);
  const int y0 = std::max(detection.y_min, 0);
  const int x1 = std::min(detection.x_max, frame.width - 1);
  const int y1 = std::min(detection.y_max, frame.height - 1);
  if (x0 > x1 || y0 > y1) {
    r.note = "box outside the image";
    return r;
  }
  r.clipped = x0 != detection.x_min || y0 != detection.y_min || x1 != detection.x_max ||
              y1 != detection.y_max;

  // 1-2: the box's finite points, floor points set aside.
  const bool use_floor = floor && floor->valid && params.floor_margin > 0.0;
  const auto& xyz = frame.cloud_camera.xyz;
  std::vector<std::size_t> box;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(frame.width) +
                            static_cast<std::size_t>(x);
      if (!finite_point(xyz[i])) continue;
      ++r.box_points;
      if (excluded && (*excluded)[i]) {
        ++r.excluded_points;
        continue;
      }
      if (use_floor) {
        const Eigen::Vector4f& f = floor->coefficients_camera;
        if (f.head<3>().dot(xyz[i]) + f[3] <= static_cast<float>(params.floor_margin)) {
          ++r.floor_points;
          continue;
        }
      }
      box.push_back(i);
    }
  }
  const std::string clip_note = r.clipped ? "box clipped to the image; " : "";
  if (box.empty()) {
    r.note = clip_note + (r.box_points == 0 ? "no points in the box"
                                            : "only floor or other objects in the box");
    return r;
  }

  // 3: downsample and cluster (paper II-D).
  PointCloud box_cloud;
  box_cloud.xyz.reserve(box.size());
  for (std::size_t i : box) box_cloud.xyz.push_back(xyz[i]);
  const PointCloud down = voxel_downsample(box_cloud, params.voxel_leaf);
  auto down_pcl = to_pcl_xyz(down);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(down_pcl);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(params.cluster_tolerance);
  ec.setMinClusterSize(std::max(1, params.min_cluster_points));
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(down_pcl);
  ec.extract(clusters);
  r.clusters = clusters.size();
  if (clusters.empty()) {
    r.note = clip_note + "no cluster of min_cluster_points in the box";
    return r;
  }
  std::vector<int> cluster_of(down.size(), -1);
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    for (int idx : clusters[c].indices)
      cluster_of[static_cast<std::size_t>(idx)] = static_cast<int>(c);
  }

  // 5 (needed by 4): each full-resolution point takes the cluster of its nearest downsampled point.
  pcl::KdTreeFLANN<pcl::PointXYZ> nearest;
  nearest.setInputCloud(down_pcl);
  std::vector<int> point_cluster(box.size(), -1);
  std::vector<int> k_index(1);
  std::vector<float> k_dist(1);
  for (std::size_t k = 0; k < box.size(); ++k) {
    const auto& p = xyz[box[k]];
    if (nearest.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, k_index, k_dist) == 1) {
      point_cluster[k] = cluster_of[static_cast<std::size_t>(k_index[0])];
    }
  }

  // 4: the nearest cluster among those that reach well into the box's central region (the
  // background lies behind the object; a detector centres its box on the object).
  const double f = std::clamp(params.central_fraction, 0.0, 1.0);
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double hw = 0.5 * f * (x1 - x0 + 1), hh = 0.5 * f * (y1 - y0 + 1);
  std::vector<std::size_t> central(clusters.size(), 0), total(clusters.size(), 0);
  std::vector<std::vector<float>> ranges(clusters.size());
  for (std::size_t k = 0; k < box.size(); ++k) {
    if (point_cluster[k] < 0) continue;
    const auto c = static_cast<std::size_t>(point_cluster[k]);
    const std::size_t x = box[k] % static_cast<std::size_t>(frame.width);
    const std::size_t y = box[k] / static_cast<std::size_t>(frame.width);
    ++total[c];
    ranges[c].push_back(xyz[box[k]].norm());
    if (std::abs(static_cast<double>(x) - cx) <= hw && std::abs(static_cast<double>(y) - cy) <= hh)
      ++central[c];
  }
  std::vector<float> median(clusters.size(), std::numeric_limits<float>::infinity());
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (ranges[c].empty()) continue;
    auto mid = ranges[c].begin() + static_cast<std::ptrdiff_t>(ranges[c].size() / 2);
    std::nth_element(ranges[c].begin(), mid, ranges[c].end());
    median[c] = *mid;
  }
  // Candidates cover at least kCentralShare of what the best-covering cluster covers; with no
  // cluster in the central region at all, every cluster is a candidate weighed by its size.
  constexpr double kCentralShare = 0.05;
  const std::size_t top_central = *std::max_element(central.begin(), central.end());
  const std::vector<std::size_t>& cover = top_central > 0 ? central : total;
  const std::size_t top = *std::max_element(cover.begin(), cover.end());
  std::size_t best = clusters.size();
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (cover[c] == 0 || static_cast<double>(cover[c]) < kCentralShare * static_cast<double>(top))
      continue;
    if (best == clusters.size() || median[c] < median[best]) best = c;
  }
  if (best == clusters.size()) {
    r.note = clip_note + "no cluster reaches the box";
    return r;
  }

  // Parts of the same object split by an occluder (a person's legs and head around a carried
  // box): other clusters at about the kept cluster's range that do not span the box's whole width
  // (background such as a wall does).
  constexpr float kSameObjectRange = 0.5f;  // [m]
  std::vector<bool> touches_left(clusters.size(), false), touches_right(clusters.size(), false);
  for (std::size_t k = 0; k < box.size(); ++k) {
    if (point_cluster[k] < 0) continue;
    const auto x = static_cast<int>(box[k] % static_cast<std::size_t>(frame.width));
    const auto c = static_cast<std::size_t>(point_cluster[k]);
    if (x <= x0 + 1) touches_left[c] = true;
    if (x >= x1 - 1) touches_right[c] = true;
  }
  std::vector<bool> keep(clusters.size(), false);
  keep[best] = true;
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    if (c == best || total[c] == 0) continue;
    keep[c] = std::abs(median[c] - median[best]) <= kSameObjectRange &&
              !(touches_left[c] && touches_right[c]);
  }

  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < box.size(); ++k) {
    if (point_cluster[k] < 0 || !keep[static_cast<std::size_t>(point_cluster[k])]) continue;
    r.indices.push_back(box[k]);
    sum += xyz[box[k]].cast<double>();
  }
  if (r.indices.empty()) {
    r.note = clip_note + "kept cluster has no full-resolution points";
    return r;
  }
  std::sort(r.indices.begin(), r.indices.end());
  r.centroid_camera = (sum / static_cast<double>(r.indices.size())).cast<float>();
  r.found = true;
  r.note = r.clipped ? "box clipped to the image" : "";
  return r;
}

}  // namespace metaroom
