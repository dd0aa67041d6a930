#pragma once
// The core's gravity-aligned object box (core/track.hpp: centre, yaw about z, sides) and the
// store's oriented box (centre, rotation, extents) are the same box in two forms; the pipeline
// writes one and the query engine and the track cache read it back.

#include "core/track.hpp"
#include "storage/records.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace metaroom::storage {

inline OrientedBox to_store_box(const ObjectBox& box) {
  OrientedBox b;
  b.center = box.centre;
  b.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()));
  b.extents = box.sides;
  return b;
}

/// The yaw is that of the box's first axis projected on the floor.
inline ObjectBox from_store_box(const OrientedBox& box) {
  ObjectBox b;
  b.centre = box.center;
  const Eigen::Vector3d x = box.rotation * Eigen::Vector3d::UnitX();
  b.yaw = std::atan2(x.y(), x.x());
  b.sides = box.extents;
  return b;
}

}  // namespace metaroom::storage
