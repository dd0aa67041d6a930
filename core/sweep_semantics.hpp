#pragma once
// The semi-dynamic paper's point selection (seeds/001 II-E, III-A; core/semi_dynamic.hpp)
// applied to a whole sweep, as the pipeline uses it before building the observation:
//   1. every frame with detections is split by select_frame_points (semi_dynamic mode): people,
//      carried boxes and resting semi-dynamic objects are taken out of what the map receives;
//   2. the map sweep has those pixels set to NaN (masked_frame), so they never enter an
//      observation and so never a meta-room;
//   3. the objects taken out are gathered in the map frame (at each frame's T_map_camera
//      estimate): one object per class and place, merging what overlapping frames of the sweep
//      saw of it (centroids of one class within SweepSemanticsParams::merge_distance in x-y:
//      objects stand on the floor, and the frames of different tilts see a person's legs and
//      head, whose centroids differ in height only), voxelised.
//      They feed object tracking with their class as `kind` (issue 9: the objects the meta-room
//      also learns to remove).
//   4. detections of a class in none of the lists are not ignored for their class: their points
//      (outside every known object's) are gathered the same way into `unknown_objects`, which
//      change nothing in the map sweep; the pipeline gives their class as `kind` to a dynamic
//      cluster standing where one of them is (the bicycle in the kitchen, issue 7).
// A sweep without detections comes back unchanged (used == false): the plain pipeline.
//
// Threading: pure function.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/semantic_classes.hpp"
#include "core/sweep.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

/// One detected object of a sweep, map frame (at the frames' pose estimates).
struct DetectedObject {
  PointCloud cloud;  ///< its points from every frame that saw it, voxelised
  std::string kind;  ///< detector class ("chair")
  SemanticCategory category = SemanticCategory::unknown;
  bool carried = false;    ///< a semi-dynamic object the lambda rule made dynamic
  std::size_t frames = 0;  ///< frames it was detected in [count]
  double score = 0.0;      ///< best detector score [0,1]
};

struct SweepSemanticsResult {
  bool used = false;  ///< some frame had detections of a known class
  Sweep map_sweep;    ///< the sweep the map receives (a copy; == input when !used)
  std::vector<DetectedObject> objects;     ///< largest first
  std::size_t frames_with_detections = 0;  ///< [count]
  std::size_t bad_frames = 0;              ///< frames select_frame_points rejected (used whole)
  std::size_t removed_points = 0;          ///< pixels taken out of the map sweep [count]
  std::size_t carried_objects = 0;         ///< [count]
  std::size_t ignored_detections = 0;      ///< unknown class, low score or no points [count]
  /// Detections of a class in none of the lists (a bicycle), gathered like `objects` with
  /// category unknown. Their points stay in the map sweep (nothing says whether they move); they
  /// only lend their class as `kind` to the dynamic cluster standing where they are (issue 7).
  std::vector<DetectedObject> unknown_objects;  ///< largest first
};

SweepSemanticsResult select_sweep_points(const Sweep& sweep, const SemanticClasses& classes,
                                         const CoreParams& params);

}  // namespace metaroom
