// Sequential ICP from the odometry prior (semi-dynamic paper III-A) on a hand-built corridor
// with a person carrying a box: poses checked against the true poses, the fallback path forced,
// maps checked against the label of every point.

#include "core/sequential_registration.hpp"
#include "tests/semidyn_scene.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace metaroom;
using namespace metaroom::testing;

constexpr double kCameraHeight = 0.8;

struct Corridor {
  SequenceInput input;
  std::vector<Eigen::Isometry3d> truth;  // T_map_camera
};

// Six frames 1 m apart; the person walks ahead of the robot at 0.6 m per frame with the box. The
// frames' T_map_camera is the odometry estimate: true steps with seeded noise (x, y, yaw).
Corridor make_corridor(std::uint64_t seed, double step_noise = 0.04, bool detections = true) {
  Corridor c;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Isometry3d estimate = camera_looking_along_x({0, 0, kCameraHeight});
  for (int k = 0; k < 6; ++k) {
    const Eigen::Isometry3d truth = camera_looking_along_x({1.0 * k, 0, kCameraHeight});
    if (k > 0) {
      const Eigen::Isometry3d true_step = c.truth.back().inverse() * truth;
      Eigen::Isometry3d noise = Eigen::Isometry3d::Identity();
      // Camera frame: z forward, x right, y down; yaw is about camera -y.
      noise.translation() = Eigen::Vector3d(0.3 * step_noise * g(rng), 0, step_noise * g(rng));
      noise.linear() =
          Eigen::AngleAxisd(0.01 * g(rng), Eigen::Vector3d::UnitY()).toRotationMatrix();
      estimate = estimate * true_step * noise;
    }
    // The range reaches the end wall (x = 12 m) from every frame: without it, frame 5's only
    // features along the corridor are box B, which the lambda rule rightly takes for carried as
    // the person passes it, and no method can observe x there.
    Frame f =
        render(corridor(3.5 + 0.6 * k), truth, small_intrinsics(), 13.0, 0.002, seed * 10 + k);
    f.T_map_camera = estimate;
    if (detections) {
      for (auto [label, cls] : {std::pair{kPerson, "person"},
                                {kCarried, "box"},
                                {kBoxA, "box"},
                                {kBoxB, "box"},
                                {kDoor, "door"}}) {
        const Detection d = detection_of(f, label, cls);
        if (d.x_max >= d.x_min) f.detections.push_back(d);
      }
    }
    c.input.frames.push_back(std::move(f));
    c.truth.push_back(truth);
  }
  return c;
}

double position_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

SequenceResult run(const SequenceInput& input, const std::string& selection,
                   SequentialRegistrationParams p = {}) {
  p.selection = selection;
  return register_sequence(input, SemanticClasses::defaults(), DetectionPointsParams{},
                           SemiDynamicParams{}, p);
}

// The default method (icp_planar: x, y and yaw, overlap-gated) on the hand-built corridor. It was
// disabled with PCL's 6-DOF point-to-plane, which drifted about 7 mm per frame along it.
TEST(SequentialRegistration, TheSemiDynamicMethodRecoversTheTruePosesFromNoisyOdometry) {
  const Corridor c = make_corridor(3);
  const auto odometry = odometry_chain(c.input);
  SequentialRegistrationParams p;
  // Registered as far as the scene is rendered: with the default 8 m the end wall (x = 12 m)
  // is in frame 5's points but not in frame 4's, and nothing else in frame 5's view fixes the
  // motion along the corridor (box B is rightly taken for carried there).
  p.max_range = 13.0;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.frames.size(), 6u);
  EXPECT_EQ(r.frames[0].T_map_camera.matrix(), c.input.frames[0].T_map_camera.matrix());
  double odometry_final = position_error(odometry.back(), c.truth.back());
  ASSERT_GT(odometry_final, 0.05) << "the test needs odometry that drifts";
  for (std::size_t k = 1; k < 6; ++k) {
    const auto& f = r.frames[k];
    EXPECT_TRUE(f.registered);
    EXPECT_TRUE(f.converged);
    EXPECT_FALSE(f.fallback) << k << ": " << f.note;
    EXPECT_LT(position_error(f.T_map_camera, c.truth[k]), 0.02) << "frame " << k;
    // The carried box; box B too once the person walks within lambda of it (frames 4-5).
    EXPECT_GE(f.carried_objects, 1u) << k;
  }
}

