// The semi-dynamic selection (paper II-E): class mapping, the lambda rule at its boundary, and
// which pixels serve registration and the map in each of Table I's three modes, checked against
// the label of every pixel of hand-built, exactly ray-cast scenes.

#include "core/semi_dynamic.hpp"
#include "daemon/config.hpp"
#include "tests/semidyn_scene.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace {

using namespace metaroom;
using namespace metaroom::testing;

const Eigen::Isometry3d kCamera = camera_looking_along_x({0.0, 0.0, 0.8});

// --- class mapping ---

TEST(SemanticClasses, DefaultsFollowThePaper) {
  const SemanticClasses c = SemanticClasses::defaults();
  EXPECT_EQ(c.category("person"), SemanticCategory::dynamic);
  EXPECT_EQ(c.category("box"), SemanticCategory::semi_dynamic);
  EXPECT_EQ(c.category("chair"), SemanticCategory::semi_dynamic);
  EXPECT_EQ(c.category("cart"), SemanticCategory::semi_dynamic);
  EXPECT_EQ(c.category("door"), SemanticCategory::static_object);
  EXPECT_EQ(c.category(" Person "), SemanticCategory::dynamic);
  EXPECT_EQ(c.category("giraffe"), SemanticCategory::unknown);
  EXPECT_EQ(c.size(), 5u);
}

TEST(SemanticClasses, ListsComeFromParamsAndBadListsAreErrors) {
  SemanticClassParams p;
  p.dynamic_classes = "person, Dog ,robot";
  p.semi_dynamic_classes = "";
  const auto parsed = SemanticClasses::from_params(p);
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  EXPECT_EQ(parsed.classes.category("dog"), SemanticCategory::dynamic);
  EXPECT_EQ(parsed.classes.category("box"), SemanticCategory::unknown);

  p = SemanticClassParams{};
  p.static_classes = "door,box";
  auto bad = SemanticClasses::from_params(p);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.error.find("\"box\" is listed as both static and semi_dynamic"), std::string::npos)
      << bad.error;
  EXPECT_EQ(bad.classes.size(), 0u);

  p = SemanticClassParams{};
  p.dynamic_classes = "person,,dog";
  bad = SemanticClasses::from_params(p);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.error.find("empty class name"), std::string::npos) << bad.error;
}

TEST(SemanticClasses, TheDaemonConfigRejectsAClassInTwoLists) {
  try {
    daemon::parse_config("[semantic_classes]\nstatic_classes = \"door,person\"\n", "t.toml");
    FAIL() << "no error";
  } catch (const daemon::ConfigError& e) {
    EXPECT_EQ(e.key(), "semantic_classes");
    EXPECT_NE(std::string(e.what()).find("\"person\" is listed as both"), std::string::npos)
        << e.what();
  }
}

// --- the lambda rule ---

TEST(LambdaRule, HoldsUpToAndIncludingLambdaAndNotBeyond) {
  const std::vector<Eigen::Vector3f> dynamic = {{0, 0, 0}};
  const std::vector<Eigen::Vector3f> semi = {
      {1.0f, 0, 0}, {0.999f, 0, 0}, {1.001f, 0, 0}, {0, 0.6f, 0.8f}, {0.3f, 0.4f, 0.9f}};
  std::vector<double> nearest;
  const auto carried = lambda_rule(semi, dynamic, 1.0, &nearest);
  ASSERT_EQ(carried.size(), semi.size());
  EXPECT_TRUE(carried[0]) << "exactly lambda counts as within";
  EXPECT_TRUE(carried[1]);
  EXPECT_FALSE(carried[2]);
  EXPECT_NEAR(nearest[2], 1.001, 1e-6);
  EXPECT_EQ(carried[3], nearest[3] <= 1.0);
  EXPECT_FALSE(carried[4]) << nearest[4];  // |(0.3,0.4,0.9)| = 1.03
}

TEST(LambdaRule, MatchesBruteForceOnRandomCentroids) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  std::vector<Eigen::Vector3f> semi(200), dynamic(7);
  for (auto& p : semi) p = {u(rng), u(rng), u(rng)};
  for (auto& p : dynamic) p = {u(rng), u(rng), u(rng)};
  std::vector<double> nearest;
  const auto carried = lambda_rule(semi, dynamic, 1.0, &nearest);
  std::size_t any = 0;
  for (std::size_t s = 0; s < semi.size(); ++s) {
    bool within = false;
    for (const auto& d : dynamic) within = within || (semi[s] - d).norm() <= 1.0f;
    EXPECT_EQ(carried[s], within) << s;
    any += within;
  }
  EXPECT_GT(any, 0u);
  EXPECT_LT(any, semi.size());
}

TEST(LambdaRule, NoDynamicObjectMeansNothingIsCarried) {
  std::vector<double> nearest;
  const auto carried = lambda_rule({{0, 0, 0}}, {}, 1.0, &nearest);
  EXPECT_FALSE(carried[0]);
  EXPECT_TRUE(std::isinf(nearest[0]));
}

// --- frame selection ---

// Pixels of `frame` in `indices` by label.
std::map<std::uint32_t, std::size_t> by_label(const Frame& f,
                                              const std::vector<std::size_t>& indices) {
  std::map<std::uint32_t, std::size_t> out;
  for (std::size_t i : indices) ++out[f.cloud_camera.label[i]];
  return out;
}

