#pragma once
// Voxel-grid downsampling with a hash of 64-bit voxel keys. pcl::VoxelGrid packs the voxel index
// into a 32-bit int and refuses (or overflows) on large extents at 1 cm; this one does not.

#include "core/cloud.hpp"

#include <cstddef>

namespace metaroom {

/// One point per occupied voxel of edge `leaf` [m]: the centroid of the voxel's points, with the
/// rgb/label channels of the voxel's first point (in input order). Non-finite points are dropped.
/// Output order follows the first appearance of each voxel in the input (deterministic).
/// `leaf <= 0` or non-finite returns the finite points unchanged.
PointCloud voxel_downsample(const PointCloud& cloud, double leaf);

/// Number of occupied voxels of edge `leaf` (what voxel_downsample would return in size).
std::size_t count_voxels(const PointCloud& cloud, double leaf);

}  // namespace metaroom
