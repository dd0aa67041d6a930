// Sequential ICP from the odometry prior (semi-dynamic paper III-A) on a hand-built corridor
// with a person carrying a box: poses checked against the true poses, the fallback path forced,
// maps checked against the label of every point.

#include "core/sequential_registration.hpp"
#include "tests/semidyn_scene.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <random>
#include <set>

namespace {

using namespace metaroom;
using namespace metaroom::testing;

constexpr double kCameraHeight = 0.8;
constexpr std::uint32_t kCeiling = 6;

struct Corridor {
  SequenceInput input;
  std::vector<Eigen::Isometry3d> truth;  // T_map_camera
};

// Six frames 1 m apart; the person walks ahead of the robot at 0.6 m per frame with the box. The
// frames' T_map_camera is the odometry estimate: true steps with seeded noise (x, y, yaw).
// A ceiling at 2.5 m closes the corridor (free-space tests: a ray into the open sky returns
// nothing, which is no evidence).
std::vector<SceneBox> with_ceiling(std::vector<SceneBox> scene) {
  scene.push_back({{-2, -1.2, 2.5}, {14, 1.2, 2.6}, kCeiling});
  return scene;
}

Corridor make_corridor(std::uint64_t seed, double step_noise = 0.04, bool detections = true,
                       bool ceiling = false) {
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
    Frame f = render(ceiling ? with_ceiling(corridor(3.5 + 0.6 * k)) : corridor(3.5 + 0.6 * k),
                     truth, small_intrinsics(), 13.0, 0.002, seed * 10 + k);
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

// PCL's 6-DOF point-to-plane (method icp_plane, not the default) with a 3-frame local map. It was
// disabled (frames 4-5 off by about 10 cm) for the reason of the test above, found in session 4:
// at the default 8 m max_range no frame before 5 registers the end wall, and nothing else in
// frames 4-5's views fixes the motion along the corridor, so the odometry's drift stays. At the
// scene's 13 m render range every frame is within 3.2 mm.
TEST(SequentialRegistration, PointToPlaneAndALocalMapAlsoRecoverThePoses) {
  const Corridor c = make_corridor(4);
  SequentialRegistrationParams p;
  p.method = "icp_plane";
  p.local_map_frames = 3;
  p.max_range = 13.0;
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

// Was disabled (sessions 2-4): 5 map voxels of the person stayed in the semi-dynamic and
// person-removal maps, all 8 pixels of frame 5 (sparse grazing side-face pixels not joined to the
// person), which the free-space evidence cannot remove (every earlier frame saw that place
// hidden behind the person walking ahead). The multi-view confirmation (map_confirmation, on in
// the semi-dynamic run here) removes them: frame 4 returned from the person there, nearer, not at
// their depth. The confirmation needs no detections and would take the carried box out of every
// mode's map, so the baselines' carried-box and person assertions (what the selection alone
// leaves) run without it; the person-removal map is free of the person with it.
TEST(SequentialRegistration, OnlyTheSemiDynamicMapIsFreeOfPeopleAndCarriedBoxes) {
  const Corridor c = make_corridor(8);
  auto count = [](const PointCloud& map, std::uint32_t label) {
    return static_cast<std::size_t>(std::count(map.label.begin(), map.label.end(), label));
  };
  SequentialRegistrationParams confirmed;
  confirmed.map_confirmation = "returned";
  SequentialRegistrationParams plain;
  plain.map_confirmation = "off";
  const auto semi = run(c.input, "semi_dynamic", confirmed);
  const auto people = run(c.input, "remove_dynamic", plain);
  const auto people_confirmed = run(c.input, "remove_dynamic", confirmed);
  const auto all = run(c.input, "all", plain);
  ASSERT_TRUE(semi.ok && people.ok && people_confirmed.ok && all.ok);
  ASSERT_TRUE(semi.map.has_label());
  EXPECT_EQ(count(semi.map, kPerson), 0u);
  EXPECT_EQ(count(semi.map, kCarried), 0u);
  EXPECT_EQ(count(semi.map, kBoxA), 0u);  // semi-dynamic: never in the map
  EXPECT_GT(count(semi.map, kDoor), 0u);
  EXPECT_EQ(count(people_confirmed.map, kPerson), 0u);
  EXPECT_GT(count(people.map, kCarried), 0u);  // the selection alone keeps the carried box
  EXPECT_GT(count(all.map, kPerson), 0u);
  EXPECT_GT(count(all.map, kCarried), 0u);
}

// Free-space evidence, brute force on two frames from one pose: frame 0 sees a person at x = 3,
// frame 1 the same corridor without them. Every person pixel of frame 0 is seen past by frame 1
// (dropped), no structure pixel is; frame 1 has nothing frame 0 saw past but the wall and floor
// the person hid from frame 0 (kept: hidden is not seen past).
TEST(FreeSpaceEvidence, APointAnotherFrameSawClearlyPastIsDroppedAndNothingElse) {
  const Eigen::Isometry3d T = camera_looking_along_x({0, 0, kCameraHeight});
  std::vector<Frame> frames = {
      render(with_ceiling(corridor(3.0, true, false)), T, small_intrinsics(), 13.0),
      render(with_ceiling(corridor(3.0, false, false)), T, small_intrinsics(), 13.0)};
  std::vector<std::vector<std::size_t>> all(2);
  for (std::size_t k = 0; k < 2; ++k) {
    for (std::size_t i = 0; i < frames[k].cloud_camera.size(); ++i) {
      if (frames[k].cloud_camera.xyz[i].allFinite()) all[k].push_back(i);
    }
  }
  const SequentialRegistrationParams p;
  const auto kept = drop_seen_through(frames, {T, T}, all, p);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[1], all[1]);
  const std::set<std::size_t> k0(kept[0].begin(), kept[0].end());
  std::size_t person = 0, person_kept = 0;
  for (std::size_t i : all[0]) {
    const std::uint32_t label = frames[0].cloud_camera.label[i];
    if (label == kPerson) {
      ++person;
      person_kept += k0.count(i);
      continue;
    }
    // Brute force: the identical pose and noise-free render see every static point again.
    ASSERT_TRUE(k0.count(i)) << "static pixel " << i << " label " << label;
  }
  ASSERT_GT(person, 100u);
  // Where the person stands, the ray past their feet meets the floor right behind them (within
  // the margin): those are kept; every pixel of the person higher than that is seen past.
  double highest_kept = 0.0;
  for (std::size_t i : kept[0]) {
    if (frames[0].cloud_camera.label[i] != kPerson) continue;
    highest_kept = std::max(highest_kept, (T * frames[0].cloud_camera.xyz[i].cast<double>()).z());
  }
  std::printf("person %zu kept %zu highest kept %.3f\n", person, person_kept, highest_kept);
  EXPECT_LT(highest_kept, 0.1);
  EXPECT_LT(person_kept, person / 10);

  // The window: with frame 1's returns missing (NaN) around the person, nothing is evidence.
  std::vector<Frame> dropout = frames;
  for (std::size_t i : all[0]) {
    if (frames[0].cloud_camera.label[i] == kPerson) dropout[1].cloud_camera.xyz[i].setConstant(NAN);
  }
  EXPECT_EQ(drop_seen_through(dropout, {T, T}, all, p)[0], all[0]);
  // A margin larger than the corridor behind the person: nothing is seen past either.
  SequentialRegistrationParams wide = p;
  wide.free_space_margin = 20.0;
  EXPECT_EQ(drop_seen_through(frames, {T, T}, all, wide)[0], all[0]);
  // Sizes that differ: empty.
  EXPECT_TRUE(drop_seen_through(frames, {T}, all, p).empty());
}

// A sensor with a range limit: behind the person frame 1 has no return at all (the corridor
// lies beyond 4.5 m there). No return is no evidence by default; with free_space_no_return_range
// a point nearer than it with no return anywhere around its projection counts as seen past.
TEST(FreeSpaceEvidence, NoReturnIsEvidenceOnlyWithinTheGivenRange) {
  const Eigen::Isometry3d T = camera_looking_along_x({0, 0, kCameraHeight});
  std::vector<Frame> frames = {
      render(with_ceiling(corridor(3.0, true, false)), T, small_intrinsics(), 4.5),
      render(with_ceiling(corridor(3.0, false, false)), T, small_intrinsics(), 4.5)};
  std::vector<std::vector<std::size_t>> all(2);
  std::size_t person = 0;
  for (std::size_t k = 0; k < 2; ++k) {
    for (std::size_t i = 0; i < frames[k].cloud_camera.size(); ++i) {
      if (!frames[k].cloud_camera.xyz[i].allFinite()) continue;
      all[k].push_back(i);
      person += k == 0 && frames[0].cloud_camera.label[i] == kPerson;
    }
  }
  ASSERT_GT(person, 100u);
  SequentialRegistrationParams p;
  const auto by_default = drop_seen_through(frames, {T, T}, all, p);
  const std::size_t dropped_by_default = all[0].size() - by_default[0].size();
  EXPECT_LT(dropped_by_default, person / 2) << "most of the person has only range limit behind it";
  p.free_space_no_return_range = 4.0;
  const auto within = drop_seen_through(frames, {T, T}, all, p);
  std::size_t person_kept = 0;
  const std::set<std::size_t> k0(within[0].begin(), within[0].end());
  for (std::size_t i : all[0]) {
    if (frames[0].cloud_camera.label[i] == kPerson) {
      person_kept += k0.count(i);
    } else {
      ASSERT_TRUE(k0.count(i)) << "static pixel " << i;  // every one is still there in frame 1
    }
  }
  EXPECT_LT(person_kept, person / 10);
  EXPECT_EQ(within[1], all[1]);
}

// The filter needs no detections. On the hand-built corridor at the true poses: no structure
// pixel of any frame is dropped, and the person and the carried box are dropped where a later
// frame saw past them. A person walking ahead of the robot along its line of sight hides from
// every earlier frame the places they will be, so the evidence comes from later frames only:
// the first frames lose nearly all of the person, the last frame keeps it (the filter's limit,
// which the detections cover).
TEST(FreeSpaceEvidence, WithoutDetectionsThePersonAndTheCarriedBoxLeaveWhereALaterFrameSawPast) {
  const Corridor c = make_corridor(11, 0.04, /*detections=*/false, /*ceiling=*/true);
  std::vector<std::vector<std::size_t>> all(6);
  for (std::size_t k = 0; k < 6; ++k) {
    for (std::size_t i = 0; i < c.input.frames[k].cloud_camera.size(); ++i) {
      if (c.input.frames[k].cloud_camera.xyz[i].allFinite()) all[k].push_back(i);
    }
  }
  const auto kept = drop_seen_through(c.input.frames, c.truth, all, SequentialRegistrationParams{});
  ASSERT_EQ(kept.size(), 6u);
  std::vector<std::size_t> person(6, 0), person_kept(6, 0), carried(6, 0), carried_kept(6, 0);
  for (std::size_t k = 0; k < 6; ++k) {
    const Frame& f = c.input.frames[k];
    const std::set<std::size_t> kk(kept[k].begin(), kept[k].end());
    for (std::size_t i : all[k]) {
      const std::uint32_t label = f.cloud_camera.label[i];
      if (label == kPerson) {
        ++person[k];
        person_kept[k] += kk.count(i);
      } else if (label == kCarried) {
        ++carried[k];
        carried_kept[k] += kk.count(i);
      } else if (label != kBoxA && label != kBoxB) {
        ASSERT_TRUE(kk.count(i)) << "frame " << k << " static pixel " << i << " label " << label;
      }
    }
  }
  for (std::size_t k : {0u, 1u}) {
    EXPECT_LT(person_kept[k], person[k] * 15 / 100) << k;
    EXPECT_EQ(carried_kept[k], 0u) << k;
  }
  EXPECT_GE(person_kept[5], person[5] * 99 / 100) << "no frame after the last";
  EXPECT_GE(carried_kept[5], carried[5] * 99 / 100);

  // In the pipeline it acts on the map after the registration, which it leaves alone.
  SequentialRegistrationParams off;
  off.free_space_filter = false;
  const auto with = run(c.input, "semi_dynamic");
  const auto without = run(c.input, "semi_dynamic", off);
  ASSERT_TRUE(with.ok && without.ok);
  std::size_t dropped = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_TRUE(with.frames[k].T_map_camera.isApprox(without.frames[k].T_map_camera, 1e-12)) << k;
    EXPECT_EQ(with.frames[k].seen_through.size(), with.frames[k].seen_through_points) << k;
    EXPECT_TRUE(without.frames[k].seen_through.empty()) << k;
    dropped += with.frames[k].seen_through_points;
  }
  EXPECT_GT(dropped, 0u);
  EXPECT_LT(with.map.size(), without.map.size());
}

// Multi-view confirmation, no detections, at the true poses: the person walks 0.6 m a frame
// ahead of the robot, so no other frame returns at the depth of any of their points (frames
// behind see past the place or the person elsewhere, nearer); the box they carry likewise. The
// static corridor is seen again from the next pose: against the labels, a small share of it is
// dropped (the near floor of frame 0 and what only one frame saw at its range end).
TEST(MapConfirmation, APersonWalkingAheadIsNeverConfirmedAndTheCorridorMostlyIs) {
  const Corridor c = make_corridor(12, 0.04, /*detections=*/false, /*ceiling=*/true);
  std::vector<std::vector<std::size_t>> all(6);
  for (std::size_t k = 0; k < 6; ++k) {
    for (std::size_t i = 0; i < c.input.frames[k].cloud_camera.size(); ++i) {
      if (c.input.frames[k].cloud_camera.xyz[i].allFinite()) all[k].push_back(i);
    }
  }
  SequentialRegistrationParams p;
  p.map_confirmation = "viewable";
  const auto kept = confirmed_by_another_frame(c.input.frames, c.truth, all, p);
  ASSERT_EQ(kept.size(), 6u);
  std::size_t moving = 0, moving_kept = 0, fixed = 0, fixed_kept = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    const Frame& f = c.input.frames[k];
    const std::set<std::size_t> kk(kept[k].begin(), kept[k].end());
    for (std::size_t i : all[k]) {
      const std::uint32_t label = f.cloud_camera.label[i];
      if (label == kPerson || label == kCarried) {
        ++moving;
        moving_kept += kk.count(i);
      } else if (label != kBoxA && label != kBoxB) {
        ++fixed;
        fixed_kept += kk.count(i);
      }
    }
  }
  std::printf("moving %zu kept %zu, static %zu kept %zu\n", moving, moving_kept, fixed, fixed_kept);
  ASSERT_GT(moving, 1000u);
  // The person's feet meet the floor at their own depth in other frames (within the margin).
  EXPECT_LT(moving_kept, moving / 50);
  EXPECT_GT(fixed_kept, fixed * 95 / 100);
  // "all" also drops what no other frame could have seen: never more kept than "viewable".
  p.map_confirmation = "all";
  const auto strict = confirmed_by_another_frame(c.input.frames, c.truth, all, p);
  for (std::size_t k = 0; k < 6; ++k) EXPECT_LE(strict[k].size(), kept[k].size()) << k;
  // Sizes that differ: empty.
  EXPECT_TRUE(confirmed_by_another_frame(c.input.frames, {c.truth[0]}, all, p).empty());
  // In register_sequence: the map only, the registration untouched; "off" changes nothing.
  SequentialRegistrationParams on;
  on.map_confirmation = "viewable";
  SequentialRegistrationParams off;
  off.map_confirmation = "off";
  const auto with = run(c.input, "semi_dynamic", on);
  const auto without = run(c.input, "semi_dynamic", off);
  ASSERT_TRUE(with.ok && without.ok);
  std::size_t dropped = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_TRUE(with.frames[k].T_map_camera.isApprox(without.frames[k].T_map_camera, 1e-12)) << k;
    EXPECT_EQ(with.frames[k].unconfirmed.size(), with.frames[k].unconfirmed_points) << k;
    EXPECT_TRUE(without.frames[k].unconfirmed.empty()) << k;
    dropped += with.frames[k].unconfirmed_points;
  }
  EXPECT_GT(dropped, 0u);
  EXPECT_LT(with.map.size(), without.map.size());
  on.map_confirmation = "sometimes";
  EXPECT_EQ(run(c.input, "semi_dynamic", on).failure, "unknown map_confirmation \"sometimes\"");
}

