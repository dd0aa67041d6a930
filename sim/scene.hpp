#pragma once
// The simulated world: objects built from boxes, cylinders and spheres with real sizes and
// colours. Every object has its own frame (z up, origin where it rests: on the floor or on the
// furniture top it stands on), so placing an object is choosing T_map_object.

#include "sim/ground_truth.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

namespace metaroom::sim {

class Rng;

/// An object and where it is. Parts are in the object frame.
struct SceneObject {
  std::uint32_t id = 0;
  std::string kind;
  ObjectClass cls = ObjectClass::Static;
  std::string detector_class;  ///< "" when a detector would not report it
  bool pickable = false;
  std::vector<GtPart> parts;
  Eigen::Isometry3d T_map_object = Eigen::Isometry3d::Identity();
  /// Height of the surface other things can stand on, in the object frame (desk top); 0 = none.
  double support_height = 0.0;

  /// Axis-aligned box of all parts in the object frame: centre and size.
  void local_box(Eigen::Vector3d& center, Eigen::Vector3d& size) const;
  /// Footprint in the map frame: min/max x, y of the placed parts (conservative for rotations).
  Eigen::Vector4d footprint_map() const;
};

/// Packs 8-bit channels as 0x00RRGGBB.
constexpr std::uint32_t rgb(int r, int g, int b) {
  return (static_cast<std::uint32_t>(r) << 16) | (static_cast<std::uint32_t>(g) << 8) |
         static_cast<std::uint32_t>(b);
}

/// A pose on the floor (or at height z): translation and yaw about z.
Eigen::Isometry3d pose_xy_yaw(double x, double y, double yaw, double z = 0.0);

// Part helpers: boxes and cylinders given by centre (object frame) and size.
GtPart box_part(const Eigen::Vector3d& center, const Eigen::Vector3d& size, std::uint32_t colour,
                const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity());
GtPart cylinder_part(const Eigen::Vector3d& center, double radius, double height,
                     std::uint32_t colour, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity());
GtPart sphere_part(const Eigen::Vector3d& center, double radius, std::uint32_t colour);

// Object factories (sizes in metres, typical of real furniture). `rng` picks size and colour
// variations; ids, class and pose are set by the caller.
SceneObject make_desk(Rng& rng);
SceneObject make_cupboard(Rng& rng);
SceneObject make_shelf(Rng& rng);
SceneObject make_couch(Rng& rng);
SceneObject make_chair(Rng& rng);
SceneObject make_bin(Rng& rng);
SceneObject make_cardboard_box(Rng& rng, double scale = 1.0);
SceneObject make_person_standing(Rng& rng);
/// A person sitting on a chair made by make_chair() (same frame as the chair).
SceneObject make_person_sitting(Rng& rng);
SceneObject make_backpack(Rng& rng);
/// A jacket hanging over the back of a chair made by make_chair() (same frame as the chair).
SceneObject make_jacket(Rng& rng);
SceneObject make_laptop(Rng& rng);
SceneObject make_monitor(Rng& rng);
SceneObject make_cup(Rng& rng);
SceneObject make_bicycle(Rng& rng);
SceneObject make_door_leaf(Rng& rng);
// Small things of the before-after paper (pickable) and a few large ones (not).
SceneObject make_can(Rng& rng);
SceneObject make_carton(Rng& rng);
SceneObject make_bottle(Rng& rng);
SceneObject make_paper(Rng& rng);

}  // namespace metaroom::sim
