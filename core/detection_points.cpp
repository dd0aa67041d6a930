#include "core/detection_points.hpp"

#include "core/pcl_adapters.hpp"
#include "core/plane_fit.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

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
  const PlaneFit f = metaroom::fit_plane(points);
  if (!f.ok) return false;
  const Eigen::Vector3d n = f.normal.dot(up.cast<double>()) < 0.0 ? -f.normal : f.normal;
  plane->head<3>() = n.cast<float>();
  (*plane)[3] = static_cast<float>(-n.dot(f.centre));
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

namespace {

// A detection's box after validation and clipping.
struct Box {
  bool valid = false;
  bool clipped = false;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  bool contains(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
  double area() const { return static_cast<double>(x1 - x0 + 1) * (y1 - y0 + 1); }
};

// Per cluster and detection: what of the cluster lies in the detection's box.
struct Overlap {
  std::size_t in = 0;                // pixels in the box
  std::size_t central = 0;           // pixels in the box's central region
  bool left = false, right = false;  // reaches the box's left / right edge
  std::vector<float> ranges;         // of its pixels in the box
};

float median_of(std::vector<float>& v) {
  if (v.empty()) return std::numeric_limits<float>::infinity();
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Voxel-downsamples (params.voxel_leaf) and Euclidean-clusters (params.cluster_tolerance) the
// pixels `points` of `xyz` (paper II-D); every pixel takes the cluster of its nearest voxel
// (-1: none, its voxel's cluster was below min_cluster_points).
void cluster_pixels(const std::vector<Eigen::Vector3f>& xyz, const std::vector<std::size_t>& points,
                    const DetectionPointsParams& params, PointCloud* down,
                    std::vector<pcl::PointIndices>* clusters, std::vector<int>* point_cluster) {
  point_cluster->assign(points.size(), -1);
  clusters->clear();
  if (points.empty()) return;
  PointCloud cloud;
  cloud.xyz.reserve(points.size());
  for (std::size_t i : points) cloud.xyz.push_back(xyz[i]);
  *down = voxel_downsample(cloud, params.voxel_leaf);
  auto down_pcl = to_pcl_xyz(*down);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(down_pcl);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(params.cluster_tolerance);
  ec.setMinClusterSize(std::max(1, params.min_cluster_points));
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(down_pcl);
  ec.extract(*clusters);
  std::vector<int> cluster_of(down->size(), -1);
  for (std::size_t c = 0; c < clusters->size(); ++c) {
    for (int idx : (*clusters)[c].indices)
      cluster_of[static_cast<std::size_t>(idx)] = static_cast<int>(c);
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> nearest;
  nearest.setInputCloud(down_pcl);
  std::vector<int> k_index(1);
  std::vector<float> k_dist(1);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const auto& p = xyz[points[k]];
    if (nearest.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, k_index, k_dist) == 1) {
      (*point_cluster)[k] = cluster_of[static_cast<std::size_t>(k_index[0])];
    }
  }
}

}  // namespace

std::vector<DetectionPointsResult> resolve_detections(const Frame& frame,
                                                      const std::vector<DetectionRequest>& requests,
                                                      const DetectionPointsParams& params,
                                                      const FloorPlane* floor,
                                                      const std::vector<std::uint8_t>* excluded) {
  const std::size_t nd = requests.size();
  std::vector<DetectionPointsResult> results(nd);
  if (nd == 0) return results;
  if (!frame_is_organized(frame)) {
    for (auto& r : results) r.note = "frame cloud does not match width x height";
    return results;
  }
  if (excluded && excluded->size() != frame.cloud_camera.size()) {
    for (auto& r : results) r.note = "exclusion mask does not match the frame";
    return results;
  }
  const std::size_t width = static_cast<std::size_t>(frame.width);
  const auto& xyz = frame.cloud_camera.xyz;

  // 1: validate and clip every box; the region is the union of the boxes grown by a context
  // margin, so that background (which extends beyond a box) shows it is not contained in it.
  std::vector<Box> boxes(nd);
  std::vector<Box> grown(nd);  // each box grown by the context margin, clipped to the image
  std::vector<std::uint8_t> region(xyz.size(), 0);
  for (std::size_t d = 0; d < nd; ++d) {
    DetectionPointsResult& r = results[d];
    const Detection* det = requests[d].detection;
    if (!det) {
      r.note = "no detection";
      continue;
    }
    if (!(det->score >= params.min_score)) {
      r.note = "score below min_score";
      continue;
    }
    if (det->x_min > det->x_max || det->y_min > det->y_max) {
      r.note = "inverted box";
      continue;
    }
    Box& b = boxes[d];
    b.x0 = std::max(det->x_min, 0);
    b.y0 = std::max(det->y_min, 0);
    b.x1 = std::min(det->x_max, frame.width - 1);
    b.y1 = std::min(det->y_max, frame.height - 1);
    if (b.x0 > b.x1 || b.y0 > b.y1) {
      r.note = "box outside the image";
      continue;
    }
    b.valid = true;
    b.clipped =
        b.x0 != det->x_min || b.y0 != det->y_min || b.x1 != det->x_max || b.y1 != det->y_max;
    r.clipped = b.clipped;
    constexpr double kContext = 0.15;  // context margin, share of the box's size
    const int mx = std::max(3, static_cast<int>(std::lround(kContext * (b.x1 - b.x0 + 1))));
    const int my = std::max(3, static_cast<int>(std::lround(kContext * (b.y1 - b.y0 + 1))));
    Box& g = grown[d];
    g.valid = true;
    g.x0 = std::max(0, b.x0 - mx);
    g.y0 = std::max(0, b.y0 - my);
    g.x1 = std::min(frame.width - 1, b.x1 + mx);
    g.y1 = std::min(frame.height - 1, b.y1 + my);
    for (int y = g.y0; y <= g.y1; ++y) {
      for (int x = g.x0; x <= g.x1; ++x) {
        region[static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x)] = 1;
      }
    }
  }

