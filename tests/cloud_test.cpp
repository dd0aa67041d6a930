#include "core/cloud.hpp"
#include "core/pcl_adapters.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {

using metaroom::PointCloud;

PointCloud three_points() {
  PointCloud c;
  c.xyz = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}};
  c.rgb = {0xff0000, 0x00ff00, 0x0000ff};
  c.label = {1, 2, 3};
  return c;
}

TEST(Cloud, SelectKeepsChannelsInIndexOrder) {
  const PointCloud s = metaroom::select(three_points(), {2, 0});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.xyz[0], Eigen::Vector3f(0, 2, 0));
  EXPECT_EQ(s.rgb[1], 0xff0000u);
  EXPECT_EQ(s.label[0], 3u);
  EXPECT_TRUE(s.consistent());
}

TEST(Cloud, TransformMovesPointsAndTheSensorOrigin) {
  Eigen::Isometry3d T_b_a = Eigen::Isometry3d::Identity();
  T_b_a.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  T_b_a.pretranslate(Eigen::Vector3d(1, 0, 0));
  const PointCloud b = metaroom::transformed(three_points(), T_b_a);
  EXPECT_TRUE(b.xyz[1].isApprox(Eigen::Vector3f(1, 1, 0)));
  EXPECT_TRUE(b.sensor_origin.isApprox(Eigen::Vector3f(1, 0, 0)));
  EXPECT_EQ(b.rgb, three_points().rgb);
}

TEST(Cloud, AppendDropsAChannelTheOtherCloudLacks) {
  PointCloud a = three_points();
  PointCloud b;
  b.xyz = {{5, 5, 5}};
  metaroom::append(a, b);
  EXPECT_EQ(a.size(), 4u);
  EXPECT_TRUE(a.rgb.empty());
  EXPECT_TRUE(a.consistent());
}

TEST(Cloud, FiniteOnlyRemovesNoReturnPoints) {
  PointCloud c = three_points();
  c.xyz[1].x() = std::numeric_limits<float>::quiet_NaN();
  const PointCloud f = metaroom::finite_only(c);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f.label[1], 3u);
}

TEST(Cloud, BoundsAndCentroidMatchHandComputedValues) {
  const auto b = metaroom::bounds(three_points());
  ASSERT_TRUE(b.valid);
  EXPECT_EQ(b.max, Eigen::Vector3f(1, 2, 0));
  EXPECT_TRUE(metaroom::centroid(three_points()).isApprox(Eigen::Vector3f(1.f / 3, 2.f / 3, 0)));
  EXPECT_FALSE(metaroom::bounds(PointCloud{}).valid);
}

PointCloud random_cloud(std::size_t n, unsigned seed, float extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) c.xyz.emplace_back(u(rng), u(rng), 0.5f * u(rng));
  return c;
}

TEST(Cloud, IndicesNearHoldEveryPointWithinReachAsBruteForceFindsAndNoneFarAway) {
  const PointCloud cloud = random_cloud(20000, 7, 2.f);
  for (const float reach : {0.01f, 0.05f, 0.3f}) {
    const PointCloud around = random_cloud(200, 11, 2.f);
    const std::vector<std::size_t> near = metaroom::indices_near(cloud, around, reach);
    EXPECT_TRUE(std::is_sorted(near.begin(), near.end()));
    std::vector<char> in(cloud.size(), 0);
    for (std::size_t i : near) in[i] = 1;
    std::size_t within = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      float nearest_axis = std::numeric_limits<float>::infinity(), nearest = nearest_axis;
      for (const auto& a : around.xyz) {
        nearest = std::min(nearest, (cloud.xyz[i] - a).norm());
        nearest_axis = std::min(nearest_axis, (cloud.xyz[i] - a).cwiseAbs().maxCoeff());
      }
      if (nearest <= reach) {
        ++within;
        EXPECT_TRUE(in[i]) << "point " << i << " within " << reach << " left out";
      }
      // Kept only from the 27-cell block around an `around` point: under 2 reach per axis.
      if (in[i]) {
        EXPECT_LT(nearest_axis, 2.f * reach * 1.001f) << i;
      }
    }
    EXPECT_GT(within, 0u);
    EXPECT_LT(near.size(), cloud.size());  // the point of it: most of the cloud is skipped
  }
}

TEST(Cloud, IndicesNearKeepEveryPointForABadReachAndLeaveOutNonFinitePoints) {
  PointCloud c = three_points();
  const PointCloud around = metaroom::select(c, {0});
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()})
    EXPECT_EQ(metaroom::indices_near(c, around, bad).size(), 3u) << bad;
  EXPECT_EQ(metaroom::indices_near(c, around, 0.1), std::vector<std::size_t>{0});
  c.xyz[0].x() = std::numeric_limits<float>::quiet_NaN();  // no return: never near anything
  PointCloud at_origin;
  at_origin.xyz = {{0, 0, 0}, {std::numeric_limits<float>::infinity(), 0, 0}};
  EXPECT_TRUE(metaroom::indices_near(c, at_origin, 0.1).empty());
  EXPECT_TRUE(metaroom::indices_near(c, PointCloud{}, 0.1).empty());
}

TEST(Cloud, PclAdaptersRoundTripPositionsColoursAndOrigin) {
  PointCloud c = three_points();
  c.sensor_origin = Eigen::Vector3f(0.5f, -1.f, 1.6f);
  const PointCloud back = metaroom::from_pcl(*metaroom::to_pcl_xyzrgb(c));
  EXPECT_EQ(back.xyz, c.xyz);
  EXPECT_EQ(back.rgb, c.rgb);
  EXPECT_EQ(back.sensor_origin, c.sensor_origin);
  EXPECT_EQ(metaroom::from_pcl(*metaroom::to_pcl_xyz(c)).xyz, c.xyz);
}

}  // namespace
