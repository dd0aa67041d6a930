#pragma once
// Conversions between metaroom::PointCloud and PCL clouds. This header includes PCL: include it
// only from .cpp files (PCL headers are slow to compile), never from another header.

#include "core/cloud.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace metaroom {

/// Positions only; the sensor origin goes to `sensor_origin_`.
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const PointCloud& cloud);
/// Positions and colour (white when the cloud has none).
pcl::PointCloud<pcl::PointXYZRGB>::Ptr to_pcl_xyzrgb(const PointCloud& cloud);

PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZ>& cloud);
PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud);
PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGBL>& cloud);

}  // namespace metaroom
