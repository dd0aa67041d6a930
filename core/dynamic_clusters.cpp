#include "core/dynamic_clusters.hpp"

#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/pcl_adapters.hpp"
#include "core/plane_fit.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <unordered_map>
#include <utility>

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

/// Within `distance` of the floor, the ceiling or a bounding wall.
bool on_shell(const Eigen::Vector3f& q, const RoomBounds& bounds, double distance) {
  const Eigen::Vector3d x = q.cast<double>();
  bool near = x.z() < bounds.floor_z + distance || x.z() > bounds.ceiling_z - distance;
  if (bounds.from_walls)
    for (const Eigen::Vector4d& w : bounds.walls)
      near = near || std::abs(w.head<3>().dot(x) + w.w()) < distance;
  return near;
}

/// Share of `cloud`'s points within `distance` of the floor, the ceiling or a bounding wall.
double share_on_shell(const PointCloud& cloud, const RoomBounds& bounds, double distance) {
  if (cloud.empty()) return 0.0;
  std::size_t on = 0;
  for (const auto& q : cloud.xyz) on += on_shell(q, bounds, distance);
  return static_cast<double>(on) / static_cast<double>(cloud.size());
}

/// Chromaticity (r, g) / (r + g + b) of a packed 0x00RRGGBB colour: what Lambertian shading,
/// which scales all three channels alike, leaves unchanged (black: the grey point).
Eigen::Vector2f chromaticity(std::uint32_t rgb) {
  const float r = static_cast<float>((rgb >> 16) & 255u), g = static_cast<float>((rgb >> 8) & 255u),
              b = static_cast<float>(rgb & 255u);
  const float sum = r + g + b;
  if (!(sum > 0.f)) return Eigen::Vector2f::Constant(1.f / 3.f);
  return Eigen::Vector2f(r / sum, g / sum);
}

/// A cluster's parts of one colour each: region growing over neighbours within `tolerance`, a
/// point joining while its chromaticity lies within `distance` of the region's running mean
/// (the mean, not the last point: a voxel that averaged two objects' colours at their seam is
/// no bridge). Parts of at least `min_part` points; the rest join the part of their nearest
/// part point. One part or none: empty.
std::vector<std::vector<std::size_t>> colour_parts(const PointCloud& c, double tolerance,
                                                   double distance, std::size_t min_part) {
  const std::size_t n = c.size();
  if (!c.has_rgb() || n < 2 * min_part) return {};
  std::vector<Eigen::Vector2f> chroma(n);
  for (std::size_t i = 0; i < n; ++i) chroma[i] = chromaticity(c.rgb[i]);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(to_pcl_xyz(c));
  std::vector<int> region(n, -1);
  std::vector<std::size_t> sizes;
  std::vector<int> nn;
  std::vector<float> d2;
  const auto radius = static_cast<float>(tolerance);
  const auto limit = static_cast<float>(distance);
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (region[seed] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    Eigen::Vector2f sum = chroma[seed];
    std::size_t count = 1;
    region[seed] = id;
    std::deque<std::size_t> queue{seed};
    while (!queue.empty()) {
      const std::size_t i = queue.front();
      queue.pop_front();
      const pcl::PointXYZ q(c.xyz[i].x(), c.xyz[i].y(), c.xyz[i].z());
      tree.radiusSearch(q, radius, nn, d2);
      for (int j : nn) {
        const auto u = static_cast<std::size_t>(j);
        if (region[u] >= 0) continue;
        if ((chroma[u] - sum / static_cast<float>(count)).norm() > limit) continue;
        region[u] = id;
        sum += chroma[u];
        ++count;
        queue.push_back(u);
      }
    }
    sizes.push_back(count);
  }
  std::vector<int> part_of(sizes.size(), -1);
  int parts = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k)
    if (sizes[k] >= min_part) part_of[k] = parts++;
  if (parts < 2) return {};
  std::vector<std::vector<std::size_t>> out(static_cast<std::size_t>(parts));
  PointCloud in_parts;
  std::vector<int> in_parts_part;
  std::vector<std::size_t> rest;
  for (std::size_t i = 0; i < n; ++i) {
    const int p = part_of[static_cast<std::size_t>(region[i])];
    if (p < 0) {
      rest.push_back(i);
      continue;
    }
    out[static_cast<std::size_t>(p)].push_back(i);
    in_parts.xyz.push_back(c.xyz[i]);
    in_parts_part.push_back(p);
  }
  if (!rest.empty()) {
    pcl::KdTreeFLANN<pcl::PointXYZ> parts_tree;
    parts_tree.setInputCloud(to_pcl_xyz(in_parts));
    for (std::size_t i : rest) {
      const pcl::PointXYZ q(c.xyz[i].x(), c.xyz[i].y(), c.xyz[i].z());
      parts_tree.nearestKSearch(q, 1, nn, d2);
      out[static_cast<std::size_t>(in_parts_part[static_cast<std::size_t>(nn[0])])].push_back(i);
    }
    for (auto& o : out) std::sort(o.begin(), o.end());
  }
  return out;
}