// The corridor frame with detections of everything a detector would find.
Frame detected_corridor(double person_x, bool with_carried = true) {
  Frame f = render(corridor(person_x, true, with_carried), kCamera, small_intrinsics());
  f.detections.push_back(detection_of(f, kPerson, "person"));
  if (with_carried) f.detections.push_back(detection_of(f, kCarried, "box"));
  f.detections.push_back(detection_of(f, kBoxA, "box"));
  f.detections.push_back(detection_of(f, kBoxB, "box"));
  f.detections.push_back(detection_of(f, kDoor, "door"));
  return f;
}

TEST(FrameSelection, SemiDynamicModeDropsPeopleAndCarriedBoxesAndKeepsOtherBoxesForRegistration) {
  const Frame f = detected_corridor(5.5);
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok) << sel.failure;
  ASSERT_EQ(sel.objects.size(), 5u);
  EXPECT_TRUE(sel.objects[0].treated_dynamic);
  EXPECT_TRUE(sel.objects[1].treated_dynamic) << sel.objects[1].nearest_dynamic_distance;
  EXPECT_FALSE(sel.objects[2].treated_dynamic) << sel.objects[2].nearest_dynamic_distance;
  EXPECT_FALSE(sel.objects[3].treated_dynamic) << sel.objects[3].nearest_dynamic_distance;
  EXPECT_EQ(sel.carried_objects, 1u);

  const auto reg = by_label(f, sel.registration_indices);
  const auto map = by_label(f, sel.map_indices);
  EXPECT_EQ(reg.count(kPerson), 0u);
  EXPECT_EQ(reg.count(kCarried), 0u);
  EXPECT_EQ(map.count(kPerson), 0u);
  EXPECT_EQ(map.count(kCarried), 0u);
  // Resting boxes: registration yes (all but their floor band), map never.
  EXPECT_GE(reg.at(kBoxA), pixels_of(f, kBoxA).size() * 8 / 10);
  EXPECT_EQ(map.count(kBoxA), 0u);
  EXPECT_EQ(map.count(kBoxB), 0u);
  // The door (static) and the structure serve both; a little floor near objects may be claimed.
  EXPECT_EQ(map.at(kDoor), pixels_of(f, kDoor).size());
  EXPECT_EQ(map.at(kWallLeft), pixels_of(f, kWallLeft).size());
  // (The end wall, 12 m away, is beyond the render's 8 m: count, not at(), for labels not seen.)
  EXPECT_EQ(map.count(kEnd) ? map.at(kEnd) : 0u, pixels_of(f, kEnd).size());
  EXPECT_GE(map.at(kFloor), pixels_of(f, kFloor).size() * 99 / 100);
  // Map points are a subset of registration points.
  const std::set<std::size_t> r(sel.registration_indices.begin(), sel.registration_indices.end());
  for (std::size_t i : sel.map_indices) ASSERT_TRUE(r.count(i));
}

TEST(FrameSelection, PersonRemovalModeKeepsTheCarriedBox) {
  const Frame f = detected_corridor(5.5);
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::remove_dynamic);
  ASSERT_TRUE(sel.ok);
  const auto reg = by_label(f, sel.registration_indices);
  const auto map = by_label(f, sel.map_indices);
  EXPECT_EQ(reg.count(kPerson), 0u);
  EXPECT_EQ(map.count(kPerson), 0u);
  EXPECT_EQ(reg.at(kCarried), pixels_of(f, kCarried).size());
  EXPECT_EQ(map.at(kBoxA), pixels_of(f, kBoxA).size());
  EXPECT_EQ(sel.carried_objects, 0u);
}

TEST(FrameSelection, AllModeAndAFrameWithoutDetectionsUseEveryPoint) {
  const Frame f = detected_corridor(5.5);
  std::vector<std::size_t> finite;
  for (std::size_t i = 0; i < f.cloud_camera.size(); ++i)
    if (f.cloud_camera.xyz[i].allFinite()) finite.push_back(i);
  const auto all = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::all);
  ASSERT_TRUE(all.ok);
  EXPECT_EQ(all.registration_indices, finite);
  EXPECT_EQ(all.map_indices, finite);

  Frame plain = f;
  plain.detections.clear();
  const auto none = select_frame_points(plain, SemanticClasses::defaults(), DetectionPointsParams{},
                                        SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(none.ok);
  EXPECT_EQ(none.registration_indices, finite);
  EXPECT_EQ(none.map_indices, finite);
  EXPECT_EQ(none.finite_points, finite.size());
}

TEST(FrameSelection, APersonWithoutABoxRemovesOnlyThePerson) {
  const Frame f = detected_corridor(5.5, /*with_carried=*/false);
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok);
  EXPECT_EQ(sel.carried_objects, 0u);
  const auto reg = by_label(f, sel.registration_indices);
  EXPECT_EQ(reg.count(kPerson), 0u);
  EXPECT_GE(reg.at(kBoxA), pixels_of(f, kBoxA).size() * 8 / 10);
  EXPECT_GE(reg.at(kBoxB), pixels_of(f, kBoxB).size() * 8 / 10);
  EXPECT_GE(sel.dynamic_points, pixels_of(f, kPerson).size() * 9 / 10);
  for (std::size_t i = 0; i < sel.roles.size(); ++i) {
    if (sel.roles[i] == PointRole::dynamic) {
      EXPECT_EQ(f.cloud_camera.label[i], kPerson) << i;
    }
  }
}

