// Anomalies: (a) a cupboard of a converged meta-room vanishes, moves, is hidden or unobserved,
// in a synthetic room seen from a sensor position; (b) sightings where history says the object
// never is, by track and by kind, against the smoothed probabilities computed by hand.

#include "core/anomaly.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace metaroom;

void add_box(PointCloud& c, Eigen::Vector3d lo, Eigen::Vector3d hi, double step,
             std::mt19937_64& rng) {
  std::normal_distribution<float> noise(0.0f, 0.002f);
  auto add = [&](double x, double y, double z) {
    c.xyz.emplace_back(static_cast<float>(x) + noise(rng), static_cast<float>(y) + noise(rng),
                       static_cast<float>(z) + noise(rng));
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

// A 6 x 5 m room, walls 2.4 m, sampled every 3 cm; the sensor stands at (3, 2.5, 1.2).
PointCloud room(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  PointCloud c;
  std::normal_distribution<float> noise(0.0f, 0.002f);
  for (double x = 0.0; x <= 6.0; x += 0.03)
    for (double y = 0.0; y <= 5.0; y += 0.03)
      c.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), noise(rng));
  for (double z = 0.0; z <= 2.4; z += 0.03) {
    for (double x = 0.0; x <= 6.0; x += 0.03) {
      c.xyz.emplace_back(static_cast<float>(x), noise(rng), static_cast<float>(z));
      c.xyz.emplace_back(static_cast<float>(x), 5.0f + noise(rng), static_cast<float>(z));
    }
    for (double y = 0.0; y <= 5.0; y += 0.03) {
      c.xyz.emplace_back(noise(rng), static_cast<float>(y), static_cast<float>(z));
      c.xyz.emplace_back(6.0f + noise(rng), static_cast<float>(y), static_cast<float>(z));
    }
  }
  c.sensor_origin = Eigen::Vector3f(3.0f, 2.5f, 1.2f);
  return c;
}

const Eigen::Vector3d kCupLo(0.5, 2.0, 0.0), kCupHi(1.0, 2.8, 1.8);

AnomalyParams test_params() {
  AnomalyParams p;
  p.angular_bin = 0.0175;  // 1 degree: the synthetic walls are sampled every 3 cm
  return p;
}

struct Scene {
  PointCloud metaroom, observation;
};

Scene scene() {
  std::mt19937_64 rng(1);
  Scene s{room(1), room(2)};
  add_box(s.metaroom, kCupLo, kCupHi, 0.02, rng);
  return s;
}

TEST(Anomaly, AVanishedCupboardOfAConvergedMetaRoomIsReportedWithEvidence) {
  Scene s = scene();
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.converged);
  ASSERT_EQ(r.anomalies.size(), 1u);
  const Anomaly& a = r.anomalies[0];
  EXPECT_EQ(a.type, "static_vanished");
  EXPECT_EQ(a.room, "office");
  EXPECT_LT((a.position - 0.5 * (kCupLo + kCupHi)).head<2>().norm(), 0.15);
  EXPECT_GE(a.seen_through, 0.6);
  EXPECT_NEAR(a.box.sides.z(), 1.8, 0.05);
  EXPECT_NE(a.evidence.find("seen through"), std::string::npos) << a.evidence;
  EXPECT_GT(r.seen_through, 0u);
}

TEST(Anomaly, AMovedCupboardSaysWhereItWent) {
  Scene s = scene();
  std::mt19937_64 rng(3);
  const Eigen::Vector3d shift(0.0, -1.5, 0.0);  // along the wall
  add_box(s.observation, kCupLo + shift, kCupHi + shift, 0.02, rng);
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.anomalies.size(), 1u);
  EXPECT_EQ(r.anomalies[0].type, "static_moved");
  EXPECT_LT((r.anomalies[0].moved_to - (0.5 * (kCupLo + kCupHi) + shift)).head<2>().norm(), 0.15);
}

