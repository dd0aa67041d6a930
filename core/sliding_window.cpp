#include "core/sliding_window.hpp"

#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/dynamic_clusters.hpp"
#include "core/oriented_box.hpp"
#include "core/vfh.hpp"

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace metaroom {
namespace {

struct WindowCluster {
  PointCloud points;
  Eigen::Vector3f centroid;
  Eigen::Vector3f lo, hi;  ///< axis-aligned bounds of the points [m]
  Eigen::Vector3f viewpoint;
  bool has_vfh = false;
  VfhSignature vfh{};
  /// VFH on first use: only centroid-matched clusters ever need one (normals are the cost).
  const VfhSignature& signature() {
    if (!has_vfh) {
      vfh = vfh_signature(points, viewpoint);
      has_vfh = true;
    }
    return vfh;
  }
};

/// nanoflann dataset adaptor over cluster centroids.
struct Centroids {
  const std::vector<WindowCluster>* clusters;
  std::size_t kdtree_get_point_count() const { return clusters->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return (*clusters)[i].centroid[static_cast<Eigen::Index>(dim)];
  }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};
using CentroidTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Centroids>, Centroids,
                                        3>;

bool clusters_of(const PointCloud& obs, const PointCloud& metaroom, const DifferenceParams& dp,
                 const ClusteringParams& cp, const SlidingWindowParams& sp,
                 std::vector<WindowCluster>& out, std::string& failure) {
  const DifferenceResult diff = difference(obs, metaroom, dp);
  if (!diff.ok) {
    failure = "difference: " + diff.failure;
    return false;
  }
  const PointCloud d = select(obs, diff.indices);
  const ClusteringResult cl = cluster_euclidean(d, cp.tolerance, std::max(1, sp.min_points),
                                                std::max(cp.max_points, sp.min_points));
  if (!cl.ok) {
    failure = "clustering: " + cl.failure;
    return false;
  }
  for (const auto& c : cl.clusters) {
    WindowCluster w;
    w.points = select(d, c);
    w.centroid = centroid(w.points);
    w.lo = w.hi = w.points.xyz.front();
    for (const auto& p : w.points.xyz) {
      w.lo = w.lo.cwiseMin(p);
      w.hi = w.hi.cwiseMax(p);
    }
    w.viewpoint = obs.sensor_origin;
    out.push_back(std::move(w));
  }
  return true;
}

/// True when at least `share` of `of`'s points lie within `d` of `near`'s (exact, the
/// difference operator); false when the difference fails.
bool share_within(const PointCloud& of, const PointCloud& near, double d, double share) {
  DifferenceParams dp;
  dp.distance = d;
  const DifferenceResult r = difference(of, near, dp);
  if (!r.ok) return false;
  const double within = static_cast<double>(of.size() - r.indices.size());
  return within >= share * static_cast<double>(of.size());
}

/// The same surface re-seen: at least `share` of the smaller cluster's points lie within `d` of
/// the other's. Viewpoint-independent, unlike the centroid and the VFH of what happens to be
/// visible.
bool overlaps(const WindowCluster& a, const WindowCluster& b, double d, double share) {
  const auto df = static_cast<float>(d);
  if (((a.lo.array() - df) > b.hi.array()).any() || ((b.lo.array() - df) > a.hi.array()).any())
    return false;
  const WindowCluster& small = a.points.size() <= b.points.size() ? a : b;
  const WindowCluster& big = &small == &a ? b : a;
  return share_within(small.points, big.points, d, share);
}

/// The older cluster `o` lies on at least `share` of the candidate's own points (within `d`;
/// SlidingWindowParams::min_candidate_overlap). overlaps() measures the smaller side, so a
/// small patch on a wall supports a candidate covering the whole wall: the difference of an
/// observation registered a few cm off (issue 4). Support then covers only as much of the
/// candidate as was seen before, as the paper's recurrence (IV-C) means it.
bool covers_candidate(const WindowCluster& candidate, const WindowCluster& o, double d,
                      double share) {
  return !(share > 0.0) || share_within(candidate.points, o.points, d, share);
}

/// The share of `candidate`'s points within `d` of some cluster of `view` (the clusters whose
/// bounding boxes come that close): how much of the candidate recurs in that observation,
/// whichever of its clusters (a chair and a person on it may be one cluster or two).
double share_recurring(const WindowCluster& candidate, const std::vector<WindowCluster>& view,
                       double d) {
  const auto df = static_cast<float>(d);
  PointCloud near;
  for (const WindowCluster& o : view)
    if (!(((candidate.lo.array() - df) > o.hi.array()).any() ||
          ((o.lo.array() - df) > candidate.hi.array()).any()))
      append(near, o.points);
  if (near.empty() || candidate.points.empty()) return 0.0;
  DifferenceParams dp;
  dp.distance = d;
  const DifferenceResult r = difference(candidate.points, near, dp);
  if (!r.ok) return 0.0;
  return static_cast<double>(candidate.points.size() - r.indices.size()) /
         static_cast<double>(candidate.points.size());
}

/// The q-quantile of `v` (0 <= q <= 1), v non-empty; reorders v.
float quantile(std::vector<float>& v, double q) {
  const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

/// Within `d` of the room's floor, ceiling or a bounding wall (off_room_shell's test).
bool on_room_shell(const Eigen::Vector3f& p, const RoomBounds& b, double d) {
  const Eigen::Vector3d x = p.cast<double>();
  bool shell = std::abs(x.z() - b.floor_z) < d || std::abs(x.z() - b.ceiling_z) < d;
  if (b.from_walls)
    for (const Eigen::Vector4d& w : b.walls)
      shell = shell || std::abs(w.head<3>().dot(x) + w.w()) < d;
  return shell;
}

/// Rule 4b for one candidate (SlidingWindowParams::mover_part_here): its points off the room's
/// shell are not planar (or stand on the floor) and fit in a mover seen standing at its place. A
/// candidate wholly on the shell (a floor patch a chair uncovered) is the room's, never a part of a
/// mover.
bool part_of_standing_mover(const PointCloud& points, const std::vector<Mover>& standing,
                            const SlidingWindowParams& params, const RoomBounds* bounds,
                            double shell_distance) {
  PointCloud off = points;
  if (bounds && shell_distance > 0.0) {
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!on_room_shell(points.xyz[i], *bounds, shell_distance)) keep.push_back(i);
    if (keep.empty()) return false;
    off = select(points, keep);
  }
  // A plane off the floor is a surface (a desk's rail above a chair tucked under it); one
  // standing on the floor may be a chair's seat and legs.
  if (planar_fraction(off, params.mover_plane_distance) > params.mover_max_planar_fraction &&
      !(bounds && stands_on_floor(off, *bounds, params.mover_tolerance)))
    return false;
  return part_of_mover_here(describe_mover(off), standing, params.mover_tolerance);
}

/// SlidingWindowParams::mover_arrival_planes_standing: a plane that stands on the floor (a
/// chair's back with its rear legs) or lies flat (its normal within 45 deg of vertical: a seat)
/// may be part of a chair; an upright plane off the floor is furniture's (a desk's rail).
bool lying_or_standing(const PointCloud& plane, const SlidingWindowParams& params,
                       const RoomBounds* bounds) {
  if (bounds && stands_on_floor(plane, *bounds, params.mover_tolerance)) return true;
  const OrientedBox box = oriented_box(plane);
  return box.valid && std::abs(box.axes.col(2).z()) >= std::sqrt(0.5f);
}

}  // namespace

bool arrival_of_a_mover(const PointCloud& points, const std::vector<Mover>& movers,
                        const std::vector<Mover>& arrivals, const SlidingWindowParams& params,
                        const RoomBounds* bounds, double shell_distance) {
  PointCloud off = points;
  if (bounds && shell_distance > 0.0) {  // a floor patch a chair uncovered is the room's
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!on_room_shell(points.xyz[i], *bounds, shell_distance)) keep.push_back(i);
    off = select(points, keep);
  }
  if (off.size() < static_cast<std::size_t>(std::max(1, params.min_points))) return false;
  const bool plane =
      planar_fraction(off, params.mover_plane_distance) > params.mover_max_planar_fraction;
  if (plane &&
      (!(params.mover_planar_extent > 0.0) ||
       static_cast<double>(oriented_box(off).sides.maxCoeff()) > params.mover_planar_extent))
    return false;
  if (plane && params.mover_arrival_planes_standing && !lying_or_standing(off, params, bounds))
    return false;
  const Mover d = describe_mover(off);
  if (!params.mover_arrival_seen_before && !params.mover_arrival_object_sized)
    return arrived_mover_here(d, movers, arrivals, params.mover_tolerance,
                              params.mover_arrival_span);
  // What lies wholly below an arrival (its top under the arrival's bottom) is not part of it: a
  // desk's front under a laptop that arrived on the desk. With mover_arrival_object_sized an
  // arrival narrower than mover_tolerance is no mover's (a far desk panel's sliver).
  std::vector<Mover> asked;
  for (const Mover& a : arrivals)
    if (d.z_max >= a.z_min && (!params.mover_arrival_object_sized ||
                               a.extent >= static_cast<float>(params.mover_tolerance)))
      asked.push_back(a);
  return arrived_mover_here(d, movers, asked, params.mover_tolerance, params.mover_arrival_span);
}

