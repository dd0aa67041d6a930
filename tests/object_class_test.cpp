// Object classes from a track's history: each rule of core/object_class.hpp on hand-built
// histories, against the rule evaluated by hand (brute-force counts of moves and presence).

#include "core/object_class.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace metaroom;

// A track with `visits` observations of its room and sightings at the given x positions.
Track history(int visits, const std::vector<double>& xs, const std::string& kind = "") {
  Track t;
  t.id = 1;
  t.room = "office";
  t.kind = kind;
  t.visits = visits;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    TrajectoryPoint p;
    p.stamp_ns = static_cast<std::int64_t>(i) * 1000;
    p.room = "office";
    p.centroid = Eigen::Vector3d(xs[i], 1.0, 0.4);
    t.trajectory.push_back(p);
  }
  return t;
}

TEST(TrackClass, NamesRoundTrip) {
  for (TrackClass c : {TrackClass::unknown, TrackClass::static_object, TrackClass::semi_dynamic,
                       TrackClass::dynamic}) {
    TrackClass back = TrackClass::unknown;
    ASSERT_TRUE(parse_track_class(track_class_name(c), &back));
    EXPECT_EQ(back, c);
  }
  EXPECT_FALSE(parse_track_class("chair", nullptr));
  EXPECT_STREQ(track_class_name(TrackClass::static_object), "static");
}

TEST(TrackClass, KindPriorIsCaseInsensitiveAndToleratesSpaces) {
  ObjectClassParams p;
  p.semi_dynamic_kinds = "chair, Box ,bag";
  EXPECT_EQ(kind_prior("Person", p), TrackClass::dynamic);
  EXPECT_EQ(kind_prior("box", p), TrackClass::semi_dynamic);
  EXPECT_EQ(kind_prior("TABLE", p), TrackClass::static_object);
  EXPECT_EQ(kind_prior("spaceship", p), TrackClass::unknown);
  EXPECT_EQ(kind_prior("", p), TrackClass::unknown);
}

TEST(TrackClass, ShortHistoriesUseTheKindPriorOrStayUnknown) {
  const ObjectClassParams p;
  const auto chair = classify_track(history(2, {0.0, 0.0}, "chair"), p);
  EXPECT_EQ(chair.track_class, TrackClass::semi_dynamic);
  EXPECT_TRUE(chair.from_prior);
  EXPECT_EQ(chair.rule, 1);
  const auto anon = classify_track(history(2, {0.0, 0.0}), p);
  EXPECT_EQ(anon.track_class, TrackClass::unknown);
  EXPECT_FALSE(anon.from_prior);
}

TEST(TrackClass, EachRuleDecidesItsOwnCase) {
  const ObjectClassParams p;
  // Present once in ten visits: dynamic (a person passing).
  EXPECT_EQ(classify_track(history(10, {2.0}, "chair"), p).track_class, TrackClass::dynamic);
  // Seen every time in the same place: static, even with a dynamic kind.
  const auto still = classify_track(history(8, std::vector<double>(8, 1.0), "person"), p);
  EXPECT_EQ(still.track_class, TrackClass::static_object);
  EXPECT_EQ(still.rule, 3);
  // Present most of the time, moving every time: dynamic by the move rate.
  const auto busy = classify_track(history(6, {0, 1, 2, 3, 4, 5}), p);
  EXPECT_EQ(busy.track_class, TrackClass::dynamic);
  EXPECT_EQ(busy.rule, 4);
  // Present often, moved twice in seven steps: semi-dynamic (a chair).
  const auto chair = classify_track(history(9, {0, 0, 0, 1.5, 1.5, 1.5, 1.5, 0.2, 0.2}), p);
  EXPECT_EQ(chair.track_class, TrackClass::semi_dynamic);
  EXPECT_EQ(chair.moves, 2);
  EXPECT_EQ(chair.rule, 5);
  // Never moved but often absent: comes and goes in one place, semi-dynamic.
  EXPECT_EQ(classify_track(history(10, std::vector<double>(5, 3.0)), p).track_class,
            TrackClass::semi_dynamic);
}

// `t` with a box of footprint `sx` x `sy` (z up, yaw 0) around every sighting's centroid.
Track with_boxes(Track t, double sx, double sy) {
  for (TrajectoryPoint& p : t.trajectory) {
    p.box.centre = p.centroid;
    p.box.sides = Eigen::Vector3d(sx, sy, 0.75);
  }
  return t;
}