/// DynamicClusterParams::gate_near_distance: for each component of `d` (the observation's
/// points at `in_diff`) marked `small`, the observation's points outside the difference within
/// `tolerance` of it that lie farther than `near` from the meta-room (each point counted for the
/// first such component found) [count per component].
std::vector<std::size_t> near_surface_support(
    const PointCloud& observation, const std::vector<std::size_t>& in_diff, const PointCloud& d,
    const std::vector<std::vector<std::size_t>>& comps, const std::vector<char>& small,
    const PointCloud& metaroom, double tolerance, double near) {
  std::vector<std::size_t> support(comps.size(), 0);
  const auto cell = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    const auto k = [&](float v, int o) {
      return static_cast<std::uint64_t>(
                 static_cast<std::int64_t>(std::floor(static_cast<double>(v) / tolerance)) + o +
                 (1 << 20)) &
             0x1FFFFFu;
    };
    return (k(p.x(), dx) << 42) | (k(p.y(), dy) << 21) | k(p.z(), dz);
  };
  // The small components' points in cells of side `tolerance`: a point's neighbours within it
  // are in its 27 cells.
  std::unordered_map<std::uint64_t, std::vector<std::pair<std::size_t, std::size_t>>> grid;
  for (std::size_t k = 0; k < comps.size(); ++k)
    if (small[k])
      for (std::size_t i : comps[k]) grid[cell(d.xyz[i], 0, 0, 0)].emplace_back(i, k);
  if (grid.empty()) return support;
  std::vector<char> is_diff(observation.size(), 0);
  for (std::size_t i : in_diff) is_diff[i] = 1;
  const auto t2 = static_cast<float>(tolerance * tolerance);
  std::vector<std::size_t> candidates, owner;
  for (std::size_t i = 0; i < observation.size(); ++i) {
    if (is_diff[i] || !observation.xyz[i].allFinite()) continue;
    const Eigen::Vector3f& p = observation.xyz[i];
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          const auto it = grid.find(cell(p, dx, dy, dz));
          if (it == grid.end()) continue;
          for (const auto& [j, k] : it->second)
            if ((d.xyz[j] - p).squaredNorm() < t2) {
              candidates.push_back(i);
              owner.push_back(k);
              found = true;
              break;
            }
        }
  }
  if (candidates.empty()) return support;
  DifferenceParams plain;
  plain.distance = near;
  const DifferenceResult off = difference(select(observation, candidates), metaroom, plain);
  if (!off.ok) return support;
  for (std::size_t c : off.indices) ++support[owner[c]];
  return support;
}

/// DynamicClusterParams::protruding_gate_fraction: for each component of `d` marked
/// `candidate`, whether it stands off `metaroom`: more than half of its points farther than
/// `tolerance` from it (an object in front of the room's surfaces, not a surface re-seen a
/// little off them) [per component].
/// A cluster of `points` with its centroid and its range from the sensor at `origin` (the range
/// gate reads it before the shape is worth computing).
DynamicCluster located(PointCloud points, const Eigen::Vector3f& origin) {
  DynamicCluster dc;
  dc.points = std::move(points);
  dc.centroid = centroid(dc.points);
  dc.range = static_cast<double>((dc.centroid - origin).norm());
  return dc;
}

/// The cluster's shape: the planar test's inlier fraction and its oriented box.
void add_shape(DynamicCluster& dc, double plane_distance) {
  dc.planar_fraction = planar_fraction(dc.points, plane_distance);
  dc.box = oriented_box(dc.points);
}

std::vector<char> stands_off(const PointCloud& d,
                             const std::vector<std::vector<std::size_t>>& comps,
                             const std::vector<char>& candidate, const PointCloud& metaroom,
                             double tolerance) {
  std::vector<char> off(comps.size(), 0);
  PointCloud points;
  std::vector<std::size_t> owner;
  Eigen::AlignedBox3f all;
  for (std::size_t k = 0; k < comps.size(); ++k)
    if (candidate[k])
      for (std::size_t i : comps[k]) {
        points.xyz.push_back(d.xyz[i]);
        owner.push_back(k);
        all.extend(d.xyz[i]);
      }
  if (points.empty()) return off;
  // Only meta-room points within tolerance of the candidates matter: crop it to their box.
  all.min().array() -= static_cast<float>(tolerance);
  all.max().array() += static_cast<float>(tolerance);
  std::vector<std::size_t> crop;
  for (std::size_t i = 0; i < metaroom.size(); ++i)
    if (all.contains(metaroom.xyz[i])) crop.push_back(i);
  std::vector<std::size_t> far(comps.size(), 0);
  if (crop.empty()) {
    for (std::size_t k : owner) ++far[k];
  } else {
    DifferenceParams plain;
    plain.distance = tolerance;
    const DifferenceResult r = difference(points, select(metaroom, crop), plain);
    if (!r.ok) return off;
    for (std::size_t i : r.indices) ++far[owner[i]];
  }
  for (std::size_t k = 0; k < comps.size(); ++k)
    off[k] = candidate[k] && 2 * far[k] > comps[k].size();
  return off;
}

/// DynamicClusterParams::objects_on_slivers: the objects standing on the planar sliver
/// `sliver` (the points of `d` at `comp`): its points off its RANSAC plane, clustered at
/// tolerance, each part judged as a component of its own (the size gate at its range, the
/// planar test; the movers' and the horizontal-top exceptions are the whole component's and
/// are not tried here). Each kept part with its indices into the observation (`diff_indices`:
/// d's points there).
std::vector<DynamicCluster> objects_on_sliver(const DynamicCluster& sliver, const PointCloud& d,
                                              const std::vector<std::size_t>& comp,
                                              const std::vector<std::size_t>& diff_indices,
                                              const Eigen::Vector3f& origin,
                                              const DynamicClusterParams& p,
                                              const RoomBounds* bounds, double full_range) {
  std::vector<char> on_plane(comp.size(), 0);
  for (int i : plane_inliers(sliver.points, p.plane_distance))
    on_plane[static_cast<std::size_t>(i)] = 1;
  std::vector<std::size_t> off;  // into comp
  for (std::size_t i = 0; i < comp.size(); ++i)
    if (!on_plane[i]) off.push_back(i);
  std::vector<DynamicCluster> out;
  if (off.empty()) return out;
  const PointCloud rest = select(sliver.points, off);
  const ClusteringResult cl = cluster_euclidean(rest, p.tolerance, 1, std::max(1, p.max_points));
  if (!cl.ok) return out;
  for (const auto& part : cl.clusters) {
    std::vector<std::size_t> in_d;  // the part's indices into d
    in_d.reserve(part.size());
    for (std::size_t i : part) in_d.push_back(comp[off[i]]);
    if (in_d.size() < min_points_at(d, in_d, origin, p, full_range)) continue;
    DynamicCluster dc = located(select(d, in_d), origin);
    if (dc.range > p.max_range) continue;
    add_shape(dc, p.plane_distance);
    if (dc.planar_fraction > p.max_planar_fraction &&
        !small_and_inside(dc, p, bounds, p.planar_floor_keep))
      continue;  // a sliver too (the desk's edge, a step of the sliver)
    dc.indices.reserve(in_d.size());
    for (std::size_t i : in_d) dc.indices.push_back(diff_indices[i]);
    dc.point_count = in_d.size();
    out.push_back(std::move(dc));
  }
  return out;
}

}  // namespace