  // 2: the region's finite points, floor-band points set aside.
  const bool use_floor = floor && floor->valid && params.floor_margin > 0.0;
  const Eigen::Vector4f plane = use_floor ? floor->coefficients_camera : Eigen::Vector4f::Zero();
  auto height = [&](const Eigen::Vector3f& p) { return plane.head<3>().dot(p) + plane[3]; };
  std::vector<std::size_t> points;  // region pixels clustered
  std::vector<std::size_t> floor_band;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    if (!region[i] || !finite_point(xyz[i]) || (excluded && (*excluded)[i])) continue;
    if (use_floor && height(xyz[i]) <= static_cast<float>(params.floor_margin)) {
      floor_band.push_back(i);
    } else {
      points.push_back(i);
    }
  }
  // Per box: finite, excluded and floor-band points.
  for (std::size_t d = 0; d < nd; ++d) {
    if (!boxes[d].valid) continue;
    const Box& b = boxes[d];
    for (int y = b.y0; y <= b.y1; ++y) {
      for (int x = b.x0; x <= b.x1; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x);
        if (!finite_point(xyz[i])) continue;
        ++results[d].box_points;
        if (excluded && (*excluded)[i]) {
          ++results[d].excluded_points;
        } else if (use_floor && height(xyz[i]) <= static_cast<float>(params.floor_margin)) {
          ++results[d].floor_points;
        }
      }
    }
  }

  // 3: downsample and cluster once (paper II-D); each point takes its nearest voxel's cluster.
  std::vector<pcl::PointIndices> clusters;
  std::vector<int> point_cluster;
  PointCloud down;
  cluster_pixels(xyz, points, params, &down, &clusters, &point_cluster);
  const std::size_t nc = clusters.size();

  // Cluster statistics: pixel count and extent over the region, overlap with every box.
  std::vector<std::size_t> total(nc, 0);
  std::vector<Box> extent(nc);
  for (auto& e : extent) {
    e.x0 = frame.width;
    e.y0 = frame.height;
  }
  std::vector<std::vector<Overlap>> overlap(nd, std::vector<Overlap>(nc));
  const double f = std::clamp(params.central_fraction, 0.0, 1.0);
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (point_cluster[k] < 0) continue;
    const auto c = static_cast<std::size_t>(point_cluster[k]);
    const int x = static_cast<int>(points[k] % width);
    const int y = static_cast<int>(points[k] / width);
    ++total[c];
    extent[c].x0 = std::min(extent[c].x0, x);
    extent[c].y0 = std::min(extent[c].y0, y);
    extent[c].x1 = std::max(extent[c].x1, x);
    extent[c].y1 = std::max(extent[c].y1, y);
    for (std::size_t d = 0; d < nd; ++d) {
      const Box& b = boxes[d];
      if (!b.valid || !b.contains(x, y)) continue;
      Overlap& o = overlap[d][c];
      ++o.in;
      o.ranges.push_back(xyz[points[k]].norm());
      if (x <= b.x0 + 1) o.left = true;
      if (x >= b.x1 - 1) o.right = true;
      const double cx = 0.5 * (b.x0 + b.x1), cy = 0.5 * (b.y0 + b.y1);
      const double hw = 0.5 * f * (b.x1 - b.x0 + 1), hh = 0.5 * f * (b.y1 - b.y0 + 1);
      if (std::abs(x - cx) <= hw && std::abs(y - cy) <= hh) ++o.central;
    }
  }

  // 4: each cluster to the detection it fits best (containment + IoU), people first on ties.
  constexpr double kMinContainment = 0.25;
  std::vector<int> owner(nc, -1);
  for (std::size_t c = 0; c < nc; ++c) {
    if (total[c] == 0) continue;
    double best_score = -1.0;
    for (std::size_t d = 0; d < nd; ++d) {
      const Overlap& o = overlap[d][c];
      if (o.in == 0) continue;
      const double containment = static_cast<double>(o.in) / static_cast<double>(total[c]);
      if (containment < kMinContainment) continue;
      const Box& b = boxes[d];
      const Box& e = extent[c];
      const double iw = std::min(b.x1, e.x1) - std::max(b.x0, e.x0) + 1;
      const double ih = std::min(b.y1, e.y1) - std::max(b.y0, e.y0) + 1;
      const double inter = iw > 0 && ih > 0 ? iw * ih : 0.0;
      const double iou = inter / (b.area() + e.area() - inter);
      const double score = containment + iou;
      constexpr double kTie = 1e-9;
      const bool better = owner[c] < 0 || score > best_score + kTie ||
                          (score > best_score - kTie && requests[d].dynamic &&
                           !requests[static_cast<std::size_t>(owner[c])].dynamic);
      if (better) {
        owner[c] = static_cast<int>(d);
        best_score = score;
      }
    }
  }

  // 5: each detection's object among the clusters it got.
  for (std::size_t d = 0; d < nd; ++d) {
    if (!boxes[d].valid) continue;
    DetectionPointsResult& r = results[d];
    const std::string clip_note = r.clipped ? "box clipped to the image; " : "";
    if (r.box_points == 0) {
      r.note = clip_note + "no points in the box";
      continue;
    }
    std::vector<std::size_t> mine, others;
    for (std::size_t c = 0; c < nc; ++c) {
      if (overlap[d][c].in == 0) continue;
      ++r.clusters;
      if (owner[c] == static_cast<int>(d)) {
        mine.push_back(c);
      } else if (owner[c] >= 0) {
        others.push_back(c);
        r.excluded_points += overlap[d][c].in;
      }
    }
    // Two detected objects that touch (a box held against its carrier's side) are one Euclidean
    // cluster, which went to the other detection (step 4): this one's object is then that
    // cluster's pixels inside its own box (grown by the context margin, as below), if the
    // cluster reaches the box's central region
    // (corridor, session 6: the carried box of frame 0 otherwise stayed in the map, found by
    // no detection; bench/BENCHMARKS.md).
    if (mine.empty() && !others.empty()) {
      std::size_t shared = others.front();
      for (std::size_t c : others) {
        if (overlap[d][c].in > overlap[d][shared].in) shared = c;
      }
      if (overlap[d][shared].central > 0) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (std::size_t k = 0; k < points.size(); ++k) {
          if (point_cluster[k] != static_cast<int>(shared)) continue;
          const int x = static_cast<int>(points[k] % width);
          const int y = static_cast<int>(points[k] / width);
          if (!grown[d].contains(x, y)) continue;
          r.indices.push_back(points[k]);
          sum += xyz[points[k]].cast<double>();
        }
        if (!r.indices.empty()) {
          std::sort(r.indices.begin(), r.indices.end());
          r.centroid_camera = (sum / static_cast<double>(r.indices.size())).cast<float>();
          r.found = true;
          r.note = clip_note + "shares its cluster with another detection";
          continue;
        }
      }
    }
    if (mine.empty()) {
      r.note = clip_note + (r.clusters == 0 ? (r.box_points == r.floor_points + r.excluded_points
                                                   ? "only floor or other objects in the box"
                                                   : "no cluster of min_cluster_points in the box")
                                            : "every cluster in the box belongs to another "
                                              "detection or the background");
      continue;
    }
    std::vector<float> median(nc, std::numeric_limits<float>::infinity());
    std::size_t top_central = 0, top_in = 0;
    for (std::size_t c : mine) {
      median[c] = median_of(overlap[d][c].ranges);
      top_central = std::max(top_central, overlap[d][c].central);
      top_in = std::max(top_in, overlap[d][c].in);
    }
    // Candidates cover at least kCentralShare of what the best-covering cluster covers; with no
    // cluster in the central region at all, every cluster is a candidate weighed by its size.
    constexpr double kCentralShare = 0.05;
    const bool by_central = top_central > 0;
    const std::size_t top = by_central ? top_central : top_in;
    std::size_t best = nc;
    for (std::size_t c : mine) {
      const std::size_t cover = by_central ? overlap[d][c].central : overlap[d][c].in;
      if (cover == 0 || static_cast<double>(cover) < kCentralShare * static_cast<double>(top))
        continue;
      if (best == nc || median[c] < median[best]) best = c;
    }
    if (best == nc) {
      r.note = clip_note + "no cluster reaches the box";
      continue;
    }
    // Parts of the same object: other clusters it got at about the kept cluster's range that
    // do not span the box's whole width (background such as a wall does) and either lie in the
    // kept cluster's image columns (at least half of the part's width: split by an occluder, a
    // person's legs and head around a box held in front) or touch it in the image and come
    // within kAdjacent in 3D (a face seen so sparsely that it fell apart from the rest). Another
    // object or a piece of wall beside the object at its range is neither.
    constexpr float kSameObjectRange = 0.5f;  // [m]
    constexpr float kAdjacent = 0.3f;         // [m]
    constexpr int kTouch = 3;                 // [px]
    std::vector<std::uint8_t> keep(nc, 0);
    keep[best] = 1;
    if (requests[d].every_cluster) {
      for (std::size_t c : mine) keep[c] = 1;
    }
    // Grown to a fixed point: a part may join through another part (the side face above a
    // carried box through the head and shoulders).
    for (bool grew = true; grew;) {
      grew = false;
      auto kept_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      for (std::size_t c : mine) {
        if (!keep[c]) continue;
        for (int idx : clusters[c].indices) {
          const auto& q = down.xyz[static_cast<std::size_t>(idx)];
          kept_cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
        }
      }
      pcl::KdTreeFLANN<pcl::PointXYZ> kept_tree;
      kept_tree.setInputCloud(kept_cloud);
      for (std::size_t c : mine) {
        if (keep[c]) continue;
        if (std::abs(median[c] - median[best]) > kSameObjectRange) continue;
        if (overlap[d][c].left && overlap[d][c].right) continue;
        const Box& e = extent[c];
        bool join = false;
        for (std::size_t k : mine) {
          if (!keep[k]) continue;
          const Box& o = extent[k];
          const int shared = std::min(e.x1, o.x1) - std::max(e.x0, o.x0) + 1;
          if (k == best && 2 * shared >= e.x1 - e.x0 + 1) join = true;
          if (e.x0 <= o.x1 + kTouch && o.x0 <= e.x1 + kTouch && e.y0 <= o.y1 + kTouch &&
              o.y0 <= e.y1 + kTouch) {
            join = join || [&] {
              std::vector<int> k_index(1);
              std::vector<float> k_dist(1);
              for (int idx : clusters[c].indices) {
                const auto& q = down.xyz[static_cast<std::size_t>(idx)];
                if (kept_tree.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 1, k_index,
                                             k_dist) == 1 &&
                    k_dist[0] <= kAdjacent * kAdjacent)
                  return true;
              }
              return false;
            }();
          }
          if (join) break;
        }
        if (join) {
          keep[c] = 1;
          grew = true;
        }
      }
    }
    // The object is its kept clusters' points in the box grown by the context margin: a
    // detector's box edges err (the simulated one's by N(0, 5 %) of the box's size each, the
    // margin is 3 sigma), and a person's feet or arm just past the edge are the person's, not
    // the map's (corridor, session 6: the most of the person points left in the map were such,
    // bench/BENCHMARKS.md). The clusters were assigned on the box itself (step 4).
    const Box& g = grown[d];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < points.size(); ++k) {
      if (point_cluster[k] < 0 || !keep[static_cast<std::size_t>(point_cluster[k])]) continue;
      const int x = static_cast<int>(points[k] % width);
      const int y = static_cast<int>(points[k] / width);
      if (!g.contains(x, y)) continue;
      r.indices.push_back(points[k]);
      sum += xyz[points[k]].cast<double>();
    }
    if (r.indices.empty()) {
      r.note = clip_note + "kept cluster has no full-resolution points";
      continue;
    }

    // 6: floor-band points under the object's low points are its bottom (horizontal distance
    // within voxel_leaf, in the floor plane's coordinates).
    if (use_floor && !floor_band.empty()) {
      constexpr float kLow = 0.10f;  // object points this high above the floor anchor [m]
      const Eigen::Vector3f n = plane.head<3>();
      const Eigen::Vector3f u = n.unitOrthogonal();
      const Eigen::Vector3f v = n.cross(u);
      auto flat = [&](const Eigen::Vector3f& p) { return pcl::PointXYZ(u.dot(p), v.dot(p), 0.0f); };
      auto low = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      for (std::size_t i : r.indices) {
        if (height(xyz[i]) <= static_cast<float>(params.floor_margin) + kLow)
          low->push_back(flat(xyz[i]));
      }
      if (!low->empty()) {
        pcl::KdTreeFLANN<pcl::PointXYZ> tree;
        tree.setInputCloud(low);
        std::vector<int> k_index(1);
        std::vector<float> k_dist(1);
        const float r2 = static_cast<float>(params.voxel_leaf * params.voxel_leaf);
        for (std::size_t i : floor_band) {
          const int x = static_cast<int>(i % width);
          const int y = static_cast<int>(i / width);
          if (!g.contains(x, y)) continue;
          if (tree.nearestKSearch(flat(xyz[i]), 1, k_index, k_dist) == 1 && k_dist[0] <= r2) {
            r.indices.push_back(i);
            sum += xyz[i].cast<double>();
            ++r.bottom_points;
          }
        }
        r.floor_points -= std::min(r.floor_points, r.bottom_points);
      }
    }
    std::sort(r.indices.begin(), r.indices.end());
    r.centroid_camera = (sum / static_cast<double>(r.indices.size())).cast<float>();
    r.found = true;
    r.note = r.clipped ? "box clipped to the image" : "";
  }
  return results;
}

