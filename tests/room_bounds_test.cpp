#include "core/room_bounds.hpp"
#include "synthetic_room.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace metaroom {
namespace {

using namespace metaroom::testing;

PointCloud room_cloud(const RoomSpec& spec, std::uint32_t seed) {
  PointCloud c = sample_room(spec, 1500.0, 0.003, seed);
  c.sensor_origin = Eigen::Vector3f(0.3f, -0.2f, 1.6f);
  return c;
}

Eigen::Isometry3d yaw(double a) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

/// Every true corner of the room is within tol of a polygon vertex, and vice versa.
void expect_rectangle(const std::vector<Eigen::Vector2d>& poly, const RoomSpec& s,
                      const Eigen::Isometry3d& T, double tol) {
  ASSERT_EQ(poly.size(), 4u);
  const std::vector<Eigen::Vector2d> corners = {{s.min.x(), s.min.y()},
                                                {s.max.x(), s.min.y()},
                                                {s.max.x(), s.max.y()},
                                                {s.min.x(), s.max.y()}};
  for (const auto& c : corners) {
    const Eigen::Vector2d t = (T * Eigen::Vector3d(c.x(), c.y(), 0)).head<2>();
    double best = std::numeric_limits<double>::infinity();
    for (const auto& v : poly) best = std::min(best, (v - t).norm());
    EXPECT_LT(best, tol) << "corner " << t.transpose();
  }
  // Counter-clockwise: positive signed area.
  double area2 = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const auto& a = poly[i];
    const auto& b = poly[(i + 1) % poly.size()];
    area2 += a.x() * b.y() - a.y() * b.x();
  }
  EXPECT_GT(area2, 0.0);
}

class RoomBoundsYaw : public ::testing::TestWithParam<double> {};

