#pragma once
// Change report between two observations of a room (object-identification paper, seeds/002,
// sections 4-5 and 7): the one-way difference after (-) before (4 cm; moved objects look like
// new ones, removed ones are ignored), single-linkage clusters (3 cm, >= min_points), each with
// its centroid, gravity-aligned box, the ten box features and a pick-up probability, and a
// navigation goal: a floor pose at a stand-off distance from the object's box, facing it, clear
// of obstacles and reachable from the robot in a 2D occupancy grid made from the meta-room (and
// the after observation, so the new objects block too). An object is "moved" rather than "new"
// when a cluster of the reverse difference (before (-) after) with a similar box lies within
// moved_distance (one assignment over all pairs). A cluster counts only when the before scan saw
// its place empty (rays from the before scan's sensor origin passed through it: min_seen_free),
// so parts of the room the before scan never covered are not reported as new.
//
// Both observations must already be registered in the map frame (the pipeline registers every
// observation to the meta-room, which is the paper's ICP step).
//
// Threading: pure function.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/pickup.hpp"
#include "core/track.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

/// A 2D grid over the floor (map x-y). Cells are unknown (never seen), free (floor seen, nothing
/// above it in the robot's height band) or occupied.
struct OccupancyGrid {
  enum Cell : std::uint8_t { unknown = 0, free = 1, occupied = 2 };
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  ///< corner of cell (0, 0) [m]
  double resolution = 0.05;                          ///< [m]
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> cells;  ///< row-major, width x height
  std::vector<float> top;           ///< highest obstacle point per cell, map z [m] (-inf: none)

  bool inside(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width && cy < height; }
  std::uint8_t at(int cx, int cy) const {
    if (!inside(cx, cy)) return unknown;
    return cells[static_cast<std::size_t>(cy) * width + cx];
  }
  /// Cell of a map point (may be outside).
  Eigen::Vector2i cell_of(double x, double y) const;
  Eigen::Vector2d centre_of(int cx, int cy) const;
};

/// Grid over the clouds' extent: a point within obstacle_min_height of the floor marks floor,
/// one between obstacle_min_height and obstacle_max_height above it marks an obstacle.
OccupancyGrid floor_occupancy(const std::vector<const PointCloud*>& clouds, double floor_z,
                              const ChangeReportParams& params);

struct NavigationGoal {
  bool found = false;
  std::string failure;                                 ///< why none was found
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  ///< map x-y [m]
  double yaw = 0.0;          ///< heading towards the object's centre [rad]
  double standoff = 0.0;     ///< distance from the box edge actually used [m]
  double path_length = 0.0;  ///< grid path from the robot [m]
};

/// The reachable pose nearest (by path) to the robot among goal_headings directions around the
/// box, at params.standoff from the box edge (then +0.25 m, +0.5 m when none is clear): on seen
/// floor, no occupied cell within robot_radius, and no obstacle as high as the object's top
/// between it and the box edge (a table under a cup does not hide it, a wall does).
NavigationGoal plan_goal(const OccupancyGrid& grid, const ObjectBox& box,
                         const Eigen::Vector2d& robot_xy, const ChangeReportParams& params);

struct ChangedObject {
  bool moved = false;                                    ///< a similar object vanished nearby
  Eigen::Vector3d moved_from = Eigen::Vector3d::Zero();  ///< its old centroid when moved [m]
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();    ///< centre of mass (paper 5.2) [m]
  ObjectBox box;
  std::size_t points = 0;
  std::vector<std::size_t> indices;  ///< into the after cloud
  BoxFeatures features{};
  double pickup_probability = 0.5;  ///< 0.5 when there is no trained model
  bool pickup = false;              ///< probability >= threshold with a trained model
  NavigationGoal goal;
};

struct ChangeReportInput {
  const PointCloud* before = nullptr;    ///< earlier observation, map frame
  const PointCloud* after = nullptr;     ///< later observation, map frame
  const PointCloud* metaroom = nullptr;  ///< obstacles for navigation; null: `before` is used
  double floor_z = 0.0;                  ///< [m]
  Eigen::Vector2d robot_xy = Eigen::Vector2d::Zero();  ///< where paths start [m]
  const PickupModel* model = nullptr;                  ///< null or untrained: probabilities are 0.5
  double pickup_threshold = 0.5;                       ///< PickupParams::threshold [0,1]
};

struct ChangeReport {
  bool ok = false;
  std::string failure;
  std::vector<ChangedObject> objects;      ///< new and moved objects, largest first
  std::size_t difference_points = 0;       ///< after (-) before [count]
  std::size_t clusters_too_small = 0;      ///< below min_points [count]
  std::size_t clusters_unseen_before = 0;  ///< dropped: the before scan did not see the place
                                           ///< empty (min_seen_free) [count]
  std::size_t removed_clusters = 0;        ///< clusters of before (-) after [count]
  std::size_t goals_found = 0;             ///< [count]
  OccupancyGrid grid;                      ///< the grid the goals were planned in
  double seconds = 0.0;                    ///< [s]
};

ChangeReport change_report(const ChangeReportInput& input, const ChangeReportParams& params);

}  // namespace metaroom