TEST(Anomaly, ACupboardHalfHiddenBehindAPanelIsStillSeenGone) {
  // A panel between the sensor and the vanished cupboard hides the cupboard's points with
  // y < 2.5 (about 60 % of them); the sweep saw through the rest. Hidden points are no evidence
  // either way, so the share is judged over the observed ones: gone.
  Scene s = scene();
  std::mt19937_64 rng(7);
  add_box(s.observation, {2.0, 2.3, 0.0}, {2.3, 2.5, 2.2}, 0.02, rng);
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.anomalies.size(), 1u);
  const Anomaly& a = r.anomalies[0];
  EXPECT_EQ(a.type, "static_vanished");
  EXPECT_LT(a.seen_through, 0.6);  // of all its points: the old rule would not report it
  EXPECT_GT(a.seen_through, 0.2);
  EXPECT_GE(a.score, 0.9);  // of the observed ones
  EXPECT_GT(r.hidden, 0u);
}

TEST(Anomaly, AShelfThatFallsApartIntoBoardsIsOneAnomaly) {
  // Four boards 0.4 m apart: four clusters at 3 cm, but one vanished shelf.
  std::mt19937_64 rng(6);
  PointCloud metaroom = room(1), observation = room(2);
  for (double z : {0.4, 0.8, 1.2, 1.6})
    add_box(metaroom, {0.5, 2.0, z}, {0.9, 2.8, z + 0.02}, 0.02, rng);
  RemovedStructureInput in{&metaroom, 10, &observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.anomalies.size(), 1u);
  EXPECT_EQ(r.anomalies[0].type, "static_vanished");
  EXPECT_NEAR(r.anomalies[0].box.sides.z(), 1.22, 0.03);
  EXPECT_LT((r.anomalies[0].position - Eigen::Vector3d(0.7, 2.4, 1.0)).norm(), 0.1);
  // Parts farther apart than part_merge_distance stay separate anomalies.
  AnomalyParams apart = test_params();
  PointCloud two = room(1);
  add_box(two, {0.5, 0.5, 0.0}, {0.9, 1.0, 1.0}, 0.02, rng);
  add_box(two, {0.5, 3.5, 0.0}, {0.9, 4.0, 1.0}, 0.02, rng);
  RemovedStructureInput in2{&two, 10, &observation, "office", {}};
  EXPECT_EQ(detect_removed_structure(in2, apart).anomalies.size(), 2u);
}

TEST(Anomaly, ADeskSeenSparselyIsJoinedFromItsSmallPieces) {
  // A far desk top seen by a low-resolution sweep: rows 7 cm apart of 10-point strips 6 cm
  // apart, so at removed_tolerance (5 cm) it is 45 pieces of 10 points (office-week seed 2: two
  // moved desks of 484 and 488 missing points in 40-47 pieces, the largest 209 and 196). Pieces
  // are joined by footprint before the part minimum is applied; dropping the small ones first
  // (30 points, the earlier rule) left nothing to judge.
  PointCloud metaroom = room(1), observation = room(2);
  std::size_t desk = 0;
  for (int row = 0; row < 9; ++row)
    for (int strip = 0; strip < 5; ++strip)
      for (int k = 0; k < 10; ++k, ++desk)
        metaroom.xyz.emplace_back(static_cast<float>(4.0 + 0.24 * strip + 0.02 * k),
                                  static_cast<float>(1.0 + 0.07 * row), 0.75f);
  ASSERT_EQ(desk, 450u);
  RemovedStructureInput in{&metaroom, 10, &observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.anomalies.size(), 1u);
  EXPECT_EQ(r.anomalies[0].type, "static_vanished");
  EXPECT_EQ(r.anomalies[0].points, 450u);
  EXPECT_LT((r.anomalies[0].position - Eigen::Vector3d(4.59, 1.28, 0.75)).norm(), 0.05);
  AnomalyParams earlier = test_params();
  earlier.removed_min_piece_points = 30;
  EXPECT_TRUE(detect_removed_structure(in, earlier).anomalies.empty());
}