TEST(FrameSelection, ABoxNextToAPersonIsCarriedOnlyWithinLambda) {
  // Person at 5.5 m; the resting box B's centroid is about 1.7 m from the person's: a lambda of
  // 2 m makes it carried, the default 1 m does not.
  const Frame f = detected_corridor(5.5);
  SemiDynamicParams wide;
  wide.lambda = 2.0;
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       wide, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok);
  const double d = sel.objects[3].nearest_dynamic_distance;
  ASSERT_GT(d, 1.0);
  ASSERT_LT(d, 2.0);
  EXPECT_TRUE(sel.objects[3].treated_dynamic);
  EXPECT_EQ(by_label(f, sel.registration_indices).count(kBoxB), 0u);
  // Exactly at its own distance the rule still holds; a hair below, it does not.
  SemiDynamicParams at;
  at.lambda = d;
  EXPECT_TRUE(select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{}, at,
                                  SelectionMode::semi_dynamic)
                  .objects[3]
                  .treated_dynamic);
  at.lambda = d - 1e-3;
  EXPECT_FALSE(select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{}, at,
                                   SelectionMode::semi_dynamic)
                   .objects[3]
                   .treated_dynamic);
}

TEST(FrameSelection, DetectionsWithNoPointsAndUnknownClassesChangeNothing) {
  Frame f = render(corridor(5.5), kCamera, small_intrinsics());
  // A person box over a region with no returns, and a class nobody listed.
  Detection ghost = detection_of(f, kPerson, "person");
  for (int v = ghost.y_min; v <= ghost.y_max; ++v)
    for (int u = ghost.x_min; u <= ghost.x_max; ++u)
      f.cloud_camera.xyz[static_cast<std::size_t>(v * f.width + u)].setConstant(NAN);
  f.detections = {ghost, detection_of(f, kBoxA, "giraffe")};
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok);
  EXPECT_EQ(sel.ignored_detections, 2u);
  EXPECT_FALSE(sel.objects[0].points.found);
  EXPECT_EQ(sel.objects[0].points.note, "no points in the box");
  EXPECT_EQ(sel.objects[1].category, SemanticCategory::unknown);
  EXPECT_EQ(sel.registration_indices.size(), sel.finite_points);
  EXPECT_EQ(sel.map_indices.size(), sel.finite_points);
}

TEST(FrameSelection, APersonBoxCoveringTheWholeFrameRemovesThePersonNotTheFrame) {
  Frame f = render(corridor(3.0, true, false), kCamera, small_intrinsics());
  Detection whole;
  whole.class_name = "person";
  whole.score = 0.8;
  whole.x_min = -100;
  whole.y_min = -100;
  whole.x_max = 10000;
  whole.y_max = 10000;
  f.detections = {whole};
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok);
  ASSERT_TRUE(sel.objects[0].points.found) << sel.objects[0].points.note;
  EXPECT_TRUE(sel.objects[0].points.clipped);
  EXPECT_LT(sel.dynamic_points, sel.finite_points / 4);
  const auto removed = by_label(f, sel.objects[0].points.indices);
  EXPECT_GE(static_cast<double>(removed.count(kPerson) ? removed.at(kPerson) : 0),
            0.95 * static_cast<double>(sel.objects[0].points.indices.size()));
}

TEST(FrameSelection, ABadFrameIsReported) {
  Frame f = render(corridor(5.5), kCamera, small_intrinsics());
  f.height = 3;
  auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                 SemiDynamicParams{}, SelectionMode::semi_dynamic);
  EXPECT_FALSE(sel.ok);
  EXPECT_EQ(sel.failure, "frame cloud does not match width x height");
  f = render(corridor(5.5), kCamera, small_intrinsics());
  f.cloud_camera.label.pop_back();
  sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                            SemiDynamicParams{}, SelectionMode::semi_dynamic);
  EXPECT_FALSE(sel.ok);
  EXPECT_EQ(sel.failure, "frame cloud channels do not match its points");
}

// --- motion evidence (our refinement of the lambda rule, moving sequences) ---

// Two frames of a robot 0.5 m apart (exact poses): the person walks 0.6 m with the carried box
// and passes box B, within lambda of it in frame 0 only.
struct TwoFrames {
  std::vector<Frame> frames;
  std::vector<Eigen::Isometry3d> T_map_camera;
  std::vector<FrameSelection> selections;
};
// `box_b_class_1` empty: frame 1's detector misses box B; `carried_1` false: the carried box.
TwoFrames person_passing_box_b(const SemiDynamicParams& params, const char* box_b_class_1 = "box",
                               bool carried_1 = true) {
  TwoFrames t;
  for (int k = 0; k < 2; ++k) {
    const Eigen::Isometry3d T = camera_looking_along_x({0.5 * k, 0.0, 0.8});
    Frame f = render(corridor(7.6 + 0.6 * k), T, small_intrinsics(), 13.0);
    f.detections.push_back(detection_of(f, kPerson, "person"));
    if (k == 0 || carried_1) f.detections.push_back(detection_of(f, kCarried, "box"));
    const std::string b_class = k == 1 ? box_b_class_1 : "box";
    if (!b_class.empty()) f.detections.push_back(detection_of(f, kBoxB, b_class));
    t.selections.push_back(select_frame_points(f, SemanticClasses::defaults(),
                                               DetectionPointsParams{}, params,
                                               SelectionMode::semi_dynamic));
    t.frames.push_back(std::move(f));
    t.T_map_camera.push_back(T);
  }
  return t;
}