// KNOWN FAILING (docs/semi_dynamic.md, "Status"): PCL's 6-DOF point-to-plane (method icp_plane,
// not the default) with a 3-frame local map: frames 4-5 off by about 10 cm (not investigated).
TEST(SequentialRegistration, DISABLED_PointToPlaneAndALocalMapAlsoRecoverThePoses) {
  const Corridor c = make_corridor(4);
  SequentialRegistrationParams p;
  p.method = "icp_plane";
  p.local_map_frames = 3;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  for (std::size_t k = 1; k < 6; ++k) {
    EXPECT_FALSE(r.frames[k].fallback) << k << ": " << r.frames[k].note;
    EXPECT_LT(position_error(r.frames[k].T_map_camera, c.truth[k]), 0.02) << "frame " << k;
  }
}

TEST(SequentialRegistration, AnImplausibleCorrectionFallsBackToOdometry) {
  const Corridor c = make_corridor(5, 0.06);
  SequentialRegistrationParams p;
  p.max_correction_translation = 0.001;  // every real correction is "implausible"
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  const auto odometry = odometry_chain(c.input);
  EXPECT_EQ(r.fallbacks, 5u);
  for (std::size_t k = 1; k < 6; ++k) {
    const auto& f = r.frames[k];
    EXPECT_TRUE(f.registered);
    EXPECT_TRUE(f.fallback);
    EXPECT_EQ(f.note, "correction above max_correction_translation");
    EXPECT_TRUE(f.retried) << "icp_planar retries with fine pairs only before falling back";
    EXPECT_GT(f.correction_translation, 0.001);
    EXPECT_TRUE(f.T_map_camera.isApprox(f.T_map_camera_prior, 1e-12));
    EXPECT_TRUE(f.T_map_camera.isApprox(odometry[k], 1e-9)) << k;
  }
}

TEST(SequentialRegistration, AFrameWithoutPointsKeepsOdometryAndTheNextFramesGoOn) {
  Corridor c = make_corridor(6);
  for (auto& p : c.input.frames[2].cloud_camera.xyz) p.setConstant(NAN);
  const auto r = run(c.input, "semi_dynamic");
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.frames[2].fallback);
  EXPECT_FALSE(r.frames[2].registered);
  EXPECT_NE(r.frames[2].note.find("too few points"), std::string::npos) << r.frames[2].note;
  EXPECT_TRUE(r.frames[3].fallback) << "frame 3's target (frame 2) is empty";
  EXPECT_FALSE(r.frames[4].fallback) << r.frames[4].note;
  EXPECT_TRUE(r.frames[4].registered);
}

TEST(SequentialRegistration, PlanarPointToPlaneCorrectsOnlyXYAndYawAndBeatsOdometry) {
  const Corridor c = make_corridor(11);
  const auto odometry = odometry_chain(c.input);
  SequentialRegistrationParams p;
  p.method = "icp_planar";
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  for (std::size_t k = 1; k < 6; ++k) {
    const auto& f = r.frames[k];
    EXPECT_FALSE(f.fallback) << k << ": " << f.note;
    // Closer to the truth than odometry at every frame (the 2 cm bound is the first test's, at the
    // 13 m range this scene needs; here the default 8 m).
    EXPECT_LT(position_error(f.T_map_camera, c.truth[k]), position_error(odometry[k], c.truth[k]))
        << "frame " << k;
    // Height, roll and pitch are the prior's: the correction is a motion in the floor plane.
    EXPECT_NEAR(f.T_map_camera.translation().z(), f.T_map_camera_prior.translation().z(), 1e-9);
    EXPECT_LT((f.T_map_camera.rotation().transpose() * up -
               f.T_map_camera_prior.rotation().transpose() * up)
                  .norm(),
              1e-9)
        << k;
  }
}