std::vector<SphericalRangeImage> unexplained_views(
    const std::deque<PointCloud>& views, std::size_t count, const PointCloud& metaroom,
    const DynamicClustersResult& result, const DifferenceParams& difference,
    const DynamicClusterParams& params, double angular_bin, double margin,
    const RoomBounds* furniture_bounds, double shell_distance) {
  std::vector<Eigen::AlignedBox3f> boxes;
  Eigen::AlignedBox3f all;
  for (const DynamicCluster& c : result.clusters) {
    Eigen::AlignedBox3f b;
    for (const auto& p : c.points.xyz) b.extend(p);
    b.min().array() -= static_cast<float>(margin);
    b.max().array() += static_cast<float>(margin);
    boxes.push_back(b);
    all.extend(b);
  }
  // Each view's returns near a cluster, and the largest difference threshold among them.
  count = std::min(count, views.size());
  std::vector<PointCloud> near(count);
  double threshold = difference.distance;
  for (std::size_t v = 0; v < count; ++v) {
    const PointCloud& view = views[v];
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < view.size(); ++i) {
      const Eigen::Vector3f& q = view.xyz[i];
      if (!all.contains(q)) continue;
      if (std::any_of(boxes.begin(), boxes.end(),
                      [&](const Eigen::AlignedBox3f& b) { return b.contains(q); })) {
        in.push_back(i);
        const double r = static_cast<double>((q - view.sensor_origin).norm());
        threshold = std::max(threshold, params.range_coefficient * r * r);
      }
    }
    near[v] = select(view, in);
    near[v].sensor_origin = view.sensor_origin;
  }
  // Only meta-room points within the largest threshold of those returns can explain one: the
  // meta-room cropped to the clusters' boxes grown by it (the same difference, a smaller tree).
  Eigen::AlignedBox3f grown = all;
  grown.min().array() -= static_cast<float>(threshold);
  grown.max().array() += static_cast<float>(threshold);
  std::vector<std::size_t> crop;
  for (std::size_t i = 0; i < metaroom.size(); ++i)
    if (grown.contains(metaroom.xyz[i])) crop.push_back(i);
  const PointCloud room = select(metaroom, crop);
  std::vector<SphericalRangeImage> out;
  for (std::size_t v = 0; v < count; ++v) {
    out.emplace_back(views[v].sensor_origin, angular_bin);
    if (near[v].empty()) continue;
    if (room.empty()) {
      out.back().insert(near[v]);
      continue;
    }
    const DifferenceResult d = difference_range_scaled(
        near[v], room, difference, params.range_coefficient, views[v].sensor_origin);
    if (!d.ok) continue;
    if (!furniture_bounds) {
      out.back().insert(select(near[v], d.indices));
      continue;
    }
    std::vector<char> keep(near[v].size(), 0);
    for (std::size_t i : d.indices) keep[i] = 1;
    for (std::size_t i = 0; i < near[v].size(); ++i)
      keep[i] = keep[i] || !on_shell(near[v].xyz[i], *furniture_bounds, shell_distance);
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < keep.size(); ++i)
      if (keep[i]) in.push_back(i);
    out.back().insert(select(near[v], in));
  }
  return out;
}

std::vector<int> history_of_part(const PointCloud& points,
                                 const std::vector<SphericalRangeImage>& earlier,
                                 const std::vector<SphericalRangeImage>& unexplained, double share,
                                 double margin) {
  const auto m = static_cast<float>(margin);
  std::vector<int> out;
  out.reserve(earlier.size());
  std::vector<std::pair<std::uint32_t, float>> br;
  for (std::size_t v = 0; v < earlier.size(); ++v) {
    const SphericalRangeImage& image = earlier[v];
    br.clear();
    for (const auto& p : points.xyz) {
      std::uint32_t b = 0;
      float range = 0.f;
      if (image.bin_of(p, b, range)) br.emplace_back(b, range);
    }
    std::sort(br.begin(), br.end());
    std::size_t here = 0, gone = 0;
    for (std::size_t i = 0; i < br.size();) {
      std::size_t j = i;
      while (j < br.size() && br[j].first == br[i].first) ++j;
      const float rmin = image.nearest(br[i].first);
      // No return: no evidence. Beyond the part (free, or what the part now covers: the seat
      // under a jacket): not here. At the part: here, when that return was no room surface
      // (the floor under a shoe is no evidence). Nearer: hidden, no evidence.
      if (!std::isinf(rmin)) {
        if (rmin > br[j - 1].second + m) {
          ++gone;
        } else if (rmin >= br[i].second - m && v < unexplained.size()) {
          const float u = unexplained[v].nearest(br[i].first);
          here += u >= br[i].second - m && u <= br[j - 1].second + m;
        }
      }
      i = j;
    }
    int h = 0;
    if (here + gone > 0) {
      const double f = static_cast<double>(here) / static_cast<double>(here + gone);
      h = f >= share ? 1 : f <= 1.0 - share ? -1 : 0;
    }
    out.push_back(h);
  }
  return out;
}