TEST(MotionEvidence, ARestingBoxAPersonWalksPastIsNotCarriedButTheCarriedBoxIs) {
  TwoFrames t = person_passing_box_b(SemiDynamicParams{});
  ASSERT_TRUE(t.selections[0].ok && t.selections[1].ok);
  // The paper's rule alone, frame 0: both boxes are within lambda of the person.
  ASSERT_TRUE(t.selections[0].objects[1].treated_dynamic);
  ASSERT_TRUE(t.selections[0].objects[2].treated_dynamic)
      << t.selections[0].objects[2].nearest_dynamic_distance;
  ASSERT_FALSE(t.selections[1].objects[2].treated_dynamic)
      << t.selections[1].objects[2].nearest_dynamic_distance;
  const std::vector<std::size_t> map_before = t.selections[0].map_indices;
  ASSERT_TRUE(apply_motion_evidence(t.frames, t.T_map_camera, SemiDynamicParams{}, &t.selections));
  const FrameSelection& s = t.selections[0];
  EXPECT_TRUE(s.objects[1].treated_dynamic) << "the carried box moved 0.6 m with the person";
  EXPECT_FALSE(s.objects[1].resting_by_motion);
  EXPECT_FALSE(s.objects[2].treated_dynamic) << "box B stayed where frame 1 saw it";
  EXPECT_TRUE(s.objects[2].resting_by_motion);
  EXPECT_EQ(s.carried_objects, 1u);
  EXPECT_EQ(s.resting_by_motion, 1u);
  // Box B serves registration again, never the map; the map is unchanged.
  const auto reg = by_label(t.frames[0], s.registration_indices);
  EXPECT_GE(reg.at(kBoxB), pixels_of(t.frames[0], kBoxB).size() * 8 / 10);
  EXPECT_EQ(reg.count(kCarried), 0u);
  EXPECT_EQ(reg.count(kPerson), 0u);
  EXPECT_EQ(s.map_indices, map_before);
  EXPECT_EQ(s.semi_dynamic_points, s.objects[2].points.indices.size());
  // Frame 1 had nothing to change.
  EXPECT_EQ(t.selections[1].resting_by_motion, 0u);
  EXPECT_TRUE(t.selections[1].objects[1].treated_dynamic);
}

// Without a detection in frame 1 the depth image answers: box B's points meet frame 1's returns
// at their own depth (still there), the carried box's old place is seen past or hidden (gone).
TEST(MotionEvidence, TheAdjacentFramesDepthAnswersWhereTheirDetectorSawNothing) {
  for (const char* b_class : {"", "chair"}) {
    TwoFrames t = person_passing_box_b(SemiDynamicParams{}, b_class, /*carried_1=*/false);
    ASSERT_TRUE(t.selections[0].objects[2].treated_dynamic);
    ASSERT_TRUE(
        apply_motion_evidence(t.frames, t.T_map_camera, SemiDynamicParams{}, &t.selections));
    EXPECT_TRUE(t.selections[0].objects[2].resting_by_motion) << "box B, frame 1 class " << b_class;
    EXPECT_FALSE(t.selections[0].objects[2].treated_dynamic);
    EXPECT_TRUE(t.selections[0].objects[1].treated_dynamic) << "the carried box moved";
    EXPECT_FALSE(t.selections[0].objects[1].resting_by_motion);
  }
  // The carried box alone, 0.6 m a frame: no depth within carried_min_motion = 0.3 m of its old
  // place. Allowed 0.7 m, its old points meet frame 1's returns from it: "resting".
  SemiDynamicParams loose;
  loose.carried_min_motion = 0.7;
  TwoFrames t = person_passing_box_b(loose, "", /*carried_1=*/false);
  ASSERT_TRUE(apply_motion_evidence(t.frames, t.T_map_camera, loose, &t.selections));
  EXPECT_TRUE(t.selections[0].objects[1].resting_by_motion);
}

// Box B pushed along the corridor by `shift` between the frames (no one carries it): resting
// while it moved less than carried_min_motion (0.3 m), carried (as the lambda rule said) beyond.
// Both answers agree: its centroid moves by the shift, and the depth of its front face too.
TEST(MotionEvidence, ABoxThatMovedLessThanTheMinimumMotionIsRestingAndMoreIsNot) {
  for (double shift : {0.0, 0.2, 0.25, 0.35, 0.45}) {
    for (bool detected_1 : {true, false}) {
      TwoFrames t;
      for (int k = 0; k < 2; ++k) {
        const Eigen::Isometry3d T = camera_looking_along_x({0.5 * k, 0.0, 0.8});
        std::vector<SceneBox> scene = corridor(7.6 + 0.6 * k);
        for (SceneBox& b : scene) {
          if (b.id == kBoxB && k == 1) b.min.x() += shift, b.max.x() += shift;
        }
        Frame f = render(scene, T, small_intrinsics(), 13.0);
        f.detections.push_back(detection_of(f, kPerson, "person"));
        f.detections.push_back(detection_of(f, kCarried, "box"));
        if (k == 0 || detected_1) f.detections.push_back(detection_of(f, kBoxB, "box"));
        t.selections.push_back(select_frame_points(f, SemanticClasses::defaults(),
                                                   DetectionPointsParams{}, SemiDynamicParams{},
                                                   SelectionMode::semi_dynamic));
        t.frames.push_back(std::move(f));
        t.T_map_camera.push_back(T);
      }
      ASSERT_TRUE(t.selections[0].objects[2].treated_dynamic);
      ASSERT_TRUE(
          apply_motion_evidence(t.frames, t.T_map_camera, SemiDynamicParams{}, &t.selections));
      const bool resting = shift < 0.3;
      EXPECT_EQ(t.selections[0].objects[2].resting_by_motion, resting)
          << "shift " << shift << " detected in frame 1 " << detected_1;
      EXPECT_EQ(t.selections[0].objects[2].treated_dynamic, !resting) << shift;
    }
  }
}