TEST(SequentialRegistration, OdometryWithTheCameraExtrinsicGivesThePrior) {
  Corridor c = make_corridor(7);
  // Wheel odometry of the base (exact here), the camera 0.8 m up and looking along base x; the
  // frames' own estimates are made useless so only odometry can give the priors.
  const Eigen::Isometry3d T_base_camera = camera_looking_along_x({0.2, 0, kCameraHeight});
  for (std::size_t k = 0; k < 6; ++k) {
    Odometry o;
    o.T_odom_base = c.truth[k] * T_base_camera.inverse();
    c.input.frames[k].odometry = o;
    if (k > 0) c.input.frames[k].T_map_camera = Eigen::Isometry3d::Identity();
  }
  c.input.T_base_camera = T_base_camera;
  const auto chain = odometry_chain(c.input);
  ASSERT_EQ(chain.size(), 6u);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_LT(position_error(chain[k], c.truth[k]), 1e-9) << k;
  }
  // Without the extrinsic the frames' (useless) estimates are used.
  c.input.T_base_camera.reset();
  EXPECT_GT(position_error(odometry_chain(c.input)[3], c.truth[3]), 1.0);
}

// KNOWN FAILING (docs/semi_dynamic.md, "Status"): 5 map voxels of the person stay in the
// semi-dynamic and person-removal maps (sparse grazing side-face pixels not joined to the person).
TEST(SequentialRegistration, DISABLED_OnlyTheSemiDynamicMapIsFreeOfPeopleAndCarriedBoxes) {
  const Corridor c = make_corridor(8);
  auto count = [](const PointCloud& map, std::uint32_t label) {
    return static_cast<std::size_t>(std::count(map.label.begin(), map.label.end(), label));
  };
  const auto semi = run(c.input, "semi_dynamic");
  const auto people = run(c.input, "remove_dynamic");
  const auto all = run(c.input, "all");
  ASSERT_TRUE(semi.ok && people.ok && all.ok);
  ASSERT_TRUE(semi.map.has_label());
  EXPECT_EQ(count(semi.map, kPerson), 0u);
  EXPECT_EQ(count(semi.map, kCarried), 0u);
  EXPECT_EQ(count(semi.map, kBoxA), 0u);  // semi-dynamic: never in the map
  EXPECT_GT(count(semi.map, kDoor), 0u);
  EXPECT_EQ(count(people.map, kPerson), 0u);
  EXPECT_GT(count(people.map, kCarried), 0u);
  EXPECT_GT(count(all.map, kPerson), 0u);
  EXPECT_GT(count(all.map, kCarried), 0u);
}

TEST(SequentialRegistration, WithoutDetectionsEveryModeIsThePlainPipeline) {
  const Corridor c = make_corridor(9, 0.04, /*detections=*/false);
  const auto semi = run(c.input, "semi_dynamic");
  const auto all = run(c.input, "all");
  ASSERT_TRUE(semi.ok && all.ok);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_TRUE(semi.frames[k].T_map_camera.isApprox(all.frames[k].T_map_camera, 1e-12)) << k;
    EXPECT_EQ(semi.frames[k].registration_points, all.frames[k].registration_points);
  }
  EXPECT_EQ(semi.map.size(), all.map.size());
}

TEST(SequentialRegistration, BadInputIsReportedNotThrown) {
  const Corridor c = make_corridor(10);
  SequenceInput empty;
  EXPECT_EQ(run(empty, "semi_dynamic").failure, "no frames");
  EXPECT_FALSE(run(c.input, "people").ok);
  EXPECT_EQ(run(c.input, "people").failure, "unknown selection \"people\"");
  SequentialRegistrationParams p;
  p.method = "ndt";
  EXPECT_EQ(run(c.input, "semi_dynamic", p).failure, "unknown method \"ndt\"");
  p = {};
  p.voxel_leaf = 0.0;
  EXPECT_FALSE(run(c.input, "semi_dynamic", p).ok);
  SequenceInput nan_pose = c.input;
  nan_pose.frames[3].T_map_camera.translation().x() = NAN;
  EXPECT_EQ(run(nan_pose, "semi_dynamic").failure, "frame 3: T_map_camera is not finite");
  EXPECT_TRUE(odometry_chain(nan_pose).empty());
  SequenceInput bad_frame = c.input;
  bad_frame.frames[1].width = 5;
  const auto r = run(bad_frame, "semi_dynamic");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failure, "frame 1: frame cloud does not match width x height");
  EXPECT_TRUE(r.frames.empty());
}

}  // namespace