std::vector<std::vector<std::size_t>> join_parts_of_one_history(
    const PointCloud& cluster, const std::vector<std::vector<std::size_t>>& parts,
    const std::vector<SphericalRangeImage>& earlier,
    const std::vector<SphericalRangeImage>& unexplained, double tolerance, double share,
    double margin) {
  const std::size_t k = parts.size();
  std::vector<std::vector<int>> history(k);
  for (std::size_t a = 0; a < k; ++a)
    history[a] = history_of_part(select(cluster, parts[a]), earlier, unexplained, share, margin);
  // Of different histories: one view saw one part here and the other not (one was there
  // before the other came).
  const auto differ = [&](std::size_t a, std::size_t b) {
    for (std::size_t v = 0; v < earlier.size(); ++v)
      if (history[a][v] * history[b][v] < 0) return true;
    return false;
  };
  // Contact between parts: their point pairs within tolerance.
  std::vector<int> part_of(cluster.size(), -1);
  for (std::size_t a = 0; a < k; ++a)
    for (std::size_t i : parts[a]) part_of[i] = static_cast<int>(a);
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> contact;
  if (k > 1) {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(to_pcl_xyz(cluster));
    std::vector<int> nn;
    std::vector<float> d2;
    for (std::size_t i = 0; i < cluster.size(); ++i) {
      if (part_of[i] < 0) continue;
      const pcl::PointXYZ q(cluster.xyz[i].x(), cluster.xyz[i].y(), cluster.xyz[i].z());
      tree.radiusSearch(q, static_cast<float>(tolerance), nn, d2);
      for (int j : nn) {
        const int pj = part_of[static_cast<std::size_t>(j)];
        if (pj > part_of[i])
          ++contact[{static_cast<std::size_t>(part_of[i]), static_cast<std::size_t>(pj)}];
      }
    }
  }
  std::vector<std::pair<std::size_t, std::size_t>> order;
  order.reserve(contact.size());
  for (const auto& [ab, n] : contact) order.push_back(ab);
  std::stable_sort(order.begin(), order.end(),
                   [&](const auto& x, const auto& y) { return contact[x] > contact[y]; });
  // Groups of parts (each part's group, and each group's parts).
  std::vector<std::size_t> group(k);
  std::vector<std::vector<std::size_t>> members(k);
  for (std::size_t a = 0; a < k; ++a) group[a] = a, members[a] = {a};
  for (const auto& [a, b] : order) {
    const std::size_t ga = group[a], gb = group[b];
    if (ga == gb) continue;
    bool apart = false;
    for (std::size_t x : members[ga])
      for (std::size_t y : members[gb]) apart = apart || differ(x, y);
    if (apart) continue;
    for (std::size_t y : members[gb]) group[y] = ga;
    members[ga].insert(members[ga].end(), members[gb].begin(), members[gb].end());
    members[gb].clear();
  }
  std::vector<std::vector<std::size_t>> out;
  for (std::size_t g = 0; g < k; ++g) {
    if (members[g].empty()) continue;
    std::vector<std::size_t> points;
    for (std::size_t a : members[g]) points.insert(points.end(), parts[a].begin(), parts[a].end());
    std::sort(points.begin(), points.end());
    out.push_back(std::move(points));
  }
  return out;
}