TEST(MotionEvidence, ThePapersRuleOneFrameOrBadSizesLeaveTheLambdaRule) {
  SemiDynamicParams paper;
  paper.carried_rule = "lambda";
  TwoFrames t = person_passing_box_b(paper);
  ASSERT_TRUE(apply_motion_evidence(t.frames, t.T_map_camera, paper, &t.selections));
  EXPECT_TRUE(t.selections[0].objects[2].treated_dynamic);
  EXPECT_EQ(t.selections[0].resting_by_motion, 0u);

  // One frame alone has no motion evidence.
  TwoFrames one = person_passing_box_b(SemiDynamicParams{});
  one.frames.pop_back();
  one.T_map_camera.pop_back();
  one.selections.pop_back();
  ASSERT_TRUE(
      apply_motion_evidence(one.frames, one.T_map_camera, SemiDynamicParams{}, &one.selections));
  EXPECT_TRUE(one.selections[0].objects[2].treated_dynamic);

  TwoFrames bad = person_passing_box_b(SemiDynamicParams{});
  bad.T_map_camera.pop_back();
  EXPECT_FALSE(
      apply_motion_evidence(bad.frames, bad.T_map_camera, SemiDynamicParams{}, &bad.selections));
  EXPECT_FALSE(apply_motion_evidence(bad.frames, bad.T_map_camera, SemiDynamicParams{}, nullptr));
}

// --- predicted detections (ours: a missed person or carried box, predicted from its neighbours)
// ---

// Three frames of a robot 0.5 m apart (exact poses), the person walking 0.6 m a frame with the
// carried box towards box B (never detected: an undetected static object next to the path).
// Frame `missed` has no detection of the person or the carried box (-1: none missed).
struct Sequence3 {
  std::vector<Frame> frames;
  std::vector<Eigen::Isometry3d> T_map_camera;
  std::vector<FrameSelection> selections;
};
Sequence3 person_walking(int missed, bool any_detections = true) {
  Sequence3 t;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T = camera_looking_along_x({0.5 * k, 0.0, 0.8});
    Frame f = render(corridor(5.5 + 0.6 * k), T, small_intrinsics(), 13.0);
    if (any_detections && k != missed) {
      f.detections.push_back(detection_of(f, kPerson, "person"));
      f.detections.push_back(detection_of(f, kCarried, "box"));
    }
    if (any_detections) f.detections.push_back(detection_of(f, kDoor, "door"));
    t.selections.push_back(select_frame_points(f, SemanticClasses::defaults(),
                                               DetectionPointsParams{}, SemiDynamicParams{},
                                               SelectionMode::semi_dynamic));
    t.frames.push_back(std::move(f));
    t.T_map_camera.push_back(T);
  }
  return t;
}

TEST(PredictedDetections, APersonMissedInTheMiddleOrTheLastFrameIsStillRemoved) {
  for (int missed : {1, 2}) {
    Sequence3 t = person_walking(missed);
    const Frame& f = t.frames[static_cast<std::size_t>(missed)];
    const FrameSelection& s = t.selections[static_cast<std::size_t>(missed)];
    const std::size_t person = pixels_of(f, kPerson).size();
    const std::size_t carried = pixels_of(f, kCarried).size();
    ASSERT_GT(person, 100u);
    ASSERT_GT(carried, 20u);
    ASSERT_EQ(by_label(f, s.map_indices).at(kPerson), person) << "the detector missed them";
    ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{},
                                          SemiDynamicParams{}, &t.selections));
    EXPECT_GE(s.predicted_objects, 1u) << "frame " << missed;
    const auto reg = by_label(f, s.registration_indices);
    const auto map = by_label(f, s.map_indices);
    // The person's bottom 3 cm is floor band: a few pixels may stay (as with a detection).
    EXPECT_LE(map.count(kPerson) ? map.at(kPerson) : 0u, person / 50) << "frame " << missed;
    EXPECT_LE(map.count(kCarried) ? map.at(kCarried) : 0u, carried / 50) << "frame " << missed;
    EXPECT_LE(reg.count(kPerson) ? reg.at(kPerson) : 0u, person / 50) << "frame " << missed;
    // Frames whose detector fired are unchanged.
    for (std::size_t k = 0; k < 3; ++k) {
      if (static_cast<int>(k) != missed) {
        EXPECT_EQ(t.selections[k].predicted_objects, 0u);
      }
    }
  }
}

