// Re-identification: synthetic objects (box surfaces with a colour) seen across observations,
// checked against their ground-truth identities; the global assignment, the track model, other
// rooms, presence as structure, closing, and bad input.

#include "core/reidentification.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>

namespace {

using namespace metaroom;

// The visible surface of an axis-aligned box standing on the floor (z = 0), sampled on a 2 cm
// grid with 3 mm noise; `top_fraction` < 1 hides the upper part (a partial view).
PointCloud box_cloud(double x, double y, Eigen::Vector3d sides, std::uint32_t rgb,
                     std::uint64_t seed, double top_fraction = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.003f);
  PointCloud c;
  const double step = 0.02;
  const double h = sides.z() * top_fraction;
  auto add = [&](double px, double py, double pz) {
    c.xyz.emplace_back(static_cast<float>(px) + noise(rng), static_cast<float>(py) + noise(rng),
                       static_cast<float>(pz) + noise(rng));
    c.rgb.push_back(rgb);
  };
  const double hx = sides.x() / 2, hy = sides.y() / 2;
  for (double z = 0.0; z <= h; z += step) {
    for (double u = -hx; u <= hx; u += step) {
      add(x + u, y - hy, z);
      add(x + u, y + hy, z);
    }
    for (double v = -hy; v <= hy; v += step) {
      add(x - hx, y + v, z);
      add(x + hx, y + v, z);
    }
  }
  if (top_fraction >= 1.0) {
    for (double u = -hx; u <= hx; u += step)
      for (double v = -hy; v <= hy; v += step) add(x + u, y + v, sides.z());
  }
  return c;
}

struct Thing {
  Eigen::Vector3d sides;
  std::uint32_t rgb;
};

const std::vector<Thing> kThings = {
    {{0.5, 0.5, 0.9}, 0xc02020},   // red chair-sized
    {{0.5, 0.5, 0.9}, 0x2040c0},   // blue chair-sized
    {{0.3, 0.4, 0.45}, 0x20a040},  // green box
    {{1.2, 0.6, 0.75}, 0x806040},  // brown table-sized
    {{0.4, 0.4, 1.7}, 0xd0d0d0},   // grey tall thing
};

ReidInput observation(const std::string& room, std::int64_t t) {
  ReidInput in;
  in.room = room;
  in.stamp_ns = t * 86400LL * 1000000000LL;  // one observation a day
  return in;
}

TEST(Reidentification, ObjectsMovingUpToTwoMetresKeepTheirIdentities) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> angle(0.0, 2 * M_PI), dist(0.0, 2.0);
  std::vector<Eigen::Vector2d> pos = {{0, 0}, {3, 0}, {0, 3}, {3, 3}, {6, 1.5}};
  TrackSet tracks;
  std::map<std::int64_t, std::map<int, int>> votes;  // track -> truth -> views
  int views = 0;
  for (int day = 0; day < 12; ++day) {
    ReidInput in = observation("office", day);
    std::vector<int> truth;
    for (std::size_t k = 0; k < kThings.size(); ++k) {
      if (day > 0 && (day + static_cast<int>(k)) % 4 == 0) {  // moves on some days
        const double a = angle(rng), d = dist(rng);
        pos[k] += Eigen::Vector2d(std::cos(a), std::sin(a)) * d;
      }
      in.views.push_back({box_cloud(pos[k].x(), pos[k].y(), kThings[k].sides, kThings[k].rgb,
                                    static_cast<std::uint64_t>(day * 10 + static_cast<int>(k))),
                          ""});
      truth.push_back(static_cast<int>(k));
    }
    const ReidResult r = reidentify(tracks, in, ReidParams{});
    ASSERT_TRUE(r.ok) << r.failure;
    ASSERT_EQ(r.matches.size(), truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) ++votes[r.matches[i].track_id][truth[i]];
    views += static_cast<int>(truth.size());
  }
  // Every track holds one object, and every object is one track.
  EXPECT_EQ(tracks.tracks.size(), kThings.size());
  for (const auto& [id, truths] : votes) EXPECT_EQ(truths.size(), 1u) << "track " << id;
  for (const auto& t : tracks.tracks) {
    EXPECT_EQ(t.sightings(), 12);
    EXPECT_EQ(t.visits, 12);
    EXPECT_TRUE(t.open);
  }
  EXPECT_EQ(views, 60);
}

