#include "core/pcl_normals.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <memory>

namespace metaroom {

pcl::PointCloud<pcl::PointNormal>::Ptr with_normals(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k_neighbours, double radius) {
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  if (k_neighbours > 0) {
    ne.setKSearch(k_neighbours);
  } else {
    ne.setRadiusSearch(radius);
  }
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  out->reserve(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const auto& n = normals[i];
    const auto& p = (*cloud)[i];
    // A NaN/Inf point or normal must never reach a kd-tree downstream: PCL's
    // KdTreeFLANN::nearestKSearch asserts on it (Debian's PCL keeps asserts and aborts).
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z) ||
        !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      continue;
    }
    pcl::PointNormal q;
    q.x = (*cloud)[i].x;
    q.y = (*cloud)[i].y;
    q.z = (*cloud)[i].z;
    q.normal_x = n.normal_x;
    q.normal_y = n.normal_y;
    q.normal_z = n.normal_z;
    q.curvature = n.curvature;
    out->push_back(q);
  }
  return out;
}

}  // namespace metaroom
