#pragma once
// Surface normals for point-to-plane registration. Includes PCL: only from .cpp files.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace metaroom {

/// The points of `cloud` with their PCA normals, from the `k_neighbours` nearest points when
/// `k_neighbours` > 0, else from all points within `radius` [m]. Points whose neighbourhood
/// gives no plane (too few neighbours) are left out: they cannot constrain point-to-plane ICP.
pcl::PointCloud<pcl::PointNormal>::Ptr with_normals(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k_neighbours, double radius = 0.0);

}  // namespace metaroom
