#include "core/change_report.hpp"

#include "core/assignment.hpp"
#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/range_image.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>

namespace metaroom {

Eigen::Vector2i OccupancyGrid::cell_of(double x, double y) const {
  return {static_cast<int>(std::floor((x - origin.x()) / resolution)),
          static_cast<int>(std::floor((y - origin.y()) / resolution))};
}

Eigen::Vector2d OccupancyGrid::centre_of(int cx, int cy) const {
  return origin + Eigen::Vector2d((cx + 0.5) * resolution, (cy + 0.5) * resolution);
}

OccupancyGrid floor_occupancy(const std::vector<const PointCloud*>& clouds, double floor_z,
                              const ChangeReportParams& params) {
  OccupancyGrid g;
  g.resolution = params.grid_resolution;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const PointCloud* c : clouds) {
    if (!c) continue;
    for (const auto& p : c->xyz) {
      if (!p.allFinite()) continue;
      lo = lo.cwiseMin(p.head<2>().cast<double>());
      hi = hi.cwiseMax(p.head<2>().cast<double>());
    }
  }
  if (!(lo.x() <= hi.x())) return g;
  const double pad = 2.0 * g.resolution;
  g.origin = lo - Eigen::Vector2d::Constant(pad);
  g.width = static_cast<int>(std::ceil((hi.x() - lo.x() + 2 * pad) / g.resolution)) + 1;
  g.height = static_cast<int>(std::ceil((hi.y() - lo.y() + 2 * pad) / g.resolution)) + 1;
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, OccupancyGrid::unknown);
  g.top.assign(g.cells.size(), -std::numeric_limits<float>::infinity());
  for (const PointCloud* c : clouds) {
    if (!c) continue;
    for (const auto& p : c->xyz) {
      if (!p.allFinite()) continue;
      const double h = p.z() - floor_z;
      const Eigen::Vector2i cell = g.cell_of(p.x(), p.y());
      const std::size_t i = static_cast<std::size_t>(cell.y()) * g.width + cell.x();
      auto& v = g.cells[i];
      if (h > params.obstacle_min_height && h < params.obstacle_max_height) {
        v = OccupancyGrid::occupied;
        g.top[i] = std::max(g.top[i], p.z());
      } else if (h <= params.obstacle_min_height && v == OccupancyGrid::unknown) {
        v = OccupancyGrid::free;
      }
    }
  }
  return g;
}

namespace {

// Cells within the robot's radius of an occupied cell: where the robot's centre cannot be.
std::vector<char> blocked_cells(const OccupancyGrid& g, double radius) {
  std::vector<char> blocked(g.cells.size(), 0);
  const int r = static_cast<int>(std::ceil(radius / g.resolution));
  std::vector<Eigen::Vector2i> disc;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (std::hypot(dx, dy) * g.resolution <= radius + 0.5 * g.resolution)
        disc.emplace_back(dx, dy);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      if (g.at(x, y) != OccupancyGrid::occupied) continue;
      for (const auto& d : disc) {
        const int cx = x + d.x(), cy = y + d.y();
        if (g.inside(cx, cy)) blocked[static_cast<std::size_t>(cy) * g.width + cx] = 1;
      }
    }
  return blocked;
}

}  // namespace

