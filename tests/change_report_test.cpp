// Change report (seeds/002): a synthetic room before and after objects are introduced, moved
// and removed; every introduced object is found at its true place, moved ones are told apart,
// removed ones are ignored, pick-up probabilities come from the model, and every navigation goal
// is checked by brute force against the obstacle points (clear of the robot's radius) and the
// object (at the stand-off distance, facing it).

#include "core/change_report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace metaroom;

void add_box(PointCloud& c, Eigen::Vector3d lo, Eigen::Vector3d hi, double step,
             std::mt19937_64& rng, std::uint32_t rgb = 0x808080) {
  std::normal_distribution<float> noise(0.0f, 0.002f);
  auto add = [&](double x, double y, double z) {
    c.xyz.emplace_back(static_cast<float>(x) + noise(rng), static_cast<float>(y) + noise(rng),
                       static_cast<float>(z) + noise(rng));
    c.rgb.push_back(rgb);
  };
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += step)
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += step) add(x, y, hi.z());
  for (double z = lo.z(); z <= hi.z() + 1e-9; z += step) {
    for (double x = lo.x(); x <= hi.x() + 1e-9; x += step) {
      add(x, lo.y(), z);
      add(x, hi.y(), z);
    }
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += step) {
      add(lo.x(), y, z);
      add(hi.x(), y, z);
    }
  }
}

// A 6 x 5 m room (floor z = 0, walls 2.4 m) with a table, sampled every 3 cm.
PointCloud room(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  PointCloud c;
  std::normal_distribution<float> noise(0.0f, 0.002f);
  for (double x = 0.0; x <= 6.0; x += 0.03)
    for (double y = 0.0; y <= 5.0; y += 0.03) {
      c.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), noise(rng));
      c.rgb.push_back(0x404040);
    }
  for (double z = 0.0; z <= 2.4; z += 0.03) {
    for (double x = 0.0; x <= 6.0; x += 0.03) {
      c.xyz.emplace_back(static_cast<float>(x), 0.0f, static_cast<float>(z));
      c.xyz.emplace_back(static_cast<float>(x), 5.0f, static_cast<float>(z));
    }
    for (double y = 0.0; y <= 5.0; y += 0.03) {
      c.xyz.emplace_back(0.0f, static_cast<float>(y), static_cast<float>(z));
      c.xyz.emplace_back(6.0f, static_cast<float>(y), static_cast<float>(z));
    }
  }
  c.rgb.resize(c.xyz.size(), 0xe0e0e0);
  c.sensor_origin = Eigen::Vector3f(3.0f, 2.5f, 1.2f);
  add_box(c, {4.0, 3.5, 0.0}, {5.5, 4.3, 0.75}, 0.03, rng);  // table
  return c;
}

struct Placed {
  Eigen::Vector3d lo, hi;
  Eigen::Vector3d centre() const { return 0.5 * (lo + hi); }
};

double footprint_distance(const Placed& o, const Eigen::Vector2d& p) {
  const double dx = std::max({o.lo.x() - p.x(), 0.0, p.x() - o.hi.x()});
  const double dy = std::max({o.lo.y() - p.y(), 0.0, p.y() - o.hi.y()});
  return std::hypot(dx, dy);
}

ChangeReportParams test_params() {
  ChangeReportParams p;
  p.angular_bin = 0.0175;  // 1 degree: the synthetic room is sampled every 3 cm
  p.min_seen_free = 0.3;   // synthetic boxes also have the back faces no sensor could see
  // The paper's 400 points: the synthetic scenes are sampled at 1-3 cm like its laser scans, so
  // their noise patches (wall seams, box corners) reach the 50 points of the RGB-D default.
  p.min_points = 400;
  return p;
}

PickupModel small_things_model() {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> small(0.05, 0.3), large(0.45, 1.2);
  std::vector<PickupSample> s;
  for (int i = 0; i < 30; ++i) {
    auto& d = i % 2 ? large : small;
    s.push_back({box_features(Eigen::Vector3d(d(rng), d(rng), d(rng))), i % 2 == 0});
  }
  return train_pickup(s, PickupParams{}, false, 1).model;
}

