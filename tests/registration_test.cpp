#include "core/registration.hpp"
#include "synthetic_room.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

namespace metaroom {
namespace {

using testing::RoomSpec;
using testing::sample_room;

Eigen::Isometry3d pose(double x, double y, double z, double yaw, double roll = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

struct Errors {
  double translation, rotation;
};
Errors errors(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return {d.translation().norm(), Eigen::AngleAxisd(d.linear()).angle()};
}

// The synthetic room sampled twice (different noise), the second seen from a displaced pose.
struct DisplacedRoom {
  PointCloud target, source;
  Eigen::Isometry3d T_target_source;
};
DisplacedRoom displaced_room() {
  RoomSpec spec;
  DisplacedRoom r;
  r.target = sample_room(spec, 2000.0, 0.003, 11);
  r.T_target_source = pose(0.15, -0.1, 0.02, 0.08, 0.01);
  r.source = transformed(sample_room(spec, 2000.0, 0.003, 12), r.T_target_source.inverse());
  return r;
}

class RegistrationMethods : public ::testing::TestWithParam<const char*> {};

TEST_P(RegistrationMethods, RecoversAKnownTransformOfASyntheticRoom) {
  const DisplacedRoom room = displaced_room();
  const PointCloud& target = room.target;
  const PointCloud& source = room.source;
  const Eigen::Isometry3d& T_target_source = room.T_target_source;
  RegistrationParams p;
  p.method = GetParam();
  const RegistrationResult r = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(r.converged) << r.failure;
  EXPECT_TRUE(r.failure.empty());
  const Errors e = errors(T_target_source, r.T_target_source);
  EXPECT_LT(e.translation, 0.02) << p.method;
  EXPECT_LT(e.rotation, 0.01) << p.method;
  EXPECT_LT(r.fitness, p.max_fitness);
  EXPECT_GT(r.inlier_fraction, 0.8);
  EXPECT_GT(r.iterations, 0);
  std::cout << p.method << ": " << r.seconds << " s, " << r.iterations << " iterations, fitness "
            << r.fitness << ", inliers " << r.inlier_fraction << ", error " << e.translation
            << " m " << e.rotation << " rad\n";
  EXPECT_NEAR(r.correction_translation, T_target_source.translation().norm(), 0.03);
}

TEST_P(RegistrationMethods, ReportsGarbageInputAsFailureWithoutThrowing) {
  RegistrationParams p;
  p.method = GetParam();
  RoomSpec spec;
  const PointCloud room = sample_room(spec, 500.0, 0.003, 13);
  // Empty source, empty target.
  RegistrationResult r = register_clouds(PointCloud{}, room, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.failure.find("source has too few points"), std::string::npos) << r.failure;
  r = register_clouds(room, PointCloud{}, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.failure.find("target has too few points"), std::string::npos) << r.failure;
  // All points NaN.
  PointCloud nans = room;
  for (auto& q : nans.xyz) q.setConstant(std::numeric_limits<float>::quiet_NaN());
  r = register_clouds(nans, room, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.failure.empty());
  // Non-finite guess.
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  r = register_clouds(room, room, bad, p);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.failure.find("not finite"), std::string::npos) << r.failure;
  // Random noise against a room: whatever the method reports, it is not a plausible fit.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-20.f, 20.f);
  PointCloud noise;
  for (int i = 0; i < 3000; ++i) noise.xyz.emplace_back(u(rng), u(rng), u(rng));
  r = register_clouds(noise, room, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.failure.empty());
  EXPECT_TRUE(r.T_target_source.matrix().allFinite());
}

TEST_P(RegistrationMethods, RejectsAGuessTooFarToCorrectPlausibly) {
  RoomSpec spec;
  const PointCloud target = sample_room(spec, 1000.0, 0.003, 14);
  // The truth is 1.2 m and 0.6 rad from the guess: beyond max_translation/max_rotation, so
  // even if the method found it, the correction is implausible for a localized robot.
  const Eigen::Isometry3d T_target_source = pose(1.2, 0.0, 0.0, 0.6);
  const PointCloud source = transformed(target, T_target_source.inverse());
  RegistrationParams p;
  p.method = GetParam();
  const RegistrationResult r = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged) << "fitness " << r.fitness << " inliers " << r.inlier_fraction
                            << " correction " << r.correction_translation << " m "
                            << r.correction_rotation << " rad";
  EXPECT_FALSE(r.failure.empty());
}

TEST_P(RegistrationMethods, DegenerateGeometryGivesAFiniteResultInsteadOfAborting) {
  // One exactly flat wall (noise-free, as a simulated frame): sliding along it is unconstrained,
  // so point-to-plane's 6x6 system is singular (PCL solved it to NaN and then aborted in a
  // kd-tree assert before the guard).
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  PointCloud wall;
  for (int i = 0; i < 20000; ++i) wall.xyz.emplace_back(2.f, u(rng), 1.f + u(rng) * 0.5f);
  const PointCloud source = transformed(wall, pose(0.05, 0.1, 0.0, 0.02));
  RegistrationParams p;
  p.method = GetParam();
  const RegistrationResult r = register_clouds(source, wall, Eigen::Isometry3d::Identity(), p);
  EXPECT_TRUE(r.T_target_source.matrix().allFinite());
  EXPECT_TRUE(std::isfinite(r.fitness));
}

TEST_P(RegistrationMethods, APoorFitIsRetriedFromShiftedGuessesAndStillFindsTheTruth) {
  RoomSpec spec;
  const PointCloud target = sample_room(spec, 1000.0, 0.003, 16);
  const Eigen::Isometry3d T_target_source = pose(0.12, -0.05, 0.0, 0.03);
  const PointCloud source =
      transformed(sample_room(spec, 1000.0, 0.003, 17), T_target_source.inverse());
  RegistrationParams p;
  p.method = GetParam();
  p.retry_fitness = 0.0;  // off: one run from the guess
  const RegistrationResult once = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  EXPECT_EQ(once.retries, 0);
  EXPECT_FALSE(once.retry_used);
  p.retry_fitness = 1e-12;  // every fit is "poor": all four shifted starts run
  const RegistrationResult r = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(r.converged) << r.failure;
  EXPECT_EQ(r.retries, 4);
  const Errors e = errors(T_target_source, r.T_target_source);
  EXPECT_LT(e.translation, 0.02) << p.method;
  EXPECT_LT(e.rotation, 0.01) << p.method;
  // The kept result fits at least as well as the single run's (the selection never keeps a
  // worse start), up to the inlier set changing by a point or two.
  EXPECT_GE(r.inlier_fraction, once.inlier_fraction - 0.01);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, RegistrationMethods,
                         ::testing::Values("ndt", "gicp", "icp_plane"));

// NDT scores points against 0.5 m cells and stops where its step gets small, a few mm short of
// the planes' own fit (BENCHMARKS.md issue 4, session 12 (cons)); the point-to-plane polish
// from its result must land closer to the truth, and is reported.
TEST(Registration, APointToPlanePolishTakesNdtFromWhereItStoppedCloserToTheTruth) {
  const DisplacedRoom room = displaced_room();
  const PointCloud& target = room.target;
  const PointCloud& source = room.source;
  const Eigen::Isometry3d& T_target_source = room.T_target_source;
  RegistrationParams p;  // NDT, stopping where a step moves under 1 cm (the reference's
  p.epsilon = 0.01;      // epsilon), so that it stops short as it does in some random orders
  p.refine_correspondence = 0.0;  // NDT alone first (the polish is on by default)
  const RegistrationResult ndt = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(ndt.converged) << ndt.failure;
  EXPECT_FALSE(ndt.refined);
  p.refine_correspondence = 0.05;
  p.refine_min_correction = 0.0;  // every polish kept
  const RegistrationResult r = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(r.converged) << r.failure;
  EXPECT_TRUE(r.refined);
  EXPECT_FALSE(r.retry_used);
  const Errors before = errors(T_target_source, ndt.T_target_source);
  const Errors after = errors(T_target_source, r.T_target_source);
  std::cout << "NDT " << 1000 * before.translation << " mm " << 1000 * before.rotation
            << " mrad; polished " << 1000 * after.translation << " mm " << 1000 * after.rotation
            << " mrad\n";
  EXPECT_GT(before.translation, 0.002);  // the case: NDT alone stops short (2.5 mm, 1.9 mrad)
  EXPECT_GT(before.rotation, 0.001);
  EXPECT_LT(after.translation, 0.001);  // polished: 0.6 mm, 0.24 mrad
  EXPECT_LT(after.rotation, 0.0005);
}

// The polish is kept only when it moves the result at least refine_min_correction (1 cm, the
// difference threshold): a NDT result 2.5 mm short stays as it is, one a few cm short is taken
// onto the truth.
TEST(Registration, OnlyAPolishThatMovesTheResultAtLeastTheMinimumCorrectionIsKept) {
  const DisplacedRoom room = displaced_room();
  const PointCloud& target = room.target;
  const PointCloud& source = room.source;
  const Eigen::Isometry3d& T_target_source = room.T_target_source;
  RegistrationParams p;
  p.epsilon = 0.01;               // NDT stops 2.5 mm short (the test above)
  p.refine_correspondence = 0.0;  // NDT alone first (the polish is on by default)
  const RegistrationResult ndt = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(ndt.converged) << ndt.failure;
  p.refine_correspondence = 0.05;  // refine_min_correction at its default, 1 cm
  const RegistrationResult small =
      register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(small.converged) << small.failure;
  EXPECT_FALSE(small.refined);
  EXPECT_GT(small.refine_translation, 0.001);  // it ran, and moved under 1 cm
  EXPECT_LT(small.refine_translation, p.refine_min_correction);
  EXPECT_TRUE(small.T_target_source.isApprox(ndt.T_target_source));

  p.epsilon = 0.05;  // NDT stops after a long first step, centimetres short
  p.refine_correspondence = 0.0;
  const RegistrationResult slip = register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(slip.converged) << slip.failure;
  p.refine_correspondence = 0.05;
  const RegistrationResult fixed =
      register_clouds(source, target, Eigen::Isometry3d::Identity(), p);
  ASSERT_TRUE(fixed.converged) << fixed.failure;
  const Errors before = errors(T_target_source, slip.T_target_source);
  const Errors after = errors(T_target_source, fixed.T_target_source);
  std::cout << "NDT " << 1000 * before.translation << " mm; polish moved "
            << 1000 * fixed.refine_translation << " mm, error " << 1000 * after.translation
            << " mm\n";
  EXPECT_GT(before.translation, 0.01);
  EXPECT_TRUE(fixed.refined);
  EXPECT_LT(after.translation, 0.002);
}

// refine_point_to_plane (the shell polish of update_metaroom): from a start a few mm off, as
// NDT leaves some random-order updates (office-week seed 2: 5-8 mm), onto the truth.
TEST(Registration, RefinePointToPlaneTakesAStartAFewMillimetresOffOntoTheTruth) {
  const DisplacedRoom room = displaced_room();
  RegistrationParams p;
  const Eigen::Isometry3d start = room.T_target_source * pose(0.006, -0.003, 0.002, 0.002);
  const RegistrationResult r = refine_point_to_plane(room.source, room.target, {}, start, p);
  ASSERT_TRUE(r.converged) << r.failure;
  EXPECT_TRUE(r.refined);
  const Errors before = errors(room.T_target_source, start);
  const Errors after = errors(room.T_target_source, r.T_target_source);
  EXPECT_GT(before.translation, 0.006);
  EXPECT_LT(after.translation, 0.001);
  EXPECT_LT(after.rotation, 0.0005);
  EXPECT_NEAR(r.refine_translation, (start.inverse() * r.T_target_source).translation().norm(),
              1e-9);
}

// The same with the target's normals given: its shell alone (the room box's structure points),
// each with its face's normal, as update_metaroom passes the bounds' planes.
TEST(Registration, RefinePointToPlaneWithTheShellsPlaneNormalsTakesTheStartOntoTheTruth) {
  const DisplacedRoom room = displaced_room();
  const RoomSpec spec;
  PointCloud shell;
  std::vector<Eigen::Vector3f> normals;
  for (std::size_t i = 0; i < room.target.size(); ++i) {
    if (room.target.label[i] != testing::kStructure) continue;
    const Eigen::Vector3d x = room.target.xyz[i].cast<double>();
    // The nearest face of the box [min, max] and its inward normal.
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      for (const bool high : {false, true}) {
        const double d = std::abs(x[a] - (high ? spec.max[a] : spec.min[a]));
        if (d < best) {
          best = d;
          n = Eigen::Vector3d::Unit(a) * (high ? -1.0 : 1.0);
        }
      }
    if (best > 0.05) continue;  // the wall beyond the door
    shell.xyz.push_back(room.target.xyz[i]);
    normals.push_back(n.cast<float>());
  }
  ASSERT_GT(shell.size(), 10000u);
  RegistrationParams p;
  const Eigen::Isometry3d start = room.T_target_source * pose(0.006, -0.003, 0.002, 0.002);
  const RegistrationResult r = refine_point_to_plane(room.source, shell, normals, start, p);
  ASSERT_TRUE(r.converged) << r.failure;
  const Errors after = errors(room.T_target_source, r.T_target_source);
  EXPECT_LT(after.translation, 0.001);
  EXPECT_LT(after.rotation, 0.0005);
  EXPECT_EQ(r.target_points, shell.size());
  // A point or a normal that is not finite is left out, not passed to PCL's kd-tree.
  PointCloud damaged = shell;
  std::vector<Eigen::Vector3f> damaged_normals = normals;
  damaged.xyz[0].x() = std::numeric_limits<float>::quiet_NaN();
  damaged_normals[1].z() = std::numeric_limits<float>::infinity();
  const RegistrationResult nan_in =
      refine_point_to_plane(room.source, damaged, damaged_normals, start, p);
  ASSERT_TRUE(nan_in.converged) << nan_in.failure;
  EXPECT_LT(errors(room.T_target_source, nan_in.T_target_source).translation, 0.001);
  // Normals that do not match the points are refused, and the start is kept.
  normals.pop_back();
  const RegistrationResult bad = refine_point_to_plane(room.source, shell, normals, start, p);
  EXPECT_FALSE(bad.converged);
  EXPECT_NE(bad.failure.find("normals"), std::string::npos) << bad.failure;
  EXPECT_TRUE(bad.T_target_source.isApprox(start));
}

TEST(Registration, RefinePointToPlaneReportsBadInputAndKeepsTheStart) {
  const DisplacedRoom room = displaced_room();
  const Eigen::Isometry3d start = room.T_target_source * pose(0.006, 0.0, 0.0, 0.0);
  RegistrationParams p;
  const RegistrationResult empty = refine_point_to_plane(PointCloud{}, room.target, {}, start, p);
  EXPECT_FALSE(empty.converged);
  EXPECT_NE(empty.failure.find("too few points"), std::string::npos) << empty.failure;
  EXPECT_TRUE(empty.T_target_source.isApprox(start));
  Eigen::Isometry3d nan = start;
  nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
  const RegistrationResult bad = refine_point_to_plane(room.source, room.target, {}, nan, p);
  EXPECT_FALSE(bad.converged);
  EXPECT_FALSE(bad.failure.empty());
  p.refine_correspondence = 0.0;
  const RegistrationResult off = refine_point_to_plane(room.source, room.target, {}, start, p);
  EXPECT_FALSE(off.converged);
  EXPECT_TRUE(off.T_target_source.isApprox(start));
}

TEST(Registration, ReportsAnUnknownMethod) {
  RegistrationParams p;
  p.method = "magic";
  RoomSpec spec;
  const PointCloud room = sample_room(spec, 300.0, 0.003, 15);
  const RegistrationResult r = register_clouds(room, room, Eigen::Isometry3d::Identity(), p);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.failure.find("unknown registration method"), std::string::npos);
}

}  // namespace
}  // namespace metaroom
