#include "core/voxel_grid.hpp"
#include "core/pcl_adapters.hpp"

#include <gtest/gtest.h>
#include <pcl/filters/voxel_grid.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <tuple>

namespace metaroom {
namespace {

PointCloud random_cloud(std::size_t n, float extent, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), u(rng));
    c.rgb.push_back(static_cast<std::uint32_t>(i));
    c.label.push_back(static_cast<std::uint32_t>(i % 7));
  }
  return c;
}

using Key = std::tuple<long, long, long>;
Key key_of(const Eigen::Vector3f& p, double leaf) {
  return {static_cast<long>(std::floor(p.x() / leaf)), static_cast<long>(std::floor(p.y() / leaf)),
          static_cast<long>(std::floor(p.z() / leaf))};
}

TEST(VoxelGrid, MatchesBruteForceCentroidsAndFirstPointChannels) {
  const double leaf = 0.05;
  const PointCloud c = random_cloud(20000, 0.6f, 1);
  std::map<Key, std::pair<Eigen::Vector3d, int>> sums;
  std::map<Key, std::size_t> first;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Key k = key_of(c.xyz[i], leaf);
    auto& s = sums[k];
    if (s.second == 0) s.first.setZero();
    s.first += c.xyz[i].cast<double>();
    ++s.second;
    first.emplace(k, i);
  }
  const PointCloud d = voxel_downsample(c, leaf);
  ASSERT_EQ(d.size(), sums.size());
  ASSERT_EQ(d.rgb.size(), d.size());
  ASSERT_EQ(d.label.size(), d.size());
  EXPECT_EQ(count_voxels(c, leaf), sums.size());
  for (std::size_t j = 0; j < d.size(); ++j) {
    const Key k = key_of(d.xyz[j], leaf);
    ASSERT_TRUE(sums.count(k));
    const Eigen::Vector3d expect = sums[k].first / sums[k].second;
    EXPECT_LT((d.xyz[j].cast<double>() - expect).norm(), 1e-5);
    EXPECT_EQ(d.rgb[j], c.rgb[first[k]]);
    EXPECT_EQ(d.label[j], c.label[first[k]]);
  }
}

TEST(VoxelGrid, AgreesWithPclVoxelGridOnASmallCloud) {
  const double leaf = 0.1;
  const PointCloud c = random_cloud(5000, 1.0f, 2);
  const PointCloud ours = voxel_downsample(c, leaf);
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(to_pcl_xyz(c));
  vg.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
  pcl::PointCloud<pcl::PointXYZ> theirs;
  vg.filter(theirs);
  ASSERT_EQ(ours.size(), theirs.size());
  // Same voxels, same centroids (PCL's grid is aligned to multiples of the leaf too).
  std::map<Key, Eigen::Vector3f> ref;
  for (const auto& p : theirs) ref[key_of(p.getVector3fMap(), leaf)] = p.getVector3fMap();
  for (const auto& p : ours.xyz) {
    const auto it = ref.find(key_of(p, leaf));
    ASSERT_NE(it, ref.end());
    EXPECT_LT((it->second - p).norm(), 1e-4);
  }
}

TEST(VoxelGrid, HandlesExtentsThatOverflowPclAtOneCentimetre) {
  // 400 m at 1 cm is 4e4 voxels per axis: 6.4e13 in all, beyond PCL's 32-bit index.
  PointCloud c;
  c.xyz = {{-200.f, -200.f, -10.f},
           {200.f, 200.f, 10.f},
           {200.004f, 200.004f, 10.004f},
           {0.f, 0.f, 0.f}};
  const PointCloud d = voxel_downsample(c, 0.01);
  EXPECT_EQ(d.size(), 3u);
}

TEST(VoxelGrid, DropsNonFinitePointsAndReportsBadLeafByPassingThrough) {
  PointCloud c = random_cloud(100, 1.0f, 3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.xyz[5] = {nan, 0.f, 0.f};
  c.xyz[6] = {std::numeric_limits<float>::infinity(), 0.f, 0.f};
  // A leaf of 10 m: the points in [-1, 1]^3 fall into the 8 voxels around the origin.
  EXPECT_EQ(voxel_downsample(c, 10.0).size(), 8u);
  EXPECT_EQ(voxel_downsample(c, 0.0).size(), 98u);
  EXPECT_EQ(voxel_downsample(c, -1.0).size(), 98u);
  EXPECT_EQ(voxel_downsample(c, std::numeric_limits<double>::quiet_NaN()).size(), 98u);
  EXPECT_TRUE(voxel_downsample(PointCloud{}, 0.01).empty());
}

}  // namespace
}  // namespace metaroom