void split_by_colour(DynamicClustersResult& result, const DynamicClusterParams& params,
                     const Eigen::Vector3f& origin, const RoomBounds* bounds,
                     const std::vector<SphericalRangeImage>* earlier,
                     const std::vector<SphericalRangeImage>* unexplained, double present_margin) {
  if (!(params.colour_split_distance > 0.0) || !result.ok) return;
  const auto min_part = static_cast<std::size_t>(std::max(1, params.min_points));
  const auto make = [&](const DynamicCluster& c, const std::vector<std::size_t>& part) {
    DynamicCluster dc = located(select(c.points, part), origin);
    add_shape(dc, params.plane_distance);
    dc.indices.reserve(part.size());
    for (std::size_t i : part) dc.indices.push_back(c.indices[i]);
    dc.point_count = part.size();
    dc.free_before = c.free_before;
    dc.present_before = c.present_before;
    dc.mover_here = c.mover_here;
    dc.needs_free_before = c.needs_free_before;
    dc.horizontal_top = c.horizontal_top;
    return dc;
  };
  std::vector<DynamicCluster> out;
  out.reserve(result.clusters.size());
  for (DynamicCluster& c : result.clusters) {
    const auto parts =
        colour_parts(c.points, params.tolerance, params.colour_split_distance, min_part);
    if (parts.empty()) {
      out.push_back(std::move(c));
      continue;
    }
    // Each part judged as a component would be. A planar part lying in the room's shell (a floor
    // patch under a box) is static by definition (IV-A): dropped. A planar part inside the room
    // that a component test would call a sliver is no object alone: it joins the part it
    // touches when smaller than it (a box's tape), and is what that part lies on when larger
    // (a desk top under a laptop): a part of its own, as the whole was kept.
    std::vector<std::vector<std::size_t>> kept, flat;
    std::size_t shell = 0;
    for (const auto& part : parts) {
      const DynamicCluster dc = make(c, part);
      if (!(dc.planar_fraction > params.max_planar_fraction) ||
          small_and_inside(dc, params, bounds, params.planar_floor_keep)) {
        kept.push_back(part);
      } else if (bounds && share_on_shell(dc.points, *bounds, params.planar_bound_distance) >=
                               params.max_planar_fraction) {
        ++shell;
      } else {
        flat.push_back(part);
      }
    }
    if (kept.empty()) {
      out.push_back(std::move(c));  // no part is an object alone
      continue;
    }
    if (!flat.empty()) {
      PointCloud kept_points;
      std::vector<std::size_t> kept_part;
      for (std::size_t k = 0; k < kept.size(); ++k)
        for (std::size_t i : kept[k]) {
          kept_points.xyz.push_back(c.points.xyz[i]);
          kept_part.push_back(k);
        }
      pcl::KdTreeFLANN<pcl::PointXYZ> tree;
      tree.setInputCloud(to_pcl_xyz(kept_points));
      std::vector<int> nn;
      std::vector<float> d2;
      const std::size_t n_kept = kept.size();
      for (const auto& part : flat) {
        // The part it touches: the one most of its points are nearest to.
        std::vector<std::size_t> votes(n_kept, 0);
        for (std::size_t i : part) {
          const pcl::PointXYZ q(c.points.xyz[i].x(), c.points.xyz[i].y(), c.points.xyz[i].z());
          tree.nearestKSearch(q, 1, nn, d2);
          ++votes[kept_part[static_cast<std::size_t>(nn[0])]];
        }
        const auto to =
            static_cast<std::size_t>(std::max_element(votes.begin(), votes.end()) - votes.begin());
        // Smaller than that part: a face or a strip of it (a box's tape). Larger: what it lies
        // on (a desk top under a laptop), a cluster of its own as the whole was.
        if (part.size() < kept[to].size())
          kept[to].insert(kept[to].end(), part.begin(), part.end());
        else
          kept.push_back(part);
      }
      for (auto& k : kept) std::sort(k.begin(), k.end());
    }
    // colour_split_history_share: cut only where one part was here before and the other not
    // (objects that arrive together, a person's head, shirt and trousers, move together).
    if (params.colour_split_history_share > 0.0 && kept.size() > 1) {
      if (earlier && unexplained && !earlier->empty()) {
        kept = join_parts_of_one_history(c.points, kept, *earlier, *unexplained, params.tolerance,
                                         params.colour_split_history_share, present_margin);
      } else {  // a single frame: no history, no cut
        std::vector<std::size_t> all;
        for (const auto& k : kept) all.insert(all.end(), k.begin(), k.end());
        std::sort(all.begin(), all.end());
        kept = {std::move(all)};
      }
    }
    if (kept.size() == 1 && shell == 0) {
      out.push_back(std::move(c));  // one object (and its faces) after all
      continue;
    }
    ++result.colour_split;
    result.colour_parts += kept.size();
    result.colour_parts_planar += shell;
    for (const auto& part : kept) out.push_back(make(c, part));
  }
  // Largest first, as extract_dynamic_clusters gives them (stable: ties keep their order).
  std::stable_sort(out.begin(), out.end(), [](const DynamicCluster& a, const DynamicCluster& b) {
    return a.point_count > b.point_count;
  });
  result.clusters = std::move(out);
}

namespace {

/// `c` grown by `extra` (observation indices outside every cluster): re-located and re-shaped
/// with its own evidence kept (free before, present before, mover here), for the report steps
/// after extraction (edges, pieces).
DynamicCluster grown_by(const DynamicCluster& c, const std::vector<std::size_t>& extra,
                        const PointCloud& observation, const Eigen::Vector3f& origin,
                        double plane_distance) {
  std::vector<std::size_t> indices = c.indices;
  indices.insert(indices.end(), extra.begin(), extra.end());
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  DynamicCluster dc = located(select(observation, indices), origin);
  add_shape(dc, plane_distance);
  dc.indices = std::move(indices);
  dc.point_count = dc.indices.size();
  dc.free_before = c.free_before;
  dc.present_before = c.present_before;
  dc.mover_here = c.mover_here;
  dc.needs_free_before = c.needs_free_before;
  dc.horizontal_top = c.horizontal_top;
  return dc;
}

}  // namespace

