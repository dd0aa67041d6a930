#pragma once
// An object's points from a 2D detection in an organized frame (semi-dynamic paper, seeds/001
// section II-D). The box's pixels hold the object AND whatever is behind or under it, so:
//   1. the box is clipped to the image; its finite points are gathered;
//   2. points within `floor_margin` above the frame's floor plane are set aside (our addition: an
//      object resting on the floor is otherwise one Euclidean cluster with the floor, and through
//      it with the walls);
//   3. the rest is voxel-downsampled and Euclidean-clustered (as the paper);
//   4. the cluster kept is the NEAREST (median range) of the clusters that reach into the box's
//      central region (the central `central_fraction` of its width and height, with at least 5%
//      of the best-covering cluster's pixels there): a detector centres its box on the object and
//      the background lies behind it. When no cluster reaches the central region, the nearest of
//      the clusters holding at least 5% of the largest one's points is kept. Other clusters within
//      0.5 m of its range that do not span the box's whole width join it (parts of the object
//      split by an occluder: a person's legs and head around the box they carry);
//   5. every full-resolution point of the box whose nearest downsampled point is in the kept
//      cluster is an object point.
// Pure function of its inputs; nothing is thrown for bad data: the result says what happened.

#include "core/params.hpp"
#include "core/sweep.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

/// The floor as a plane in the camera frame: n.p + d = 0 with n the unit "up" (n.p + d is the
/// height above the floor) [m].
struct FloorPlane {
  bool valid = false;
  Eigen::Vector4f coefficients_camera = Eigen::Vector4f::Zero();
  std::size_t inliers = 0;  ///< points within 2 cm of the plane [count]
  std::string note;         ///< why not valid
};

/// Finds the floor of an organized frame: the lowest height band (along the map's up axis, known
/// from T_map_camera's rotation) that holds at least 5% of the finite points, refined by a
/// least-squares plane through its points. Invalid when no such band exists or its plane is
/// tilted more than 15 degrees from the expected up axis (e.g. a frame that sees no floor).
FloorPlane estimate_floor_plane(const Frame& frame);

struct DetectionPointsResult {
  bool found = false;                ///< an object cluster was found
  std::string note;                  ///< why not found; also says when the box was clipped
  bool clipped = false;              ///< the box reached beyond the image
  std::vector<std::size_t> indices;  ///< row-major pixel indices of the object's points, sorted
  Eigen::Vector3f centroid_camera = Eigen::Vector3f::Zero();  ///< mean of the object points [m]
  std::size_t box_points = 0;       ///< finite points in the (clipped) box [count]
  std::size_t floor_points = 0;     ///< set aside as floor [count]
  std::size_t excluded_points = 0;  ///< set aside as another object's points [count]
  std::size_t clusters = 0;         ///< clusters found in the box [count]
};

/// The object points of `detection` in `frame` (see the file comment). `floor` may be null (or
/// invalid): then no floor points are set aside. Detections below `params.min_score`, boxes
/// outside the image or inverted, frames whose cloud does not match width x height, and boxes
/// with no points give found = false with a note.
/// `excluded` (may be null; else one flag per pixel) marks pixels that are not candidates, such
/// as the points of another detection's object seen in front (a carried box in a person's box).
DetectionPointsResult detection_points(const Frame& frame, const Detection& detection,
                                       const DetectionPointsParams& params,
                                       const FloorPlane* floor = nullptr,
                                       const std::vector<std::uint8_t>* excluded = nullptr);

}  // namespace metaroom