TEST(Reidentification, TheAssignmentIsGlobalNotGreedy) {
  // Two identical objects 0.9 m apart both move +0.6 m in x: greedily the first new view would
  // go to the second object (0.3 m away); the global optimum keeps both identities.
  const Thing& same = kThings[0];
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0.0, 0.0, same.sides, same.rgb, 1), ""});
  a.views.push_back({box_cloud(0.9, 0.0, same.sides, same.rgb, 2), ""});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  ReidInput b = observation("office", 1);
  b.views.push_back({box_cloud(0.6, 0.0, same.sides, same.rgb, 3), ""});
  b.views.push_back({box_cloud(1.5, 0.0, same.sides, same.rgb, 4), ""});
  const auto r = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.matches[0].track_id, tracks.tracks[0].id);
  EXPECT_EQ(r.matches[1].track_id, tracks.tracks[1].id);
  EXPECT_TRUE(r.new_tracks.empty());
}

TEST(Reidentification, AViewIsComparedWithTheWholeModelNotOnlyTheLastView) {
  const Thing& chair = kThings[0];
  ReidParams p;
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0, 0, chair.sides, chair.rgb, 1), ""});
  ASSERT_TRUE(reidentify(tracks, a, p).ok);
  ReidInput b = observation("office", 1);  // the top 30 % not seen (in shadow)
  b.views.push_back({box_cloud(0.3, 0, chair.sides, chair.rgb, 2, 0.7), ""});
  ASSERT_TRUE(reidentify(tracks, b, p).ok);
  ASSERT_EQ(tracks.tracks.size(), 1u);
  ASSERT_EQ(tracks.tracks[0].views.size(), 2u);
  // Full view again, 1.3 m away: against the partial view alone the height cue costs 1.8 and the
  // match would fail; the model's full view makes it cheap.
  ViewDescriptor full = describe_view(box_cloud(1.6, 0, chair.sides, chair.rgb, 3), 0.0, false);
  Track last_only = tracks.tracks[0];
  last_only.views.erase(last_only.views.begin());
  EXPECT_GT(match_cost(full, last_only, true, p).total, p.new_track_cost);
  const CueCosts with_model = match_cost(full, tracks.tracks[0], true, p);
  EXPECT_LT(with_model.height, 0.2);
  ReidInput c = observation("office", 2);
  c.views.push_back({box_cloud(1.6, 0, chair.sides, chair.rgb, 3), ""});
  const auto r = reidentify(tracks, c, p);
  ASSERT_TRUE(r.ok);
  EXPECT_FALSE(r.matches[0].new_track);
  EXPECT_EQ(r.matches[0].track_id, tracks.tracks[0].id);
}

TEST(Reidentification, SomethingNewStartsATrack) {
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0, 0, kThings[0].sides, kThings[0].rgb, 1), "chair"});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  ReidInput b = observation("office", 1);
  b.views.push_back({box_cloud(0.2, 0, kThings[0].sides, kThings[0].rgb, 2), "chair"});
  b.views.push_back({box_cloud(0.5, 1.0, kThings[4].sides, kThings[4].rgb, 3), "person"});
  const auto r = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(r.ok);
  EXPECT_FALSE(r.matches[0].new_track);
  EXPECT_TRUE(r.matches[1].new_track);
  EXPECT_EQ(r.new_tracks, std::vector<std::int64_t>{r.matches[1].track_id});
  EXPECT_EQ(tracks.find(r.matches[1].track_id)->kind, "person");
  EXPECT_EQ(tracks.find(r.matches[0].track_id)->kind, "chair");
}