TEST(PredictedDetections, AStaticObjectIsNeverTakenByAPrediction) {
  for (int missed : {1, 2}) {
    Sequence3 t = person_walking(missed);
    ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{},
                                          SemiDynamicParams{}, &t.selections));
    const Frame& f = t.frames[static_cast<std::size_t>(missed)];
    const auto taken =
        by_label(f, t.selections[static_cast<std::size_t>(missed)].predicted_indices);
    for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
      EXPECT_EQ(taken.count(label), 0u) << "label " << label << ", frame " << missed;
    }
    // The floor at the person's feet may go with them, as with a detection (bottom band).
    EXPECT_LE(taken.count(kFloor) ? taken.at(kFloor) : 0u, 20u);
  }
  // Held in place (one neighbour, no velocity) over box B, the prediction finds box B's cluster,
  // which the other frame's depth image sees at its own depth: occupied, not taken.
  Sequence3 t = person_walking(1);
  t.selections[2] = select_frame_points(t.frames[2], SemanticClasses::defaults(),
                                        DetectionPointsParams{}, SemiDynamicParams{},
                                        SelectionMode::all);  // frame 2 gives no objects
  SemiDynamicParams wide;
  wide.predict_margin = 2.0;
  ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{}, wide,
                                        &t.selections));
  const auto taken = by_label(t.frames[1], t.selections[1].predicted_indices);
  for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
    EXPECT_EQ(taken.count(label), 0u) << "label " << label << " (wide margin)";
  }
}

/// The person standing at x = 3 m with the box (both detected in frame 0 only), seen from
/// x = 0, 0.5 and 1.0 m; frame 2 no longer holds them and renders to `last_range` [m].
Sequence3 person_standing_then_gone(double last_range) {
  Sequence3 t;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T = camera_looking_along_x({0.5 * k, 0.0, 0.8});
    Frame f = render(k < 2 ? corridor(3.0) : corridor(3.0, false, false), T, small_intrinsics(),
                     k == 2 ? last_range : 13.0);
    if (k == 0) {
      f.detections.push_back(detection_of(f, kPerson, "person"));
      f.detections.push_back(detection_of(f, kCarried, "box"));
    }
    t.selections.push_back(select_frame_points(f, SemanticClasses::defaults(),
                                               DetectionPointsParams{}, SemiDynamicParams{},
                                               SelectionMode::semi_dynamic));
    t.frames.push_back(std::move(f));
    t.T_map_camera.push_back(T);
  }
  return t;
}

/// The sequence after the predictions of missed detections with occupied_floor_band = band [m].
Sequence3 predicted_with_floor_band(Sequence3 s, double band) {
  SemiDynamicParams p;
  p.occupied_floor_band = band;
  EXPECT_TRUE(predict_missed_detections(s.frames, s.T_map_camera, DetectionPointsParams{}, p,
                                        &s.selections));
  return s;
}

// A person standing at x = 3 m with the box, detected in frame 0, missed in frame 1, gone by
// frame 2 (no velocity: held at frame 0's place). Projected into frame 0, the predicted person's
// points meet frame 0's person (its pixels are no answer) and, at their feet, the floor, within
// carried_min_motion of the feet's depth: "still there", and nothing else answers. The floor
// answers for the floor only (occupied_floor_band): with it the person is taken. Without it
// their place was "occupied" and the whole person stayed in frame 1's map (session 8); since
// session 9 frame 1 (no detection) has its floor plane too, its candidates no longer hold the
// floor, the few floor answers at the feet no longer outvote the rest, and the person is taken
// with 0 as well (the box, which frame 0 sees nothing but itself behind, is taken in both).
TEST(PredictedDetections, TheFloorAtAPersonsFeetDoesNotMakeTheirPlaceOccupied) {
  const Sequence3 t = person_standing_then_gone(13.0);
  const std::size_t person = pixels_of(t.frames[1], kPerson).size();
  ASSERT_GT(person, 100u);
  for (double band : {0.05, 0.0}) {
    const Sequence3 s = predicted_with_floor_band(t, band);
    const auto map = by_label(s.frames[1], s.selections[1].map_indices);
    const std::size_t left = map.count(kPerson) ? map.at(kPerson) : 0u;
    EXPECT_EQ(map.count(kCarried), 0u) << "band " << band;
    EXPECT_EQ(s.selections[1].predicted_objects, 2u) << "band " << band;
    EXPECT_LE(left, person / 50) << "band " << band;
  }
}

// Frame 1's detector found nothing at all (the person, the box and the door missed), so
// select_frame_points() estimated no floor plane there. The prediction estimates it: without
// the floor set aside the person's feet are one cluster with the floor (corridor-rich seed 8
// frame 1, session 9: 126 px of feet stayed in the map).
TEST(PredictedDetections, AMissedPersonIsTakenWithoutTheFloorInAFrameWithNoDetections) {
  Sequence3 t = person_walking(1);
  t.frames[1].detections.clear();
  t.selections[1] =
      select_frame_points(t.frames[1], SemanticClasses::defaults(), DetectionPointsParams{},
                          SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_FALSE(t.selections[1].floor.valid) << "no detections: no floor estimated";
  const Frame& f = t.frames[1];
  const std::size_t person = pixels_of(f, kPerson).size();
  ASSERT_GT(person, 100u);
  ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{},
                                        SemiDynamicParams{}, &t.selections));
  const FrameSelection& s = t.selections[1];
  EXPECT_TRUE(s.floor.valid);
  EXPECT_GE(s.predicted_objects, 1u);
  const auto map = by_label(f, s.map_indices);
  EXPECT_LE(map.count(kPerson) ? map.at(kPerson) : 0u, person / 50);
  const auto taken = by_label(f, s.predicted_indices);
  EXPECT_LE(taken.count(kFloor) ? taken.at(kFloor) : 0u, 20u) << "the floor is not the person's";
}

