#include "core/cloud.hpp"

#include <cmath>

namespace metaroom {

void PointCloud::clear() {
  xyz.clear();
  rgb.clear();
  label.clear();
}

void PointCloud::reserve(std::size_t n) {
  xyz.reserve(n);
  if (has_rgb()) rgb.reserve(n);
  if (has_label()) label.reserve(n);
}

bool PointCloud::consistent() const {
  return (rgb.empty() || rgb.size() == xyz.size()) && (label.empty() || label.size() == xyz.size());
}

void PointCloud::push_from(const PointCloud& other, std::size_t i) {
  // A channel is kept only while every point carries it: decide on the first point.
  const bool first = xyz.empty();
  xyz.push_back(other.xyz[i]);
  if ((first || !rgb.empty()) && other.has_rgb()) rgb.push_back(other.rgb[i]);
  if ((first || !label.empty()) && other.has_label()) label.push_back(other.label[i]);
}

PointCloud select(const PointCloud& cloud, const std::vector<std::size_t>& indices) {
  PointCloud out;
  out.sensor_origin = cloud.sensor_origin;
  out.xyz.reserve(indices.size());
  if (cloud.has_rgb()) out.rgb.reserve(indices.size());
  if (cloud.has_label()) out.label.reserve(indices.size());
  for (std::size_t i : indices) {
    out.xyz.push_back(cloud.xyz[i]);
    if (cloud.has_rgb()) out.rgb.push_back(cloud.rgb[i]);
    if (cloud.has_label()) out.label.push_back(cloud.label[i]);
  }
  return out;
}

PointCloud transformed(const PointCloud& cloud_a, const Eigen::Isometry3d& T_b_a) {
  PointCloud out = cloud_a;
  const Eigen::Isometry3f T = T_b_a.cast<float>();
  for (auto& p : out.xyz) p = T * p;
  out.sensor_origin = T * cloud_a.sensor_origin;
  return out;
}

void append(PointCloud& cloud, const PointCloud& extra) {
  const bool was_empty = cloud.empty();
  const bool keep_rgb = (was_empty || cloud.has_rgb()) && (extra.has_rgb() || extra.empty());
  const bool keep_label = (was_empty || cloud.has_label()) && (extra.has_label() || extra.empty());
  cloud.xyz.insert(cloud.xyz.end(), extra.xyz.begin(), extra.xyz.end());
  if (keep_rgb) {
    cloud.rgb.insert(cloud.rgb.end(), extra.rgb.begin(), extra.rgb.end());
  } else {
    cloud.rgb.clear();
  }
  if (keep_label) {
    cloud.label.insert(cloud.label.end(), extra.label.begin(), extra.label.end());
  } else {
    cloud.label.clear();
  }
  if (was_empty) cloud.sensor_origin = extra.sensor_origin;
}

PointCloud finite_only(const PointCloud& cloud) {
  std::vector<std::size_t> keep;
  keep.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.xyz[i].allFinite()) keep.push_back(i);
  }
  return select(cloud, keep);
}

Bounds bounds(const PointCloud& cloud) {
  Bounds b;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    if (!b.valid) {
      b.min = b.max = p;
      b.valid = true;
    } else {
      b.min = b.min.cwiseMin(p);
      b.max = b.max.cwiseMax(p);
    }
  }
  return b;
}

Eigen::Vector3f centroid(const PointCloud& cloud) {
  if (cloud.empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.xyz) sum += p.cast<double>();
  return (sum / static_cast<double>(cloud.size())).cast<float>();
}

}  // namespace metaroom