namespace {

/// Rule 2b asks only objects, as the movers from dynamic clusters are: at least min_points off
/// the room's shell, at most mover_max_extent across (horizontal diagonal) and not planar. A
/// floor patch, a desk top or a shelf face found whole and then in part was occluded in the later
/// view, not gone (office-week seed 2, obs 4-6: three floor patches, a desk top and a low shelf
/// refused so; the meta-room then diverged and precision fell 95.1 -> 93.6 %).
bool object_sized(const PointCloud& points, const SlidingWindowParams& params,
                  const RoomBounds* bounds, double shell_distance) {
  PointCloud off = points;
  if (bounds && shell_distance > 0.0) {
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!on_room_shell(points.xyz[i], *bounds, shell_distance)) keep.push_back(i);
    off = select(points, keep);
  }
  if (off.size() < static_cast<std::size_t>(std::max(1, params.min_points))) return false;
  return describe_mover(off).extent <= params.mover_max_extent &&
         planar_fraction(off, params.mover_plane_distance) <= params.mover_max_planar_fraction;
}

}  // namespace

PointCloud off_room_shell(const PointCloud& cluster, const RoomBounds& b, double d) {
  if (!(d > 0.0)) return cluster;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < cluster.size(); ++i)
    if (!on_room_shell(cluster.xyz[i], b, d)) keep.push_back(i);
  return keep.empty() ? cluster : select(cluster, keep);
}