DetectionPointsResult detection_points(const Frame& frame, const Detection& detection,
                                       const DetectionPointsParams& params, const FloorPlane* floor,
                                       const std::vector<std::uint8_t>* excluded,
                                       bool every_cluster) {
  DetectionRequest request;
  request.detection = &detection;
  request.every_cluster = every_cluster;
  return resolve_detections(frame, {request}, params, floor, excluded).front();
}

std::vector<std::vector<std::size_t>> box_clusters(const Frame& frame, const Detection& detection,
                                                   const DetectionPointsParams& params,
                                                   const FloorPlane* floor,
                                                   const std::vector<std::uint8_t>* excluded) {
  std::vector<std::vector<std::size_t>> out;
  if (!frame_is_organized(frame)) return out;
  if (excluded && excluded->size() != frame.cloud_camera.size()) return out;
  const int x0 = std::max(detection.x_min, 0), y0 = std::max(detection.y_min, 0);
  const int x1 = std::min(detection.x_max, frame.width - 1);
  const int y1 = std::min(detection.y_max, frame.height - 1);
  if (x0 > x1 || y0 > y1) return out;
  const std::size_t width = static_cast<std::size_t>(frame.width);
  const auto& xyz = frame.cloud_camera.xyz;
  const bool use_floor = floor && floor->valid && params.floor_margin > 0.0;
  const Eigen::Vector4f plane = use_floor ? floor->coefficients_camera : Eigen::Vector4f::Zero();
  std::vector<std::size_t> points;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x);
      if (!finite_point(xyz[i]) || (excluded && (*excluded)[i])) continue;
      if (use_floor &&
          plane.head<3>().dot(xyz[i]) + plane[3] <= static_cast<float>(params.floor_margin))
        continue;
      points.push_back(i);
    }
  }
  std::vector<pcl::PointIndices> clusters;
  std::vector<int> point_cluster;
  PointCloud down;
  cluster_pixels(xyz, points, params, &down, &clusters, &point_cluster);
  out.resize(clusters.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (point_cluster[k] >= 0) out[static_cast<std::size_t>(point_cluster[k])].push_back(points[k]);
  }
  return out;
}

}  // namespace metaroom