TEST(Anomaly, TwoEndPanelsOfOneKnownDeskFarApartAreOnePart) {
  // A moved desk whose top was never in the meta-room leaves its two end panels missing, 0.7 m
  // apart, each below removed_min_points (office-week seed 2, desk 2009: 252 and 118 points).
  // The footprints are too far apart to join; the desk's box (a track absorbed into the
  // meta-room) says they were one object.
  PointCloud metaroom = room(1), observation = room(2);
  for (const double x : {4.0, 4.7})
    for (double y = 1.0; y <= 1.6 + 1e-9; y += 0.04)
      for (double z = 0.05; z <= 0.7 + 1e-9; z += 0.04)
        metaroom.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                  static_cast<float>(z));
  const std::size_t panels = metaroom.size() - room(1).size();
  ASSERT_EQ(panels, 2u * 16u * 17u);
  RemovedStructureInput in{&metaroom, 10, &observation, "office", {}};
  const auto alone = detect_removed_structure(in, test_params());
  ASSERT_TRUE(alone.ok) << alone.failure;
  EXPECT_TRUE(alone.anomalies.empty());  // each panel alone is below removed_min_points
  ObjectBox desk;
  desk.centre = Eigen::Vector3d(4.35, 1.3, 0.375);
  desk.sides = Eigen::Vector3d(0.75, 0.65, 0.7);
  in.object_boxes = {desk};
  const auto joined = detect_removed_structure(in, test_params());
  ASSERT_TRUE(joined.ok) << joined.failure;
  ASSERT_EQ(joined.anomalies.size(), 1u);
  EXPECT_EQ(joined.anomalies[0].type, "static_vanished");
  EXPECT_EQ(joined.anomalies[0].points, panels);
  EXPECT_LT((joined.anomalies[0].position - Eigen::Vector3d(4.35, 1.3, 0.37)).norm(), 0.05);
  // A known object elsewhere joins nothing.
  desk.centre = Eigen::Vector3d(2.0, 4.0, 0.375);
  in.object_boxes = {desk};
  EXPECT_TRUE(detect_removed_structure(in, test_params()).anomalies.empty());
}

TEST(Anomaly, TheMetaRoomsObjectsAreTheRoomsOpenTracksLastSeenAsStructure) {
  auto track = [](std::int64_t id, const std::string& room, bool as_structure, bool open) {
    Track t;
    t.id = id;
    t.room = room;
    t.open = open;
    TrajectoryPoint tp;
    tp.room = room;
    tp.box.centre = Eigen::Vector3d(static_cast<double>(id), 0.0, 0.4);
    tp.box.sides = Eigen::Vector3d(1.0, 0.5, 0.8);
    tp.as_structure = as_structure;
    t.trajectory.push_back(tp);
    return t;
  };
  TrackSet set;
  set.tracks = {track(1, "office", true, true), track(2, "office", false, true),
                track(3, "kitchen", true, true), track(4, "office", true, false)};
  const auto boxes = metaroom_object_boxes(set, "office");
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_EQ(boxes[0].centre.x(), 1.0);
  EXPECT_TRUE(metaroom_object_boxes(set, "hall").empty());
}

TEST(Anomaly, AYoungMetaRoomJudgesNothing) {
  Scene s = scene();
  RemovedStructureInput in{&s.metaroom, 2, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok);
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(r.anomalies.empty());
}

TEST(Anomaly, ACupboardTheSweepBarelyLookedAtIsNoEvidenceEvenIfWhatItSawIsGone) {
  // A panel hides all of the vanished cupboard but a sliver at its far end (y > ~2.7): what the
  // sweep did observe of it was seen through, but that is a small share of its points.
  Scene s = scene();
  std::mt19937_64 rng(11);
  add_box(s.observation, {2.0, 1.5, 0.0}, {2.3, 2.58, 2.2}, 0.02, rng);
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  AnomalyParams p = test_params();
  const auto r = detect_removed_structure(in, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.anomalies.empty());
  // The cupboard is among the parts judged and not reported, with little of it seen through.
  bool cupboard_weak = false;
  for (const auto& w : r.weak)
    cupboard_weak |= (w.position - 0.5 * (kCupLo + kCupHi)).head<2>().norm() < 0.3 &&
                     w.seen_through < p.removed_min_observed && w.score >= 0.6;
  EXPECT_TRUE(cupboard_weak);
  // The same scene with the rule off is reported: the share observed is what decided it.
  p.removed_min_observed = 0.0;
  const auto off = detect_removed_structure(in, p);
  ASSERT_TRUE(off.ok);
  EXPECT_EQ(off.anomalies.size(), 1u);
}