TEST(Reidentification, ObjectsThatTravelAreFoundInOtherRooms) {
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0, 0, kThings[2].sides, kThings[2].rgb, 1), ""});
  a.views.push_back({box_cloud(2, 0, kThings[1].sides, kThings[1].rgb, 4), ""});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  // Next office visit: the green box is gone, the blue one still there.
  ReidInput a2 = observation("office", 1);
  a2.views.push_back({box_cloud(2, 0, kThings[1].sides, kThings[1].rgb, 5), ""});
  ASSERT_TRUE(reidentify(tracks, a2, ReidParams{}).ok);
  ReidInput b = observation("kitchen", 2);
  b.views.push_back({box_cloud(20, 5, kThings[2].sides, kThings[2].rgb, 2), ""});
  b.views.push_back({box_cloud(22, 5, kThings[3].sides, kThings[3].rgb, 3), ""});
  b.views.push_back({box_cloud(24, 5, kThings[1].sides, kThings[1].rgb, 6), ""});  // a look-alike
  const auto r = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.matches[0].track_id, tracks.tracks[0].id);
  EXPECT_TRUE(r.matches[0].other_room);
  EXPECT_TRUE(r.matches[1].new_track);
  // The blue box's track was seen at home last time: the kitchen's look-alike is another object.
  EXPECT_TRUE(r.matches[2].new_track);
  EXPECT_EQ(tracks.tracks[1].room, "office");
  const Track& t = tracks.tracks[0];
  ASSERT_EQ(t.trajectory.size(), 2u);
  EXPECT_EQ(t.trajectory[0].room, "office");
  EXPECT_EQ(t.trajectory[1].room, "kitchen");
  EXPECT_EQ(t.room, "kitchen");
  EXPECT_NEAR(t.trajectory[1].centroid.x(), 20.0, 0.05);
}

TEST(Reidentification, AnObjectThatVisitedAnotherRoomComesBackToItsTrack) {
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0, 0, kThings[2].sides, kThings[2].rgb, 1), ""});
  a.views.push_back({box_cloud(2, 0, kThings[1].sides, kThings[1].rgb, 2), ""});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  ReidInput a2 = observation("office", 1);  // the green box is away
  a2.views.push_back({box_cloud(2, 0, kThings[1].sides, kThings[1].rgb, 3), ""});
  ASSERT_TRUE(reidentify(tracks, a2, ReidParams{}).ok);
  ReidInput b = observation("kitchen", 1);  // ... visiting the kitchen
  b.views.push_back({box_cloud(20, 5, kThings[2].sides, kThings[2].rgb, 4), ""});
  const auto visit = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(visit.ok);
  EXPECT_EQ(visit.matches[0].track_id, tracks.tracks[0].id);
  // Back home next time: its track was last seen (and not missed) in the kitchen, but it has
  // been in the office before, so it is a candidate there.
  ReidInput a3 = observation("office", 2);
  a3.views.push_back({box_cloud(0, 0, kThings[2].sides, kThings[2].rgb, 5), ""});
  a3.views.push_back({box_cloud(2, 0, kThings[1].sides, kThings[1].rgb, 6), ""});
  const auto back = reidentify(tracks, a3, ReidParams{});
  ASSERT_TRUE(back.ok);
  EXPECT_EQ(back.matches[0].track_id, tracks.tracks[0].id);
  EXPECT_TRUE(back.matches[0].other_room);
  EXPECT_EQ(back.matches[1].track_id, tracks.tracks[1].id);
  EXPECT_EQ(tracks.tracks.size(), 2u);
  EXPECT_EQ(tracks.tracks[0].room, "office");
}

