#pragma once
// Viewpoint Feature Histogram (pcl::VFHEstimation) of a cluster, used by the sliding window
// (paper IV-C) to check that recurring clusters "belong to the same class". Kept in its own
// file so PCL's feature headers reach one translation unit only.

#include "core/cloud.hpp"

#include <Eigen/Core>

#include <array>

namespace metaroom {

using VfhSignature = std::array<float, 308>;

/// VFH of `cluster` seen from `viewpoint`, normalised to sum 1 (all zeros when the cluster has
/// fewer than 3 points). Normals from the `normal_neighbours` nearest points.
VfhSignature vfh_signature(const PointCloud& cluster, const Eigen::Vector3f& viewpoint,
                           int normal_neighbours = 10);

/// L1 distance of two normalised signatures, in [0, 2].
double vfh_distance(const VfhSignature& a, const VfhSignature& b);

}  // namespace metaroom
