// Object points from 2D detections (semi-dynamic paper II-D), checked against the label of
// every pixel of hand-built, exactly ray-cast scenes.

#include "core/detection_points.hpp"
#include "tests/semidyn_scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

namespace {

using namespace metaroom;
using namespace metaroom::testing;

const Eigen::Isometry3d kCamera = camera_looking_along_x({0.0, 0.0, 0.8});

// Share of `indices` whose pixel carries `label`.
double precision(const Frame& f, const std::vector<std::size_t>& indices, std::uint32_t label) {
  if (indices.empty()) return 0.0;
  std::size_t good = 0;
  for (std::size_t i : indices) good += f.cloud_camera.label[i] == label;
  return static_cast<double>(good) / static_cast<double>(indices.size());
}

// Share of the label's pixels inside `d` that `indices` holds.
double recall(const Frame& f, const std::vector<std::size_t>& indices, std::uint32_t label,
              const Detection& d) {
  const std::set<std::size_t> got(indices.begin(), indices.end());
  std::size_t want = 0, found = 0;
  for (std::size_t i : pixels_of(f, label)) {
    const int u = static_cast<int>(i % static_cast<std::size_t>(f.width));
    const int v = static_cast<int>(i / static_cast<std::size_t>(f.width));
    if (u < d.x_min || u > d.x_max || v < d.y_min || v > d.y_max) continue;
    ++want;
    found += got.count(i);
  }
  return want ? static_cast<double>(found) / static_cast<double>(want) : 0.0;
}

TEST(FloorPlane, MatchesTheTrueFloorUnderTheCamera) {
  const Frame f = render(corridor(4.0), kCamera, small_intrinsics());
  const FloorPlane floor = estimate_floor_plane(f);
  ASSERT_TRUE(floor.valid) << floor.note;
  // The true floor in the camera frame: up = -y, the camera 0.8 m above it.
  const Eigen::Vector3f up(0, -1, 0);
  EXPECT_GT(floor.coefficients_camera.head<3>().dot(up), std::cos(0.5 * M_PI / 180.0));
  EXPECT_NEAR(floor.coefficients_camera[3], 0.8, 0.005);
  EXPECT_GE(floor.inliers, pixels_of(f, kFloor).size() * 9 / 10);
}

TEST(FloorPlane, IsInvalidForAFrameThatSeesNoFloorAndForABadFrame) {
  // Only a wall straight ahead: no height band holds the share of points a floor would.
  const std::vector<SceneBox> wall = {{{3.0, -5, -5}, {3.2, 5, 5}, 1}};
  const Frame f = render(wall, kCamera, small_intrinsics());
  const FloorPlane seen = estimate_floor_plane(f);
  EXPECT_FALSE(seen.valid);
  EXPECT_FALSE(seen.note.empty());
  Frame bad = f;
  bad.width = 7;
  EXPECT_FALSE(estimate_floor_plane(bad).valid);
  EXPECT_EQ(estimate_floor_plane(bad).note, "frame cloud does not match width x height");
}

TEST(DetectionPoints, KeepsTheBoxOnTheFloorAndNotTheFloorOrWallBehind) {
  const Frame f = render(corridor(9.0, false, false), kCamera, small_intrinsics());
  const Detection d = detection_of(f, kBoxA, "box", 4);
  const FloorPlane floor = estimate_floor_plane(f);
  ASSERT_TRUE(floor.valid);
  const auto r = detection_points(f, d, DetectionPointsParams{}, &floor);
  ASSERT_TRUE(r.found) << r.note;
  EXPECT_GE(precision(f, r.indices, kBoxA), 0.98);
  EXPECT_GE(recall(f, r.indices, kBoxA, d), 0.80);
  EXPECT_GT(r.floor_points, 0u);
  // What was missed is the bottom band set aside with the floor (floor_margin) and the top and
  // side faces, seen at grazing angles so sparsely that they fall apart into small clusters:
  // the front face (x = 3.0 m) is complete above the band.
  const std::set<std::size_t> got(r.indices.begin(), r.indices.end());
  for (std::size_t i : pixels_of(f, kBoxA)) {
    if (got.count(i)) continue;
    const Eigen::Vector3d p = f.T_map_camera * f.cloud_camera.xyz[i].cast<double>();
    EXPECT_TRUE(p.z() < DetectionPointsParams{}.floor_margin + 0.01 || p.x() > 3.001)
        << "pixel " << i << " at " << p.transpose();
  }
  // The centroid is the mean of the kept points (brute force).
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i : r.indices) sum += f.cloud_camera.xyz[i].cast<double>();
  const Eigen::Vector3f mean = (sum / static_cast<double>(r.indices.size())).cast<float>();
  EXPECT_LT((mean - r.centroid_camera).norm(), 1e-5f);
}