TEST(Reidentification, AnObjectAbsorbedIntoTheStructureIsStillPresent) {
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  const PointCloud cloud = box_cloud(1, 1, kThings[3].sides, kThings[3].rgb, 1);
  a.views.push_back({cloud, ""});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  // Next time it is not a dynamic cluster any more (the meta-room has it), but it is there.
  ReidInput b = observation("office", 1);
  const PointCloud room_with_it = box_cloud(1, 1, kThings[3].sides, kThings[3].rgb, 2);
  b.observation = &room_with_it;
  const auto r = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.present_as_structure, std::vector<std::int64_t>{tracks.tracks[0].id});
  EXPECT_EQ(tracks.tracks[0].sightings(), 2);
  EXPECT_TRUE(tracks.tracks[0].trajectory.back().as_structure);
  EXPECT_EQ(tracks.tracks[0].misses, 0);
  // Gone: the observation has no points there.
  ReidInput c = observation("office", 2);
  const PointCloud empty_room = box_cloud(4, 4, kThings[2].sides, kThings[2].rgb, 3);
  c.observation = &empty_room;
  const auto gone = reidentify(tracks, c, ReidParams{});
  EXPECT_TRUE(gone.present_as_structure.empty());
  EXPECT_EQ(tracks.tracks[0].misses, 1);
}

// A vertical rectangle x = const, y in [y0, y1], z in [z0, z1], sampled every `step` metres.
PointCloud wall_cloud(double x, double y0, double y1, double z0, double z1, double step) {
  PointCloud c;
  for (double y = y0; y <= y1; y += step)
    for (double z = z0; z <= z1; z += step) {
      c.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      c.rgb.push_back(0x808080);
    }
  return c;
}

TEST(Reidentification, ADeskHalfHiddenBehindSomethingNearerIsStillPresentAsStructure) {
  // A desk (x 2.7-3.3, y -0.6-0.6) seen whole once, from a sensor at (0, 0, 0.5). Next time
  // only its y >= 0 half is in the observation: behind a panel at x = 1.5 that hides the other
  // half it is still there (the hidden half is no evidence); with nothing in front, the sensor
  // saw through that half to the wall behind, and the desk is gone from there.
  const Eigen::Vector3d sides(0.6, 1.2, 0.75);
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(3, 0, sides, 0x806040, 1), "desk"});
  ASSERT_TRUE(reidentify(tracks, a, ReidParams{}).ok);
  ASSERT_EQ(tracks.tracks.size(), 1u);

  PointCloud half;
  const PointCloud whole = box_cloud(3, 0, sides, 0x806040, 2);
  for (std::size_t i = 0; i < whole.size(); ++i)
    if (whole.xyz[i].y() >= 0.0f) half.push_from(whole, i);
  const PointCloud back_wall = wall_cloud(5.0, -2.0, 2.0, 0.0, 1.5, 0.02);
  PointCloud hidden = half, seen_through = half;
  append(hidden, wall_cloud(1.5, -0.4, 0.02, 0.0, 1.0, 0.01));
  append(hidden, back_wall);
  append(seen_through, back_wall);
  hidden.sensor_origin = seen_through.sensor_origin = Eigen::Vector3f(0.0f, 0.0f, 0.5f);

  // Half of the last points are near the observation either way: below presence_fraction 0.7.
  ReidInput b = observation("office", 1);
  b.observation = &hidden;
  const auto r = reidentify(tracks, b, ReidParams{});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.present_as_structure, std::vector<std::int64_t>{tracks.tracks[0].id});
  EXPECT_EQ(tracks.tracks[0].misses, 0);

  ReidInput c = observation("office", 2);
  c.observation = &seen_through;
  const auto gone = reidentify(tracks, c, ReidParams{});
  ASSERT_TRUE(gone.ok);
  EXPECT_TRUE(gone.present_as_structure.empty());
  EXPECT_EQ(tracks.tracks[0].misses, 1);
}