TEST_P(RoomBoundsYaw, FindsFloorCeilingAndTheFourBoundingWalls) {
  RoomSpec spec;
  const Eigen::Isometry3d T = yaw(GetParam());
  const PointCloud c = transformed(room_cloud(spec, 1), T);
  const RoomBoundsResult r = compute_room_bounds(c, RoomBoundsParams{});
  ASSERT_TRUE(r.walls_found) << r.note;
  EXPECT_TRUE(r.bounds.from_walls);
  EXPECT_TRUE(r.floor_found);
  EXPECT_TRUE(r.ceiling_found);
  EXPECT_NEAR(r.bounds.floor_z, spec.min.z(), 0.02);
  EXPECT_NEAR(r.bounds.ceiling_z, spec.max.z(), 0.02);
  EXPECT_EQ(r.bounds.walls.size(), 4u) << r.note;
  EXPECT_GE(r.wall_candidates, 4u);
  expect_rectangle(r.bounds.polygon, spec, T, 0.05);
  // Inward normals: the sensor origin is on the positive side of each wall.
  for (const auto& w : r.bounds.walls) {
    EXPECT_GT(w.head<3>().dot(c.sensor_origin.cast<double>()) + w[3], 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Yaws, RoomBoundsYaw, ::testing::Values(0.0, 0.3, -1.0));

TEST(RoomBounds, RefiningOnTheRoomsPointsMovesOffWallsFloorAndCeilingOntoThem) {
  // Bounds found on the room, then spoilt as a partial first view can spoil them: one wall
  // turned by 0.5 deg and shifted 2 cm, the floor 1.5 cm high. Refining on the room's points
  // puts every primitive back within 3 mm of the true one and rebuilds the polygon.
  RoomSpec spec;
  const Eigen::Isometry3d T = yaw(0.3);
  const PointCloud c = transformed(room_cloud(spec, 3), T);
  const RoomBoundsResult r = compute_room_bounds(c, RoomBoundsParams{});
  ASSERT_TRUE(r.walls_found) << r.note;
  RoomBounds b = r.bounds;
  const double a = 0.5 * M_PI / 180.0;
  const Eigen::Vector2d n = Eigen::Rotation2Dd(a) * Eigen::Vector2d(b.walls[0].head<2>());
  b.walls[0] = Eigen::Vector4d(n.x(), n.y(), 0.0, b.walls[0].w() + 0.02);
  b.floor_z += 0.015;
  refine_room_bounds(b, c, 0.03, 2000);
  EXPECT_NEAR(b.floor_z, spec.min.z(), 0.003);
  EXPECT_NEAR(b.ceiling_z, spec.max.z(), 0.003);
  ASSERT_EQ(b.walls.size(), 4u);
  // Each refined wall: the true corners on it lie within 3 mm of its plane.
  const std::vector<Eigen::Vector2d> corners = {{spec.min.x(), spec.min.y()},
                                                {spec.max.x(), spec.min.y()},
                                                {spec.max.x(), spec.max.y()},
                                                {spec.min.x(), spec.max.y()}};
  for (const Eigen::Vector4d& w : b.walls) {
    std::size_t on = 0;
    for (const auto& k : corners) {
      const Eigen::Vector2d t = (T * Eigen::Vector3d(k.x(), k.y(), 0)).head<2>();
      on += std::abs(w.head<2>().dot(t) + w.w()) < 0.003;
    }
    EXPECT_EQ(on, 2u) << "wall " << w.transpose();
    EXPECT_GT(w.head<3>().dot(c.sensor_origin.cast<double>()) + w[3], 0.0);  // still inward
  }
  expect_rectangle(b.polygon, spec, T, 0.005);
}

TEST(RoomBounds, CropRemovesWhatWasSeenThroughTheDoorAndKeepsTheRoom) {
  RoomSpec spec;
  const PointCloud c = room_cloud(spec, 2);
  RoomBoundsParams p;
  const RoomBoundsResult r = compute_room_bounds(c, p);
  ASSERT_TRUE(r.walls_found) << r.note;
  const CropResult crop = crop_to_room(c, r.bounds, p);
  std::size_t outside_in = 0, outside_total = 0, room_total = 0;
  for (auto l : c.label) {
    outside_total += l == kOutside;
    room_total += l != kOutside;
  }
  ASSERT_GT(outside_total, 1000u);
  for (auto l : crop.inside.label) outside_in += l == kOutside;
  EXPECT_EQ(outside_in, 0u);
  EXPECT_GE(static_cast<double>(crop.inside.size()), 0.999 * static_cast<double>(room_total));
  EXPECT_EQ(crop.outside + crop.inside.size(), c.size());
  EXPECT_EQ(crop.inside.sensor_origin, c.sensor_origin);
  // inside_room agrees with the polygon: the sensor is inside, a point 1 m beyond the door is not.
  EXPECT_TRUE(inside_room(r.bounds, 0.3, -0.2, 0.0));
  EXPECT_FALSE(inside_room(r.bounds, spec.max.x() + 1.0, -1.0, p.crop_margin));
  EXPECT_TRUE(inside_room(r.bounds, spec.max.x() + 0.05, -1.0, p.crop_margin));
}

TEST(RoomBounds, FallsBackToARangeCutOffWhenWallsAreMissingAndSaysSo) {
  // Floor and ceiling only: no wall to find.
  PointCloud c;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-6.f, 6.f);
  for (int i = 0; i < 40000; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), (i % 2) ? 0.f : 2.7f);
  }
  RoomBoundsParams p;
  const RoomBoundsResult r = compute_room_bounds(c, p);
  EXPECT_FALSE(r.walls_found);
  EXPECT_FALSE(r.bounds.from_walls);
  EXPECT_NE(r.note.find("range cut-off"), std::string::npos) << r.note;
  EXPECT_DOUBLE_EQ(r.bounds.fallback_range, p.fallback_range);
  const CropResult crop = crop_to_room(c, r.bounds, p);
  for (const auto& q : crop.inside.xyz) {
    // The circle is a circumscribed 64-gon: corners reach 1/cos(pi/64) of the radius.
    EXPECT_LE(q.head<2>().norm(), (p.fallback_range + p.crop_margin) / std::cos(M_PI / 64) + 1e-4);
  }
  EXPECT_GT(crop.outside, 0u);
  // Everything within the plain range stays.
  std::size_t within = 0;
  for (const auto& q : c.xyz) within += q.head<2>().norm() <= p.fallback_range;
  EXPECT_GE(crop.inside.size(), within);
  // Two walls only: not enclosed either.
  RoomSpec spec;
  PointCloud two = room_cloud(spec, 4);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < two.size(); ++i) {
    const auto& q = two.xyz[i];
    if (q.x() < spec.max.x() - 0.1 && q.y() < spec.max.y() - 0.1) keep.push_back(i);
  }
  const RoomBoundsResult r2 = compute_room_bounds(select(two, keep), p);
  EXPECT_FALSE(r2.walls_found);
  EXPECT_NE(r2.note.find("do not enclose"), std::string::npos) << r2.note;
}

TEST(RoomBounds, ReportsBadInputWithoutThrowing) {
  RoomBoundsParams p;
  RoomBoundsResult r = compute_room_bounds(PointCloud{}, p);
  EXPECT_FALSE(r.walls_found);
  EXPECT_NE(r.note.find("no finite points"), std::string::npos) << r.note;
  PointCloud c = room_cloud(RoomSpec{}, 5);
  c.sensor_origin.x() = std::numeric_limits<float>::infinity();
  r = compute_room_bounds(c, p);
  EXPECT_FALSE(r.walls_found);
  EXPECT_NE(r.note.find("not finite"), std::string::npos) << r.note;
  RoomBoundsParams bad;
  bad.height_bin = 0.0;
  r = compute_room_bounds(room_cloud(RoomSpec{}, 6), bad);
  EXPECT_FALSE(r.walls_found);
  EXPECT_NE(r.note.find("invalid"), std::string::npos);
}

}  // namespace
}  // namespace metaroom
