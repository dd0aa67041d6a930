#include "core/difference.hpp"
#include "core/pcl_adapters.hpp"
#include "core/sorted_grid.hpp"

#include <gtest/gtest.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/segment_differences.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace {

using metaroom::DifferenceParams;
using metaroom::PointCloud;

PointCloud random_cloud(std::size_t n, float extent, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, extent);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) c.xyz.emplace_back(u(rng), u(rng), u(rng));
  return c;
}

/// Eq. (1) by brute force, with the arithmetic PCL uses (float squared distance vs d*d).
std::vector<std::size_t> brute_force(const PointCloud& p, const PointCloud& q, double d) {
  std::vector<std::size_t> s;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!p.xyz[i].allFinite()) continue;
    bool near = false;
    for (const auto& b : q.xyz) {
      if (!b.allFinite()) continue;
      if (static_cast<double>(metaroom::detail::squared_distance(p.xyz[i], b)) <= d * d) {
        near = true;
        break;
      }
    }
    if (!near) s.push_back(i);
  }
  return s;
}

std::vector<std::size_t> pcl_difference(const PointCloud& p, const PointCloud& q, double d) {
  auto pp = metaroom::to_pcl_xyz(p);
  auto qq = metaroom::to_pcl_xyz(q);
  // Label each P point by its index in a copy, so the output can be mapped back.
  pcl::PointCloud<pcl::PointXYZL>::Ptr pl(new pcl::PointCloud<pcl::PointXYZL>);
  pcl::PointCloud<pcl::PointXYZL>::Ptr ql(new pcl::PointCloud<pcl::PointXYZL>);
  for (std::size_t i = 0; i < p.size(); ++i) {
    pcl::PointXYZL a;
    a.getVector3fMap() = p.xyz[i];
    a.label = static_cast<std::uint32_t>(i);
    pl->push_back(a);
  }
  for (const auto& b : q.xyz) {
    pcl::PointXYZL a;
    a.getVector3fMap() = b;
    ql->push_back(a);
  }
  pcl::SegmentDifferences<pcl::PointXYZL> sd;
  sd.setInputCloud(pl);
  sd.setTargetCloud(ql);
  sd.setSearchMethod(
      pcl::search::KdTree<pcl::PointXYZL>::Ptr(new pcl::search::KdTree<pcl::PointXYZL>));
  sd.setDistanceThreshold(d * d);  // PCL compares squared distances
  pcl::PointCloud<pcl::PointXYZL> out;
  sd.segment(out);
  std::vector<std::size_t> s;
  for (const auto& a : out) s.push_back(a.label);
  return s;
}

TEST(Difference, MatchesBruteForceOnRandomClouds) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const PointCloud p = random_cloud(3000, 0.25f, seed);
    const PointCloud q = random_cloud(3000, 0.25f, seed + 100);
    DifferenceParams params;
    params.distance = 0.01;
    const auto r = metaroom::difference(p, q, params);
    ASSERT_TRUE(r.ok) << r.failure;
    const auto expected = brute_force(p, q, params.distance);
    EXPECT_EQ(r.indices, expected) << "seed " << seed;
    // Both outcomes occur, so the test means something.
    EXPECT_GT(expected.size(), 100u);
    EXPECT_LT(expected.size(), p.size() - 100u);
  }
}

TEST(Difference, MatchesPclSegmentDifferencesGivenTheSquaredThreshold) {
  const PointCloud p = random_cloud(20000, 0.5f, 7);
  const PointCloud q = random_cloud(20000, 0.5f, 8);
  DifferenceParams params;
  params.distance = 0.01;
  const auto r = metaroom::difference(p, q, params);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.indices, pcl_difference(p, q, params.distance));
}