TEST(Anomaly, HiddenOrUnobservedIsNoEvidence) {
  // A panel between the sensor and the cupboard: the cupboard's points are missing but hidden.
  Scene s = scene();
  std::mt19937_64 rng(4);
  add_box(s.observation, {2.0, 1.5, 0.0}, {2.3, 3.5, 2.2}, 0.02, rng);
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto hidden = detect_removed_structure(in, test_params());
  ASSERT_TRUE(hidden.ok);
  EXPECT_TRUE(hidden.anomalies.empty());
  EXPECT_GT(hidden.hidden, 0u);
  // An observation that only covers the other half of the room: unobserved.
  Scene t = scene();
  PointCloud half;
  half.sensor_origin = t.observation.sensor_origin;
  for (const auto& p : t.observation.xyz)
    if (p.x() > 3.2f) half.xyz.push_back(p);
  RemovedStructureInput in2{&t.metaroom, 10, &half, "office", {}};
  const auto unobserved = detect_removed_structure(in2, test_params());
  ASSERT_TRUE(unobserved.ok);
  EXPECT_TRUE(unobserved.anomalies.empty());
  EXPECT_GT(unobserved.unobserved, 0u);
}

TEST(Anomaly, NothingChangedMeansNoAnomaly) {
  Scene s = scene();
  std::mt19937_64 rng(5);
  add_box(s.observation, kCupLo, kCupHi, 0.02, rng);
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.anomalies.empty());
}

TEST(Anomaly, BadInputForRemovedStructureIsReported) {
  Scene s = scene();
  EXPECT_FALSE(detect_removed_structure({}, test_params()).ok);
  s.observation.sensor_origin.x() = std::nanf("");
  RemovedStructureInput in{&s.metaroom, 10, &s.observation, "office", {}};
  const auto r = detect_removed_structure(in, test_params());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("sensor origin"), std::string::npos) << r.failure;
}

std::vector<Sighting> at(const std::string& room, int n, Eigen::Vector3d p) {
  return std::vector<Sighting>(static_cast<std::size_t>(n), Sighting{room, p});
}

TEST(Anomaly, UnusualRoomAndPlaceFollowTheSmoothedCounts) {
  const AnomalyParams p;
  // 12 sightings in the corridor, now in the kitchen: p = 1 / 14.
  auto c = check_location(at("corridor", 12, {1, 1, 0}), {"kitchen", {5, 5, 0}}, p);
  EXPECT_TRUE(c.anomalous);
  EXPECT_EQ(c.type, "unusual_room");
  EXPECT_DOUBLE_EQ(c.room_probability, 1.0 / 14.0);
  // Too little history to judge.
  EXPECT_FALSE(
      check_location(at("corridor", p.min_history - 1, {1, 1, 0}), {"kitchen", {}}, p).anomalous);
  // Mostly in the kitchen: fine.
  auto h = at("corridor", 6, {1, 1, 0});
  auto k = at("kitchen", 6, {5, 5, 0});
  h.insert(h.end(), k.begin(), k.end());
  EXPECT_FALSE(check_location(h, {"kitchen", {5.2, 5, 0}}, p).anomalous);
  // 25 sightings in one corner of the room, now 3 m away: p(place) = 1 / 27.
  const auto place = check_location(at("office", 25, {1, 1, 0}), {"office", {4, 1, 0}}, p);
  EXPECT_TRUE(place.anomalous);
  EXPECT_EQ(place.type, "unusual_place");
  EXPECT_DOUBLE_EQ(place.place_probability, 1.0 / 27.0);
  EXPECT_EQ(place.near, 0);
  // Within the place radius: fine.
  EXPECT_FALSE(check_location(at("office", 25, {1, 1, 0}), {"office", {1.8, 1, 0}}, p).anomalous);
}

