#include "core/cloud.hpp"
#include "core/pcl_adapters.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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
