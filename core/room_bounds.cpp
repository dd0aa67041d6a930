// Stage 2 (paper IV-A): bounding primitives. "We first extract the floor and ceiling primitives,
// the heights of which we determine through a histogram analysis of the heights of all the
// points ... we first compute all the primitives perpendicular to the floor primitive, and
// subsequently ... find the ones on the outside (i.e. the ones for which all other primitives lie
// only on one side)." Convex rooms only, as in the paper.
// GCC 12 at -O3 reports false positives inside PCL's sample-consensus templates: silenced here.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"

#include "core/room_bounds.hpp"

#include "core/pcl_adapters.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace metaroom {
namespace {

using Clock = std::chrono::steady_clock;

// A histogram bin is a floor/ceiling candidate when it holds at least this share of the fullest
// bin: the floor and ceiling are the largest horizontal surfaces of a room.
constexpr double kPeakShare = 0.25;
// Floor and ceiling are at least this far apart; a lower "ceiling" is a table top [m].
constexpr double kMinRoomHeight = 1.5;
// A wall is bounding when at most this share of the other walls' points lies beyond it
// (the paper says "all"; a few points of a wall seen through a door must not veto it).
constexpr double kMaxOutsideShare = 0.05;

struct HeightPeaks {
  bool floor = false, ceiling = false;
  double floor_z = 0.0, ceiling_z = 0.0;
};

/// Mean height of the points within one bin of `z`, the refined peak position.
double refine_peak(const PointCloud& c, double z, double bin) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto& p : c.xyz) {
    if (std::abs(p.z() - z) <= bin) {
      sum += p.z();
      ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : z;
}

HeightPeaks height_peaks(const PointCloud& c, const Bounds& b, double bin) {
  HeightPeaks h;
  const double z0 = b.min.z();
  const auto nbins = static_cast<std::size_t>(std::floor((b.max.z() - z0) / bin)) + 1;
  std::vector<std::size_t> hist(nbins, 0);
  for (const auto& p : c.xyz) {
    const auto k = static_cast<std::size_t>(std::floor((p.z() - z0) / bin));
    ++hist[std::min(k, nbins - 1)];
  }
  std::size_t top = 0;
  for (std::size_t v : hist) top = std::max(top, v);
  const auto threshold = static_cast<std::size_t>(kPeakShare * static_cast<double>(top));
  std::size_t lo = nbins, hi = nbins;
  for (std::size_t k = 0; k < nbins; ++k) {
    if (hist[k] >= threshold && hist[k] > 0) {
      if (lo == nbins) lo = k;
      hi = k;
    }
  }
  if (lo == nbins) return h;
  // A peak is a local maximum: walk to the fullest neighbouring bin.
  while (lo + 1 < nbins && hist[lo + 1] > hist[lo]) ++lo;
  while (hi > 0 && hist[hi - 1] > hist[hi]) --hi;
  h.floor = true;
  h.floor_z = refine_peak(c, z0 + (static_cast<double>(lo) + 0.5) * bin, bin);
  const double cz = refine_peak(c, z0 + (static_cast<double>(hi) + 0.5) * bin, bin);
  if (hi > lo && cz - h.floor_z >= kMinRoomHeight) {
    h.ceiling = true;
    h.ceiling_z = cz;
  }
  return h;
}

struct Wall {
  Eigen::Vector2d n;  // horizontal unit normal, pointing to the sensor origin
  double d = 0.0;     // n.p + d = 0
  std::vector<Eigen::Vector2d> points;
};

/// Clips the convex CCW polygon `poly` to the half-plane n.p + d >= 0 (Sutherland-Hodgman).
std::vector<Eigen::Vector2d> clip(const std::vector<Eigen::Vector2d>& poly,
                                  const Eigen::Vector2d& n, double d) {
  std::vector<Eigen::Vector2d> out;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % poly.size()];
    const double da = n.dot(a) + d, db = n.dot(b) + d;
    if (da >= 0) out.push_back(a);
    if ((da >= 0) != (db >= 0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
  return out;
}

}  // namespace

RoomBoundsResult compute_room_bounds(const PointCloud& cloud_map, const RoomBoundsParams& params) {
  const auto t0 = Clock::now();
  RoomBoundsResult r;
  RoomBounds& rb = r.bounds;
  rb.centre = cloud_map.sensor_origin.head<2>().cast<double>();
  rb.fallback_range = params.fallback_range;
  auto done = [&](std::string note) {
    r.note = std::move(note);
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return r;
  };
  if (!cloud_map.sensor_origin.allFinite()) {
    rb.centre.setZero();
    return done("the sensor origin is not finite: range cut-off around (0, 0)");
  }
  if (!(params.height_bin > 0.0) || !(params.plane_distance > 0.0) || params.max_walls < 0 ||
      params.min_wall_points < 1 || !(params.fallback_range > 0.0)) {
    return done("invalid room bounds parameters: range cut-off");
  }
  const PointCloud pts = finite_only(cloud_map);
  const Bounds b = bounds(pts);
  if (!b.valid) return done("the cloud has no finite points: range cut-off");
  rb.floor_z = b.min.z();
  rb.ceiling_z = b.max.z();

  const HeightPeaks h = height_peaks(pts, b, params.height_bin);
  r.floor_found = h.floor;
  r.ceiling_found = h.ceiling;
  if (h.floor) rb.floor_z = h.floor_z;
  if (h.ceiling) rb.ceiling_z = h.ceiling_z;

  // Wall candidates: points clear of floor and ceiling, on the plane_distance grid (the inlier
  // counts below refer to that grid, so they do not depend on the input density).
  const double clear = 3.0 * params.plane_distance;
  std::vector<std::size_t> mid;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double z = pts.xyz[i].z();
    if (z > rb.floor_z + clear && z < rb.ceiling_z - clear) mid.push_back(i);
  }
  const PointCloud wall_pts = voxel_downsample(select(pts, mid), params.plane_distance);
  auto remaining = to_pcl_xyz(wall_pts);

  pcl::SACSegmentation<pcl::PointXYZ> seg;  // fixed seed: deterministic
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PARALLEL_PLANE);  // planes containing the z axis: vertical
  seg.setAxis(Eigen::Vector3f::UnitZ());
  seg.setEpsAngle(params.max_wall_tilt);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(params.plane_distance);
  seg.setMaxIterations(1000);
  const Eigen::Vector2d origin = rb.centre;
  std::vector<Wall> walls;
  for (int k = 0; k < params.max_walls; ++k) {
    if (remaining->size() < static_cast<std::size_t>(params.min_wall_points)) break;
    pcl::ModelCoefficients coeff;
    pcl::PointIndices inliers;
    seg.setInputCloud(remaining);
    seg.segment(inliers, coeff);
    if (inliers.indices.size() < static_cast<std::size_t>(params.min_wall_points)) break;
    Wall w;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i : inliers.indices) {
      const auto& p = (*remaining)[static_cast<std::size_t>(i)];
      w.points.emplace_back(p.x, p.y);
      mean += w.points.back();
    }
    mean /= static_cast<double>(w.points.size());
    // Vertical by construction up to max_wall_tilt: use the horizontal part of the normal.
    Eigen::Vector2d n(coeff.values[0], coeff.values[1]);
    if (n.norm() > 1e-6) {
      n.normalize();
      double d = -n.dot(mean);
      if (n.dot(origin) + d < 0) {
        n = -n;
        d = -d;
      }
      w.n = n;
      w.d = d;
      walls.push_back(std::move(w));
    }
    pcl::ExtractIndices<pcl::PointXYZ> extract;
    extract.setInputCloud(remaining);
    extract.setIndices(std::make_shared<pcl::PointIndices>(inliers));
    extract.setNegative(true);
    auto rest = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    extract.filter(*rest);
    remaining = rest;
  }
  r.wall_candidates = walls.size();

  // Primitives seen through an opening of another wall are outside the room: most of their
  // points lie beyond that wall and the line of sight to them crosses the wall's plane within the
  // wall's extent (through a door or window). The paper's rule alone would keep such a patch,
  // since every other primitive lies on its inner side, and reject the wall with the door.
  const Eigen::Vector2d s = origin;
  std::vector<double> tmin(walls.size()), tmax(walls.size());
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const Eigen::Vector2d t(-walls[i].n.y(), walls[i].n.x());
    tmin[i] = std::numeric_limits<double>::infinity();
    tmax[i] = -tmin[i];
    for (const auto& p : walls[i].points) {
      tmin[i] = std::min(tmin[i], t.dot(p));
      tmax[i] = std::max(tmax[i], t.dot(p));
    }
  }
  std::vector<bool> seen_through(walls.size(), false);
  for (std::size_t j = 0; j < walls.size(); ++j) {
    for (std::size_t i = 0; i < walls.size() && !seen_through[j]; ++i) {
      // Only a larger wall can have an opening that shows a primitive: a RANSAC plane extends
      // over everything coplanar, so a small interior face may span far beyond its points.
      if (i == j || walls[i].points.size() <= walls[j].points.size()) continue;
      const Wall& w = walls[i];
      const Eigen::Vector2d t(-w.n.y(), w.n.x());
      std::size_t through = 0;
      for (const auto& p : walls[j].points) {
        const double dp = w.n.dot(p) + w.d;
        if (dp >= -params.crop_margin) continue;
        const double ds = w.n.dot(s) + w.d;  // > 0: the origin is inside
        const Eigen::Vector2d x = s + (p - s) * (ds / (ds - dp));
        const double tx = t.dot(x);
        if (tx >= tmin[i] && tx <= tmax[i]) ++through;
      }
      seen_through[j] = 2 * through > walls[j].points.size();
    }
  }

  for (bool b_out : seen_through) r.seen_through += b_out;

  // Bounding walls (paper): (almost) every point of every other primitive inside the room lies
  // on the inner side.
  std::size_t total = 0;
  for (std::size_t i = 0; i < walls.size(); ++i) {
    if (!seen_through[i]) total += walls[i].points.size();
  }
  std::vector<const Wall*> bounding;
  for (std::size_t i = 0; i < walls.size(); ++i) {
    if (seen_through[i]) continue;
    const Wall& w = walls[i];
    std::size_t beyond = 0;
    for (std::size_t j = 0; j < walls.size(); ++j) {
      if (j == i || seen_through[j]) continue;
      for (const auto& p : walls[j].points) {
        if (w.n.dot(p) + w.d < -params.crop_margin) ++beyond;
      }
    }
    const std::size_t others = total - w.points.size();
    if (others == 0 ||
        static_cast<double>(beyond) <= kMaxOutsideShare * static_cast<double>(others)) {
      bounding.push_back(&w);
    }
  }
  r.bounding_walls = bounding.size();
  for (std::size_t i = 0; i < walls.size(); ++i) {
    r.candidates.emplace_back(walls[i].n.x(), walls[i].n.y(), 0.0, walls[i].d);
    r.candidate_points.push_back(walls[i].points.size());
    int role = seen_through[i] ? 2 : 0;
    for (const Wall* w : bounding) role = w == &walls[i] ? 1 : role;
    r.candidate_roles.push_back(role);
  }

  // The room polygon: the box around all points, clipped by each bounding wall's half-plane.
  const double pad = 1.0;
  std::vector<Eigen::Vector2d> poly = {{b.min.x() - pad, b.min.y() - pad},
                                       {b.max.x() + pad, b.min.y() - pad},
                                       {b.max.x() + pad, b.max.y() + pad},
                                       {b.min.x() - pad, b.max.y() + pad}};
  for (const Wall* w : bounding) poly = clip(poly, w->n, w->d);
  // Closed by walls when no vertex is left on the padded box.
  bool closed = poly.size() >= 3 && bounding.size() >= 3;
  for (const auto& v : poly) {
    if (v.x() <= b.min.x() - pad + 1e-6 || v.x() >= b.max.x() + pad - 1e-6 ||
        v.y() <= b.min.y() - pad + 1e-6 || v.y() >= b.max.y() + pad - 1e-6) {
      closed = false;
    }
  }
  const std::string counts = std::to_string(walls.size()) + " wall candidates, " +
                             std::to_string(r.seen_through) + " seen through openings, " +
                             std::to_string(bounding.size()) + " bounding";
  for (const Wall* w : bounding) rb.walls.emplace_back(w->n.x(), w->n.y(), 0.0, w->d);
  if (!closed) {
    // Fallback: the range cut-off, a circle (as a 64-gon), still clipped by the bounding walls
    // that were found, so that a room open on one side is still cropped on the others.
    constexpr int kSides = 64;
    std::vector<Eigen::Vector2d> circle;
    // The circle's polygon is inscribed: grow it so that it contains the full circle.
    const double radius = params.fallback_range / std::cos(M_PI / kSides);
    for (int k = 0; k < kSides; ++k) {
      const double a = 2.0 * M_PI * k / kSides;
      circle.push_back(rb.centre + radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
    for (const Wall* w : bounding) circle = clip(circle, w->n, w->d);
    rb.polygon = circle;
    return done("walls do not enclose the room (" + counts + "): range cut-off of " +
                std::to_string(params.fallback_range) + " m around the sensor" +
                (bounding.empty() ? std::string() : ", clipped by the bounding walls found"));
  }
  rb.polygon = poly;
  rb.from_walls = true;
  r.walls_found = true;
  return done("room polygon from " + counts + (h.floor ? "" : "; no floor peak") +
              (h.ceiling ? "" : "; no ceiling peak"));
}

void refine_room_bounds(RoomBounds& rb, const PointCloud& cloud, double distance,
                        std::size_t min_points) {
  if (!(distance > 0.0) || cloud.empty()) return;
  for (int pass = 0; pass < 2; ++pass) {
    // Floor and ceiling: horizontal (z is up in the map frame), the mean height of their band.
    for (double* z : {&rb.floor_z, &rb.ceiling_z}) {
      double sum = 0.0;
      std::size_t n = 0;
      for (const auto& p : cloud.xyz)
        if (std::abs(p.z() - *z) < distance) {
          sum += p.z();
          ++n;
        }
      if (n >= min_points) *z = sum / static_cast<double>(n);
    }
    // Walls: a total least-squares line through the inliers' x-y, normal kept pointing inward.
    const double zlo = rb.floor_z + 3.0 * distance, zhi = rb.ceiling_z - 3.0 * distance;
    for (Eigen::Vector4d& w : rb.walls) {
      const Eigen::Vector2d n0 = w.head<2>();
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      std::vector<Eigen::Vector2d> in;
      for (const auto& p : cloud.xyz) {
        if (p.z() < zlo || p.z() > zhi) continue;
        const Eigen::Vector2d q = p.head<2>().cast<double>();
        if (std::abs(n0.dot(q) + w.w()) >= distance) continue;
        // Only where the wall bounds the room: not its plane's extension past a corner.
        if (!inside_room(rb, q.x(), q.y(), distance)) continue;
        in.push_back(q);
        mean += q;
      }
      if (in.size() < min_points) continue;
      mean /= static_cast<double>(in.size());
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (const auto& q : in) cov += (q - mean) * (q - mean).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
      Eigen::Vector2d n = es.eigenvectors().col(0);  // smallest eigenvalue: the normal
      if (n.dot(n0) < 0) n = -n;
      w = Eigen::Vector4d(n.x(), n.y(), 0.0, -n.dot(mean));
    }
    if (rb.from_walls && rb.walls.size() >= 3 && rb.polygon.size() >= 3) {
      // Rebuild the polygon: a box around the old one, clipped by every refined wall.
      Eigen::Vector2d lo = rb.polygon.front(), hi = lo;
      for (const auto& v : rb.polygon) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      const double pad = 1.0;
      std::vector<Eigen::Vector2d> poly = {{lo.x() - pad, lo.y() - pad},
                                           {hi.x() + pad, lo.y() - pad},
                                           {hi.x() + pad, hi.y() + pad},
                                           {lo.x() - pad, hi.y() + pad}};
      for (const Eigen::Vector4d& w : rb.walls) poly = clip(poly, w.head<2>(), w.w());
      if (poly.size() >= 3) rb.polygon = poly;
    }
  }
}

bool inside_room(const RoomBounds& bounds, double x, double y, double margin) {
  if (bounds.polygon.size() < 3) {
    const double r = bounds.fallback_range + margin;
    return (Eigen::Vector2d(x, y) - bounds.centre).squaredNorm() <= r * r;
  }
  const Eigen::Vector2d p(x, y);
  const auto& poly = bounds.polygon;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d e = poly[(i + 1) % poly.size()] - poly[i];
    const double len = e.norm();
    if (len < 1e-12) continue;
    // Counter-clockwise: the inside is on the left of every edge.
    const double left = (e.x() * (p.y() - poly[i].y()) - e.y() * (p.x() - poly[i].x())) / len;
    if (left < -margin) return false;
  }
  return true;
}

CropResult crop_to_room(const PointCloud& cloud_map, const RoomBounds& bounds,
                        const RoomBoundsParams& params) {
  CropResult r;
  const double m = params.crop_margin;
  const double zlo = bounds.floor_z - m, zhi = bounds.ceiling_z + m;
  const bool use_z = bounds.ceiling_z > bounds.floor_z;
  std::vector<std::size_t> keep;
  keep.reserve(cloud_map.size());
  for (std::size_t i = 0; i < cloud_map.size(); ++i) {
    const auto& p = cloud_map.xyz[i];
    if (!p.allFinite()) continue;
    if (use_z && (p.z() < zlo || p.z() > zhi)) continue;
    if (inside_room(bounds, p.x(), p.y(), m)) keep.push_back(i);
  }
  r.inside = select(cloud_map, keep);
  r.outside = cloud_map.size() - keep.size();
  return r;
}

}  // namespace metaroom