// object_weight: only the semi-dynamic selection knows which registration points are a door or
// a resting box, so only it weighs them; the baselines' poses are those of weight 1 exactly. In
// the frames that see the door and box A (1-3) the weighted poses recover the truth and differ
// from the unweighted ones. Measured, not asserted: frame 5 (no object in view) then ends 0.107 m
// off against under 0.02 m unweighted (frame 4's slightly different estimate starts frame 5's ICP
// in another minimum); with the corridor experiment's figures, why the default weight is 1.
TEST(SequentialRegistration, ObjectWeightActsOnlyOnTheSemiDynamicRegistration) {
  const Corridor c = make_corridor(3);
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  SequentialRegistrationParams w = p;
  w.object_weight = 5.0;
  for (const char* selection : {"all", "remove_dynamic"}) {
    const auto plain = run(c.input, selection, p);
    const auto weighted = run(c.input, selection, w);
    ASSERT_TRUE(plain.ok && weighted.ok);
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_EQ(weighted.frames[k].object_points, 0u) << selection << " " << k;
      EXPECT_TRUE(weighted.frames[k].T_map_camera.isApprox(plain.frames[k].T_map_camera, 1e-12))
          << selection << " " << k;
    }
  }
  const auto semi = run(c.input, "semi_dynamic", w);
  const auto semi_plain = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(semi.ok && semi_plain.ok) << semi.failure;
  for (std::size_t k = 1; k < 6; ++k) {
    EXPECT_LE(semi.frames[k].object_points, semi.frames[k].source_points);
    EXPECT_EQ(semi_plain.frames[k].object_points, 0u) << k;
    EXPECT_FALSE(semi.frames[k].fallback) << k << ": " << semi.frames[k].note;
  }
  for (std::size_t k = 1; k <= 3; ++k) {
    EXPECT_GT(semi.frames[k].object_points, 0u) << "the door and box A are in view: " << k;
    EXPECT_FALSE(semi.frames[k].T_map_camera.isApprox(semi_plain.frames[k].T_map_camera, 1e-9))
        << k;
    EXPECT_LT(position_error(semi.frames[k].T_map_camera, c.truth[k]), 0.02) << "frame " << k;
  }
}