// The person walks on with the box; frame 2's detector misses the box but finds the person, and
// the odometry prior the prediction runs under puts frames 1 and 2 `slip` too far along x (a
// wheel slip in step 0-1). Constant velocity from frames 0 and 1 then puts the box `slip` beyond
// its place as frame 2 sees it (corridor seed 12 frame 0, session 9).
// The box is held beside the person (as the simulator's corridor), 0.1 m apart: not one cluster
// with them, so frame 2's person detection does not take it.
// beside_wall: the box is held close beside the left wall (7 cm from it) and the person
// walks nearer the corridor's middle, as in AMissedBoxHeldBesideAWallIsTakenAsItsWholeCluster.
Sequence3 box_missed_under_a_slip(double slip, bool beside_wall = false) {
  Sequence3 t;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d T = camera_looking_along_x({0.5 * k, 0.0, 0.8});
    const double x = 5.5 + 0.6 * k;
    std::vector<SceneBox> scene = corridor(x);
    for (SceneBox& b : scene) {
      if (b.id == kCarried && beside_wall)
        b = {{x - 0.1, 0.6, 0.8}, {x + 0.3, 0.93, 1.2}, kCarried};
      if (b.id == kCarried && !beside_wall)
        b = {{x - 0.1, 0.05, 0.8}, {x + 0.3, 0.45, 1.2}, kCarried};
      if (b.id == kPerson && beside_wall) b = {{x, 0.05, 0.0}, {x + 0.3, 0.45, 1.75}, kPerson};
    }
    Frame f = render(scene, T, small_intrinsics(), 13.0);
    f.detections.push_back(detection_of(f, kPerson, "person"));
    if (k != 2) f.detections.push_back(detection_of(f, kCarried, "box"));
    f.detections.push_back(detection_of(f, kDoor, "door"));
    t.selections.push_back(select_frame_points(f, SemanticClasses::defaults(),
                                               DetectionPointsParams{}, SemiDynamicParams{},
                                               SelectionMode::semi_dynamic));
    t.frames.push_back(std::move(f));
    Eigen::Isometry3d prior = T;
    if (k > 0) prior.translation().x() += slip;
    t.T_map_camera.push_back(prior);
  }
  return t;
}

// The carried box left in frame 2's map after the prediction.
std::size_t carried_left(Sequence3 t, const SemiDynamicParams& p) {
  EXPECT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{}, p,
                                        &t.selections));
  const auto taken = by_label(t.frames[2], t.selections[2].predicted_indices);
  for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
    EXPECT_EQ(taken.count(label), 0u) << "label " << label;
  }
  const auto map = by_label(t.frames[2], t.selections[2].map_indices);
  return map.count(kCarried) ? map.at(kCarried) : 0u;
}

// 0.8 m off, the region (the box grown by 0.3 m) holds none of the box. From its carrier, found
// in frame 2, at its offset from them in frame 1 (predict_from_carrier), it is where frame 2 sees
// it.
TEST(PredictedDetections, AMissedCarriedBoxIsPredictedFromItsCarrierNotThroughTheOdometryError) {
  const Sequence3 t = box_missed_under_a_slip(0.8);
  const std::size_t carried = pixels_of(t.frames[2], kCarried).size();
  ASSERT_GT(carried, 20u);
  SemiDynamicParams p;
  EXPECT_LE(carried_left(t, p), carried / 50);
  p.predict_from_carrier = false;
  EXPECT_GT(carried_left(t, p), carried / 2) << "constant velocity through the odometry error";
}

// Grown by 0.6 m, frame 1's predicted regions reach box B, undetected, resting next to the
// person's path, and the wall beside them. Clustered over the whole window
// (predict_whole_clusters), the wall reaches far beyond the region: background; box B lies
// inside it, but frames 0 and 2 see it in place: left out, and the person is still taken.
TEST(PredictedDetections, AStaticObjectInAWidePredictedRegionIsLeftOutAndThePersonTaken) {
  for (bool whole : {true, false}) {
    Sequence3 t = person_walking(1);
    SemiDynamicParams p;
    p.predict_margin = 0.6;
    p.predict_whole_clusters = whole;
    ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{}, p,
                                          &t.selections));
    const Frame& f = t.frames[1];
    const auto taken = by_label(f, t.selections[1].predicted_indices);
    for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
      EXPECT_EQ(taken.count(label), 0u) << "label " << label << ", whole " << whole;
    }
    const auto map = by_label(f, t.selections[1].map_indices);
    EXPECT_LE(map.count(kPerson) ? map.at(kPerson) : 0u, pixels_of(f, kPerson).size() / 50)
        << "whole " << whole;
  }
}

// The scene of the test above, with frame 2 (the person gone) placed at x = 1.0 m and its depth
// ending at `range` (the simulator's sensor ends at 4.5 m): the rays through the missed
// person's places pass above the floor to the far corridor and return nothing, except those past
// their feet, which meet the floor within carried_min_motion behind them: "still there", and
// nothing says "gone". With the floor answering for the floor only (occupied_floor_band) those
// are no answer and the person is taken; with 0 the place is "occupied" and the person stays in
// frame 1's map (session 8's failure on the corridors, which session 9's frame-1 floor plane
// alone does not fix here).
TEST(PredictedDetections, TheFloorPastAPersonsFeetDoesNotOutvoteWhereTheOtherFramesRangeEnds) {
  for (double range : {2.2, 2.4}) {
    const Sequence3 t = person_standing_then_gone(range);
    const std::size_t person = pixels_of(t.frames[1], kPerson).size();
    ASSERT_GT(person, 100u);
    for (double band : {0.05, 0.0}) {
      const Sequence3 s = predicted_with_floor_band(t, band);
      const auto map = by_label(s.frames[1], s.selections[1].map_indices);
      const std::size_t left = map.count(kPerson) ? map.at(kPerson) : 0u;
      if (band > 0.0) {
        EXPECT_LE(left, person / 50) << "range " << range;
      } else {
        EXPECT_GT(left, person / 2) << "range " << range << ": refused without the band";
      }
      const auto taken = by_label(s.frames[1], s.selections[1].predicted_indices);
      for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
        EXPECT_EQ(taken.count(label), 0u) << "label " << label << ", range " << range;
      }
    }
  }
}