TEST(Reidentification, TracksUnseenForAWhileAreClosedAndNeverMatchedAgain) {
  ReidParams p;
  p.close_after_misses = 3;
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0, 0, kThings[1].sides, kThings[1].rgb, 1), ""});
  ASSERT_TRUE(reidentify(tracks, a, p).ok);
  for (int day = 1; day <= 3; ++day) {
    const auto r = reidentify(tracks, observation("office", day), p);
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(tracks.tracks[0].open, day < 3) << day;
    if (day == 3) {
      EXPECT_EQ(r.closed, std::vector<std::int64_t>{tracks.tracks[0].id});
    }
  }
  // Other rooms' observations do not count as misses, but time does.
  ReidInput b = observation("office", 4);
  b.views.push_back({box_cloud(0, 0, kThings[1].sides, kThings[1].rgb, 2), ""});
  const auto r = reidentify(tracks, b, p);
  EXPECT_TRUE(r.matches[0].new_track);
  EXPECT_EQ(tracks.tracks.size(), 2u);
  for (int day = 5; day < 8; ++day) ASSERT_TRUE(reidentify(tracks, observation("lab", day), p).ok);
  EXPECT_TRUE(tracks.tracks[1].open);
  const auto late = reidentify(tracks, observation("lab", 4 + 15), p);  // 15 days > 14
  EXPECT_EQ(late.closed, std::vector<std::int64_t>{tracks.tracks[1].id});
  EXPECT_FALSE(tracks.tracks[1].open);
}

TEST(Reidentification, TheModelKeepsAtMostModelViews) {
  ReidParams p;
  p.model_views = 3;
  TrackSet tracks;
  for (int day = 0; day < 6; ++day) {
    ReidInput in = observation("office", day);
    in.views.push_back({box_cloud(0.1 * day, 0, kThings[0].sides, kThings[0].rgb,
                                  static_cast<std::uint64_t>(day), day % 2 ? 0.8 : 1.0),
                        ""});
    ASSERT_TRUE(reidentify(tracks, in, p).ok);
  }
  ASSERT_EQ(tracks.tracks.size(), 1u);
  EXPECT_EQ(tracks.tracks[0].views.size(), 3u);
  EXPECT_EQ(tracks.tracks[0].sightings(), 6);
}

