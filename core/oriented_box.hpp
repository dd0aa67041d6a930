#pragma once
// PCA-oriented bounding box of a cluster, and the ten box features of the before/after paper
// (seeds/002, 6.1): volume, the three face areas, the three sides, the three side ratios.

#include "core/cloud.hpp"

#include <Eigen/Core>

#include <array>

namespace metaroom {

struct OrientedBox {
  bool valid = false;                                ///< false for an empty cloud
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();  ///< box centre [m]
  /// Columns: the box axes (unit, right-handed), ordered by side length, longest first.
  Eigen::Matrix3f axes = Eigen::Matrix3f::Identity();
  Eigen::Vector3f sides = Eigen::Vector3f::Zero();  ///< side lengths along `axes`, descending [m]
};

/// Box whose axes are the principal axes of the points' covariance, just enclosing them.
OrientedBox oriented_box(const PointCloud& cloud);

// The ten box features of the pick-up classifier are core/pickup.hpp box_features(sides).

}  // namespace metaroom
