#pragma once
// An object's points from 2D detections in an organized frame (semi-dynamic paper, seeds/001
// section II-D). A box's pixels hold the object AND whatever is behind, under or in front of it
// (another detected object: a person's box holds the box they carry), so a frame's detections are
// resolved JOINTLY:
//   1. each box is clipped to the image; the points of the union of the boxes, each grown by a
//      context margin (15% of its size, at least 3 px), are gathered;
//   2. points within `floor_margin` above the frame's floor plane are set aside (our addition: an
//      object resting on the floor is otherwise one Euclidean cluster with the floor, and through
//      it with the walls);
//   3. the rest is voxel-downsampled and Euclidean-clustered ONCE (as the paper, but over all the
//      boxes together); every full-resolution point takes the cluster of its nearest voxel;
//   4. each cluster goes to at most one detection: the one maximizing containment (share of the
//      cluster's pixels inside the box) + IoU (cluster's pixel extent vs the box); clusters less
//      than 25% inside every box are background. Ties go to dynamic detections (people first).
//      So a box carried in front of a person, fitting its own box better, is not the person's;
//      the person's legs in front of a resting box are not the box's;
//   5. among the clusters a detection got, the object is the NEAREST (median range) of those that
//      reach into the box's central region (the central `central_fraction` of its width and
//      height, with at least 5% of the best-covering cluster's pixels there): a detector centres
//      its box on the object and the background lies behind it (a box covering the whole frame
//      keeps the central object, not the wall). Other clusters it got within 0.5 m of that range,
//      in its image columns (half of their width at least), that do not span the box's whole
//      width join it (parts split by an occluder: a person's legs and head around the box they
//      carry; not another object or a piece of wall beside it);
//   6. floor-band points of the box lying under the object (within `voxel_leaf` horizontally of an
//      object point less than 10 cm above the floor) are the object's bottom, not floor: they
//      join it (else a resting box's or a person's bottom 3 cm stay in the map).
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
  std::size_t floor_points = 0;     ///< set aside as floor (not under the object) [count]
  std::size_t bottom_points = 0;    ///< floor-band points joined as the object's bottom [count]
  std::size_t excluded_points = 0;  ///< excluded, or in clusters of another detection [count]
  std::size_t clusters = 0;         ///< clusters found in the box [count]
};

/// One detection to resolve with the others of its frame.
struct DetectionRequest {
  const Detection* detection = nullptr;  ///< must outlive the call
  bool dynamic = false;                  ///< wins ties for a cluster (people first)
  /// The object is every cluster the detection got, not the nearest and its parts (step 5): for
  /// a predicted region whose candidates are already the object's place (semi_dynamic.hpp)
  bool every_cluster = false;
};

/// The object points of every request in `frame`, resolved jointly (see the file comment); one
/// result per request, in order. `floor` may be null (or invalid): then no floor points are set
/// aside. Detections below `params.min_score`, boxes outside the image or inverted, frames whose
/// cloud does not match width x height, and boxes with no points give found = false with a note.
/// `excluded` (may be null; else one flag per pixel) marks pixels that are no candidates.
std::vector<DetectionPointsResult> resolve_detections(
    const Frame& frame, const std::vector<DetectionRequest>& requests,
    const DetectionPointsParams& params, const FloorPlane* floor = nullptr,
    const std::vector<std::uint8_t>* excluded = nullptr);

/// One detection alone: resolve_detections() with a single request (`every_cluster` as
/// DetectionRequest's).
DetectionPointsResult detection_points(const Frame& frame, const Detection& detection,
                                       const DetectionPointsParams& params,
                                       const FloorPlane* floor = nullptr,
                                       const std::vector<std::uint8_t>* excluded = nullptr,
                                       bool every_cluster = false);

/// The Euclidean clusters (as step 3: voxel_leaf, cluster_tolerance, min_cluster_points) of the
/// finite pixels of `detection`'s box (clipped to the image; no context margin, no score check)
/// that are neither `excluded` nor within floor_margin above `floor`: each cluster's row-major
/// pixel indices, sorted. Empty for a bad frame, mask or box.
std::vector<std::vector<std::size_t>> box_clusters(
    const Frame& frame, const Detection& detection, const DetectionPointsParams& params,
    const FloorPlane* floor = nullptr, const std::vector<std::uint8_t>* excluded = nullptr);

}  // namespace metaroom