TEST(Reidentification, BadInputIsReportedNotThrown) {
  TrackSet tracks;
  ReidInput no_room;
  EXPECT_NE(reidentify(tracks, no_room, ReidParams{}).failure.find("room"), std::string::npos);
  ReidInput bad = observation("office", 0);
  PointCloud broken = box_cloud(0, 0, kThings[0].sides, kThings[0].rgb, 1);
  broken.rgb.pop_back();
  bad.views.push_back({broken, ""});
  const auto r = reidentify(tracks, bad, ReidParams{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("view 0"), std::string::npos) << r.failure;
  EXPECT_TRUE(tracks.tracks.empty());
  // An empty view is skipped and counted, not made into a track.
  ReidInput empty = observation("office", 0);
  empty.views.push_back({PointCloud{}, ""});
  const auto e = reidentify(tracks, empty, ReidParams{});
  ASSERT_TRUE(e.ok);
  EXPECT_EQ(e.empty_views, 1u);
  EXPECT_EQ(e.matches[0].track_id, 0);
  EXPECT_TRUE(tracks.tracks.empty());
}

// A floor (z = 0, 2 cm grid) over [x0, x1] x [y0, y1] plus the given views: what the sensor
// sees of the room, for the "still in place" test of the tracks.
PointCloud room_with(const std::vector<const PointCloud*>& views, double x0, double x1, double y0,
                     double y1) {
  PointCloud c;
  for (double x = x0; x <= x1; x += 0.02)
    for (double y = y0; y <= y1; y += 0.02) {
      c.xyz.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
      c.rgb.push_back(0x808080);
    }
  for (const PointCloud* v : views) append(c, *v);
  return c;
}

TEST(Reidentification, TheProximityCostIsCheapForMovesOfATrackThatLeftItsPlace) {
  const ReidParams p;
  // Brute force over distances: equal to the paper's linear cue while the track is still in
  // place or its state is unknown; when it left, the base cost of a move (the linear cue at
  // stay_radius) within stay_radius, never above the linear cue beyond it, continuous and
  // non-decreasing.
  const double at_stay = p.weight_proximity * p.stay_radius / p.proximity_radius;
  double previous = -1.0;
  for (int i = 0; i <= 300; ++i) {
    const double d = 0.01 * i;
    const double linear = p.weight_proximity * d / p.proximity_radius;
    EXPECT_DOUBLE_EQ(proximity_cost(d, -1.0, p), linear) << d;
    EXPECT_DOUBLE_EQ(proximity_cost(d, 0.9, p), linear) << d;
    const double left = proximity_cost(d, 0.0, p);
    if (d <= p.stay_radius) {
      EXPECT_DOUBLE_EQ(left, at_stay) << d;
    } else {
      EXPECT_LE(left, linear + 1e-12) << d;
    }
    EXPECT_GE(left, previous - 1e-12) << d;
    if (previous >= 0.0) {
      EXPECT_LE(left - previous, 0.011 * p.weight_proximity / p.proximity_radius + 1e-12) << d;
    }
    previous = left;
  }
  // The 2 m move of a chair whose place is empty costs stay + weight_move, not 2.
  EXPECT_NEAR(proximity_cost(p.move_radius, 0.0, p),
              p.weight_proximity * p.stay_radius / p.proximity_radius + p.weight_move, 1e-12);
  // A track that left its place did not stay: 0.2 m from it costs a move's base, not 0.2.
  EXPECT_DOUBLE_EQ(proximity_cost(0.2, 0.0, p), at_stay);
}

TEST(Reidentification, OfTwoIdenticalChairsThatBothLeftTheOneSetDownNearTheOthersPlaceIsNoStay) {
  // Chairs A at (0, 0) and B at (1.2, 0), identical. Next day both places are empty; one
  // chair stands at (0.1, 0.1), 0.14 m from A's old place, the other at (-0.78, 0.63). Either
  // chair could be either: by the distance moved beyond stay_radius, B -> (0.1, 0.1) and
  // A -> (-0.78, 0.63) move less (0.81 + 0.70 m) than the swap (0 + 1.78 m). Taking the near
  // view for A "staying" (the linear cue, 0.14) made the swap cheaper (office-week seed 3,
  // chairs 1015/1016 at observation 10); A left its place, so it moved, and the near view
  // pays a move's base cost like any move.
  const Thing chair{{0.5, 0.4, 0.9}, 0x2040c0};
  const ReidParams p;
  const PointCloud a0 = box_cloud(0.0, 0.0, chair.sides, chair.rgb, 1);
  const PointCloud b0 = box_cloud(1.2, 0.0, chair.sides, chair.rgb, 2);
  const PointCloud near = box_cloud(0.1, 0.1, chair.sides, chair.rgb, 3);
  const PointCloud far = box_cloud(-0.778, 0.629, chair.sides, chair.rgb, 4);
  PointCloud room0 = room_with({&a0, &b0}, -2, 2, -1, 2);
  PointCloud room1 = room_with({&near, &far}, -2, 2, -1, 2);
  // The sensor stands in front of the chairs: it sees through both old places to the floor.
  room0.sensor_origin = room1.sensor_origin = Eigen::Vector3f(0.6f, -1.5f, 1.2f);
  TrackSet tracks;
  ReidInput d0 = observation("office", 0);
  d0.views = {{a0, "chair"}, {b0, "chair"}};
  d0.observation = &room0;
  const auto r0 = reidentify(tracks, d0, p);
  ASSERT_TRUE(r0.ok);
  ReidInput d1 = observation("office", 1);
  d1.views = {{near, "chair"}, {far, "chair"}};
  d1.observation = &room1;
  const auto r1 = reidentify(tracks, d1, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  EXPECT_EQ(r1.matches[0].track_id, r0.matches[1].track_id);  // B moved next to A's place
  EXPECT_EQ(r1.matches[1].track_id, r0.matches[0].track_id);  // A moved away
  EXPECT_TRUE(r1.new_tracks.empty());
}

TEST(Reidentification, AMovedChairWhosePlaceIsEmptyKeepsItsTrack) {
  // Day 0 a chair at (0, 0); day 1 it stands 1.9 m away, seen partly (the upper 20 % in shadow).
  // By the paper's proximity cue alone the move (1.9) plus the height difference (1.2) cost more
  // than a new track (2.5); the observation shows its old place empty, so it moved, and a move
  // within 2 m costs 0.3 + 0.5 * 1.6 / 1.7.
  const Thing& chair = kThings[0];
  const ReidParams p;
  const PointCloud day0 = box_cloud(0, 0, chair.sides, chair.rgb, 1);
  const PointCloud day1 = box_cloud(1.9, 0.0, chair.sides, chair.rgb, 2, 0.8);
  const PointCloud room0 = room_with({&day0}, -1, 3, -1, 1);
  const PointCloud room1 = room_with({&day1}, -1, 3, -1, 1);
  for (const bool with_room : {false, true}) {
    TrackSet tracks;
    ReidInput a = observation("office", 0);
    a.views.push_back({day0, "chair"});
    if (with_room) a.observation = &room0;
    ASSERT_TRUE(reidentify(tracks, a, p).ok);
    ReidInput b = observation("office", 1);
    b.views.push_back({day1, "chair"});
    if (with_room) b.observation = &room1;
    const auto r = reidentify(tracks, b, p);
    ASSERT_TRUE(r.ok) << r.failure;
    // Without the observation the state is unknown and the linear cue applies: a new track.
    EXPECT_EQ(r.matches[0].new_track, !with_room) << with_room;
    if (with_room) {
      EXPECT_EQ(r.matches[0].track_id, tracks.tracks[0].id);
      EXPECT_LT(r.matches[0].costs.total, p.new_track_cost);
    }
  }
}

TEST(Reidentification, OfTwoIdenticalChairsTheOneThatStayedKeepsItsTrack) {
  // Two identical chairs 1.2 m apart. Next day chair A stays, chair B moves 2.2 m to the far
  // side of A (1.1 m from A's place) and is seen partly (upper 20 % in shadow: height cost 1.2).
  // With the paper's linear cue B's match costs 3.4 > new_track_cost (a new track); with A
  // still in place and B's place empty, B's move costs 1.0 + 1.2 and A stays the cheaper owner
  // of the view at its place: both identities kept, no track started.
  const Thing& chair = kThings[1];
  const ReidParams p;
  const PointCloud a0 = box_cloud(0.0, 0.0, chair.sides, chair.rgb, 1);
  const PointCloud b0 = box_cloud(1.2, 0.0, chair.sides, chair.rgb, 2);
  const PointCloud a1 = box_cloud(0.0, 0.0, chair.sides, chair.rgb, 3);
  const PointCloud b1 = box_cloud(-0.9, 0.6, chair.sides, chair.rgb, 4, 0.8);
  const PointCloud room0 = room_with({&a0, &b0}, -2, 2, -1, 2);
  const PointCloud room1 = room_with({&a1, &b1}, -2, 2, -1, 2);
  TrackSet tracks;
  ReidInput d0 = observation("office", 0);
  d0.views = {{a0, "chair"}, {b0, "chair"}};
  d0.observation = &room0;
  const auto r0 = reidentify(tracks, d0, p);
  ASSERT_TRUE(r0.ok);
  ReidInput d1 = observation("office", 1);
  d1.views = {{b1, "chair"}, {a1, "chair"}};
  d1.observation = &room1;
  const auto r1 = reidentify(tracks, d1, p);
  ASSERT_TRUE(r1.ok);
  EXPECT_EQ(r1.matches[1].track_id, r0.matches[0].track_id);  // A stayed
  EXPECT_EQ(r1.matches[0].track_id, r0.matches[1].track_id);  // B moved
  EXPECT_TRUE(r1.new_tracks.empty());
}

TEST(Reidentification, ColourHistogramsSeparateColoursAndMatchThemselves) {
  const auto red = colour_histogram(box_cloud(0, 0, kThings[0].sides, 0xc02020, 1));
  const auto red2 = colour_histogram(box_cloud(1, 0, kThings[0].sides, 0xc02020, 2));
  const auto blue = colour_histogram(box_cloud(0, 0, kThings[0].sides, 0x2040c0, 1));
  float sum = 0;
  for (float v : red) sum += v;
  EXPECT_NEAR(sum, 1.0f, 1e-5f);
  EXPECT_NEAR(histogram_distance(red.data(), red2.data(), red.size()), 0.0, 1e-6);
  EXPECT_NEAR(histogram_distance(red.data(), blue.data(), red.size()), 1.0, 1e-6);
}

TEST(Reidentification, VfhIsComputedWhenWeighted) {
  const PointCloud c = box_cloud(0, 0, kThings[2].sides, kThings[2].rgb, 1);
  const ViewDescriptor with = describe_view(c, 0.0, true);
  ASSERT_EQ(with.vfh.size(), 308u);
  double sum = 0;
  for (float v : with.vfh) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-4);
  EXPECT_TRUE(describe_view(c, 0.0, false).vfh.empty());
  EXPECT_NEAR(with.top, 0.45, 0.02);
  EXPECT_NEAR(with.width, 0.4, 0.02);
}

TEST(Reidentification, TheDetectorClassIsACue) {
  // A backpack and a bicycle of the same box and colour (the detector tells them apart, the
  // geometry does not) both leave; one view of kind "bicycle" appears 0.9 m from the backpack's
  // place and 1.1 m from the bicycle's. By proximity it is the backpack; the kind says bicycle.
  const Thing& same = kThings[2];
  ReidParams p;
  ASSERT_GT(p.kind_mismatch_cost, 0.2);  // more than the proximity difference
  auto run = [&](const ReidParams& params, const std::string& kind) {
    TrackSet tracks;
    ReidInput a = observation("office", 0);
    a.views.push_back({box_cloud(0.0, 0.0, same.sides, same.rgb, 1), "backpack"});
    a.views.push_back({box_cloud(2.0, 0.0, same.sides, same.rgb, 2), "bicycle"});
    EXPECT_TRUE(reidentify(tracks, a, params).ok);
    ReidInput b = observation("office", 1);
    b.views.push_back({box_cloud(0.9, 0.0, same.sides, same.rgb, 3), kind});
    const ReidResult r = reidentify(tracks, b, params);
    EXPECT_TRUE(r.ok);
    return r.matches.at(0).track_id;
  };
  EXPECT_EQ(run(p, "bicycle"), 2);
  EXPECT_EQ(run(p, "backpack"), 1);
  EXPECT_EQ(run(p, ""), 1);  // no detection: the geometry decides
  ReidParams no_kind = p;
  no_kind.kind_mismatch_cost = 0.0;
  EXPECT_EQ(run(no_kind, "bicycle"), 1);
  // The cost itself: the same view against the same track, with and without a class clash.
  TrackSet tracks;
  ReidInput a = observation("office", 0);
  a.views.push_back({box_cloud(0.0, 0.0, same.sides, same.rgb, 1), "backpack"});
  ASSERT_TRUE(reidentify(tracks, a, p).ok);
  ViewDescriptor v = describe_view(box_cloud(0.5, 0.0, same.sides, same.rgb, 4), 0.0, false);
  const CueCosts unknown = match_cost(v, tracks.tracks[0], true, p);
  v.kind = "bicycle";
  const CueCosts clash = match_cost(v, tracks.tracks[0], true, p);
  EXPECT_DOUBLE_EQ(clash.kind, 1.0);
  EXPECT_DOUBLE_EQ(clash.total, unknown.total + p.kind_mismatch_cost);
  v.kind = "backpack";
  EXPECT_DOUBLE_EQ(match_cost(v, tracks.tracks[0], true, p).total, unknown.total);
}

}  // namespace