// Solution remapping (min_constraint) is recorded per frame: the information of the pairs'
// normal equations (ascending) and its weakest direction, which on a corridor along x is x.
// With min_constraint above every eigenvalue every direction is kept, and the estimate is the
// odometry prior exactly (no fallback: the prior is ICP's answer).
TEST(SequentialRegistration,
     TheWeakestDirectionIsRecordedAndAboveEveryEigenvalueAllStayAtThePrior) {
  const Corridor c = make_corridor(3);
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  for (std::size_t k = 1; k < 6; ++k) {
    const auto& f = r.frames[k];
    EXPECT_LE(f.information[0], f.information[1]) << k;
    EXPECT_LE(f.information[1], f.information[2]) << k;
    EXPECT_NEAR(f.weakest_direction.norm(), 1.0, 1e-9) << k;
    EXPECT_GT(std::abs(f.weakest_direction.x()), 0.9) << k << ": the corridor runs along x";
    EXPECT_EQ(f.kept_directions, 0) << k << ": the end wall, door post and boxes face x";
  }
  p.min_constraint = 1e12;
  const auto kept = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(kept.ok) << kept.failure;
  for (std::size_t k = 1; k < 6; ++k) {
    const auto& f = kept.frames[k];
    EXPECT_EQ(f.kept_directions, 3) << k;
    EXPECT_FALSE(f.fallback) << k << ": " << f.note;
    EXPECT_TRUE(f.T_map_camera.isApprox(f.T_map_camera_prior, 1e-12)) << k;
  }
}