Track track_with(std::int64_t id, const std::string& kind, const std::string& room, int n,
                 Eigen::Vector3d pos) {
  Track t;
  t.id = id;
  t.kind = kind;
  t.room = room;
  for (int i = 0; i < n; ++i) {
    TrajectoryPoint tp;
    tp.room = room;
    tp.centroid = pos;
    t.trajectory.push_back(tp);
  }
  return t;
}

TEST(Anomaly, ABicycleInTheKitchenIsJudgedByAllBicycles) {
  TrackSet tracks;
  for (int i = 0; i < 3; ++i)
    tracks.tracks.push_back(track_with(i + 1, "bicycle", "corridor", 4, {1.0 * i, 0, 0}));
  tracks.tracks.push_back(track_with(4, "bicycle", "kitchen", 1, {8, 8, 0}));  // new today
  tracks.tracks.push_back(track_with(5, "chair", "kitchen", 1, {9, 8, 0}));    // new, no history
  ReidResult reid;
  reid.ok = true;
  reid.matches.push_back({4, true, false, {}});
  reid.matches.push_back({5, true, false, {}});
  const auto anomalies = location_anomalies(tracks, reid, "kitchen", AnomalyParams{});
  ASSERT_EQ(anomalies.size(), 1u);
  const Anomaly& a = anomalies[0];
  EXPECT_EQ(a.type, "unusual_room");
  EXPECT_EQ(a.track_id, 4);
  EXPECT_EQ(a.kind, "bicycle");
  EXPECT_EQ(a.history, 12);
  EXPECT_DOUBLE_EQ(a.room_probability, 1.0 / 14.0);
  EXPECT_NE(a.evidence.find("kind 'bicycle'"), std::string::npos) << a.evidence;
}

TEST(Anomaly, AKindNeverSeenInTheRoomIsUnusualOnceTheRoomIsWellKnown) {
  // The office has been observed 12 times (its desk track counts every visit); a bicycle, a
  // kind no track has ever had, appears: too rare to judge by its own sightings, so judged by
  // the room: p(kind | office) = (0 + 1) / (11 + 2).
  const AnomalyParams p;
  auto make = [](int visits, bool bicycle_before) {
    TrackSet tracks;
    Track desk = track_with(1, "desk", "office", 12, {1, 1, 0});
    desk.visits = visits;
    tracks.tracks.push_back(desk);
    if (bicycle_before) {
      Track old = track_with(2, "bicycle", "office", 1, {3, 3, 0});
      old.trajectory[0].stamp_ns = 5;
      old.visits = 3;
      tracks.tracks.push_back(old);
    }
    tracks.tracks.push_back(track_with(3, "bicycle", "office", 1, {2, 2, 0}));
    return tracks;
  };
  ReidResult reid;
  reid.ok = true;
  reid.matches.push_back({3, true, false, {}});
  const auto found = location_anomalies(make(12, false), reid, "office", p);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].type, "unusual_kind");
  EXPECT_EQ(found[0].kind, "bicycle");
  EXPECT_EQ(found[0].history, 11);
  EXPECT_DOUBLE_EQ(found[0].room_probability, 1.0 / 13.0);
  EXPECT_NE(found[0].evidence.find("0 of 11"), std::string::npos) << found[0].evidence;
  // A young room (7 earlier observations < min_history) judges nothing.
  EXPECT_TRUE(location_anomalies(make(8, false), reid, "office", p).empty());
  // Seen once before in this room: p = 2 / 13 >= 0.1.
  EXPECT_TRUE(location_anomalies(make(12, true), reid, "office", p).empty());
}

