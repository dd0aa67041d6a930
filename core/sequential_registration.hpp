#pragma once
// Sequential registration of a moving sequence (semi-dynamic paper, seeds/001 sections II-E and
// III-A): frames recorded while the robot drives, each with wheel odometry. Frame k is registered
// by ICP to frame k-1 (or to the last `local_map_frames` frames, a local map), starting from the
// odometry prior T_map_camera(k-1) * delta_odometry. "If the correction amount by localization
// using ICP is extremely large, the point cloud registration is judged as a failure, and only
// wheel odometry is used": corrections beyond max_correction_translation / _rotation, ICP that
// did not converge, and fitness beyond max_fitness all fall back to the prior. Which points are
// registered and which enter the map is select_frame_points()'s selection mode (Table I's rows).
// Frame 0 anchors the sequence at its own T_map_camera. With params.skip_edges > 0 each frame is
// also registered to earlier, non-adjacent frames, and all poses are then solved together from
// every accepted edge (a small planar pose graph, solve_pose_graph() in the .cpp).
// Methods (params.method): "icp" (PCL point-to-point, as the paper), "icp_plane" (PCL
// point-to-plane, 6 DOF) and "icp_planar", the default (our point-to-plane in x, y and yaw only,
// for a robot on a flat floor: pairs only points some target frame could see, `overlap_gating`;
// directions the pairs hardly constrain stay at the odometry prior, `min_constraint`).
// Pure: no threads, no shared state; call from any thread.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/semantic_classes.hpp"
#include "core/semi_dynamic.hpp"
#include "core/sweep.hpp"

#include <Eigen/Geometry>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace metaroom {

/// A skip edge (params.skip_edges): frame k registered on its own to an earlier frame `from`
/// (k-2 or earlier), from frame k's frame-to-frame estimate, with the same fallback rule.
struct SkipEdgeResult {
  std::size_t from = 0;     ///< the earlier frame (the target)
  bool registered = false;  ///< ICP ran (false when source or target were too small)
  bool converged = false;
  bool fallback = false;  ///< left out of the pose graph (ICP failed or was implausible)
  std::string note;       ///< why it was left out (empty when used)
  bool retried = false;   ///< an implausible correction was retried with fine pairs only
  double fitness = 0.0;   ///< mean squared residual of the fine stage's pairs [m^2]
  /// Eigenvalues (ascending) of the last iteration's normal equations in (x, y, yaw about the
  /// source centroid), as SequenceFrameResult::information [count]
  Eigen::Vector3d information = Eigen::Vector3d::Zero();
  /// The same normal equations along the frame's own (frame-to-frame) weakest direction: what
  /// this edge adds where the adjacent pair was weakest [count]
  double information_along_weakest = 0.0;
  double correction_translation = 0.0;  ///< |t| of the frame-to-frame estimate^-1 * result [m]
  double correction_rotation = 0.0;     ///< its angle [rad]
};

/// What is recorded for every frame of a sequence.
struct SequenceFrameResult {
  bool registered = false;  ///< ICP ran (false for frame 0 and when inputs were too small)
  bool converged = false;   ///< PCL's ICP reported convergence
  bool fallback = false;    ///< the odometry prior was kept (ICP failed or was implausible)
  std::string note;         ///< why the prior was kept (empty when ICP was accepted)
  bool retried = false;  ///< icp_planar: an implausible correction was retried with fine pairs only
  double fitness = 0.0;  ///< mean squared residual of correspondences [m^2]
  /// icp_planar: eigenvalues (ascending) of the last iteration's weighted normal equations in
  /// (x, y, yaw about the source centroid): about how many pairs face each direction [count]
  Eigen::Vector3d information = Eigen::Vector3d::Zero();
  /// icp_planar: the eigen-direction of the smallest of them (x, y, yaw) [1]
  Eigen::Vector3d weakest_direction = Eigen::Vector3d::Zero();
  int kept_directions = 0;  ///< icp_planar: of them, left at the prior (below min_constraint)
  double correction_translation = 0.0;  ///< |t| of prior^-1 * ICP result [m]
  double correction_rotation = 0.0;     ///< angle of prior^-1 * ICP result [rad]
  /// ICP's start and the fallback: from odometry (with the motion model, fused with the
  /// previous registered step)
  Eigen::Isometry3d T_map_camera_prior = Eigen::Isometry3d::Identity();
  /// params.motion_model_*: how far the motion model moved the prior from the odometry's [m]
  double motion_model_shift = 0.0;
  Eigen::Isometry3d T_map_camera = Eigen::Isometry3d::Identity();  ///< the estimate
  std::size_t source_points = 0;        ///< after range filter and voxel grid [count]
  std::size_t target_points = 0;        ///< [count]
  std::size_t object_points = 0;        ///< of source_points, weighted by object_weight [count]
  std::size_t registration_points = 0;  ///< selected for registration (full resolution) [count]
  std::size_t map_points = 0;           ///< selected for the map (full resolution) [count]
  std::size_t carried_objects = 0;      ///< semi-dynamic objects made dynamic by the lambda rule
  std::size_t dynamic_points = 0;       ///< [count]
  std::size_t resting_by_motion = 0;    ///< lambda-rule objects motion evidence found resting
  std::size_t seen_through_points = 0;  ///< map points another frame saw past, dropped [count]
  std::size_t predicted_objects = 0;    ///< missed people / carried boxes predicted here [count]
  std::size_t predicted_points = 0;     ///< pixels those predictions took from registration and map
  /// Those pixels, sorted (predict_missed_detections()): the frame's own detections alone would
  /// have given them to the map
  std::vector<std::size_t> predicted;
  /// The selection's map pixels another frame saw past, sorted: left out of `map`; the daemon
  /// blanks them before the sweep's observation is built
  std::vector<std::size_t> seen_through;
  std::size_t unconfirmed_points = 0;  ///< map points no other frame confirmed, dropped [count]
  /// The map pixels map_confirmation left out (no other frame saw a return there), sorted; the
  /// daemon blanks them as it does `seen_through`
  std::vector<std::size_t> unconfirmed;
  /// params.skip_edges > 0: this frame's edges to frames k-2, k-3, ... (in that order)
  std::vector<SkipEdgeResult> skip_edges;
  /// params.skip_edges > 0: the frame-to-frame estimate, before the pose graph moved it to
  /// T_map_camera (equal when the graph is off or had nothing to add)
  Eigen::Isometry3d T_map_camera_sequential = Eigen::Isometry3d::Identity();
  double graph_correction_translation = 0.0;  ///< |t| the pose graph moved the camera by [m]
  double seconds = 0.0;                       ///< selection + registration of this frame [s]
};