void grow_into_edges(DynamicClustersResult& result, const PointCloud& observation,
                     const PointCloud& metaroom, const DifferenceParams& difference,
                     const DynamicClusterParams& params) {
  const double reach = params.edge_grow_distance;
  if (!(reach > 0.0) || !result.ok || result.clusters.empty() || metaroom.empty()) return;
  const double fit = params.tolerance;
  const auto margin = static_cast<float>(reach + fit);
  const std::size_t n = observation.size();
  // The clusters' points as extracted (each with its cluster), and their boxes.
  std::vector<char> taken(n, 0);
  PointCloud members;
  std::vector<std::size_t> member_of;
  std::vector<Eigen::AlignedBox3f> boxes(result.clusters.size());
  for (std::size_t k = 0; k < result.clusters.size(); ++k)
    for (std::size_t i : result.clusters[k].indices) {
      if (i >= n) continue;
      taken[i] = 1;
      members.xyz.push_back(observation.xyz[i]);
      member_of.push_back(k);
      boxes[k].extend(observation.xyz[i]);
    }
  if (members.empty()) return;
  for (auto& b : boxes) {
    b.min().array() -= margin;
    b.max().array() += margin;
  }
  const auto near_a_box = [&](const Eigen::Vector3f& q) {
    return std::any_of(boxes.begin(), boxes.end(),
                       [&](const Eigen::AlignedBox3f& b) { return b.contains(q); });
  };
  std::vector<std::size_t> crop;  // the meta-room near the clusters
  for (std::size_t i = 0; i < metaroom.size(); ++i)
    if (near_a_box(metaroom.xyz[i])) crop.push_back(i);
  if (crop.empty()) return;
  const PointCloud room = select(metaroom, crop);
  pcl::KdTreeFLANN<pcl::PointXYZ> member_tree, room_tree;
  member_tree.setInputCloud(to_pcl_xyz(members));
  room_tree.setInputCloud(to_pcl_xyz(room));
  const Eigen::Vector3f origin = observation.sensor_origin;
  std::vector<std::vector<std::size_t>> grown(result.clusters.size());
  std::vector<int> nn;
  std::vector<float> d2;
  std::vector<Eigen::Vector3f> local;
  const auto fit_r = static_cast<float>(fit), own_r = static_cast<float>(reach + fit);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = observation.xyz[i];
    if (taken[i] || !p.allFinite() || !near_a_box(p)) continue;
    const pcl::PointXYZ q(p.x(), p.y(), p.z());
    // Its cluster: the one of its nearest cluster point, within reach.
    if (member_tree.nearestKSearch(q, 1, nn, d2) < 1 || static_cast<double>(d2[0]) > reach * reach)
      continue;
    const std::size_t k = member_of[static_cast<std::size_t>(nn[0])];
    // Left out by the difference: within its range-scaled distance of the meta-room (IV-B's
    // 1 cm, widened with the depth noise as extract_dynamic_clusters does).
    const double range2 = static_cast<double>((p - origin).squaredNorm());
    const double t = std::max(difference.distance, params.range_coefficient * range2);
    if (room_tree.nearestKSearch(q, 1, nn, d2) < 1 || static_cast<double>(d2[0]) > t * t) continue;
    // The meta-room's local surface there, and the cluster's own.
    local.clear();
    room_tree.radiusSearch(q, fit_r, nn, d2);
    for (int j : nn) local.push_back(room.xyz[static_cast<std::size_t>(j)]);
    const PlaneFit room_fit = fit_plane(local);
    if (!room_fit.ok) continue;
    local.clear();
    // The cluster's surface from beyond the band the difference left out (the foot's height is
    // up to the difference distance): its points within reach + tolerance.
    member_tree.radiusSearch(q, own_r, nn, d2);
    for (int j : nn)
      if (member_of[static_cast<std::size_t>(j)] == k)
        local.push_back(members.xyz[static_cast<std::size_t>(j)]);
    const PlaneFit own = fit_plane(local);
    if (!own.ok) continue;
    // Each distance in its surface's own spread (the depth noise along the ray differs between
    // a face seen head-on and a floor seen at a grazing angle): the point is on the surface it
    // is fewer standard deviations from, and within two of the cluster's. A spread is at most
    // the depth noise there (the difference threshold t is 3 sigma of two samples' difference):
    // a cluster whose local fit spreads more than twice that is no plane there (a cup's wall
    // within reach + tolerance of its foot), which would otherwise explain the desk around it.
    const double sigma = t / (3.0 * std::sqrt(2.0));
    const double s_room = std::clamp(room_fit.rms, 1e-4, sigma),
                 s_own = std::clamp(own.rms, 1e-4, sigma);
    const Eigen::Vector3d x = p.cast<double>();
    const double d_own = std::abs(own.normal.dot(x - own.centre)),
                 d_room = std::abs(room_fit.normal.dot(x - room_fit.centre));
    if (own.rms <= 2.0 * sigma && d_own * s_room < d_room * s_own && d_own <= 2.0 * s_own)
      grown[k].push_back(i);
  }
  for (std::size_t k = 0; k < result.clusters.size(); ++k) {
    if (grown[k].empty()) continue;
    DynamicCluster& c = result.clusters[k];
    result.edge_points += grown[k].size();
    c = grown_by(c, grown[k], observation, origin, params.plane_distance);
  }
  std::stable_sort(result.clusters.begin(), result.clusters.end(),
                   [](const DynamicCluster& a, const DynamicCluster& b) {
                     return a.point_count > b.point_count;
                   });
}

bool along_metaroom_surface(const PointCloud& piece, const PointCloud& metaroom, double reach) {
  if (piece.empty() || metaroom.empty() || !(reach > 0.0)) return false;
  // The meta-room near the piece: cropped to its box grown by reach, then the exact difference.
  Eigen::AlignedBox3f box;
  for (const auto& q : piece.xyz) box.extend(q);
  box.min().array() -= static_cast<float>(reach);
  box.max().array() += static_cast<float>(reach);
  std::vector<std::size_t> crop;
  for (std::size_t i = 0; i < metaroom.size(); ++i)
    if (box.contains(metaroom.xyz[i])) crop.push_back(i);
  if (crop.empty()) return false;
  DifferenceParams within;
  within.distance = reach;
  const DifferenceResult far = difference(piece, select(metaroom, crop), within);
  if (!far.ok) return false;
  // A sliver of a surface lies all along it; a leg touches the floor with its foot only.
  return 2 * (piece.size() - far.indices.size()) > piece.size();
}

namespace {
/// The points of some of a result's clusters in a kd-tree: which cluster lies nearest to a set
/// of observation points (tops_beside_clusters_to_pieces, join_pieces). Read-only after
/// construction; one instance must not be queried from two threads (the tree's search buffers).
class NearestCluster {
 public:
  template <typename Included>
  NearestCluster(const DynamicClustersResult& result, const PointCloud& observation,
                 Included included)
      : observation_(observation) {
    PointCloud members;
    for (std::size_t k = 0; k < result.clusters.size(); ++k)
      if (included(result.clusters[k]))
        for (std::size_t i : result.clusters[k].indices)
          if (i < observation.size()) {
            members.xyz.push_back(observation.xyz[i]);
            member_of_.push_back(k);
          }
    if (!members.empty()) tree_.setInputCloud(to_pcl_xyz(members));
  }
  bool empty() const { return member_of_.empty(); }
  /// The squared distance [m^2] from the nearest finite point of `indices` to a cluster point,
  /// and that point's cluster (infinity and 0 when there is none).
  std::pair<float, std::size_t> nearest(const std::vector<std::size_t>& indices) {
    float best = std::numeric_limits<float>::infinity();
    std::size_t k = 0;
    for (std::size_t i : indices) {
      if (i >= observation_.size() || !observation_.xyz[i].allFinite()) continue;
      const Eigen::Vector3f& p = observation_.xyz[i];
      if (tree_.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, nn_, d2_) < 1) continue;
      if (d2_[0] < best) best = d2_[0], k = member_of_[static_cast<std::size_t>(nn_[0])];
    }
    return {best, k};
  }

