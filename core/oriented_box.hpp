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

struct BoxFeatures {
  double volume = 0.0;                  ///< a*b*c [m^3]
  std::array<double, 3> face_areas{};   ///< a*b, a*c, b*c [m^2]
  std::array<double, 3> sides{};        ///< a >= b >= c [m]
  std::array<double, 3> side_ratios{};  ///< a/b, a/c, b/c (>= 1; sides floored at 1 mm) [1]
  /// The ten features in the order above.
  std::array<double, 10> as_array() const;
};

BoxFeatures box_features(const OrientedBox& box);

}  // namespace metaroom