struct SequenceResult {
  bool ok = false;
  std::string failure;  ///< why not ok (no frames, a bad frame, bad parameters)
  SelectionMode mode = SelectionMode::semi_dynamic;
  std::vector<SequenceFrameResult> frames;
  /// Every frame's map points in the map frame at its estimated pose, voxelized at map_voxel
  /// (channels of each voxel's first point kept, so labels survive for evaluation).
  PointCloud map;
  std::size_t fallbacks = 0;  ///< frames that kept the odometry prior [count]
  double seconds = 0.0;       ///< [s]
};

/// A moving sequence: frames in recording order. The odometry prior between frames k-1 and k is
/// T_base_camera^-1 * T_odom_base(k-1)^-1 * T_odom_base(k) * T_base_camera when every frame has
/// odometry and T_base_camera is given; otherwise the relative motion of the frames' own
/// T_map_camera estimates (which a robot writes from its odometry).
struct SequenceInput {
  std::vector<Frame> frames;
  std::optional<Eigen::Isometry3d> T_base_camera;  ///< camera extrinsic on the robot base
};

/// Registers the sequence with the selection mode named by params.selection.
SequenceResult register_sequence(const SequenceInput& input, const SemanticClasses& classes,
                                 const DetectionPointsParams& points_params,
                                 const SemiDynamicParams& semi_params,
                                 const SequentialRegistrationParams& params);

/// Free-space evidence across a sequence (params.free_space_*): for every frame k, the pixels of
/// map_indices[k] that no other frame j, at T_map_camera[j], saw clearly past: projected into
/// frame j's organized image (its own range image), every pixel within free_space_window of the
/// projection returned a depth more than free_space_margin + free_space_margin_quadratic * z^2
/// behind the point's depth z there. A point seen past was not there when frame j looked: a
/// person or carried box that moved, whether or not the detector found it (a point frame j could
/// not see, being out of its view, occluded or without return, is kept). Sorted; parallel to
/// `frames`; empty when the sizes differ.
std::vector<std::vector<std::size_t>> drop_seen_through(
    const std::vector<Frame>& frames, const std::vector<Eigen::Isometry3d>& T_map_camera,
    const std::vector<std::vector<std::size_t>>& map_indices,
    const SequentialRegistrationParams& params);

/// Multi-view confirmation across a sequence (params.map_confirmation, ours): for every frame k,
/// the pixels of map_indices[k] that some other frame j, at T_map_camera[j], confirms: projected
/// into frame j's organized image, a pixel within confirmation_window of the projection returned
/// within free_space_margin + free_space_margin_quadratic * z^2 of the point's depth z there.
/// Something that stays put is seen again from the next pose; a person walking about 1 m a frame
/// is not (frame j sees past the place, or the person elsewhere nearer). Which frames judge:
/// "returned": those with a return around the projection (no return, a range end or dropout,
/// is no judgement); "viewable": every frame that could have seen the place (inside its image,
/// not beyond its farthest return), return or not; points no frame judges are kept. "all":
/// every point without a confirmation is dropped. Sorted; parallel to `frames`; empty when the
/// sizes differ.
std::vector<std::vector<std::size_t>> confirmed_by_another_frame(
    const std::vector<Frame>& frames, const std::vector<Eigen::Isometry3d>& T_map_camera,
    const std::vector<std::vector<std::size_t>>& map_indices,
    const SequentialRegistrationParams& params);

/// The odometry priors alone (what every frame falls back to), frame 0 at its T_map_camera.
/// Empty when the input has no frames or a non-finite pose.
std::vector<Eigen::Isometry3d> odometry_chain(const SequenceInput& input);

}  // namespace metaroom