// The odometry noise model fused by information (odometry_sigma_*, off by default): nothing is
// projected out, even with min_constraint above every eigenvalue, and where the pairs constrain
// every direction (the hand-built corridor with its end wall, door post and boxes) the poses are
// as good as the first test's.
TEST(SequentialRegistration, TheOdometryNoiseModelReplacesTheProjectionAndKeepsThePoses) {
  const Corridor c = make_corridor(3);
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  p.odometry_sigma_translation = 0.08;
  p.odometry_sigma_rotation = 0.035;
  p.min_constraint = 1e12;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  for (std::size_t k = 1; k < 6; ++k) {
    EXPECT_EQ(r.frames[k].kept_directions, 0) << k;
    EXPECT_FALSE(r.frames[k].fallback) << k << ": " << r.frames[k].note;
    EXPECT_LT(position_error(r.frames[k].T_map_camera, c.truth[k]), 0.02) << "frame " << k;
  }
}

// Skip edges (skip_edges, off by default) on the hand-built corridor whose frame 2 lost every
// return but the floor's within 3 m (a sensor's dropout): the pairs
// (1, 2) and (2, 3) then hold nothing along the corridor, and frame to frame frames 3-5 keep the
// odometry's error of steps 2 and 3 along x. Frames 1 and 3 both see the boxes, the door post and
// the end wall: the skip edge (1, 3) holds what frame 2 lacks, and the pose graph brings frame 3
// back to the truth (within 2 cm). Every edge is recorded; without skip edges nothing is.
TEST(SequentialRegistration,
     ASkipEdgeCarriesTheMotionAlongTheCorridorPastAFrameThatSawOnlyTheFloor) {
  Corridor c = make_corridor(7, 0.06);
  Frame& blind = c.input.frames[2];
  for (std::size_t i = 0; i < blind.cloud_camera.size(); ++i) {
    const std::uint32_t label = blind.cloud_camera.label[i];
    if (label != kFloor || !(blind.cloud_camera.xyz[i].z() < 3.0f))
      blind.cloud_camera.xyz[i].setConstant(std::numeric_limits<float>::quiet_NaN());
  }
  blind.detections.clear();
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  const auto frame_to_frame = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(frame_to_frame.ok) << frame_to_frame.failure;
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_TRUE(frame_to_frame.frames[k].skip_edges.empty()) << k;
    EXPECT_TRUE(frame_to_frame.frames[k].T_map_camera.isApprox(
        frame_to_frame.frames[k].T_map_camera_sequential, 1e-12))
        << k;
  }
  ASSERT_GT(position_error(frame_to_frame.frames[3].T_map_camera, c.truth[3]), 0.04)
      << "the test needs odometry that drifts along x in steps 2-3";
  p.skip_edges = 2;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  for (std::size_t k = 0; k < 6; ++k) {
    // Frames 0-1 have no skip edge; frame k >= 2 one to k-2, and from frame 3 on one to k-3.
    const std::size_t expected = k < 2 ? 0u : (k == 2 ? 1u : 2u);
    ASSERT_EQ(r.frames[k].skip_edges.size(), expected) << k;
    for (std::size_t e = 0; e < expected; ++e) {
      EXPECT_EQ(r.frames[k].skip_edges[e].from, k - 2 - e) << k;
      EXPECT_TRUE(r.frames[k].skip_edges[e].registered) << k;
    }
    EXPECT_TRUE(
        r.frames[k].T_map_camera_sequential.isApprox(frame_to_frame.frames[k].T_map_camera, 1e-12))
        << k << ": the frame-to-frame pass is unchanged";
  }
  const SkipEdgeResult& past = r.frames[3].skip_edges[0];  // (1, 3)
  EXPECT_FALSE(past.fallback) << past.note;
  EXPECT_GT(past.information_along_weakest, 10.0 * p.min_constraint);
  EXPECT_LT(position_error(r.frames[3].T_map_camera, c.truth[3]), 0.02);
  EXPECT_GT(r.frames[3].graph_correction_translation, 0.05);
  EXPECT_LT(position_error(r.frames[1].T_map_camera, c.truth[1]), 0.02);
  // Frames 4-5 are not helped (a known limit, one reason skip_edges ships off): their skip edges
  // to frames 1-3, registered from 8-15 cm off, stop short of their minimum and hold them near
  // 0.12 m, whether frame to frame left them at 0.08-0.09 m (session 9's merged selection, which
  // predicts frame 2's missed objects) or at 0.15 m (before it).
  for (std::size_t k = 4; k < 6; ++k)
    EXPECT_LT(position_error(r.frames[k].T_map_camera, c.truth[k]), 0.15) << "frame " << k;
}