 private:
  const PointCloud& observation_;
  std::vector<std::size_t> member_of_;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
  std::vector<int> nn_;
  std::vector<float> d2_;
};

/// planar_top_in_arrival: a top kept for its arrival (horizontal_top, no free-space test left) is
/// a piece of the cluster beside it when one lies within `reach` and holds at least twice its
/// points (a box's top beside its sides, a chair's seat beside its back): it goes back to
/// result.refused, as the sliver it was without the key, and join_pieces judges it as one. A
/// top with no such cluster beside it (a seat seen alone from above) stays a cluster.
void tops_beside_clusters_to_pieces(DynamicClustersResult& result, const PointCloud& observation,
                                    double reach) {
  const auto arrived_top = [](const DynamicCluster& c) {
    return c.horizontal_top && !c.needs_free_before;
  };
  NearestCluster others(result, observation,
                        [&](const DynamicCluster& c) { return !arrived_top(c); });
  if (others.empty()) return;
  std::vector<std::size_t> count(result.clusters.size());
  for (std::size_t k = 0; k < result.clusters.size(); ++k)
    count[k] = result.clusters[k].point_count;
  std::vector<DynamicCluster> kept;
  kept.reserve(result.clusters.size());
  for (DynamicCluster& c : result.clusters) {
    if (arrived_top(c)) {
      const auto [best, k] = others.nearest(c.indices);
      if (static_cast<double>(best) <= reach * reach && 2 * c.point_count <= count[k]) {
        result.refused.push_back(c.indices);
        continue;
      }
    }
    kept.push_back(std::move(c));
  }
  result.clusters = std::move(kept);
}
}  // namespace

void join_pieces(DynamicClustersResult& result, const PointCloud& observation,
                 const PointCloud& metaroom, const DynamicClusterParams& params) {
  const double reach = params.piece_join_distance;
  if (!(reach > 0.0) || !result.ok || result.clusters.empty()) return;
  if (params.planar_top_in_arrival) tops_beside_clusters_to_pieces(result, observation, reach);
  if (result.clusters.empty() || result.refused.empty()) return;
  NearestCluster clusters(result, observation, [](const DynamicCluster&) { return true; });
  if (clusters.empty()) return;
  std::vector<std::vector<std::size_t>> joined(result.clusters.size());
  std::vector<std::size_t> pieces(result.clusters.size(), 0);
  std::vector<std::pair<std::size_t, std::size_t>> near_pieces;  // (refused piece, its cluster)
  PointCloud near_points;                                        // their points
  for (std::size_t j = 0; j < result.refused.size(); ++j) {
    const std::vector<std::size_t>& piece = result.refused[j];
    // The piece's nearest cluster: the one of the nearest cluster point to any of its points.
    const auto [best, k] = clusters.nearest(piece);
    if (!(static_cast<double>(best) <= reach * reach)) continue;
    near_pieces.emplace_back(j, k);
    append(near_points, select(observation, piece));
  }
  // The surface test reads the meta-room within piece_surface_reach of a piece only: one pass
  // over the meta-room for all of them (indices_near), not one per piece; the same verdicts.
  const PointCloud around =
      near_pieces.empty()
          ? PointCloud{}
          : select(metaroom, indices_near(metaroom, near_points, params.piece_surface_reach));
  for (const auto& [j, k] : near_pieces) {
    const std::vector<std::size_t>& piece = result.refused[j];
    if (along_metaroom_surface(select(observation, piece), around, params.piece_surface_reach))
      continue;
    joined[k].insert(joined[k].end(), piece.begin(), piece.end());
    ++pieces[k];
  }
  const Eigen::Vector3f origin = observation.sensor_origin;
  for (std::size_t k = 0; k < result.clusters.size(); ++k) {
    if (joined[k].empty()) continue;
    DynamicCluster& c = result.clusters[k];
    // An object's pieces are the smaller part of it: where the pieces near a cluster hold more
    // than half as many points as it, the cluster is the small thing beside them (a cup among
    // a desk's edge slivers, office-week seed 1 obs 14 and seed 3 obs 13: the desk became the
    // cluster's majority) and none joins; with at most half, its own points stay two thirds
    // of it however impure it was, before the edges.
    if (2 * joined[k].size() > c.point_count) continue;
    DynamicCluster dc = grown_by(c, joined[k], observation, origin, params.plane_distance);
    result.pieces_joined += pieces[k];
    result.piece_points += dc.point_count - c.point_count;
    c = std::move(dc);
  }
  std::stable_sort(result.clusters.begin(), result.clusters.end(),
                   [](const DynamicCluster& a, const DynamicCluster& b) {
                     return a.point_count > b.point_count;
                   });
}

double full_density_range(double pixel_pitch, double voxel_leaf) {
  if (!(pixel_pitch > 0.0) || !(voxel_leaf > 0.0) || !std::isfinite(pixel_pitch)) return 0.0;
  return voxel_leaf / pixel_pitch;
}