Mover describe_mover(const PointCloud& cluster) {
  Mover m;
  m.points = cluster.size();
  if (cluster.empty()) return m;
  m.centroid = centroid(cluster);
  // Percentiles, not extremes: one stray point must not make a chair a table.
  std::vector<float> z;
  z.reserve(cluster.size());
  for (const auto& p : cluster.xyz) z.push_back(p.z());
  m.z_max = quantile(z, 0.99);
  m.z_min = quantile(z, 0.01);
  // Horizontal PCA: the footprint's axes, whatever the object's yaw.
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  const Eigen::Vector2d c = m.centroid.head<2>().cast<double>();
  for (const auto& p : cluster.xyz) {
    const Eigen::Vector2d d = p.head<2>().cast<double>() - c;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Matrix2d axes = eig.eigenvectors();
  std::vector<float> u, v;
  u.reserve(cluster.size());
  v.reserve(cluster.size());
  for (const auto& p : cluster.xyz) {
    const Eigen::Vector2d d = p.head<2>().cast<double>() - c;
    u.push_back(static_cast<float>(axes.col(0).dot(d)));
    v.push_back(static_cast<float>(axes.col(1).dot(d)));
  }
  const float du = quantile(u, 0.99) - quantile(u, 0.01);
  const float dv = quantile(v, 0.99) - quantile(v, 0.01);
  m.extent = std::hypot(du, dv);
  return m;
}

bool matches_mover(const Mover& candidate, const Mover& mover, double tolerance) {
  const auto tol = static_cast<float>(tolerance);
  return std::abs(candidate.z_max - mover.z_max) <= tol && candidate.extent <= mover.extent + tol;
}

bool within_footprint(const Mover& candidate, const Mover& mover, double tolerance) {
  const float reach = 0.5f * mover.extent + static_cast<float>(tolerance);
  return (candidate.centroid.head<2>() - mover.centroid.head<2>()).norm() <= reach;
}

bool matches_any_mover(const PointCloud& cluster, const std::vector<Mover>& movers,
                       const SlidingWindowParams& params, bool planar_anywhere) {
  if (movers.empty()) return false;
  const Mover d = describe_mover(cluster);
  const auto shape = [&](const Mover& m) { return matches_mover(d, m, params.mover_tolerance); };
  if (!std::any_of(movers.begin(), movers.end(), shape)) return false;
  if (planar_fraction(cluster, params.mover_plane_distance) <= params.mover_max_planar_fraction)
    return true;
  if (!(params.mover_planar_extent > 0.0) ||
      static_cast<double>(oriented_box(cluster).sides.maxCoeff()) > params.mover_planar_extent)
    return false;  // a surface
  if (planar_anywhere) return true;
  return std::any_of(movers.begin(), movers.end(), [&](const Mover& m) {
    return m.seen_standing && shape(m) && within_footprint(d, m, params.mover_tolerance);
  });
}

bool part_of_mover_here(const Mover& candidate, const std::vector<Mover>& standing,
                        double tolerance) {
  const auto tol = static_cast<float>(tolerance);
  return std::any_of(standing.begin(), standing.end(), [&](const Mover& m) {
    return candidate.z_max <= m.z_max + tol && candidate.extent <= m.extent + tol &&
           within_footprint(candidate, m, tolerance);
  });
}

namespace {
/// Rule 4c's fit: `candidate` lies within what arrived (`a`): not taller or wider, within its
/// footprint and, with `span`, not reaching below its bottom.
bool fits_in_arrival(const Mover& candidate, const Mover& a, double tolerance, bool span) {
  const auto tol = static_cast<float>(tolerance);
  return candidate.z_max <= a.z_max + tol && candidate.extent <= a.extent + tol &&
         (!span || candidate.z_min >= a.z_min - tol) && within_footprint(candidate, a, tolerance);
}
}  // namespace

bool arrived_mover_here(const Mover& candidate, const std::vector<Mover>& movers,
                        const std::vector<Mover>& arrivals, double tolerance, bool span) {
  const auto of_a_moved_shape = [&](const Mover& a) {
    return std::any_of(movers.begin(), movers.end(),
                       [&](const Mover& m) { return m.moved && matches_mover(a, m, tolerance); });
  };
  return std::any_of(arrivals.begin(), arrivals.end(), [&](const Mover& a) {
    return fits_in_arrival(candidate, a, tolerance, span) && of_a_moved_shape(a);
  });
}

std::vector<Mover> arrived_by(const std::vector<Mover>& arrivals, std::uint64_t first_seen) {
  if (first_seen == 0) return arrivals;
  std::vector<Mover> out;
  for (const Mover& a : arrivals)
    if ((a.since ? a.since : a.version) <= first_seen) out.push_back(a);
  return out;
}

bool stands_on_floor(const PointCloud& cluster, const RoomBounds& bounds, double tolerance) {
  if (cluster.empty()) return false;
  std::vector<float> z;
  z.reserve(cluster.size());
  for (const auto& p : cluster.xyz) z.push_back(p.z());
  return static_cast<double>(quantile(z, 0.01)) <= bounds.floor_z + tolerance;
}

bool refresh_standing_mover(std::vector<Mover>& movers, const Mover& m, double tolerance,
                            std::uint64_t version) {
  for (auto it = movers.rbegin(); it != movers.rend(); ++it) {
    if (!it->moved || !matches_mover(m, *it, tolerance) || !within_footprint(m, *it, tolerance))
      continue;
    Mover o = *it;
    o.version = version;
    movers.erase(std::next(it).base());
    movers.push_back(o);
    return true;
  }
  return false;
}

void remember_mover(std::vector<Mover>& movers, const Mover& m_in, double tolerance, int memory,
                    bool per_place) {
  if (memory <= 0) return;
  // The replaced entry's extent is kept when larger: a partial view of the same thing must not
  // shrink it below the full view the window will see next (office-week seed 2, bin 1019: its
  // 0.31 m view at obs 14 replaced 0.4 m, and the 0.43 m candidate at obs 15 matched nothing).
  Mover m = m_in;
  movers.erase(std::remove_if(movers.begin(), movers.end(),
                              [&](const Mover& o) {
                                const bool same =
                                    matches_mover(m_in, o, tolerance) &&
                                    matches_mover(o, m_in, tolerance) &&
                                    (!per_place || within_footprint(m_in, o, tolerance));
                                if (same) {
                                  m.extent = std::max(m.extent, o.extent);
                                  m.z_min = std::min(m.z_min, o.z_min);
                                  // When it was first seen here: a chair re-seen standing where
                                  // it arrived did not arrive again.
                                  const std::uint64_t a = m.since ? m.since : m.version,
                                                      b = o.since ? o.since : o.version;
                                  m.since = std::min(a, b);
                                  m.seen_standing = m.seen_standing || o.seen_standing;
                                  m.moved = m.moved || o.moved;  // it moved to this place
                                }
                                return same;
                              }),
               movers.end());
  movers.push_back(m);
  while (movers.size() > static_cast<std::size_t>(memory)) movers.erase(movers.begin());
}

std::size_t support_after_whole(std::vector<bool>& supported, const std::vector<double>& share,
                                const std::vector<bool>& same_cluster, double min_share) {
  if (!(min_share > 0.0)) return 0;
  std::size_t dropped = 0;
  bool whole = false;  // an earlier view found this very cluster: IV-C's centroid + VFH match
  for (std::size_t k = 0; k + 1 < supported.size() && k < share.size(); ++k) {
    if (!supported[k]) continue;
    if (share[k] >= min_share) {
      whole = whole || (k < same_cluster.size() && same_cluster[k]);
    } else if (whole) {  // part of what was there: the rest left (IV-C's "recur" fails)
      supported[k] = false;
      ++dropped;
    }
  }
  return dropped;
}

bool came_and_went(const PointCloud& points, const std::vector<bool>& supported, std::size_t first,
                   const std::function<bool(const PointCloud&, std::size_t)>& seen_through) {
  if (!seen_through) return false;
  const auto seen = std::find(supported.begin(), supported.end(), true);
  if (seen == supported.end()) return false;
  for (auto k = static_cast<std::size_t>(seen - supported.begin()) + 1; k < supported.size(); ++k)
    if (!supported[k] && seen_through(points, first + k)) return true;
  return false;
}

std::size_t window_support(const SlidingWindowParams& params) {
  return std::max<std::size_t>(
      1, static_cast<std::size_t>(
             std::ceil(params.min_fraction * static_cast<double>(params.window) - 1e-9)));
}

SlidingWindowResult analyse_sliding_window(
    const std::deque<PointCloud>& window, const PointCloud& metaroom,
    const DifferenceParams& difference_params, const ClusteringParams& clustering,
    const SlidingWindowParams& params, const std::vector<Mover>& movers, const RoomBounds* bounds,
    double shell_distance, const std::function<bool(const PointCloud&)>& seen_empty,
    const std::function<bool(const PointCloud&, std::size_t)>& seen_through,
    const std::vector<Mover>& standing, const std::vector<Mover>& arrivals, std::uint64_t version) {
  const auto t0 = std::chrono::steady_clock::now();
  SlidingWindowResult r;
  if (params.window < 1 || !(params.min_fraction > 0.0 && params.min_fraction <= 1.0) ||
      !(params.centroid_distance > 0.0) || !(params.max_vfh_distance >= 0.0) ||
      !(params.min_overlap >= 0.0 && params.min_overlap <= 1.0) ||
      !(params.min_candidate_overlap >= 0.0 && params.min_candidate_overlap <= 1.0) ||
      !(params.min_share_after_whole >= 0.0 && params.min_share_after_whole <= 1.0)) {
    r.failure =
        "sliding window needs window >= 1, min_fraction in (0, 1], centroid_distance > 0, "
        "max_vfh_distance >= 0, min_overlap, min_candidate_overlap and min_share_after_whole in "
        "[0, 1]";
    return r;
  }
  if (!(params.mover_tolerance >= 0.0) || !(params.mover_plane_distance > 0.0) ||
      !(params.mover_planar_extent >= 0.0) ||
      !(params.mover_max_planar_fraction >= 0.0 && params.mover_max_planar_fraction <= 1.0)) {
    r.failure =
        "sliding window needs mover_tolerance >= 0, mover_plane_distance > 0, "
        "mover_planar_extent >= 0, "
        "mover_max_planar_fraction in [0, 1]";
    return r;
  }
  const std::size_t n = std::min(window.size(), static_cast<std::size_t>(params.window));
  r.window_size = n;
  r.required_support = window_support(params);
  if (n == 0 || n < r.required_support) {  // cannot reach the support: skip the work
    r.ok = true;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

  std::vector<std::vector<WindowCluster>> per_obs(n);
  for (std::size_t k = 0; k < n; ++k) {
    const PointCloud& obs = window[window.size() - n + k];
    if (!clusters_of(obs, metaroom, difference_params, clustering, params, per_obs[k], r.failure))
      return r;
  }
  std::vector<WindowCluster>& candidates = per_obs.back();
  r.candidates = candidates.size();
  r.support.assign(candidates.size(), 1);
  // Which window observations support each candidate (rule 5 reads their order).
  std::vector<std::vector<bool>> supported(candidates.size(), std::vector<bool>(n, false));
  for (auto& s : supported) s.back() = true;
  // Which older cluster supported it and how: 'C' centroid + VFH, 'O' overlap (diagnostics).
  std::vector<std::vector<std::pair<char, std::size_t>>> by(
      candidates.size(), std::vector<std::pair<char, std::size_t>>(n, {'-', 0}));

  const float radius2 = static_cast<float>(params.centroid_distance * params.centroid_distance);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    if (per_obs[k].empty()) continue;
    Centroids data{&per_obs[k]};
    CentroidTree tree(3, data, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    tree.buildIndex();
    std::vector<std::pair<std::uint32_t, float>> matches;
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      matches.clear();
      tree.radiusSearch(candidates[c].centroid.data(), radius2, matches, nanoflann::SearchParams());
      bool same = false;
      if (!matches.empty()) {
        ++r.centroid_matches;
        for (const auto& m : matches) {
          if (vfh_distance(candidates[c].signature(), per_obs[k][m.first].signature()) <=
              params.max_vfh_distance) {
            same = true;
            by[c][k] = {'C', m.first};
            break;
          }
        }
        if (!same) ++r.vfh_rejected;
      }
      // Or the same surface from another viewpoint (SlidingWindowParams::min_overlap).
      if (!same && params.min_overlap > 0.0) {
        for (std::size_t i = 0; i < per_obs[k].size(); ++i) {
          const WindowCluster& o = per_obs[k][i];
          if (!overlaps(candidates[c], o, params.centroid_distance, params.min_overlap)) continue;
          if (!covers_candidate(candidates[c], o, params.centroid_distance,
                                params.min_candidate_overlap)) {
            ++r.overlap_guarded;
            continue;
          }
          same = true;
          by[c][k] = {'O', i};
          ++r.overlap_matches;
          break;
        }
      }
      if (same) {
        ++r.support[c];
        supported[c][k] = true;
      }
    }
  }
  // How much of candidate c recurs in window observation k (share_recurring), computed once,
  // only for supported pairs of candidates that reach the support (rule 2b, diagnostics).
  std::vector<std::vector<double>> shares(candidates.size());
  const auto share_of = [&](std::size_t c, std::size_t k) {
    if (shares[c].empty()) shares[c].assign(n, -1.0);
    if (shares[c][k] < 0.0)
      shares[c][k] =
          k + 1 == n ? 1.0 : share_recurring(candidates[c], per_obs[k], params.centroid_distance);
    return shares[c][k];
  };
  // Diagnostics: how each window observation supported candidate c, and how much of it.
  const auto detail = [&](std::size_t c) {
    std::string out;
    for (std::size_t k = 0; k < n; ++k) {
      if (!out.empty()) out += ' ';
      if (k + 1 == n) {
        out += "self";
        continue;
      }
      if (by[c][k].first == '-') {
        out += '-';
        continue;
      }
      out += by[c][k].first + std::to_string(per_obs[k][by[c][k].second].points.size()) + '/' +
             std::to_string(static_cast<int>(std::lround(100.0 * share_of(c, k))));
      if (!supported[c][k]) out += 'x';  // dropped by rule 2b
    }
    return out;
  };
  // Diagnostics: where candidate c is and its height span (off nothing: all its points).
  const auto where = [&](std::size_t c) {
    const Mover d = describe_mover(candidates[c].points);
    char b[96];
    std::snprintf(b, sizeof b, " | %zu pts at (%.2f %.2f), z %.2f-%.2f, extent %.2f", d.points,
                  d.centroid.x(), d.centroid.y(), d.z_min, d.z_max, d.extent);
    return std::string(b);
  };
  // Diagnostics: the arrival that holds candidate c under rule 4c, and the moved mover whose
  // shape it has (arrived_mover_here's test, reported).
  const auto held_by = [&](std::size_t c, const std::vector<Mover>& held) {
    const PointCloud off = bounds && shell_distance > 0.0
                               ? off_room_shell(candidates[c].points, *bounds, shell_distance)
                               : candidates[c].points;
    const Mover d = describe_mover(off);
    std::string out;
    for (const Mover& a : held) {
      if (!fits_in_arrival(d, a, params.mover_tolerance, params.mover_arrival_span)) continue;
      for (const Mover& m : movers) {
        if (!m.moved || !matches_mover(a, m, params.mover_tolerance)) continue;
        char b[200];
        std::snprintf(b, sizeof b,
                      " | arrival v%llu since %llu at (%.2f %.2f) z %.2f-%.2f ext %.2f, %zu pts;"
                      " mover v%llu at (%.2f %.2f) z %.2f-%.2f ext %.2f, %zu pts%s",
                      static_cast<unsigned long long>(a.version),
                      static_cast<unsigned long long>(a.since), a.centroid.x(), a.centroid.y(),
                      a.z_min, a.z_max, a.extent, a.points,
                      static_cast<unsigned long long>(m.version), m.centroid.x(), m.centroid.y(),
                      m.z_min, m.z_max, m.extent, m.points, m.seen_standing ? " standing" : "");
        out += b;
        break;
      }
    }
    return out;
  };
  // SlidingWindowParams::mover_arrival_seen_before: the version of the oldest window view that
  // supported candidate c with most of its points (at least half within centroid_distance): it
  // was there then. The candidate's own view when none did; 0 when versions are unknown.
  const auto first_seen = [&](std::size_t c) -> std::uint64_t {
    if (version == 0) return 0;
    for (std::size_t k = 0; k + 1 < n; ++k)
      if (supported[c][k] && share_of(c, k) >= 0.5)
        return version > n - 1 - k ? version - (n - 1 - k) : 1;
    return version;
  };
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    if (r.support[c] >= r.required_support && params.min_share_after_whole > 0.0 &&
        object_sized(candidates[c].points, params, bounds, shell_distance)) {
      // Rule 2b: a view finding only part of what an earlier view found whole does not count.
      std::vector<double> share(n, 0.0);
      std::vector<bool> same_cluster(n, false);
      for (std::size_t k = 0; k + 1 < n; ++k) {
        if (supported[c][k]) share[k] = share_of(c, k);
        same_cluster[k] = by[c][k].first == 'C';
      }
      const std::size_t dropped =
          support_after_whole(supported[c], share, same_cluster, params.min_share_after_whole);
      r.support[c] -= dropped;
      if (dropped > 0 && r.support[c] < r.required_support) {
        ++r.shrunk;
        r.shrunk_clusters.push_back(describe_mover(candidates[c].points));
        r.refused_support.push_back("shrunk: " + detail(c));
        continue;
      }
    }
    if (r.support[c] >= r.required_support) {
      if (!movers.empty()) {  // rule 4: something that moved before is not static
        const PointCloud pts = bounds
                                   ? off_room_shell(candidates[c].points, *bounds, shell_distance)
                                   : candidates[c].points;
        if (matches_any_mover(pts, movers, params)) {
          // Its place was seen empty: a mover of its shape was remembered there (every mover's
          // place was seen free: a C1 removal, or mover_needs_free_space), or an earlier
          // observation of the history saw through it.
          const Mover d = describe_mover(pts);
          const bool mover_there = std::any_of(movers.begin(), movers.end(), [&](const Mover& m) {
            return matches_mover(d, m, params.mover_tolerance) &&
                   within_footprint(d, m, params.mover_tolerance);
          });
          if (!seen_empty || mover_there || seen_empty(candidates[c].points)) {
            ++r.mover_rejected;
            r.refused_support.push_back("mover: " + detail(c) + where(c));
            continue;
          }
          ++r.never_seen_empty;  // always there: nothing moved at its place
        }
      }
      // Rule 4c: part of a mover-shaped thing that arrived here (the arrival: its place seen
      // empty before, remembered beyond the window).
      if (params.mover_arrived_here && !arrivals.empty()) {
        const std::uint64_t seen = params.mover_arrival_seen_before ? first_seen(c) : 0;
        if (arrival_of_a_mover(candidates[c].points, movers, arrived_by(arrivals, seen), params,
                               bounds, shell_distance)) {
          ++r.mover_arrival_rejected;
          r.refused_support.push_back("arrived: " + detail(c) + where(c) +
                                      held_by(c, arrived_by(arrivals, seen)));
          continue;
        }
      }
      if (params.mover_part_here && !standing.empty() &&
          part_of_standing_mover(candidates[c].points, standing, params, bounds, shell_distance)) {
        ++r.mover_part_rejected;
        r.refused_support.push_back("part: " + detail(c));
        continue;
      }
      std::string pattern;
      if (params.refuse_came_and_went && seen_through)  // diagnostics: what each view saw
        for (std::size_t k = 0; k < n; ++k)
          pattern += supported[c][k]                                             ? 'S'
                     : seen_through(candidates[c].points, window.size() - n + k) ? 'o'
                                                                                 : '.';
      if (params.refuse_came_and_went &&
          came_and_went(candidates[c].points, supported[c], window.size() - n, seen_through)) {
        ++r.came_and_went;
        r.went.push_back(describe_mover(candidates[c].points));
        append(r.went_points, candidates[c].points);
        r.went_pattern.push_back(pattern);
        r.refused_support.push_back("went: " + detail(c));
        continue;
      }
      if (!pattern.empty()) r.added_pattern.push_back(pattern);
      append(r.to_add, candidates[c].points);
      r.added_support.push_back(detail(c));
      r.added.push_back(describe_mover(candidates[c].points));
      ++r.added_clusters;
    }
  }
  r.ok = true;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace metaroom