// The fallback rule holds per skip edge: with max_fitness below every residual each frame falls
// back to odometry and each skip edge is refused with its reason, so the pose graph has nothing
// but the odometry and every frame stays exactly on the odometry chain.
TEST(SequentialRegistration, ASkipEdgeTheFallbackRuleRefusesIsRecordedAndLeftOut) {
  const Corridor c = make_corridor(5, 0.06);
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  p.max_fitness = 1e-12;
  p.skip_edges = 2;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  const auto odometry = odometry_chain(c.input);
  EXPECT_EQ(r.fallbacks, 5u);
  std::size_t edges = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    for (const SkipEdgeResult& e : r.frames[k].skip_edges) {
      EXPECT_TRUE(e.registered) << k;
      EXPECT_TRUE(e.fallback) << k;
      EXPECT_FALSE(e.note.empty()) << k;
      EXPECT_GT(e.correction_translation, 0.0) << k << ": the edge measured something";
      ++edges;
    }
    EXPECT_TRUE(r.frames[k].T_map_camera.isApprox(odometry[k], 1e-9)) << k;
    EXPECT_LT(r.frames[k].graph_correction_translation, 1e-9) << k;
  }
  EXPECT_EQ(edges, 7u);
}

// The constant-velocity motion model (motion_model_*, off by default) against a brute-force
// chain: with min_constraint above every eigenvalue the pairs decide nothing, so every frame is
// its prior exactly, and each prior must be the previous estimate times the information-weighted
// mean of the odometry step and the previous estimated step, scaled by the frames' intervals
// (stamps 1 s apart, then a 2 s gap: the predicted step doubles, and halves after it). Off, the
// chain is the odometry's exactly.
TEST(SequentialRegistration, TheMotionModelPriorIsTheWeightedMeanOfOdometryAndTheLastStep) {
  Corridor c = make_corridor(5, 0.06);
  const std::int64_t kSecond = 1000000000;
  const std::int64_t stamps[] = {0, 1, 2, 4, 5, 6};
  for (std::size_t k = 0; k < 6; ++k) c.input.frames[k].stamp_ns = stamps[k] * kSecond;
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  p.min_constraint = 1e12;
  const auto off = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(off.ok) << off.failure;
  const auto odometry = odometry_chain(c.input);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_TRUE(off.frames[k].T_map_camera.isApprox(odometry[k], 1e-9)) << k;
    EXPECT_EQ(off.frames[k].motion_model_shift, 0.0) << k;
  }
  p.motion_model_sigma_translation = 0.05;
  p.motion_model_sigma_rotation = 0.02;
  p.motion_model_odometry_sigma_translation = 0.08;
  p.motion_model_odometry_sigma_rotation = 0.035;
  const auto on = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(on.ok) << on.failure;
  const double wt = 0.08 * 0.08 / (0.08 * 0.08 + 0.05 * 0.05);
  const double wr = 0.035 * 0.035 / (0.035 * 0.035 + 0.02 * 0.02);
  std::vector<Eigen::Isometry3d> expected = {c.input.frames[0].T_map_camera};
  for (std::size_t k = 1; k < 6; ++k) {
    const Eigen::Isometry3d odo = odometry[k - 1].inverse() * odometry[k];
    Eigen::Isometry3d step = odo;
    if (k >= 2) {
      const Eigen::Isometry3d last = expected[k - 2].inverse() * expected[k - 1];
      const double ratio = static_cast<double>(stamps[k] - stamps[k - 1]) /
                           static_cast<double>(stamps[k - 1] - stamps[k - 2]);
      const Eigen::AngleAxisd a(last.linear());
      step.translation() = (1.0 - wt) * odo.translation() + wt * ratio * last.translation();
      step.linear() =
          Eigen::Quaterniond(odo.linear())
              .slerp(wr, Eigen::Quaterniond(Eigen::AngleAxisd(ratio * a.angle(), a.axis())))
              .toRotationMatrix();
      EXPECT_NEAR(on.frames[k].motion_model_shift, (step.translation() - odo.translation()).norm(),
                  1e-9)
          << k;
    } else {
      EXPECT_EQ(on.frames[k].motion_model_shift, 0.0) << "frame 1 has no previous step";
    }
    expected.push_back(expected.back() * step);
    EXPECT_FALSE(on.frames[k].fallback) << k << ": " << on.frames[k].note;
    EXPECT_TRUE(on.frames[k].T_map_camera.isApprox(expected[k], 1e-9)) << k;
    EXPECT_TRUE(on.frames[k].T_map_camera_prior.isApprox(expected[k], 1e-9)) << k;
  }
  // The 2 s gap doubled the predicted step: frame 3 lies farther ahead than with the odometry.
  EXPECT_GT(on.frames[3].motion_model_shift, 0.3);
}