// A carried box held close beside the left wall (7 cm from it), detected in frames 0-1 and
// missed in frame 2, where its carrier is found: predicted from the carrier (exactly, or under a
// 0.3 m slip of the prior), its region (the box grown by predict_margin) reaches into the wall.
// Clustered over the whole window (predict_whole_clusters) the wall is one cluster reaching far
// beyond the region (background) and the box's cluster lies within it: taken whole. With the
// candidates cut to the region first (the rule off), nothing is taken and the box stays in frame
// 2's map.
TEST(PredictedDetections, AMissedBoxHeldBesideAWallIsTakenAsItsWholeCluster) {
  for (double slip : {0.0, 0.3}) {
    for (bool whole : {true, false}) {
      Sequence3 t = box_missed_under_a_slip(slip, true);
      ASSERT_EQ(t.selections[1].carried_objects, 1u) << "carried in frame 1";
      const std::size_t carried = pixels_of(t.frames[2], kCarried).size();
      ASSERT_GT(carried, 50u);
      SemiDynamicParams p;
      p.predict_whole_clusters = whole;
      ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{}, p,
                                            &t.selections));
      const auto taken = by_label(t.frames[2], t.selections[2].predicted_indices);
      for (std::uint32_t label : {kBoxA, kBoxB, kDoor, kWallLeft, kWallRight, kEnd}) {
        EXPECT_EQ(taken.count(label), 0u) << "label " << label << ", slip " << slip;
      }
      const auto map = by_label(t.frames[2], t.selections[2].map_indices);
      const std::size_t left = map.count(kCarried) ? map.at(kCarried) : 0u;
      if (whole) {
        EXPECT_LE(left, carried / 50) << "slip " << slip;
      } else {
        EXPECT_GT(left, carried / 2) << "slip " << slip << ": cut to the region, the box stays";
      }
    }
  }
}

TEST(PredictedDetections, NoDetectionsOrThePredictionOffChangeNothing) {
  Sequence3 t = person_walking(-1, /*any_detections=*/false);
  const std::vector<FrameSelection> before = t.selections;
  ASSERT_TRUE(predict_missed_detections(t.frames, t.T_map_camera, DetectionPointsParams{},
                                        SemiDynamicParams{}, &t.selections));
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(t.selections[k].predicted_objects, 0u);
    EXPECT_EQ(t.selections[k].map_indices, before[k].map_indices);
    EXPECT_EQ(t.selections[k].registration_indices, before[k].registration_indices);
  }
  SemiDynamicParams off;
  off.predict_missed = false;
  Sequence3 m = person_walking(1);
  const std::vector<std::size_t> map_before = m.selections[1].map_indices;
  ASSERT_TRUE(predict_missed_detections(m.frames, m.T_map_camera, DetectionPointsParams{}, off,
                                        &m.selections));
  EXPECT_EQ(m.selections[1].map_indices, map_before);
  m.T_map_camera.pop_back();
  EXPECT_FALSE(predict_missed_detections(m.frames, m.T_map_camera, DetectionPointsParams{},
                                         SemiDynamicParams{}, &m.selections));
}

TEST(MaskedFrame, KeepsOnlyTheSelectedPixelsInTheOrganizedLayout) {
  const Frame f = detected_corridor(5.5);
  const auto sel = select_frame_points(f, SemanticClasses::defaults(), DetectionPointsParams{},
                                       SemiDynamicParams{}, SelectionMode::semi_dynamic);
  ASSERT_TRUE(sel.ok);
  std::vector<std::size_t> keep = sel.map_indices;
  keep.push_back(f.cloud_camera.size() + 7);  // out of range: ignored
  const Frame m = masked_frame(f, keep);
  ASSERT_EQ(m.cloud_camera.size(), f.cloud_camera.size());
  EXPECT_EQ(m.width, f.width);
  EXPECT_EQ(m.detections.size(), f.detections.size());
  const std::set<std::size_t> kept(sel.map_indices.begin(), sel.map_indices.end());
  for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
    if (kept.count(i)) {
      ASSERT_EQ(m.cloud_camera.xyz[i], f.cloud_camera.xyz[i]) << i;
    } else {
      ASSERT_FALSE(m.cloud_camera.xyz[i].allFinite()) << i;
    }
  }
}

TEST(SelectionMode, NamesRoundTripAndUnknownNamesAreRejected) {
  for (SelectionMode m :
       {SelectionMode::all, SelectionMode::remove_dynamic, SelectionMode::semi_dynamic}) {
    SelectionMode back = SelectionMode::all;
    ASSERT_TRUE(parse_selection_mode(to_string(m), &back));
    EXPECT_EQ(back, m);
  }
  SelectionMode m = SelectionMode::all;
  EXPECT_FALSE(parse_selection_mode("people", &m));
}

}  // namespace