TEST(Difference, IsExactOnPointsAtTheThresholdDistance) {
  // A lattice of spacing d and Q shifted by exactly d along each axis in turn: every pair sits on
  // the threshold, where float rounding decides; brute force with the same arithmetic must agree.
  const double d = 0.01;
  PointCloud p;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j)
      for (int k = 0; k < 5; ++k)
        p.xyz.emplace_back(static_cast<float>(i * d + 1.3), static_cast<float>(j * d - 0.7),
                           static_cast<float>(k * d * 1.7));
  for (int axis = 0; axis < 3; ++axis) {
    PointCloud q;
    for (auto v : p.xyz) {
      v[axis] += static_cast<float>(d);
      q.xyz.push_back(v);
    }
    DifferenceParams params;
    params.distance = d;
    const auto r = metaroom::difference(p, q, params);
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.indices, brute_force(p, q, d)) << "axis " << axis;
    EXPECT_EQ(r.indices, pcl_difference(p, q, d)) << "axis " << axis;
  }
}

TEST(Difference, UsesATrueDistanceNotASquaredOne) {
  // Two points 2 cm apart: outside a 1 cm threshold, inside the reference's effective 3.2 cm.
  PointCloud p, q;
  p.xyz = {{0, 0, 0}};
  q.xyz = {{0.02f, 0, 0}};
  DifferenceParams params;
  params.distance = 0.01;
  EXPECT_EQ(metaroom::difference(p, q, params).indices.size(), 1u);
  params.distance = 0.03;
  EXPECT_TRUE(metaroom::difference(p, q, params).indices.empty());
}

TEST(Difference, EmptyAndFarCloudsAndNonFinitePoints) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  PointCloud p;
  p.xyz = {{0, 0, 0}, {nan, 0, 0}, {100, 100, 100}, {0.005f, 0, 0}};
  PointCloud q;
  q.xyz = {{0, 0, 0.001f}, {nan, nan, nan}};
  DifferenceParams params;
  const auto r = metaroom::difference(p, q, params);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.indices, (std::vector<std::size_t>{2}));
  EXPECT_EQ(r.p_non_finite, 1u);
  EXPECT_EQ(r.q_non_finite, 1u);
  // Against an empty Q every finite point is different.
  const auto all = metaroom::difference(p, PointCloud{}, params);
  EXPECT_EQ(all.indices, (std::vector<std::size_t>{0, 2, 3}));
  EXPECT_TRUE(metaroom::difference(PointCloud{}, q, params).indices.empty());
}

TEST(Difference, KeepsChannelsInTheDifferenceCloud) {
  PointCloud p;
  p.xyz = {{0, 0, 0}, {1, 0, 0}};
  p.rgb = {0x112233, 0x445566};
  p.label = {4, 5};
  p.sensor_origin = {1, 2, 3};
  PointCloud q;
  q.xyz = {{0, 0, 0}};
  const PointCloud s = metaroom::difference_cloud(p, q, DifferenceParams{});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s.rgb[0], 0x445566u);
  EXPECT_EQ(s.label[0], 5u);
  EXPECT_EQ(s.sensor_origin, p.sensor_origin);
}