TEST(Anomaly, AKnownTrackIsJudgedByItsOwnEarlierSightings) {
  TrackSet tracks;
  Track t = track_with(7, "", "office", 20, {1, 1, 0});
  TrajectoryPoint now;
  now.room = "office";
  now.centroid = {4.5, 3, 0};
  t.trajectory.push_back(now);
  tracks.tracks.push_back(t);
  ReidResult reid;
  reid.ok = true;
  reid.matches.push_back({7, false, false, {}});
  const auto anomalies = location_anomalies(tracks, reid, "office", AnomalyParams{});
  ASSERT_EQ(anomalies.size(), 1u);
  EXPECT_EQ(anomalies[0].type, "unusual_place");
  EXPECT_EQ(anomalies[0].history, 20);
  EXPECT_DOUBLE_EQ(anomalies[0].place_probability, 1.0 / 22.0);
}

TEST(Anomaly, ATrackThatWandersIsJudgedByItsKindNotByItself) {
  // A laptop track: 12 sightings in room b, a different desk each time (moves every time, there
  // half the visits: dynamic by its history), now matched in room a. By its own sightings it is
  // an unusual_room (p = 1 / 14); judged by its kind, with another laptop seen 10 times in room
  // a, it is not. A chair that moved once in 13 sightings (semi-dynamic) is still judged by
  // itself.
  TrackSet tracks;
  Track laptop = track_with(1, "laptop", "b", 12, {10, 0, 0});
  for (std::size_t i = 0; i < laptop.trajectory.size(); ++i)
    laptop.trajectory[i].centroid.x() += i % 2 == 0 ? 0.0 : 1.5;
  laptop.visits = 24;
  TrajectoryPoint now;
  now.room = "a";
  now.centroid = {0, 0, 0};
  laptop.trajectory.push_back(now);
  laptop.room = "a";
  tracks.tracks.push_back(laptop);
  tracks.tracks.push_back(track_with(2, "laptop", "a", 10, {0.5, 0, 0}));
  Track chair = track_with(3, "chair", "b", 12, {12, 2, 0});
  chair.visits = 13;
  chair.trajectory.push_back(now);
  chair.trajectory.back().centroid = {2, 2, 0};
  chair.room = "a";
  tracks.tracks.push_back(chair);
  ReidResult reid;
  reid.ok = true;
  reid.matches.push_back({1, false, true, {}});
  reid.matches.push_back({3, false, true, {}});
  const ObjectClassParams classes;
  ASSERT_EQ(classify_track(tracks.tracks[0], classes).track_class, TrackClass::dynamic);
  ASSERT_EQ(classify_track(tracks.tracks[2], classes).track_class, TrackClass::semi_dynamic);
  const auto by_track = location_anomalies(tracks, reid, "a", AnomalyParams{});
  ASSERT_EQ(by_track.size(), 2u);
  EXPECT_EQ(by_track[0].track_id, 1);
  EXPECT_EQ(by_track[0].type, "unusual_room");
  EXPECT_DOUBLE_EQ(by_track[0].room_probability, 1.0 / 14.0);
  const auto by_class = location_anomalies(tracks, reid, "a", AnomalyParams{}, classes);
  ASSERT_EQ(by_class.size(), 1u);
  EXPECT_EQ(by_class[0].track_id, 3);
  EXPECT_EQ(by_class[0].type, "unusual_room");
  EXPECT_DOUBLE_EQ(by_class[0].room_probability, 1.0 / 14.0);
  // With no other laptop anywhere, its own sightings are all its kind has: unusual again, and
  // the evidence says it was judged by its kind.
  tracks.tracks.erase(tracks.tracks.begin() + 1);
  const auto alone = location_anomalies(tracks, reid, "a", AnomalyParams{}, classes);
  ASSERT_EQ(alone.size(), 2u);
  EXPECT_EQ(alone[0].track_id, 1);
  EXPECT_NE(alone[0].evidence.find("kind 'laptop'"), std::string::npos) << alone[0].evidence;
}

}  // namespace