TEST(TrackClass, APartialViewWithinTheObjectsFootprintIsNoMove) {
  const ObjectClassParams p;
  // A 1.4 m desk whose centroid shifts 0.4 m when the chair in front hides half of it: the
  // shifted centroid stays inside the other sighting's footprint, so it never moved.
  const auto desk =
      classify_track(with_boxes(history(8, {0, 0.4, 0, 0.4, 0.4, 0, 0, 0}), 1.4, 0.7), p);
  EXPECT_EQ(desk.moves, 0);
  EXPECT_EQ(desk.track_class, TrackClass::static_object);
  // The same 0.4 m steps of a 0.3 m box leave its footprint: moves.
  const auto box =
      classify_track(with_boxes(history(8, {0, 0.4, 0, 0.4, 0.4, 0, 0, 0}), 0.3, 0.3), p);
  EXPECT_EQ(box.moves, 4);
  EXPECT_EQ(box.track_class, TrackClass::semi_dynamic);
}

TEST(TrackClass, AStaticKindThatNeverMovedIsStaticHoweverOftenItWasHidden) {
  const ObjectClassParams p;
  // Seen in 5 of 10 visits, never moved: a desk by its kind; without a kind, semi-dynamic.
  const auto desk = classify_track(history(10, std::vector<double>(5, 1.0), "desk"), p);
  EXPECT_EQ(desk.track_class, TrackClass::static_object);
  EXPECT_EQ(desk.rule, 3);
  EXPECT_TRUE(desk.from_prior);
  EXPECT_EQ(classify_track(history(10, std::vector<double>(5, 1.0)), p).track_class,
            TrackClass::semi_dynamic);
  // A desk that moved is not static because of its kind.
  EXPECT_EQ(classify_track(history(10, {1, 1, 1, 3, 3}, "desk"), p).track_class,
            TrackClass::semi_dynamic);
}

TEST(TrackClass, APersonSeatedOnAChairIsDynamicByItsKind) {
  const ObjectClassParams p;
  // Present in 4 of 10 visits, moving with its chair in 1 of 3 steps: by history alone
  // semi-dynamic; a person is dynamic (moves by itself), decided by the kind.
  const std::vector<double> xs = {1, 1, 2.5, 2.5};
  EXPECT_EQ(classify_track(history(10, xs), p).track_class, TrackClass::semi_dynamic);
  const auto person = classify_track(history(10, xs, "person"), p);
  EXPECT_EQ(person.track_class, TrackClass::dynamic);
  EXPECT_EQ(person.rule, 4);
  EXPECT_TRUE(person.from_prior);
  // Moving every time, it is dynamic by its history, not by the kind.
  const auto walker = classify_track(history(6, {0, 1, 2, 3, 4, 5}, "person"), p);
  EXPECT_EQ(walker.rule, 4);
  EXPECT_FALSE(walker.from_prior);
}

TEST(TrackClass, RatesMatchACountByHandOnRandomHistories) {
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> len(1, 15);
  std::uniform_real_distribution<double> step(0.0, 0.5);
  const ObjectClassParams p;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = len(rng);
    std::vector<double> xs;
    int moves = 0;
    double x = 0.0;
    for (int i = 0; i < n; ++i) {
      const double s = i == 0 ? 0.0 : step(rng);
      if (s > p.move_distance) ++moves;
      x += s;
      xs.push_back(x);
    }
    const int visits = n + len(rng) - 1;
    const auto d = classify_track(history(visits, xs), p);
    EXPECT_EQ(d.moves, moves);
    EXPECT_DOUBLE_EQ(d.presence_rate, static_cast<double>(n) / visits);
    EXPECT_DOUBLE_EQ(d.move_rate, n > 1 ? static_cast<double>(moves) / (n - 1) : 0.0);
    TrackClass expect = TrackClass::semi_dynamic;
    if (visits < p.min_visits) {
      expect = TrackClass::unknown;
    } else if (d.presence_rate < p.dynamic_presence) {
      expect = TrackClass::dynamic;
    } else if (moves == 0 && d.presence_rate >= p.static_presence) {
      expect = TrackClass::static_object;
    } else if (n >= 3 && d.move_rate >= p.dynamic_move_rate) {
      expect = TrackClass::dynamic;
    }
    EXPECT_EQ(d.track_class, expect) << "trial " << trial;
  }
}

TEST(TrackClass, VisitsNeverCountBelowSightings) {
  // Inconsistent input (a store that lost the visit counter): presence is capped at 1.
  const auto d = classify_track(history(0, {0, 0, 0, 0}), ObjectClassParams{});
  EXPECT_EQ(d.visits, 4);
  EXPECT_DOUBLE_EQ(d.presence_rate, 1.0);
}

}  // namespace
