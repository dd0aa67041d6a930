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

TEST(SweepSemantics, ADetectionOfAnUnknownClassKeepsItsKindAndLeavesTheMapAsItIs) {
  // Box A detected as a "plant", a class no list knows: the map keeps all its pixels, and the
  // object comes back with its class as kind, category unknown, where box A stands.
  Sweep s = corridor_sweep(false);
  for (Frame& f : s.frames) f.detections.push_back(detection_of(f, kBoxA, "plant"));
  const SweepSemanticsResult r = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  EXPECT_FALSE(r.used);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(kept_share(s, r.map_sweep, kBoxA), 1.0);
  ASSERT_EQ(r.unknown_objects.size(), 1u);
  const DetectedObject& plant = r.unknown_objects[0];
  EXPECT_EQ(plant.kind, "plant");
  EXPECT_EQ(plant.category, SemanticCategory::unknown);
  EXPECT_EQ(plant.frames, 2u);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : plant.cloud.xyz) c += p.cast<double>();
  c /= static_cast<double>(plant.cloud.size());
  // Box A spans x [3.0, 3.4], y [0.3, 0.7], z [0, 0.4]; the camera sees its x = 3.0 face.
  EXPECT_NEAR(c.x(), 3.0, 0.15);
  EXPECT_NEAR(c.y(), 0.5, 0.15);
  EXPECT_LT(c.z(), 0.45);
}

TEST(SweepSemantics, AnUnknownClassChangesNeitherTheMapNorTheKnownObjects) {
  // The corridor's person, carried box and box A detected as before, and the person's box once
  // more as a "plant": the map sweep and the known objects are exactly those without the plant,
  // which gets only pixels no known object claimed.
  const Sweep plain = corridor_sweep(true);
  Sweep s = plain;
  for (Frame& f : s.frames) f.detections.push_back(detection_of(f, kPerson, "plant"));
  const SweepSemanticsResult a =
      select_sweep_points(plain, SemanticClasses::defaults(), CoreParams{});
  const SweepSemanticsResult b = select_sweep_points(s, SemanticClasses::defaults(), CoreParams{});
  ASSERT_TRUE(a.used && b.used);
  ASSERT_EQ(a.map_sweep.frames.size(), b.map_sweep.frames.size());
  for (std::size_t f = 0; f < a.map_sweep.frames.size(); ++f) {
    const auto& pa = a.map_sweep.frames[f].cloud_camera.xyz;
    const auto& pb = b.map_sweep.frames[f].cloud_camera.xyz;
    ASSERT_EQ(pa.size(), pb.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < pa.size(); ++i) differ += pa[i].allFinite() != pb[i].allFinite();
    EXPECT_EQ(differ, 0u) << "frame " << f;
  }
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (std::size_t k = 0; k < a.objects.size(); ++k) {
    EXPECT_EQ(a.objects[k].kind, b.objects[k].kind);
    EXPECT_EQ(a.objects[k].cloud.size(), b.objects[k].cloud.size());
  }
  EXPECT_TRUE(a.unknown_objects.empty());
  for (const DetectedObject& o : b.unknown_objects) EXPECT_EQ(o.kind, "plant");
}

}  // namespace
