#pragma once
// Which points of a frame serve registration and which the map (semi-dynamic paper, seeds/001
// section II-E). Each detection's object points come from detection_points(); then
//   - dynamic objects (people) are removed from both;
//   - the lambda rule: a semi-dynamic object whose centroid lies within `lambda` of a dynamic
//     object's centroid is probably being carried and is treated as dynamic (distance <= lambda;
//     the paper leaves equality open, we take the safe side);
//   - other semi-dynamic objects serve registration but never the map (paper III-A);
//   - static objects (doors) and undetected points serve both.
// A frame's detections of known classes are resolved jointly (resolve_detections(): every cluster
// of the boxes goes to at most one detection), in every mode but "all": a carried box held in
// front of a person is otherwise the nearest cluster in the person's box and would be taken for
// the person, and a person's legs in front of a resting box for the box. A frame with no
// detections is used whole. The two baselines of the paper's Table I are selection modes of the
// same function.

#include "core/detection_points.hpp"
#include "core/params.hpp"
#include "core/semantic_classes.hpp"
#include "core/sweep.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace metaroom {

/// What the registration and the map are given (Table I's three rows).
enum class SelectionMode {
  all,             ///< "only ICP": every point for registration and map
  remove_dynamic,  ///< "human removal" (Akiba et al.): dynamic objects removed, the rest used
  semi_dynamic,    ///< the paper's method (see the file comment)
};
const char* to_string(SelectionMode mode);
/// "all", "remove_dynamic", "semi_dynamic"; false for anything else.
bool parse_selection_mode(const std::string& text, SelectionMode* mode);

/// The role of one pixel, most restrictive last.
enum class PointRole : std::uint8_t {
  background = 0,     ///< no detection claimed it
  static_object = 1,  ///< a static object (door)
  semi_dynamic = 2,   ///< a semi-dynamic object not near a dynamic one
  carried = 3,        ///< a semi-dynamic object within lambda of a dynamic one
  dynamic = 4,        ///< a dynamic object
};

/// The lambda rule on centroids alone: for each semi-dynamic centroid, whether it lies within
/// `lambda` of any dynamic centroid (distance <= lambda). `nearest` (optional) receives the
/// distance to the nearest dynamic centroid (infinity when there is none).
std::vector<bool> lambda_rule(const std::vector<Eigen::Vector3f>& semi_dynamic_centroids,
                              const std::vector<Eigen::Vector3f>& dynamic_centroids, double lambda,
                              std::vector<double>* nearest = nullptr);

/// One detection of a frame and what became of it.
struct FrameObject {
  std::size_t detection = 0;  ///< index into frame.detections
  std::string class_name;
  SemanticCategory category = SemanticCategory::unknown;
  DetectionPointsResult points;  ///< its object points (empty when ignored or not found)
  bool treated_dynamic = false;  ///< dynamic, or semi-dynamic caught by the lambda rule
  /// The lambda rule took it for carried, but an adjacent frame saw it in place (motion evidence,
  /// apply_motion_evidence()): treated as a resting semi-dynamic object
  bool resting_by_motion = false;
  /// Not a detection of this frame: predicted from adjacent frames' detections of a person or
  /// carried box the detector missed here (predict_missed_detections(); `detection` is then
  /// frame.detections.size())
  bool predicted = false;
  double nearest_dynamic_distance = std::numeric_limits<double>::infinity();  ///< [m]
};

struct FrameSelection {
  bool ok = false;
  std::string failure;  ///< why not ok (bad frame)
  SelectionMode mode = SelectionMode::semi_dynamic;
  std::vector<FrameObject> objects;  ///< one per detection, in order
  std::vector<PointRole> roles;      ///< one per pixel (background where nothing claimed it)
  std::vector<std::size_t> registration_indices;  ///< finite pixels registration uses, sorted
  std::vector<std::size_t> map_indices;           ///< finite pixels the map receives, sorted
  std::size_t finite_points = 0;                  ///< [count]
  std::size_t dynamic_points = 0;                 ///< pixels with role dynamic [count]
  std::size_t carried_points = 0;                 ///< pixels with role carried [count]
  std::size_t semi_dynamic_points = 0;            ///< pixels with role semi_dynamic [count]
  std::size_t ignored_detections = 0;             ///< unknown class, low score or no points [count]
  std::size_t carried_objects = 0;    ///< semi-dynamic objects the lambda rule made dynamic
  std::size_t resting_by_motion = 0;  ///< of the lambda rule's, found resting by motion evidence
  std::size_t predicted_objects = 0;  ///< missed people / carried boxes predicted here [count]
  std::vector<std::size_t> predicted_indices;  ///< pixels predicted objects took, sorted
  FloorPlane floor;                            ///< the floor used to separate resting objects
};

