#include "core/clustering.hpp"
#include "core/pcl_adapters.hpp"
#include "core/sorted_grid.hpp"

#include <gtest/gtest.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <random>

namespace {

using metaroom::PointCloud;
using Partition = std::vector<std::vector<std::size_t>>;

/// Canonical form: clusters sorted by first index.
Partition canonical(Partition p) {
  for (auto& c : p) std::sort(c.begin(), c.end());
  std::sort(p.begin(), p.end());
  return p;
}

Partition pcl_clusters(const PointCloud& cloud, double tol, int min_pts, int max_pts) {
  auto pc = metaroom::to_pcl_xyz(cloud);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(pc);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(tol);
  ec.setMinClusterSize(min_pts);
  ec.setMaxClusterSize(max_pts);
  ec.setSearchMethod(tree);
  ec.setInputCloud(pc);
  std::vector<pcl::PointIndices> out;
  ec.extract(out);
  Partition p;
  for (const auto& c : out) p.emplace_back(c.indices.begin(), c.indices.end());
  return canonical(p);
}

/// Connected components by brute force over all pairs (the same float test as FLANN).
Partition brute_force(const PointCloud& cloud, double tol, int min_pts, int max_pts) {
  const std::size_t n = cloud.size();
  std::vector<std::size_t> comp(n);
  std::iota(comp.begin(), comp.end(), 0);
  std::function<std::size_t(std::size_t)> find = [&](std::size_t x) {
    return comp[x] == x ? x : comp[x] = find(comp[x]);
  };
  const double tf = static_cast<double>(static_cast<float>(tol));
  const float thr = static_cast<float>(tf * tf);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (metaroom::detail::squared_distance(cloud.xyz[i], cloud.xyz[j]) < thr)
        comp[find(i)] = find(j);
  std::map<std::size_t, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < n; ++i) groups[find(i)].push_back(i);
  Partition p;
  for (auto& [root, members] : groups) {
    (void)root;
    const auto s = static_cast<int>(members.size());
    if (s >= min_pts && s <= max_pts) p.push_back(members);
  }
  return canonical(p);
}

PointCloud random_cloud(std::size_t n, float extent, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, extent);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) c.xyz.emplace_back(u(rng), u(rng), u(rng));
  return c;
}

/// Noisy planes and boxes: the kind of structure difference clouds have.
PointCloud structured_cloud(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> noise(0.f, 0.003f);
  PointCloud c;
  for (int obj = 0; obj < 12; ++obj) {
    const Eigen::Vector3f base(u(rng) * 3.f, u(rng) * 3.f, u(rng));
    const Eigen::Vector3f size(0.05f + u(rng) * 0.4f, 0.05f + u(rng) * 0.4f, 0.02f + u(rng) * 0.3f);
    const int pts = 200 + static_cast<int>(u(rng) * 1500);
    for (int i = 0; i < pts; ++i) {
      Eigen::Vector3f p(u(rng), u(rng), u(rng));
      p[i % 3] = (i % 2) ? 0.f : 1.f;  // on a face
      c.xyz.push_back(base + p.cwiseProduct(size) +
                      Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
    }
  }
  for (int i = 0; i < 300; ++i) c.xyz.emplace_back(u(rng) * 3.f, u(rng) * 3.f, u(rng));  // clutter
  return c;
}

TEST(Clustering, MatchesBruteForceOnRandomClouds) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const PointCloud c = random_cloud(2500, 0.4f, seed);
    const auto r = metaroom::cluster_euclidean(c, 0.02, 1, 1000000);
    ASSERT_TRUE(r.ok) << r.failure;
    const Partition expected = brute_force(c, 0.02, 1, 1000000);
    EXPECT_EQ(canonical(r.clusters), expected) << "seed " << seed;
    EXPECT_GT(expected.size(), 5u);  // several components: a real partition is checked
  }
}

TEST(Clustering, SamePartitionAsPclOnRandomClouds) {
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const PointCloud c = random_cloud(30000, 1.0f, seed);
    const auto r = metaroom::cluster_euclidean(c, 0.02, 3, 5000);
    ASSERT_TRUE(r.ok);
    const Partition expected = pcl_clusters(c, 0.02, 3, 5000);
    EXPECT_EQ(canonical(r.clusters), expected) << "seed " << seed;
    EXPECT_GT(expected.size(), 10u);
    EXPECT_GT(r.too_small, 0u);
  }
}

TEST(Clustering, SamePartitionAsPclOnStructuredClouds) {
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const PointCloud c = structured_cloud(seed);
    for (double tol : {0.01, 0.03, 0.05}) {
      const auto r = metaroom::cluster_euclidean(c, tol, 20, 3000);
      ASSERT_TRUE(r.ok);
      EXPECT_EQ(canonical(r.clusters), pcl_clusters(c, tol, 20, 3000))
          << "seed " << seed << " tol " << tol;
    }
  }
}

TEST(Clustering, LatticeAtExactlyTheToleranceMatchesPcl) {
  // Spacing equal to the tolerance: each pair is on the boundary; strict '<' in float decides.
  PointCloud c;
  const double s = 0.02;
  for (int i = 0; i < 15; ++i)
    for (int j = 0; j < 15; ++j)
      for (int k = 0; k < 4; ++k)
        c.xyz.emplace_back(static_cast<float>(0.37 + i * s), static_cast<float>(j * s),
                           static_cast<float>(k * s));
  const auto r = metaroom::cluster_euclidean(c, s, 1, 100000);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(canonical(r.clusters), pcl_clusters(c, s, 1, 100000));
  EXPECT_EQ(canonical(r.clusters), brute_force(c, s, 1, 100000));
}

TEST(Clustering, OrdersLargestFirstAndCountsWhatItDrops) {
  PointCloud c;
  for (int i = 0; i < 10; ++i) c.xyz.emplace_back(i * 0.01f, 0, 0);        // 10 points
  for (int i = 0; i < 30; ++i) c.xyz.emplace_back(5 + i * 0.01f, 0, 0);    // 30 points
  for (int i = 0; i < 3; ++i) c.xyz.emplace_back(9 + i * 0.01f, 0, 0);     // 3 points
  for (int i = 0; i < 200; ++i) c.xyz.emplace_back(20 + i * 0.01f, 0, 0);  // 200 points
  c.xyz.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0, 0);
  const auto r = metaroom::cluster_euclidean(c, 0.015, 5, 100);
  ASSERT_TRUE(r.ok);
  ASSERT_EQ(r.clusters.size(), 2u);
  EXPECT_EQ(r.clusters[0].size(), 30u);
  EXPECT_EQ(r.clusters[0].front(), 10u);
  EXPECT_EQ(r.clusters[1].size(), 10u);
  EXPECT_EQ(r.components, 4u);
  EXPECT_EQ(r.too_small, 1u);
  EXPECT_EQ(r.too_large, 1u);
  EXPECT_EQ(r.non_finite, 1u);
}

TEST(Clustering, RejectsBadParametersWithAClearError) {
  const PointCloud c = random_cloud(10, 1.f, 2);
  EXPECT_FALSE(metaroom::cluster_euclidean(c, 0.0, 1, 10).ok);
  EXPECT_FALSE(metaroom::cluster_euclidean(c, std::nan(""), 1, 10).ok);
  const auto r = metaroom::cluster_euclidean(c, 0.02, 0, 10);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("min_points"), std::string::npos);
  EXPECT_FALSE(metaroom::cluster_euclidean(c, 0.02, 20, 10).ok);
  EXPECT_TRUE(metaroom::cluster_euclidean(PointCloud{}, 0.02, 1, 10).ok);
}

}  // namespace
