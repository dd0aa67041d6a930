#include "core/shell_lattice.hpp"

#include "core/difference.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace {

using metaroom::PointCloud;
using metaroom::RoomBounds;
using metaroom::shell_on_lattice;
using metaroom::ShellLatticeParams;
using metaroom::ShellLatticeResult;

/// A 5 m x 4 m room, 2.5 m high: walls x = -2.5, x = 2.5, y = -2, y = 2 (normals inward), the
/// polygon counter-clockwise, as compute_room_bounds gives them; then moved by `T` (a map frame
/// another order's first view set).
RoomBounds room(const Eigen::Isometry3d& T = Eigen::Isometry3d::Identity()) {
  RoomBounds b;
  b.floor_z = 0.0 + T.translation().z();
  b.ceiling_z = 2.5 + T.translation().z();
  b.from_walls = true;
  const std::vector<Eigen::Vector2d> corners = {{-2.5, -2.0}, {2.5, -2.0}, {2.5, 2.0}, {-2.5, 2.0}};
  for (const auto& c : corners)
    b.polygon.push_back((T * Eigen::Vector3d(c.x(), c.y(), 0)).head<2>());
  for (std::size_t i = 0; i < b.polygon.size(); ++i) {
    const Eigen::Vector2d d = (b.polygon[(i + 1) % 4] - b.polygon[i]).normalized();
    const Eigen::Vector2d n(-d.y(), d.x());  // inward for a counter-clockwise polygon
    b.walls.emplace_back(n.x(), n.y(), 0.0, -n.dot(b.polygon[i]));
  }
  return b;
}

/// Random samples of the wall y = -2 (x in [-2, 2], z in [0.2, 2.2]), `per_m2` per square metre
/// with `sigma` of depth noise along y, labelled 5; then moved by `T`.
PointCloud wall_samples(int per_m2, double sigma, unsigned seed,
                        const Eigen::Isometry3d& T = Eigen::Isometry3d::Identity()) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(-2.0, 2.0), z(0.2, 2.2);
  std::normal_distribution<double> noise(0.0, sigma);
  PointCloud c;
  for (int i = 0; i < per_m2 * 8; ++i) {
    c.xyz.push_back((T * Eigen::Vector3d(x(rng), -2.0 + noise(rng), z(rng))).cast<float>());
    c.label.push_back(5);
  }
  return c;
}

std::size_t missing(const PointCloud& a, const PointCloud& b) {
  metaroom::DifferenceParams d;
  d.distance = 0.01;
  return metaroom::difference(a, b, d).indices.size();
}

TEST(ShellLatticeTest, TwoSamplingsOfAWallPublishTheSameSamplesWhereBothSawIt) {
  // 8,000 random samples per square metre (1.1 cm apart on average, 2 mm of depth noise): two
  // samplings differ at 1 cm on a tenth of the wall; on the lattice at its edges alone.
  const PointCloud a = wall_samples(8000, 0.002, 1), b = wall_samples(8000, 0.002, 2);
  const std::size_t raw = missing(a, b);
  EXPECT_GT(raw, a.size() / 20);
  const ShellLatticeParams p{0.01, 0.02, 0.04};
  ShellLatticeResult ra;
  const PointCloud la = shell_on_lattice(a, room(), p, &ra), lb = shell_on_lattice(b, room(), p);
  EXPECT_EQ(ra.shell_points, a.size());
  EXPECT_EQ(ra.planes, 6u);
  EXPECT_GT(ra.filled, 0u);
  EXPECT_EQ(ra.samples, la.size());
  EXPECT_LT(missing(la, lb), la.size() / 100);                  // the edges of the sampled patch
  for (const auto& q : la.xyz) EXPECT_NEAR(q.y(), -2.0, 0.01);  // 5 sigma
  for (auto l : la.label) EXPECT_EQ(l, 5u);
}

TEST(ShellLatticeTest, TheLatticeFollowsTheRoomNotTheMapFrame) {
  // The same wall in a map frame turned 1 degree and shifted 3 cm (another order's first view):
  // its lattice is the first frame's, moved with the room, to a millimetre.
  const Eigen::Isometry3d T = Eigen::Translation3d(0.03, -0.02, 0.0) *
                              Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitZ());
  const ShellLatticeParams p{0.01, 0.02, 0.04};
  const PointCloud la = shell_on_lattice(wall_samples(6000, 0.0, 3), room(), p);
  const PointCloud lt = shell_on_lattice(wall_samples(6000, 0.0, 3, T), room(T), p);
  PointCloud moved = la;
  for (auto& q : moved.xyz) q = (T * q.cast<double>()).cast<float>();
  // A sample a float's rounding from a cell's border may fall in the next cell in one frame.
  metaroom::DifferenceParams mm;
  mm.distance = 0.001;
  EXPECT_NEAR(static_cast<double>(lt.size()), static_cast<double>(la.size()), 10.0);
  EXPECT_LT(metaroom::difference(moved, lt, mm).indices.size(), la.size() / 1000);
  EXPECT_LT(metaroom::difference(lt, moved, mm).indices.size(), la.size() / 1000);
}

TEST(ShellLatticeTest, PointsOffTheShellAreKeptAndAGapIsFilledButNoEdgeGrown) {
  PointCloud c;
  c.xyz.emplace_back(0.3f, 0.2f, 1.0f);  // off every plane: kept first, as it is
  c.label.push_back(9);
  // A 10 x 10 cm floor patch sampled once per cell of the floor's lattice (which starts at the
  // corner (-2.5, -2): cells from x = 0, y = 0), 1 mm above the floor, but for the cell at
  // (5, 5) cm: that cell fills at the mean offset, nothing beyond the patch's edges.
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      if (i == 5 && j == 5) continue;
      c.xyz.emplace_back(0.01f * i + 0.004f, 0.01f * j + 0.006f, 0.001f);
      c.label.push_back(1);
    }
  ShellLatticeResult r;
  const PointCloud out = shell_on_lattice(c, room(), ShellLatticeParams{0.01, 0.02, 0.04}, &r);
  ASSERT_EQ(out.size(), 101u);
  EXPECT_EQ(out.xyz[0], c.xyz[0]);
  EXPECT_EQ(out.label[0], 9u);
  EXPECT_EQ(r.shell_points, 99u);
  EXPECT_EQ(r.filled, 1u);
  bool centre = false;
  for (std::size_t i = 1; i < out.size(); ++i) {
    const Eigen::Vector3f& q = out.xyz[i];
    EXPECT_GT(q.x(), 0.f);  // cell centres, within the patch
    EXPECT_LT(q.x(), 0.1f);
    EXPECT_GT(q.y(), 0.f);
    EXPECT_LT(q.y(), 0.1f);
    EXPECT_NEAR(q.z(), 0.001, 1e-5);
    EXPECT_EQ(out.label[i], 1u);
    centre = centre || (std::abs(q.x() - 0.055f) < 1e-5f && std::abs(q.y() - 0.055f) < 1e-5f);
  }
  EXPECT_TRUE(centre);
}

TEST(ShellLatticeTest, OffOrWithoutWallsTheCloudIsReturnedAsItIs) {
  const PointCloud c = wall_samples(500, 0.001, 4);
  const PointCloud off = shell_on_lattice(c, room(), ShellLatticeParams{0.0, 0.02, 0.04});
  EXPECT_EQ(off.xyz, c.xyz);
  RoomBounds fallback = room();
  fallback.from_walls = false;
  EXPECT_EQ(shell_on_lattice(c, fallback, ShellLatticeParams{0.01, 0.02, 0.04}).xyz, c.xyz);
}

}  // namespace