double planar_fraction(const PointCloud& cloud, double distance) {
  if (cloud.size() < 3) return 1.0;  // degenerate: a point or a pair is "planar"
  const std::vector<int> inliers = plane_inliers(cloud, distance);
  return static_cast<double>(inliers.size()) / static_cast<double>(cloud.size());
}

std::vector<int> plane_inliers(const PointCloud& cloud, double distance) {
  if (cloud.size() < 3) return {};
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
  return inliers.indices;
}

DynamicClustersResult extract_dynamic_clusters(
    const PointCloud& observation, const PointCloud& metaroom,
    const DifferenceParams& difference_params, const DynamicClusterParams& params,
    const RoomBounds* bounds, const std::vector<Mover>* movers, double mover_tolerance,
    double full_density_range, const std::function<bool(const PointCloud&)>& arrived_top) {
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
  std::vector<std::size_t> gates(cl.clusters.size());
  std::vector<char> small(cl.clusters.size(), 0);
  for (std::size_t k = 0; k < cl.clusters.size(); ++k) {
    gates[k] = min_points_at(d, cl.clusters[k], origin, params, full_density_range);
    small[k] = cl.clusters[k].size() < gates[k];
  }
  // A small object's part near the surface it stands on is in the observation, not in the
  // difference (the range-scaled threshold): the gate counts it (gate_near_distance).
  const std::vector<std::size_t> near =
      params.gate_near_distance > 0.0
          ? near_surface_support(observation, diff.indices, d, cl.clusters, small, metaroom,
                                 params.tolerance, params.gate_near_distance)
          : std::vector<std::size_t>(cl.clusters.size(), 0);
  // An object standing off the room's surfaces needs only a fraction of the gate: its part
  // near the surface it stands on is hidden by the range-scaled threshold
  // (protruding_gate_fraction).
  std::vector<char> off(cl.clusters.size(), 0);
  if (params.protruding_gate_fraction > 0.0) {
    std::vector<char> candidate(cl.clusters.size(), 0);
    for (std::size_t k = 0; k < cl.clusters.size(); ++k)
      candidate[k] = small[k] && cl.clusters[k].size() + near[k] < gates[k] &&
                     static_cast<double>(cl.clusters[k].size()) >=
                         params.protruding_gate_fraction * static_cast<double>(gates[k]);
    off = stands_off(d, cl.clusters, candidate, metaroom, params.tolerance);
  }
  std::vector<DynamicCluster> on_slivers;  // objects_on_slivers
  for (std::size_t k = 0; k < cl.clusters.size(); ++k) {
    const auto& c = cl.clusters[k];
    const auto refuse = [&](const std::vector<std::size_t>& part) {  // for join_pieces
      if (!(params.piece_join_distance > 0.0) || part.empty()) return;
      r.refused.emplace_back();
      for (std::size_t i : part) r.refused.back().push_back(diff.indices[i]);
    };
    if (c.size() + near[k] < gates[k] && !off[k]) {
      ++r.too_small;
      refuse(c);
      continue;
    }
    r.protruding_gated += off[k];
    r.near_gated += small[k] && !off[k];
    if (c.size() > static_cast<std::size_t>(params.max_points)) {
      ++r.too_large;
      continue;
    }
    DynamicCluster dc = located(select(d, c), origin);
    if (dc.range > params.max_range) {
      ++r.too_far;
      continue;
    }
    add_shape(dc, params.plane_distance);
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
        // planar_top_in_arrival: a seat where a chair was seen arriving is kept at once; refused
        // here, not later, so a refused top keeps its pieces and the objects on it.
        const bool top = (params.planar_top_needs_free || params.planar_top_in_arrival) &&
                         small_and_inside(dc, params, bounds, false, true);
        const bool arrived =
            top && params.planar_top_in_arrival && arrived_top && arrived_top(dc.points);
        if (!arrived && (!params.planar_top_needs_free || !top)) {
          ++r.planar;
          // A cup on a desk-top sliver is one component with it: judged apart
          // (objects_on_slivers).
          std::vector<std::size_t> objects;  // observation indices the sliver's objects took
          if (params.objects_on_slivers)
            for (DynamicCluster& o : objects_on_sliver(dc, d, c, diff.indices, origin, params,
                                                       bounds, full_density_range)) {
              ++r.sliver_objects;
              objects.insert(objects.end(), o.indices.begin(), o.indices.end());
              on_slivers.push_back(std::move(o));
            }
          if (params.piece_join_distance > 0.0) {
            std::sort(objects.begin(), objects.end());
            std::vector<std::size_t> rest;
            for (std::size_t i : c)
              if (!std::binary_search(objects.begin(), objects.end(), diff.indices[i]))
                rest.push_back(i);
            refuse(rest);
          }
          continue;
        }
        dc.needs_free_before = !arrived;
        dc.horizontal_top = true;
      }
      ++r.planar_kept;
    }
    // Half an object's samples are no object without evidence that something arrived: an
    // earlier view must have seen free space there (update_metaroom; a surface the meta-room
    // lacks, a shelf's face, was seen there and never through).
    dc.needs_free_before = dc.needs_free_before || off[k];
    dc.indices.reserve(c.size());
    for (std::size_t i : c) dc.indices.push_back(diff.indices[i]);
    dc.point_count = c.size();
    r.clusters.push_back(std::move(dc));
  }
  if (!on_slivers.empty()) {  // largest first, as the components (stable: ties keep order)
    for (DynamicCluster& o : on_slivers) r.clusters.push_back(std::move(o));
    std::stable_sort(r.clusters.begin(), r.clusters.end(),
                     [](const DynamicCluster& a, const DynamicCluster& b) {
                       return a.point_count > b.point_count;
                     });
  }
  r.seconds_filter = since(t0);
  r.ok = true;
  return r;
}

}  // namespace metaroom