TEST(ChangeReport, FindsIntroducedAndMovedObjectsWithCollisionFreeGoals) {
  std::mt19937_64 rng(1);
  PointCloud before = room(1), after = room(2);
  const Placed chair_before{{1.0, 1.0, 0.0}, {1.5, 1.5, 0.9}};
  const Placed chair_after{{2.2, 1.2, 0.0}, {2.7, 1.7, 0.9}};  // moved 1.2 m
  const Placed gone{{4.8, 1.0, 0.0}, {5.3, 1.4, 0.5}};         // removed: ignored
  const std::vector<Placed> introduced = {
      {{1.0, 3.8, 0.0}, {1.2, 3.95, 0.25}},   // carton
      {{3.0, 3.0, 0.0}, {3.35, 3.3, 0.4}},    // backpack
      {{0.15, 4.5, 0.0}, {0.4, 4.8, 0.3}},    // bin in a corner (goal must avoid the walls)
      {{4.3, 3.7, 0.75}, {4.5, 3.85, 0.95}},  // box on the table
  };
  add_box(before, chair_before.lo, chair_before.hi, 0.01, rng, 0xa02020);
  add_box(before, gone.lo, gone.hi, 0.01, rng);
  add_box(after, chair_after.lo, chair_after.hi, 0.01, rng, 0xa02020);
  for (const auto& o : introduced) add_box(after, o.lo, o.hi, 0.01, rng);

  const PickupModel model = small_things_model();
  ChangeReportInput in;
  in.before = &before;
  in.after = &after;
  in.metaroom = &before;
  in.robot_xy = {3.0, 2.0};
  in.model = &model;
  const ChangeReportParams params = test_params();
  const ChangeReport r = change_report(in, params);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.objects.size(), introduced.size() + 1);
  EXPECT_EQ(r.removed_clusters, 2u);  // the chair's old place and the removed object

  std::vector<Placed> truth = introduced;
  truth.push_back(chair_after);
  for (const Placed& t : truth) {
    const ChangedObject* found = nullptr;
    for (const auto& o : r.objects)
      if ((o.centroid - t.centre()).head<2>().norm() < 0.1) found = &o;
    ASSERT_NE(found, nullptr) << "object at " << t.centre().transpose() << " not reported";
    const bool is_chair = &t == &truth.back();
    EXPECT_EQ(found->moved, is_chair);
    if (is_chair) {
      EXPECT_LT((found->moved_from - chair_before.centre()).head<2>().norm(), 0.1);
    }
    EXPECT_EQ(found->pickup, !is_chair) << t.centre().transpose();
    EXPECT_GE(found->points, static_cast<std::size_t>(params.min_points));

    // The goal: found, at the stand-off from the box edge, facing the object, and no obstacle
    // point (meta-room or after) within the robot's radius in its height band.
    const NavigationGoal& g = found->goal;
    ASSERT_TRUE(g.found) << g.failure;
    EXPECT_NEAR(footprint_distance(t, g.position), g.standoff, 0.06);
    const Eigen::Vector2d to_object = t.centre().head<2>() - g.position;
    EXPECT_NEAR(std::remainder(std::atan2(to_object.y(), to_object.x()) - g.yaw, 2 * M_PI), 0.0,
                0.05);
    for (const PointCloud* c : {&before, &after}) {
      for (const auto& p : c->xyz) {
        if (p.z() <= params.obstacle_min_height || p.z() >= params.obstacle_max_height) continue;
        ASSERT_GT((p.head<2>().cast<double>() - g.position).norm(), params.robot_radius)
            << "goal " << g.position.transpose() << " collides with " << p.transpose();
      }
    }
    EXPECT_GT(g.position.x(), 0.0);
    EXPECT_LT(g.position.x(), 6.0);
    EXPECT_GT(g.position.y(), 0.0);
    EXPECT_LT(g.position.y(), 5.0);
  }
  EXPECT_EQ(r.goals_found, r.objects.size());
}

TEST(ChangeReport, SmallClustersAreNoise) {
  std::mt19937_64 rng(2);
  PointCloud before = room(1), after = room(2);
  add_box(after, {2.0, 2.0, 0.0}, {2.06, 2.06, 0.05}, 0.01, rng);  // under 400 points
  ChangeReportInput in;
  in.before = &before;
  in.after = &after;
  in.robot_xy = {3.0, 2.5};
  const ChangeReport r = change_report(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.objects.empty());
  EXPECT_GE(r.clusters_too_small, 1u);
  ChangeReportParams loose = test_params();
  loose.min_points = 20;
  const ChangeReport r2 = change_report(in, loose);
  ASSERT_EQ(r2.objects.size(), 1u);
  EXPECT_EQ(r2.objects[0].pickup_probability, 0.5);  // no model: undecided
  EXPECT_FALSE(r2.objects[0].pickup);
}