// What the motion model is for: frame 2 lost every return (a sensor's dropout), so frames 2
// and 3 (whose target is frame 2) cannot be registered and fall back to their prior; the true
// steps are 1.0 m exactly. From the odometry alone frames 2-3 keep its error (and frames 4-5,
// registered frame to frame, carry it on); with the motion model (its deviation 0.01 m: a
// constant speed) the registered step 0 -> 1 carries through the two frames. A first version
// kept frame 2's floor within 3 m: ICP then moved frame 2 by 0.11 m on the floor's noisy normals
// (1.3 pairs' worth of x-y information, above min_constraint), and the model, extrapolating that
// step, made frames 3-5 worse than the odometry (up to 0.74 m): it copies the last step's error.
TEST(SequentialRegistration, TheMotionModelCarriesTheLastRegisteredStepThroughADropout) {
  Corridor c = make_corridor(7, 0.06);
  Frame& blind = c.input.frames[2];
  for (Eigen::Vector3f& p : blind.cloud_camera.xyz)
    p.setConstant(std::numeric_limits<float>::quiet_NaN());
  blind.detections.clear();
  SequentialRegistrationParams p;
  p.max_range = 13.0;
  const auto plain = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(plain.ok) << plain.failure;
  ASSERT_GT(position_error(plain.frames[2].T_map_camera, c.truth[2]), 0.05)
      << "the test needs odometry that drifts in steps 2-3";
  ASSERT_GT(position_error(plain.frames[3].T_map_camera, c.truth[3]), 0.05);
  p.motion_model_sigma_translation = 0.01;
  const auto r = run(c.input, "semi_dynamic", p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.frames[1].motion_model_shift, 0.0) << "frame 1 has no previous step";
  EXPECT_LT(position_error(r.frames[1].T_map_camera, c.truth[1]), 0.01);
  for (std::size_t k = 2; k < 4; ++k) {
    EXPECT_TRUE(r.frames[k].fallback) << k << ": nothing to register";
    EXPECT_TRUE(r.frames[k].T_map_camera.isApprox(r.frames[k].T_map_camera_prior, 1e-12)) << k;
    EXPECT_GT(r.frames[k].motion_model_shift, 0.03) << k;
    EXPECT_LT(position_error(r.frames[k].T_map_camera, c.truth[k]), 0.02) << "frame " << k;
  }
  for (std::size_t k = 2; k < 6; ++k) {
    EXPECT_LT(position_error(r.frames[k].T_map_camera, c.truth[k]),
              position_error(plain.frames[k].T_map_camera, c.truth[k]) - 0.03)
        << "frame " << k;
  }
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
  SemiDynamicParams rule;
  rule.carried_rule = "motion";
  EXPECT_EQ(register_sequence(c.input, SemanticClasses::defaults(), DetectionPointsParams{}, rule,
                              SequentialRegistrationParams{})
                .failure,
            "unknown carried_rule \"motion\"");
  EXPECT_TRUE(r.frames.empty());
}

}  // namespace
