#pragma once
// What the simulator knows and a real robot does not: the true poses, every object with its
// class and pose, and the planted anomalies. Written to DIR/gt.json (docs/formats.md) next to the
// sweep; tests and benchmarks read it back through read_ground_truth() in sim/sweep_dir.hpp.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace metaroom {

/// The ground-truth classes of issue 3. `outside` are points seen through doors and windows.
enum class ObjectClass { Structure, Static, SemiDynamic, Dynamic, Outside };

/// "structure", "static", "semi_dynamic", "dynamic", "outside".
const char* to_string(ObjectClass c);
/// Inverse of to_string(); nullopt for anything else.
std::optional<ObjectClass> parse_object_class(const std::string& s);

/// Primitive shapes the simulator ray-casts analytically.
enum class Shape { Box, Cylinder, Sphere };
const char* to_string(Shape s);
std::optional<Shape> parse_shape(const std::string& s);

/// One primitive of an object, in the object's frame. `size` is the full extent along the part's
/// own axes: box (x, y, z); cylinder (2r, 2r, h) with its axis on z, centred; sphere (2r, 2r, 2r).
struct GtPart {
  Shape shape = Shape::Box;
  Eigen::Isometry3d T_object_part = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< [m]
  std::uint32_t rgb = 0x808080;                    ///< packed 0x00RRGGBB
};

/// One object of the room as it is at this observation. The object frame has z up and its origin
/// where the object rests (floor contact or furniture top), so T_map_object also gives the pose.
struct GtObject {
  std::uint32_t id = 0;  ///< the `label` its points carry (0 is "no object")
  std::string kind;      ///< "chair", "person", "desk", "wall", ...
  ObjectClass cls = ObjectClass::Static;
  std::string detector_class;  ///< what a 2D detector calls it ("" when it would not detect it)
  bool pickable = false;       ///< the robot could pick it up (before-after paper)
  bool present = false;        ///< in the room at this observation
  bool moved = false;       ///< present now and at this room's previous observation, pose changed
  bool appeared = false;    ///< present now, absent at this room's previous observation
  int moves_so_far = 0;     ///< how often it moved in this room up to and including now
  bool carried = false;     ///< held by a person (corridor scenario)
  bool introduced = false;  ///< added between before and after (before-after scenario)
  std::string anomaly;      ///< planted anomaly type at this observation, "" when none
  Eigen::Isometry3d T_map_object = Eigen::Isometry3d::Identity();
  Eigen::Vector3d box_center = Eigen::Vector3d::Zero();  ///< oriented box centre, object frame [m]
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();    ///< oriented box extents [m]
  std::vector<GtPart> parts;
};

/// A planted anomaly (issue 7): "static_moved", "static_vanished" or "out_of_place".
struct GtAnomaly {
  std::string type;
  std::uint32_t object_id = 0;
  std::string room;
  int observation = 0;  ///< index of the room's observation where it happens
  std::string note;
};

struct GtFrame {
  std::string file;
  Eigen::Isometry3d T_map_camera = Eigen::Isometry3d::Identity();  ///< the true pose
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();    ///< the true base pose
  /// The true object id behind each of the frame's detections in sweep.json (same order).
  std::vector<std::uint32_t> detection_ids;
};

struct GroundTruth {
  std::string scenario;
  std::uint64_t seed = 0;
  std::string room;
  std::string sweep_id;
  int observation = 0;  ///< index of this observation among the room's observations
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();           ///< true, at sweep start
  Eigen::Isometry3d T_map_base_estimate = Eigen::Isometry3d::Identity();  ///< the robot's belief
  std::vector<GtFrame> frames;
  std::vector<GtObject> objects;
  std::vector<GtAnomaly> anomalies;  ///< those planted at this observation

  /// The object with this id, or nullptr.
  const GtObject* find(std::uint32_t id) const;
};

}  // namespace metaroom