/// Splits one organized frame's points by `mode` (see the file comment). Bad frames (cloud not
/// width x height) give ok = false. Detections of unknown classes are ignored (counted).
FrameSelection select_frame_points(const Frame& frame, const SemanticClasses& classes,
                                   const DetectionPointsParams& points_params,
                                   const SemiDynamicParams& params, SelectionMode mode);

/// Motion evidence for the lambda rule (our refinement of paper II-E, which decides from one frame
/// alone): a person walking past a resting box puts it within lambda, and the box, a feature that
/// may be the only one fixing the motion along a corridor, is lost to registration. A box being
/// carried moves with its carrier between frames; a resting one stays. So in a sequence, an
/// object the lambda rule took for carried in frame k is resting (semi-dynamic again:
/// registration yes, map still no) when frame k-1 or k+1 found a semi-dynamic object of the same
/// class whose centroid lies within params.carried_min_motion of its centroid in the map frame,
/// under `T_map_camera` (the odometry prior is enough: adjacent frames' odometry errs by
/// centimetres, a carried box moves with a walking person, 0.6-1 m per frame here), or, needing
/// no detection there, when most of its points, projected into frame k-1's or k+1's depth image,
/// meet a return within carried_min_motion of their own depth rather than seeing past it (at
/// least 10 points answering; a nearer return or none is no answer). Without such evidence the
/// paper's rule stands (safe side). A person standing still holding a box is
/// then taken for resting: harmless, the box stays out of the map and does not move. Does nothing
/// unless params.carried_rule is "lambda_motion" and the mode is semi_dynamic. `selections` and
/// `frames` are parallel to `T_map_camera`; sizes that differ are an error (false).
bool apply_motion_evidence(const std::vector<Frame>& frames,
                           const std::vector<Eigen::Isometry3d>& T_map_camera,
                           const SemiDynamicParams& params,
                           std::vector<FrameSelection>* selections);

/// Detections propagated across a sequence (ours; the paper decides from each frame's detector
/// alone, whose misses leave a person or the box they carry in the map: about 7 % of detections
/// and more at the image border in the corridor experiment). A person, or a semi-dynamic object
/// treated as carried (and not found resting by motion evidence), found in frame k-1 or k+1 but
/// with no found object of its class within params.predict_match_distance of its predicted
/// centroid in frame k is PREDICTED in frame k, in the map frame under `T_map_camera`: midway
/// between its centroids in k-1 and k+1 (constant velocity), else extrapolated from k-1 and k-2
/// (or k+1 and k+2), else from k-1 and k-3 (or k+1 and k+3: missed twice in three frames), else
/// held where the one neighbour saw it; a carried object whose carrier is found in frame k is
/// predicted at the carrier plus its offset from them in the neighbour frame instead
/// (params.predict_from_carrier). Centroids of one class in
/// adjacent frames closer than params.predict_max_step link. The predicted region is the
/// neighbour's object box (axis-aligned in the map frame) moved to the prediction and grown by
/// params.predict_margin; it is projected into frame k's image as a detection, and
/// detection_points() finds the object among the pixels that no object of frame k claimed: with
/// params.predict_whole_clusters every cluster of the window lying mostly inside the region and
/// nowhere more than predict_margin beyond it, whole; else the object's cluster among the pixels
/// inside the region. Frames without a floor plane get one (estimate_floor_plane()). The object
/// is taken (out of registration and map)
/// unless an adjacent frame's depth image says the place is occupied there too (most of its
/// points, at least 10 answering, meet a return within carried_min_motion of their depth that
/// is not a person's or carried box's: something static stands there). Predictions use found
/// detections only (a prediction does not feed another). Does nothing unless
/// params.predict_missed and the mode is semi_dynamic. Sizes that differ are an error (false).
bool predict_missed_detections(const std::vector<Frame>& frames,
                               const std::vector<Eigen::Isometry3d>& T_map_camera,
                               const DetectionPointsParams& points_params,
                               const SemiDynamicParams& params,
                               std::vector<FrameSelection>* selections);

/// A copy of `frame` with every pixel not in `keep` set to NaN (organized layout, channels and
/// detections kept): how a selection is handed to a stage that knows nothing of detections, e.g.
/// build_observation() given each frame's map_indices. Indices out of range are ignored.
Frame masked_frame(const Frame& frame, const std::vector<std::size_t>& keep);

}  // namespace metaroom
