#pragma once
// Stage 2 (paper IV-A): the room's bounding primitives. Floor and ceiling come from a height
// histogram (z up in the map frame); wall planes from RANSAC on points between them, constrained
// to be vertical; a wall is bounding when (almost) all other primitives lie on one side of it.
// The bounding walls give a convex room polygon; points outside it (seen through doors and
// windows) are cropped from every observation. Computed once, kept with the meta-room.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

struct RoomBounds {
  double floor_z = 0.0;                ///< [m], map frame (z up)
  double ceiling_z = 0.0;              ///< [m], map frame (z up)
  std::vector<Eigen::Vector4d> walls;  ///< bounding wall planes n.p + d = 0, n points inward
  /// Convex room polygon in x-y, counter-clockwise [m]. In the fallback it is the range circle
  /// (a 64-gon) clipped by whatever bounding walls were found; empty: the plain circle.
  std::vector<Eigen::Vector2d> polygon;
  bool from_walls = false;  ///< false: fallback range cut-off around `centre`
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  ///< [m]
  double fallback_range = 0.0;                       ///< [m], used when !from_walls
};

struct RoomBoundsResult {
  RoomBounds bounds;
  bool walls_found = false;
  std::string note;                 ///< what happened (why the fallback, when it was used)
  bool floor_found = false;         ///< a floor peak was found in the height histogram
  bool ceiling_found = false;       ///< a ceiling peak was found in the height histogram
  std::size_t wall_candidates = 0;  ///< vertical planes extracted [count]
  std::size_t bounding_walls = 0;   ///< of those, bounding [count]
  std::size_t seen_through = 0;     ///< candidates seen through an opening: outside [count]
  /// Every wall candidate (n.p + d = 0, n inward), its inliers at the plane_distance grid and
  /// its role: 0 interior, 1 bounding, 2 seen through an opening (for diagnostics).
  std::vector<Eigen::Vector4d> candidates;
  std::vector<std::size_t> candidate_points;
  std::vector<int> candidate_roles;
  double seconds = 0.0;  ///< [s]
};

/// Computes the room bounds of an observation (map frame, z up). `cloud_map.sensor_origin` is
/// the centre used for the fallback and must lie inside the room.
RoomBoundsResult compute_room_bounds(const PointCloud& cloud_map, const RoomBoundsParams& params);

struct CropResult {
  PointCloud inside;
  std::size_t outside = 0;  ///< points removed [count]
};

/// Keeps the points inside the room: within the polygon grown by params.crop_margin (without a
/// polygon, within bounds.fallback_range + crop_margin of bounds.centre), and between floor and
/// ceiling grown by the margin. Channels and sensor origin are kept.
CropResult crop_to_room(const PointCloud& cloud_map, const RoomBounds& bounds,
                        const RoomBoundsParams& params);

/// Refines `bounds` on `cloud` (the meta-room, map frame), which holds more of the room's shell
/// than the first observation alone: the floor and ceiling heights become the mean z of the
/// points within `distance` of them, each bounding wall the least-squares vertical plane (a
/// line fit in x-y) of the points within `distance` of it between floor and ceiling, twice
/// (the second pass on the first's plane). The number and orientation of the primitives are
/// kept and the polygon rebuilt from the refined walls. A primitive with fewer than
/// `min_points` inliers is left as it was. So the bounds no longer depend on which observation
/// came first (BENCHMARKS.md issue 4, session 4: a wall plane off by 1-3 cm at one end left
/// the shell-hole rule blind there, and the meta-room's shell order-dependent).
void refine_room_bounds(RoomBounds& bounds, const PointCloud& cloud, double distance,
                        std::size_t min_points);

/// True when (x, y) is inside `bounds` grown by `margin` [m].
bool inside_room(const RoomBounds& bounds, double x, double y, double margin);

}  // namespace metaroom
