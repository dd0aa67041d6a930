// The semi-dynamic selection over a whole sweep (core/sweep_semantics.hpp) on ray-cast frames
// whose every pixel knows its object: people and boxes leave the map sweep, walls stay, and what
// two frames saw of the same person is one object in the map frame.

#include "core/sweep_semantics.hpp"

#include "tests/semidyn_scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace metaroom;
using namespace metaroom::testing;

/// Two frames of the corridor (a person at x = 2.5 carrying a box), 0.15 rad apart.
Sweep corridor_sweep(bool with_detections) {
  const std::vector<SceneBox> scene = corridor(2.5);
  Sweep s;
  s.robot = "r";
  s.room = "corridor";
  s.sweep_id = "s1";
  for (double yaw : {0.0, -0.15}) {
    Frame f = render(scene, camera_looking_along_x({0.0, 0.0, 1.2}, yaw), small_intrinsics());
    if (with_detections) {
      f.detections.push_back(detection_of(f, kPerson, "person"));
      f.detections.push_back(detection_of(f, kCarried, "box"));
      f.detections.push_back(detection_of(f, kBoxA, "box"));
    }
    s.frames.push_back(std::move(f));
  }
  return s;
}

/// Share of the finite pixels of `label` in the input that are still finite in the map sweep.
double kept_share(const Sweep& in, const Sweep& map, std::uint32_t label) {
  std::size_t total = 0, kept = 0;
  for (std::size_t f = 0; f < in.frames.size(); ++f)
    for (std::size_t i : pixels_of(in.frames[f], label)) {
      ++total;
      kept += map.frames[f].cloud_camera.xyz[i].allFinite();
    }
  return total ? static_cast<double>(kept) / static_cast<double>(total) : 1.0;
}

TEST(SweepSemantics, ASweepWithoutDetectionsIsLeftAsItIs) {
  const Sweep s = corridor_sweep(false);
  const SweepSemanticsResult r = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  EXPECT_FALSE(r.used);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.frames_with_detections, 0u);
  EXPECT_EQ(kept_share(s, r.map_sweep, kWallLeft), 1.0);
  EXPECT_EQ(kept_share(s, r.map_sweep, kPerson), 1.0);
}

TEST(SweepSemantics, PeopleAndBoxesLeaveTheMapAndTheWallsStay) {
  const Sweep s = corridor_sweep(true);
  const SweepSemanticsResult r = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  ASSERT_TRUE(r.used);
  EXPECT_EQ(r.frames_with_detections, 2u);
  EXPECT_GT(r.removed_points, 0u);
  EXPECT_LT(kept_share(s, r.map_sweep, kPerson), 0.1);
  EXPECT_LT(kept_share(s, r.map_sweep, kBoxA), 0.1);
  EXPECT_GT(kept_share(s, r.map_sweep, kWallLeft), 0.99);
  EXPECT_GT(kept_share(s, r.map_sweep, kWallRight), 0.99);
  EXPECT_GT(kept_share(s, r.map_sweep, kEnd), 0.99);
}

TEST(SweepSemantics, WhatTwoFramesSawOfOnePersonIsOneObjectInTheMapFrame) {
  const Sweep s = corridor_sweep(true);
  const SweepSemanticsResult r = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  int people = 0;
  for (const DetectedObject& o : r.objects) {
    if (o.kind != "person") continue;
    ++people;
    EXPECT_EQ(o.category, SemanticCategory::dynamic);
    EXPECT_EQ(o.frames, 2u);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : o.cloud.xyz) c += p.cast<double>();
    c /= static_cast<double>(o.cloud.size());
    // The person box spans x [2.5, 2.8], y [-0.45, -0.05]: its seen (front) face is at x = 2.5.
    EXPECT_NEAR(c.x(), 2.5, 0.15);
    EXPECT_NEAR(c.y(), -0.25, 0.15);
  }
  EXPECT_EQ(people, 1);
  // The resting box is an object of class "box" too.
  bool box_a = false;
  for (const DetectedObject& o : r.objects)
    if (o.kind == "box" && !o.carried) box_a = true;
  EXPECT_TRUE(box_a);
}

TEST(SweepSemantics, DetectionsOfUnknownClassesAreIgnoredAndChangeNothing) {
  Sweep s = corridor_sweep(false);
  for (Frame& f : s.frames) f.detections.push_back(detection_of(f, kPerson, "plant"));
  const SweepSemanticsResult r = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  EXPECT_FALSE(r.used);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.ignored_detections, 2u);
  EXPECT_EQ(kept_share(s, r.map_sweep, kPerson), 1.0);
}

}  // namespace
