#include "core/pcl_adapters.hpp"

namespace metaroom {
namespace {

template <class PclCloud>
void copy_header(const PointCloud& from, PclCloud& to) {
  to.width = static_cast<std::uint32_t>(from.size());
  to.height = 1;
  to.is_dense = false;
  to.sensor_origin_ =
      Eigen::Vector4f(from.sensor_origin.x(), from.sensor_origin.y(), from.sensor_origin.z(), 1.f);
}

template <class PclCloud>
PointCloud positions_of(const PclCloud& cloud) {
  PointCloud out;
  out.xyz.reserve(cloud.size());
  for (const auto& p : cloud.points) out.xyz.emplace_back(p.x, p.y, p.z);
  out.sensor_origin = cloud.sensor_origin_.template head<3>();
  return out;
}

}  // namespace

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const PointCloud& cloud) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->points.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) out->points[i].getVector3fMap() = cloud.xyz[i];
  copy_header(cloud, *out);
  return out;
}

pcl::PointCloud<pcl::PointXYZRGB>::Ptr to_pcl_xyzrgb(const PointCloud& cloud) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZRGB>>();
  out->points.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    auto& p = out->points[i];
    p.getVector3fMap() = cloud.xyz[i];
    p.rgba = 0xff000000u | (cloud.has_rgb() ? cloud.rgb[i] : 0x00ffffffu);
  }
  copy_header(cloud, *out);
  return out;
}

PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZ>& cloud) { return positions_of(cloud); }

PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud) {
  PointCloud out = positions_of(cloud);
  out.rgb.reserve(cloud.size());
  for (const auto& p : cloud.points) out.rgb.push_back(p.rgba & 0x00ffffffu);
  return out;
}

PointCloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGBL>& cloud) {
  PointCloud out = positions_of(cloud);
  out.rgb.reserve(cloud.size());
  out.label.reserve(cloud.size());
  for (const auto& p : cloud.points) {
    out.rgb.push_back(p.rgba & 0x00ffffffu);
    out.label.push_back(p.label);
  }
  return out;
}

}  // namespace metaroom