TEST(ChangeReport, WhatTheBeforeScanNeverSawIsNoChange) {
  // The before scan lacks a patch of wall (it looked elsewhere); the after scan has it. The patch
  // is in after (-) before, but no ray of the before scan passed through it: not a change. An
  // object standing where the before scan saw the floor is one.
  std::mt19937_64 rng(6);
  PointCloud full = room(1), after = room(2);
  PointCloud before;
  before.sensor_origin = full.sensor_origin;
  for (std::size_t i = 0; i < full.size(); ++i) {
    const auto& p = full.xyz[i];
    if (!(p.x() < 0.01f && p.y() > 1.0f && p.y() < 2.5f)) before.push_from(full, i);
  }
  add_box(after, {4.0, 1.0, 0.0}, {4.3, 1.3, 0.4}, 0.01, rng);
  add_box(after, {0.0, 1.0, 0.0}, {0.01, 2.5, 2.0}, 0.01, rng);  // the wall patch, seen densely
  ChangeReportInput in;
  in.before = &before;
  in.after = &after;
  in.robot_xy = {3.0, 2.5};
  const ChangeReport r = change_report(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_NEAR(r.objects[0].centroid.x(), 4.15, 0.05);
  EXPECT_GE(r.clusters_unseen_before, 1u);
  ChangeReportParams no_check = test_params();
  no_check.angular_bin = 0.0;  // without the evidence check the wall patch is "new"
  EXPECT_EQ(change_report(in, no_check).objects.size(), 2u);
}

TEST(ChangeReport, AnEnclosedObjectHasNoGoalAndSaysWhy) {
  // A cell of walls 0.6 m around the object: no pose at the stand-off is free.
  OccupancyGrid g;
  g.resolution = 0.05;
  g.width = g.height = 100;
  g.cells.assign(100 * 100, OccupancyGrid::free);
  g.top.assign(100 * 100, -1.0f);
  for (int i = 38; i <= 62; ++i) {
    for (int k : {38 * 100 + i, 62 * 100 + i, i * 100 + 38, i * 100 + 62}) {
      g.cells[static_cast<std::size_t>(k)] = OccupancyGrid::occupied;
      g.top[static_cast<std::size_t>(k)] = 2.0f;
    }
  }
  ObjectBox box;
  box.centre = {2.5, 2.5, 0.2};
  box.sides = {0.2, 0.2, 0.4};
  const NavigationGoal goal = plan_goal(g, box, {0.5, 0.5}, ChangeReportParams{});
  EXPECT_FALSE(goal.found);
  EXPECT_NE(goal.failure.find("no reachable"), std::string::npos) << goal.failure;
  // Opening the wall on one side makes a goal reachable through the gap.
  for (int i = 44; i <= 56; ++i) g.cells[i * 100 + 38] = OccupancyGrid::free;
  const NavigationGoal open = plan_goal(g, box, {0.5, 0.5}, ChangeReportParams{});
  ASSERT_TRUE(open.found) << open.failure;
  EXPECT_LT(open.position.x(), 2.5);
  EXPECT_GT(open.path_length, 2.0);
}

TEST(ChangeReport, BadInputIsReportedNotThrown) {
  ChangeReportInput in;
  EXPECT_NE(change_report(in, ChangeReportParams{}).failure.find("both"), std::string::npos);
  PointCloud a = room(1), b = room(2);
  b.rgb.pop_back();
  in.before = &a;
  in.after = &b;
  EXPECT_NE(change_report(in, ChangeReportParams{}).failure.find("channels"), std::string::npos);
  b = room(2);
  in.floor_z = std::nan("");
  EXPECT_NE(change_report(in, ChangeReportParams{}).failure.find("finite"), std::string::npos);
  in.floor_z = 0.0;
  ChangeReportParams bad;
  bad.difference_distance = -1.0;
  const ChangeReport r = change_report(in, bad);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("difference"), std::string::npos) << r.failure;
}

}  // namespace
