#include "core/vfh.hpp"

#include "core/pcl_adapters.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/features/vfh.h>
#include <pcl/search/kdtree.h>

#include <cmath>

namespace metaroom {

VfhSignature vfh_signature(const PointCloud& cluster, const Eigen::Vector3f& viewpoint,
                           int normal_neighbours) {
  VfhSignature out{};
  const PointCloud finite = finite_only(cluster);
  if (finite.size() < 3) return out;
  auto pc = to_pcl_xyz(finite);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(pc);
  ne.setSearchMethod(tree);
  ne.setKSearch(std::max(3, std::min<int>(normal_neighbours, static_cast<int>(finite.size()))));
  ne.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  ne.compute(*normals);
  // Points whose normal could not be estimated (NaN) would poison the histogram: drop them.
  pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr nrm(new pcl::PointCloud<pcl::Normal>);
  for (std::size_t i = 0; i < pc->size(); ++i) {
    const auto& n = (*normals)[i];
    if (std::isfinite(n.normal_x) && std::isfinite(n.normal_y) && std::isfinite(n.normal_z)) {
      pts->push_back((*pc)[i]);
      nrm->push_back(n);
    }
  }
  if (pts->size() < 3) return out;
  pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
  vfh.setInputCloud(pts);
  vfh.setInputNormals(nrm);
  vfh.setSearchMethod(
      pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  vfh.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  pcl::PointCloud<pcl::VFHSignature308> sig;
  vfh.compute(sig);
  if (sig.empty()) return out;
  double sum = 0.0;
  for (float v : sig[0].histogram) sum += std::isfinite(v) ? static_cast<double>(v) : 0.0;
  if (!(sum > 0.0)) return out;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const float v = sig[0].histogram[i];
    out[i] = std::isfinite(v) ? static_cast<float>(static_cast<double>(v) / sum) : 0.f;
  }
  return out;
}

double vfh_distance(const VfhSignature& a, const VfhSignature& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d += std::abs(static_cast<double>(a[i]) - b[i]);
  return d;
}

}  // namespace metaroom