NavigationGoal plan_goal(const OccupancyGrid& g, const ObjectBox& box,
                         const Eigen::Vector2d& robot_xy, const ChangeReportParams& params) {
  NavigationGoal goal;
  if (g.cells.empty()) {
    goal.failure = "empty occupancy grid";
    return goal;
  }
  const std::vector<char> blocked = blocked_cells(g, params.robot_radius);
  auto idx = [&g](int x, int y) { return static_cast<std::size_t>(y) * g.width + x; };

  // Start: the robot's cell, or the nearest unblocked cell within 0.5 m (the floor under the
  // robot is never seen, and its own footprint may touch an inflated obstacle).
  Eigen::Vector2i start = g.cell_of(robot_xy.x(), robot_xy.y());
  if (!g.inside(start.x(), start.y()) || blocked[idx(start.x(), start.y())]) {
    const int r = static_cast<int>(std::ceil(0.5 / g.resolution));
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector2i found(-1, -1);
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const int cx = start.x() + dx, cy = start.y() + dy;
        if (!g.inside(cx, cy) || blocked[idx(cx, cy)]) continue;
        if (std::hypot(dx, dy) < best) {
          best = std::hypot(dx, dy);
          found = {cx, cy};
        }
      }
    if (found.x() < 0) {
      goal.failure = "the robot's position is not in free space";
      return goal;
    }
    start = found;
  }
  // Path lengths over unblocked cells (8-connected, diagonal steps sqrt 2), label-correcting:
  // a cell is queued again whenever a shorter path to it appears, so the result is exact.
  std::vector<double> dist(g.cells.size(), std::numeric_limits<double>::infinity());
  {
    std::deque<Eigen::Vector2i> queue;
    dist[idx(start.x(), start.y())] = 0.0;
    queue.push_back(start);
    while (!queue.empty()) {
      const Eigen::Vector2i c = queue.front();
      queue.pop_front();
      const double dc = dist[idx(c.x(), c.y())];
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy) continue;
          const int nx = c.x() + dx, ny = c.y() + dy;
          if (!g.inside(nx, ny) || blocked[idx(nx, ny)]) continue;
          const double nd = dc + ((dx && dy) ? M_SQRT2 : 1.0) * g.resolution;
          if (nd + 1e-12 < dist[idx(nx, ny)]) {
            dist[idx(nx, ny)] = nd;
            queue.push_back({nx, ny});
          }
        }
    }
  }

  const Eigen::Vector2d c = box.centre.head<2>();
  const Eigen::Vector2d e1(std::cos(box.yaw), std::sin(box.yaw));
  const Eigen::Vector2d e2(-e1.y(), e1.x());
  const double object_top = box.centre.z() + 0.5 * box.sides.z();
  const int headings = std::max(1, params.goal_headings);
  for (double extra : {0.0, 0.25, 0.5}) {
    const double standoff = params.standoff + extra;
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < headings; ++k) {
      const double a = 2.0 * M_PI * k / headings;
      const Eigen::Vector2d u(std::cos(a), std::sin(a));
      const double support =
          0.5 * (box.sides.x() * std::abs(u.dot(e1)) + box.sides.y() * std::abs(u.dot(e2)));
      const Eigen::Vector2d p = c + u * (support + standoff);
      const Eigen::Vector2i cell = g.cell_of(p.x(), p.y());
      if (!g.inside(cell.x(), cell.y())) continue;
      const std::size_t i = idx(cell.x(), cell.y());
      // The goal stands on seen floor, clear of inflated obstacles, reachable from the robot.
      if (blocked[i] || g.cells[i] != OccupancyGrid::free || !std::isfinite(dist[i])) continue;
      // ... and sees the object: nothing occupied between it and the box edge (else it would
      // stand behind a wall or a cupboard, facing the object through it).
      const Eigen::Vector2d edge = c + u * support;
      const int steps = static_cast<int>(std::ceil(standoff / (0.5 * g.resolution)));
      bool clear = true;
      for (int s = 1; s < steps && clear; ++s) {
        const Eigen::Vector2d q = p + (edge - p) * (static_cast<double>(s) / steps);
        const Eigen::Vector2i qc = g.cell_of(q.x(), q.y());
        if (g.at(qc.x(), qc.y()) != OccupancyGrid::occupied ||
            box_footprint_contains(box, q.x(), q.y(), g.resolution))
          continue;
        const std::size_t qi = idx(qc.x(), qc.y());
        if (qi < g.top.size() && g.top[qi] >= object_top - 0.02) clear = false;
      }
      if (!clear) continue;
      if (dist[i] < best) {
        best = dist[i];
        goal.found = true;
        goal.position = p;
        goal.yaw = std::atan2(c.y() - p.y(), c.x() - p.x());
        goal.standoff = standoff;
        goal.path_length = dist[i];
      }
    }
    if (goal.found) return goal;
  }
  goal.failure = "no reachable, collision-free pose in sight of the object";
  return goal;
}

namespace {

struct Cluster {
  std::vector<std::size_t> indices;  // into the difference cloud
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  ObjectBox box;
};

std::vector<Cluster> clusters_of(const PointCloud& diff, const ChangeReportParams& params,
                                 std::size_t* too_small, std::string* failure) {
  std::vector<Cluster> out;
  const ClusteringResult cr =
      cluster_euclidean(diff, params.cluster_tolerance, params.min_points, params.max_points);
  if (!cr.ok) {
    *failure = "clustering: " + cr.failure;
    return out;
  }
  if (too_small) *too_small = cr.too_small;
  for (const auto& idx : cr.clusters) {
    Cluster c;
    c.indices = idx;
    const PointCloud pts = select(diff, idx);
    c.centroid = centroid(pts).cast<double>();
    c.box = fit_object_box(pts);
    out.push_back(std::move(c));
  }
  return out;
}

// Relative difference of sorted box sides (0: same shape and size).
double box_dissimilarity(const ObjectBox& a, const ObjectBox& b) {
  std::array<double, 3> sa = {a.sides.x(), a.sides.y(), a.sides.z()};
  std::array<double, 3> sb = {b.sides.x(), b.sides.y(), b.sides.z()};
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  double worst = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double m =
        std::max({sa[static_cast<std::size_t>(i)], sb[static_cast<std::size_t>(i)], 0.05});
    worst = std::max(
        worst, std::abs(sa[static_cast<std::size_t>(i)] - sb[static_cast<std::size_t>(i)]) / m);
  }
  return worst;
}

}  // namespace