TEST(DetectionPoints, WithoutTheFloorPlaneTheResidentBoxMergesWithTheFloor) {
  // Why the floor is set aside: the paper's clustering alone joins a resting box to the floor.
  const Frame f = render(corridor(9.0, false, false), kCamera, small_intrinsics());
  const Detection d = detection_of(f, kBoxA, "box", 4);
  const auto r = detection_points(f, d, DetectionPointsParams{}, nullptr);
  ASSERT_TRUE(r.found) << r.note;
  EXPECT_EQ(r.floor_points, 0u);
  EXPECT_LT(precision(f, r.indices, kBoxA), 0.98);
}

TEST(DetectionPoints, KeepsAThinPersonAndNotTheLargerWallAroundThem) {
  // A person 1.5 m ahead against the end of a short corridor: the box holds more wall than person.
  std::vector<SceneBox> s = {{{-2, -1.2, -0.1}, {14, 1.2, 0.0}, kFloor},
                             {{3.0, -3, 0}, {3.2, 3, 3}, kEnd},
                             {{1.5, -0.15, 0.0}, {1.8, 0.15, 1.75}, kPerson}};
  const Frame f = render(s, kCamera, small_intrinsics());
  Detection d = detection_of(f, kPerson, "person", 0);
  d.x_min -= 25;  // a loose box: wide margins of wall on both sides
  d.x_max += 25;
  const FloorPlane floor = estimate_floor_plane(f);
  const auto r = detection_points(f, d, DetectionPointsParams{}, &floor);
  ASSERT_TRUE(r.found) << r.note;
  std::size_t wall_in_box = 0;
  for (std::size_t i : pixels_of(f, kEnd)) {
    const int u = static_cast<int>(i % static_cast<std::size_t>(f.width));
    const int v = static_cast<int>(i / static_cast<std::size_t>(f.width));
    wall_in_box += u >= d.x_min && u <= d.x_max && v >= d.y_min && v <= d.y_max;
  }
  ASSERT_GT(wall_in_box, pixels_of(f, kPerson).size()) << "the test needs more wall than person";
  EXPECT_GE(precision(f, r.indices, kPerson), 0.98);
  EXPECT_GE(recall(f, r.indices, kPerson, d), 0.85);
  EXPECT_GE(r.clusters, 2u);
}

TEST(DetectionPoints, ABoxCoveringTheWholeFrameIsClippedAndKeepsOnlyTheCentralObject) {
  std::vector<SceneBox> s = {{{4.0, -3, -3}, {4.2, 3, 3}, kEnd},
                             {{2.0, -0.3, 0.5}, {2.4, 0.3, 1.1}, kCarried}};
  const Frame f = render(s, kCamera, small_intrinsics());
  Detection d;
  d.class_name = "box";
  d.score = 0.9;
  d.x_min = -50;
  d.y_min = -50;
  d.x_max = f.width + 50;
  d.y_max = f.height + 50;
  const auto r = detection_points(f, d, DetectionPointsParams{}, nullptr);
  ASSERT_TRUE(r.found) << r.note;
  EXPECT_TRUE(r.clipped);
  EXPECT_NE(r.note.find("clipped"), std::string::npos);
  EXPECT_LT(r.indices.size(), pixels_of(f, kEnd).size() + pixels_of(f, kCarried).size());
  EXPECT_GE(precision(f, r.indices, kCarried), 0.98);
  EXPECT_EQ(r.indices.size(), pixels_of(f, kCarried).size());
}

TEST(DetectionPoints, BadBoxesAndEmptyBoxesAreReportedNotThrown) {
  const Frame f = render(corridor(4.0), kCamera, small_intrinsics());
  const DetectionPointsParams p;
  Detection outside = detection_of(f, kBoxA, "box");
  outside.x_min = f.width + 5;
  outside.x_max = f.width + 20;
  auto r = detection_points(f, outside, p);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.note, "box outside the image");

  Detection inverted = detection_of(f, kBoxA, "box");
  std::swap(inverted.x_min, inverted.x_max);
  r = detection_points(f, inverted, p);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.note, "inverted box");

  Detection weak = detection_of(f, kBoxA, "box", 2, 0.1);
  r = detection_points(f, weak, p);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.note, "score below min_score");

  // A box over pixels with no return (the frame's returns removed there).
  Frame holes = f;
  const Detection d = detection_of(f, kBoxA, "box");
  for (int v = d.y_min; v <= d.y_max; ++v)
    for (int u = d.x_min; u <= d.x_max; ++u)
      holes.cloud_camera.xyz[static_cast<std::size_t>(v * f.width + u)].setConstant(NAN);
  r = detection_points(holes, d, p);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.note, "no points in the box");
  EXPECT_EQ(r.box_points, 0u);

  Frame bad = f;
  bad.cloud_camera.xyz.pop_back();
  r = detection_points(bad, d, p);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.note, "frame cloud does not match width x height");
}

}  // namespace