// The hole rules ask a few thousand samples against a whole meta-room: a small P inside, across
// the edge of, just beyond (within the distance of Q's points) and far from a large Q gives the
// set brute force gives, as does a large P against a small Q. Non-finite points on either side
// change nothing.
TEST(Difference, ASmallCloudAgainstALargeOneMatchesBruteForceWhereverItLies) {
  const PointCloud q = random_cloud(20000, 1.0f, 7);
  DifferenceParams params;
  params.distance = 0.02;
  for (const Eigen::Vector3f& shift :
       {Eigen::Vector3f(0.4f, 0.4f, 0.4f), Eigen::Vector3f(0.95f, 0.5f, 0.5f),
        Eigen::Vector3f(1.0f, 1.0f, 0.5f), Eigen::Vector3f(-0.1f, 0.5f, 0.5f),
        Eigen::Vector3f(3.f, 0.f, 0.f)}) {
    PointCloud p = random_cloud(500, 0.1f, 11);
    for (auto& x : p.xyz) x += shift;
    // A few points of P on Q's last cells, from outside it: within the distance of Q's points.
    for (std::size_t i = 0; i < 20; ++i) p.xyz.push_back(q.xyz[i] + Eigen::Vector3f(0.015f, 0, 0));
    p.xyz.push_back(Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    PointCloud qn = q;
    qn.xyz.push_back(Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()));
    const auto r = metaroom::difference(p, qn, params);
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_EQ(r.indices, brute_force(p, qn, params.distance)) << shift.transpose();
    EXPECT_EQ(r.p_non_finite, 1u);
    EXPECT_EQ(r.q_non_finite, 1u);
    const auto back = metaroom::difference(qn, p, params);
    ASSERT_TRUE(back.ok) << back.failure;
    EXPECT_EQ(back.indices, brute_force(qn, p, params.distance)) << shift.transpose();
  }
}

TEST(Difference, RejectsBadThresholdsAndHugeExtentsWithAClearError) {
  PointCloud p = random_cloud(10, 1.f, 1);
  DifferenceParams params;
  for (double bad : {0.0, -0.01, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    params.distance = bad;
    const auto r = metaroom::difference(p, p, params);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.failure.find("distance"), std::string::npos);
  }
  params.distance = 1e-9;
  PointCloud q;
  q.xyz = {{-1e6f, -1e6f, -1e6f}, {1e6f, 1e6f, 1e6f}};
  const auto r = metaroom::difference(p, q, params);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("extent"), std::string::npos);
}

// The range-scaled variant: t(p) = max(d, c |p - o|^2), against brute force with the same
// arithmetic (float squared distance vs t^2 in double; the range squared in float).
TEST(Difference, RangeScaledEqualsBruteForceWithAThresholdGrowingWithRange) {
  const Eigen::Vector3f origin(0.2f, -0.1f, 0.3f);
  const double d = 0.01, c = 0.002;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    // 6 m cube, sparse enough that thresholds from 1 cm to 10 cm all decide some points.
    PointCloud p = random_cloud(4000, 6.f, seed), q = random_cloud(60000, 6.f, seed + 100);
    DifferenceParams params;
    params.distance = d;
    const auto r = metaroom::difference_range_scaled(p, q, params, c, origin);
    ASSERT_TRUE(r.ok) << r.failure;
    std::vector<std::size_t> expected;
    std::size_t scaled = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double t = std::max(d, c * static_cast<double>((p.xyz[i] - origin).squaredNorm()));
      scaled += t > d;
      bool near = false;
      for (const auto& b : q.xyz)
        near =
            near || static_cast<double>(metaroom::detail::squared_distance(p.xyz[i], b)) <= t * t;
      if (!near) expected.push_back(i);
    }
    EXPECT_EQ(r.indices, expected) << "seed " << seed;
    EXPECT_GT(scaled, p.size() / 2);  // the range term decided most thresholds
    // Strictly fewer points than at the fixed threshold, and a subset of them.
    const auto fixed = metaroom::difference(p, q, params);
    EXPECT_LT(r.indices.size(), fixed.indices.size());
    EXPECT_TRUE(std::includes(fixed.indices.begin(), fixed.indices.end(), r.indices.begin(),
                              r.indices.end()));
  }
  // c = 0 is the plain difference; a bad origin is reported.
  const PointCloud p = random_cloud(2000, 2.f, 7), q = random_cloud(2000, 2.f, 8);
  EXPECT_EQ(metaroom::difference_range_scaled(p, q, {}, 0.0, origin).indices,
            metaroom::difference(p, q, {}).indices);
  const auto bad = metaroom::difference_range_scaled(
      p, q, {}, c, Eigen::Vector3f(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f));
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.failure.find("origin"), std::string::npos);
}

}  // namespace