ChangeReport change_report(const ChangeReportInput& input, const ChangeReportParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  ChangeReport report;
  if (!input.before || !input.after) {
    report.failure = "both observations are needed";
    return report;
  }
  if (!input.before->consistent() || !input.after->consistent() ||
      (input.metaroom && !input.metaroom->consistent())) {
    report.failure = "a cloud has channels of the wrong length";
    return report;
  }
  if (!std::isfinite(input.floor_z) || !input.robot_xy.allFinite()) {
    report.failure = "floor_z and robot_xy must be finite";
    return report;
  }
  if (!(params.grid_resolution > 0.0) || params.goal_headings < 1) {
    report.failure = "grid_resolution must be positive and goal_headings at least 1";
    return report;
  }
  DifferenceParams dp;
  dp.distance = params.difference_distance;
  DifferenceResult added;
  const PointCloud diff = difference_cloud(*input.after, *input.before, dp, &added);
  if (!added.ok) {
    report.failure = "difference: " + added.failure;
    return report;
  }
  report.difference_points = diff.size();
  std::vector<Cluster> news =
      clusters_of(diff, params, &report.clusters_too_small, &report.failure);
  if (!report.failure.empty()) return report;
  // A change needs evidence: the before scan must have seen the place empty (its rays passed
  // through where the cluster is now). Parts of the room the before scan did not cover (other
  // wall patches, views through doors) are not changes.
  if (params.angular_bin > 0.0 && input.before->sensor_origin.allFinite()) {
    const RangeImage image(*input.before, input.before->sensor_origin, params.angular_bin);
    std::vector<Cluster> kept;
    for (Cluster& c : news) {
      std::size_t free = 0;
      for (std::size_t k : c.indices) free += image.seen_through(diff.xyz[k], params.range_margin);
      if (static_cast<double>(free) >=
          params.min_seen_free * static_cast<double>(c.indices.size())) {
        kept.push_back(std::move(c));
      } else {
        ++report.clusters_unseen_before;
      }
    }
    news = std::move(kept);
  }
  DifferenceResult removed_result;
  const PointCloud gone = difference_cloud(*input.before, *input.after, dp, &removed_result);
  std::vector<Cluster> olds;
  if (removed_result.ok) olds = clusters_of(gone, params, nullptr, &report.failure);
  if (!report.failure.empty()) return report;
  report.removed_clusters = olds.size();

  // Moved: one assignment of new clusters to vanished ones with similar boxes nearby.
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(news.size()),
                                                   static_cast<Eigen::Index>(olds.size()),
                                                   std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < news.size(); ++i)
    for (std::size_t j = 0; j < olds.size(); ++j) {
      const double d = (news[i].centroid - olds[j].centroid).head<2>().norm();
      const double s = box_dissimilarity(news[i].box, olds[j].box);
      if (d <= params.moved_distance && s <= params.moved_box_tolerance)
        cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
            d / std::max(params.moved_distance, 1e-9) + s;
    }
  const AssignmentResult moved = solve_assignment(cost);

  const PointCloud* obstacles = input.metaroom ? input.metaroom : input.before;
  report.grid = floor_occupancy({obstacles, input.after}, input.floor_z, params);
  const bool trained = input.model && input.model->samples > 0;
  for (std::size_t i = 0; i < news.size(); ++i) {
    ChangedObject o;
    const Cluster& c = news[i];
    o.indices.reserve(c.indices.size());
    for (std::size_t k : c.indices) o.indices.push_back(added.indices[k]);
    o.points = c.indices.size();
    o.centroid = c.centroid;
    o.box = c.box;
    o.features = box_features(c.box.sides);
    if (trained) {
      o.pickup_probability = pickup_probability(*input.model, o.features);
      o.pickup = o.pickup_probability >= input.pickup_threshold;
    }
    const int j = moved.ok ? moved.col_of_row[i] : -1;
    if (j >= 0) {
      o.moved = true;
      o.moved_from = olds[static_cast<std::size_t>(j)].centroid;
    }
    o.goal = plan_goal(report.grid, o.box, input.robot_xy, params);
    report.goals_found += o.goal.found;
    report.objects.push_back(std::move(o));
  }
  report.ok = true;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace metaroom
