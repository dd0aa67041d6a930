#include "core/metaroom.hpp"
#include "core/difference.hpp"
#include "core/pcl_adapters.hpp"

#include "tests/scene_raycast.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <tuple>

namespace {

using metaroom::MetaRoom;
using metaroom::Observation;
using metaroom::PointCloud;
using metaroom::test::Box;

const Box kRoom{{-2.5f, -2.f, 0.f}, {2.5f, 2.f, 2.5f}, 0};
const Eigen::Vector3f kOrigin(0.f, 0.f, 1.2f);
const Box kCabinet{{1.6f, -1.5f, 0.f}, {2.1f, -0.9f, 1.2f}, 3};
const Box kPerson{{1.0f, 0.6f, 0.f}, {1.3f, 1.0f, 1.75f}, 7};
const Box kChair{{-1.4f, -0.8f, 0.f}, {-1.0f, -0.4f, 0.9f}, 8};
/// The published meta-room not denoised: core + shell layer as they are.
const metaroom::PublishParams kUndenoised{0.0};

Observation observe(const std::vector<Box>& boxes) {
  Observation o;
  o.cloud = metaroom::test::observe(kRoom, boxes, kOrigin, 0.015f);
  return o;
}

/// What a sensor with a `depth` range returns of the room with `boxes`: farther returns dropped,
/// as observation.max_range drops them.
Observation observe_within(const std::vector<Box>& boxes, float depth) {
  Observation o = observe(boxes);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < o.cloud.size(); ++i)
    if ((o.cloud.xyz[i] - kOrigin).norm() <= depth) keep.push_back(i);
  o.cloud = metaroom::select(o.cloud, keep);
  o.cloud.sensor_origin = kOrigin;
  return o;
}

std::size_t count_label(const PointCloud& c, std::uint32_t label) {
  std::size_t n = 0;
  for (auto l : c.label) n += l == label;
  return n;
}

/// The highest point of `label` in `c` (-inf when it has none) [m].
float top_of_label(const PointCloud& c, std::uint32_t label) {
  float z = -std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.label[i] == label) z = std::max(z, c.xyz[i].z());
  return z;
}

/// Points of `label` over all dynamic clusters of an update.
std::size_t in_clusters(const metaroom::DynamicClustersResult& dynamic, std::uint32_t label) {
  std::size_t n = 0;
  for (const auto& c : dynamic.clusters) n += count_label(c.points, label);
  return n;
}

/// A part of the room in the map frame (a patch, a strip of a face).
using Region = std::function<bool(const Eigen::Vector3f&)>;

/// `o` without its points in `region`: a view that does not sample it.
Observation without(Observation o, const Region& region) {
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < o.cloud.size(); ++i)
    if (!region(o.cloud.xyz[i])) keep.push_back(i);
  o.cloud = metaroom::select(o.cloud, keep);
  return o;
}

/// The "one view alone samples it" order tests: four `plain` views with `reaching` (the view that
/// samples the part) merged first or last, then `extra` when given.
MetaRoom merged_with_one_view(const Observation& plain, const Observation& reaching,
                              bool reaching_first, const metaroom::CoreParams& p,
                              const Observation* extra = nullptr) {
  std::vector<const Observation*> seq = {&plain, &plain, &plain, &plain};
  seq.insert(reaching_first ? seq.begin() : seq.end(), &reaching);
  if (extra) seq.push_back(extra);
  MetaRoom room;
  for (const Observation* o : seq) EXPECT_TRUE(metaroom::update_metaroom(room, *o, p).ok);
  return room;
}

/// The points of `a` in `region` with no point of `b` within 1 cm (paper Table I).
std::size_t missing_in(const PointCloud& a, const PointCloud& b, const Region& region) {
  metaroom::DifferenceParams d;
  d.distance = 0.01;
  std::size_t n = 0;
  for (std::size_t i : metaroom::difference(a, b, d).indices) n += region(a.xyz[i]);
  return n;
}

/// A patch (x in [x0, x1], z in [z0, z1]) of the wall y = -2 m, which later observations see
/// 1.5 cm beyond the wall: its depth noise at range, farther than the difference threshold from
/// the meta-room's wall. The shell band rules' tests share it.
struct WallPatch {
  float x0, x1, z0, z1;
  bool on_wall(const Eigen::Vector3f& p) const {
    return p.y() < -1.99f && p.x() > x0 && p.x() < x1 && p.z() > z0 && p.z() < z1;
  }
  /// Pushes the patch's points of `o` 1.5 cm beyond the wall.
  void push_beyond(Observation& o) const {
    for (auto& p : o.cloud.xyz)
      if (on_wall(p)) p.y() -= 0.015f;
  }
  /// Points of `c` on the patch beyond the wall (the band).
  std::size_t beyond(const PointCloud& c) const {
    std::size_t n = 0;
    for (const auto& p : c.xyz) n += on_wall(p) && p.y() < -2.008f;
    return n;
  }
};

/// A band rule's verdict, each run as (band points left in the meta-room, points the rule kept
/// out): with the rule at most 2 % of the `seen` band stays and the rule accounts for at least
/// half of it; without it (the default) the band joins and the rule reports nothing.
void expect_band_kept_out_only_with_the_rule(std::pair<std::size_t, std::size_t> on,
                                             std::pair<std::size_t, std::size_t> off,
                                             std::size_t seen) {
  EXPECT_LT(on.first, seen / 50);
  EXPECT_GT(on.second, seen / 2);
  EXPECT_GT(off.first, seen / 2);
  EXPECT_EQ(off.second, 0u);
}

/// Moves the room's own faces (label 0) half a sample step (7.5 mm) along each surface, so the
/// cloud samples the shell between another observation's samples, as two sweeps' do.
void shift_shell_samples(PointCloud& cloud) {
  const float h = 0.0075f;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.label[i] != 0) continue;
    Eigen::Vector3f& p = cloud.xyz[i];
    if (std::abs(p.z()) < 1e-3f || std::abs(p.z() - 2.5f) < 1e-3f)
      p += Eigen::Vector3f(h, h, 0.f);
    else if (std::abs(std::abs(p.x()) - 2.5f) < 1e-3f)
      p += Eigen::Vector3f(0.f, h, h);
    else
      p += Eigen::Vector3f(h, 0.f, h);
  }
}

metaroom::CoreParams params() {
  metaroom::CoreParams p;
  p.clustering.tolerance = 0.025;  // the test scenes are sampled at 1.5 cm
  return p;
}

/// A meta-room initialised on `boxes` that then lost every point of `label` (taken out by hand):
/// the next observation finds that object as a difference though nothing moved.
MetaRoom room_that_lost(const std::vector<Box>& boxes, std::uint32_t label,
                        const metaroom::CoreParams& p) {
  MetaRoom room;
  EXPECT_TRUE(metaroom::update_metaroom(room, observe(boxes), p).ok);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < room.cloud.size(); ++i)
    if (room.cloud.label[i] != label) keep.push_back(i);
  room.cloud = metaroom::select(room.cloud, keep);
  return room;
}

TEST(MetaRoom, InitialisesFromTheFirstObservationWithRoomBounds) {
  MetaRoom room;
  const Observation o = observe({kCabinet, kPerson});
  const auto r = metaroom::update_metaroom(room, o, params());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.initialised);
  EXPECT_EQ(room.version, 1u);
  EXPECT_TRUE(room.initialised);
  EXPECT_EQ(room.history.size(), 1u);
  EXPECT_EQ(room.cloud.size() + r.cropped_outside, o.cloud.size());
  EXPECT_EQ(r.points_added, room.cloud.size());
  EXPECT_GT(room.cloud.size(), o.cloud.size() * 9 / 10);
}

TEST(MetaRoom, TheShellPolishFitsAViewToTheRoomsShellAndSaysWhenTooFewPlanesAreSeen) {
  // registration.shell_refine_distance: a second view displaced 6 mm / -4 mm is taken onto the
  // meta-room by its floor and walls; a view that holds one wall alone leaves the pose free
  // along that wall, and the polish says so and leaves the method's result.
  auto p = params();
  p.registration.shell_refine_distance = 0.05;
  p.registration.shell_refine_voxel = 0.05;
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
  const Eigen::Isometry3d shift(Eigen::Translation3d(0.006, -0.004, 0.0));
  Observation o = observe({kCabinet});
  o.cloud = metaroom::transformed(o.cloud, shift);
  const auto r = metaroom::update_metaroom(room, o, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_TRUE(r.shell_refine.converged) << r.shell_refine.failure;
  EXPECT_TRUE(r.shell_refine.T_target_source.isApprox(r.registration.T_target_source));
  EXPECT_LT((shift * r.registration.T_target_source).translation().norm(), 0.002);

  // Only the wall at x = 2.5 m and the floor: nothing fixes y.
  const Observation one_wall = without(observe({kCabinet}), [](const Eigen::Vector3f& x) {
    return x.x() < -2.4f || std::abs(x.y()) > 1.9f;
  });
  const auto r1 = metaroom::update_metaroom(room, one_wall, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  EXPECT_FALSE(r1.shell_refine.converged);
  EXPECT_NE(r1.shell_refine.failure.find("too few planes"), std::string::npos)
      << r1.shell_refine.failure;
}

TEST(MetaRoom, RemovesAPersonWhoLeftAddsWhatTheyHidAndFindsANewChairAsDynamic) {
  MetaRoom room;
  const auto p = params();
  ASSERT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, kPerson}), p).ok);
  const std::size_t person_before = count_label(room.cloud, 7);
  ASSERT_GT(person_before, 1000u);

  // The person left.
  const auto r2 = metaroom::update_metaroom(room, observe({kCabinet}), p);
  ASSERT_TRUE(r2.ok) << r2.failure;
  EXPECT_TRUE(r2.registration.converged);
  EXPECT_EQ(room.version, 2u);
  EXPECT_LT(count_label(room.cloud, 7), person_before / 20);
  EXPECT_GT(r2.points_removed, person_before / 2);
  EXPECT_GT(r2.points_added_occlusion, 500u);  // the wall and floor the person hid
  EXPECT_EQ(r2.metaroom_points_after,
            r2.metaroom_points_before + r2.points_added - r2.points_removed);
  EXPECT_GE(r2.occlusion.c1_removed, 1u);
  EXPECT_GE(r2.occlusion.c2_added, 1u);
  EXPECT_TRUE(r2.dynamic.clusters.empty());
  EXPECT_GT(r2.seconds.total, 0.0);

  // A chair appears: it is a dynamic cluster, and the meta-room does not take it.
  const auto r3 = metaroom::update_metaroom(room, observe({kCabinet, kChair}), p);
  ASSERT_TRUE(r3.ok) << r3.failure;
  EXPECT_EQ(count_label(room.cloud, 8), 0u);
  ASSERT_EQ(r3.dynamic.clusters.size(), 1u);
  const auto& chair = r3.dynamic.clusters[0];
  EXPECT_GT(count_label(chair.points, 8), chair.point_count * 9 / 10);
  // What the chair hides stays in the meta-room (occluded, undecidable).
  EXPECT_EQ(r3.points_removed, 0u);
  // After the person left nothing else changed: an update with the same scene changes (almost)
  // nothing (paper Fig. 10 convergence).
  const auto r4 = metaroom::update_metaroom(room, observe({kCabinet}), p);
  ASSERT_TRUE(r4.ok);
  EXPECT_LT(r4.points_added + r4.points_removed, room.cloud.size() / 100);
}

TEST(MetaRoom, AChairThatMovedStaysOutOfTheMetaRoomWhereItStandsStillButANewCupboardJoins) {
  // The chair (8) stands at A when the meta-room is initialised, then moves to B (label 9 there,
  // for scoring) and stays there; a cupboard (10) arrives with the chair's move and stays.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  std::size_t chair_at_a = 0;
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, kChair}), p).ok);
    chair_at_a = count_label(room.cloud, 8);
    metaroom::UpdateResult last;
    for (int k = 0; k < 6; ++k) {
      last = metaroom::update_metaroom(room, observe({kCabinet, chair_b, cupboard}), p);
      EXPECT_TRUE(last.ok) << last.failure;
    }
    return last;
  };
  MetaRoom room;
  const auto r = run(params(), room);
  // The chair left A: removed there (but what the cabinet hides of it) and remembered; seen
  // arriving at B (free space there before) it is remembered there too: one entry per place
  // (sliding_window.mover_per_place), both of the chair's shape.
  ASSERT_GT(chair_at_a, 1000u);
  EXPECT_LT(count_label(room.cloud, 8), chair_at_a / 10);
  ASSERT_EQ(room.movers.size(), 2u);
  for (const auto& m : room.movers) EXPECT_NEAR(m.z_max, 0.9f, 0.03f);
  EXPECT_GT((room.movers[0].centroid - room.movers[1].centroid).head<2>().norm(), 0.5f);
  // At B it is still a dynamic cluster after six observations; the cupboard has joined.
  EXPECT_LT(count_label(room.cloud, 9), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  std::size_t chair_in_clusters = 0;
  for (const auto& c : r.dynamic.clusters) chair_in_clusters += count_label(c.points, 9);
  EXPECT_GT(chair_in_clusters, 500u);

  // Without the memory (paper IV-C alone) the window absorbs the chair at B.
  auto off = params();
  off.sliding_window.mover_memory = 0;
  MetaRoom plain;
  run(off, plain);
  EXPECT_TRUE(plain.movers.empty());
  EXPECT_GT(count_label(plain.cloud, 9), 500u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);
}

TEST(MetaRoom, WithMoversFromDynamicClustersAChairThatArrivedIsNotAbsorbedButTheCupboardIs) {
  // The meta-room never held the chair (9): it arrives with a cupboard (10) and both stand still
  // for six observations. The chair is a dynamic cluster at its arrival, remembered as a mover,
  // so the window does not absorb it; the cupboard (1.1 m across) is not remembered and joins.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t from_dynamic = 0;
    for (int k = 0; k < 6; ++k) {
      const auto r = metaroom::update_metaroom(room, observe({kCabinet, chair_b, cupboard}), p);
      EXPECT_TRUE(r.ok) << r.failure;
      from_dynamic += r.movers_from_dynamic;
    }
    return from_dynamic;
  };
  // Without mover_needs_seen_elsewhere (on by default since session 9): an
  // arrival is a mover here (with it, this chair arriving directly is absorbed: below).
  auto on = params();
  on.sliding_window.mover_from_dynamic = true;
  on.sliding_window.mover_needs_seen_elsewhere = false;
  MetaRoom room;
  EXPECT_GE(run(on, room), 1u);
  EXPECT_LT(count_label(room.cloud, 9), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  // Off: nothing ever removed the chair, so no mover matches it and the window absorbs it.
  auto off = on;
  off.sliding_window.mover_from_dynamic = false;
  MetaRoom plain;
  EXPECT_EQ(run(off, plain), 0u);
  EXPECT_GT(count_label(plain.cloud, 9), 500u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);
}

TEST(MetaRoom, WhenAMoveNeedsASightingElsewhereANarrowCupboardThatArrivedJoinsAndAMovedChairNot) {
  // A cupboard (10) under 1 m across (0.7 x 0.4 m, one side in view) arrives and stays; a chair
  // the meta-room never held stands at A for two observations, then at B (9) for six. Both
  // arrive where earlier observations saw free space, so mover_from_dynamic alone remembers both
  // and the window refuses both. With mover_needs_seen_elsewhere only the chair at B is a
  // mover (its shape was seen at A first); the cupboard is a sighting of an arrival and joins.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box cupboard{{0.6f, 1.5f, 0.f}, {1.3f, 1.9f, 1.9f}, 10};
  struct Run {
    std::size_t arrivals = 0, chair_in_clusters = 0;
  };
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room, bool chair_at_a_first) {
    Run out;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    for (int k = 0; k < 8; ++k) {
      const bool at_a = chair_at_a_first && k < 2;
      const auto r = metaroom::update_metaroom(
          room, observe({kCabinet, at_a ? kChair : chair_b, cupboard}), p);
      EXPECT_TRUE(r.ok) << r.failure;
      out.arrivals += r.sightings_arrived;
      out.chair_in_clusters = 0;
      for (const auto& c : r.dynamic.clusters) out.chair_in_clusters += count_label(c.points, 9);
    }
    return out;
  };
  auto on = params();
  on.sliding_window.mover_needs_seen_elsewhere = true;
  MetaRoom room;
  const Run r = run(on, room, true);
  EXPECT_GE(r.arrivals, 2u);  // the cupboard and the chair at A
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  EXPECT_LT(count_label(room.cloud, 9), 50u);
  EXPECT_GT(r.chair_in_clusters, 500u);
  bool chair_moved_to_b = false;
  for (const auto& m : room.movers)
    chair_moved_to_b =
        chair_moved_to_b || (m.moved && std::abs(m.z_max - 0.9f) < 0.05f &&
                             (m.centroid.head<2>() - Eigen::Vector2f(0.6f, -1.4f)).norm() < 0.3f);
  EXPECT_TRUE(chair_moved_to_b);
  // The boundary: the same chair arriving at B without being seen elsewhere is an arrival too,
  // and the window absorbs it like the cupboard (paper IV-C).
  MetaRoom direct;
  run(on, direct, false);
  EXPECT_GT(count_label(direct.cloud, 10), 2000u);
  EXPECT_GT(count_label(direct.cloud, 9), 500u);
  // Off (the default before session 9): both arrivals are movers and the window refuses the
  // cupboard too.
  auto off = params();
  off.sliding_window.mover_needs_seen_elsewhere = false;
  MetaRoom plain;
  EXPECT_EQ(run(off, plain, true).arrivals, 0u);
  EXPECT_LT(count_label(plain.cloud, 10), 50u);
  EXPECT_LT(count_label(plain.cloud, 9), 50u);
}

TEST(MetaRoom, WithMoversFromSmallPlanesAChairSeenFromBehindWhereItMovedIsNotAbsorbed) {
  // A chair (8) the meta-room never held stands at A for two observations, then stands at B seen
  // from behind: one plane (9, its back, 0.4 x 0.9 m), for six. A cupboard (10) arrives with it.
  // The plane at B matches the chair's shape (top 0.9 m, narrower), but rule 4 matches a plane
  // only where a mover was seen standing; planar dynamic clusters were never remembered, so the
  // window absorbed it. With mover_from_small_planes it is a mover at B (seen at A first) and
  // stays out; the cupboard (1.9 m tall, matching nothing seen elsewhere) joins either way.
  const Box back_b{{0.4f, -1.42f, 0.f}, {0.8f, -1.4f, 0.9f}, 9};
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t back_in_clusters = 0;
    for (int k = 0; k < 8; ++k) {
      const auto r = metaroom::update_metaroom(
          room, observe({kCabinet, k < 2 ? kChair : back_b, cupboard}), p);
      EXPECT_TRUE(r.ok) << r.failure;
      back_in_clusters = 0;
      for (const auto& c : r.dynamic.clusters) back_in_clusters += count_label(c.points, 9);
    }
    return back_in_clusters;
  };
  auto on = params();
  on.sliding_window.mover_from_small_planes = true;
  MetaRoom room;
  EXPECT_GT(run(on, room), 300u);  // still a dynamic cluster at the last observation
  EXPECT_LT(count_label(room.cloud, 9), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  bool plane_moved_to_b = false;
  for (const auto& m : room.movers)
    plane_moved_to_b =
        plane_moved_to_b || (m.moved && m.seen_standing && std::abs(m.centroid.y() + 1.4f) < 0.1f);
  EXPECT_TRUE(plane_moved_to_b);
  // Off (the default): no mover where the plane stands, and the window absorbs it.
  MetaRoom plain;
  run(params(), plain);
  EXPECT_GT(count_label(plain.cloud, 9), 300u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);
}

TEST(MetaRoom, WithMoverPartHereAPartialViewWhereAMovedChairStoodIsNotAbsorbed) {
  // A chair (8) stands at A for two observations, then at B (9) for two, then only its lower
  // part is seen at B (11, the seat and legs: top 0.45 m) for four. The chair at B is a mover
  // (seen at A first) and rule 4 keeps it out; its lower part has another top, so rule 4 does
  // not match it and the window absorbs it. With mover_part_here it fits in the chair seen
  // standing there within the window and stays out; the cupboard (10) joins either way.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box lower_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.45f}, 11};
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t parts_rejected = 0;
    for (int k = 0; k < 8; ++k) {
      const Box& chair = k < 2 ? kChair : k < 4 ? chair_b : lower_b;
      const auto r = metaroom::update_metaroom(room, observe({kCabinet, chair, cupboard}), p);
      EXPECT_TRUE(r.ok) << r.failure;
      parts_rejected += r.sliding_window.mover_part_rejected;
    }
    return parts_rejected;
  };
  // Rule 4c (on by default) refuses the part too (the chair was seen arriving whole at B): both
  // halves run without it, so that they ask rule 4b alone.
  auto plain_params = params();
  plain_params.sliding_window.mover_arrived_here = false;
  auto on = plain_params;
  on.sliding_window.mover_part_here = true;
  MetaRoom room;
  EXPECT_GE(run(on, room), 1u);
  EXPECT_LT(count_label(room.cloud, 11), 50u);
  EXPECT_LT(count_label(room.cloud, 9), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  // Neither rule: the lower part is absorbed.
  MetaRoom plain;
  EXPECT_EQ(run(plain_params, plain), 0u);
  EXPECT_GT(count_label(plain.cloud, 11), 300u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);
  // The defaults (4c, not 4b): kept out all the same.
  MetaRoom by_default;
  EXPECT_EQ(run(params(), by_default), 0u);
  EXPECT_LT(count_label(by_default.cloud, 11), 50u);
  EXPECT_GT(count_label(by_default.cloud, 10), 2000u);
}

// The came-and-went scene: one view of the cabinet alone, then five with the cabinet and the
// cupboard, the person only in views 1, 3 and 5; `look` renders a view's boxes. Returns the
// updates' came-and-went refusals.
std::size_t person_in_three_of_five(
    const metaroom::CoreParams& p, MetaRoom& room, const Box& person, const Box& cupboard,
    const std::function<Observation(const std::vector<Box>&)>& look) {
  EXPECT_TRUE(metaroom::update_metaroom(room, look({kCabinet}), p).ok);
  std::size_t went = 0;
  for (int k = 1; k <= 5; ++k) {
    const auto r =
        metaroom::update_metaroom(room,
                                  look(k % 2 ? std::vector<Box>{kCabinet, person, cupboard}
                                             : std::vector<Box>{kCabinet, cupboard}),
                                  p);
    EXPECT_TRUE(r.ok) << r.failure;
    went += r.sliding_window.came_and_went;
  }
  return went;
}

TEST(MetaRoom, WithRefuseCameAndWentAThingSeenInThreeOfFiveViewsIsNotAbsorbedButACupboardIs) {
  // A person sitting (11, 1.3 m across: wider than mover_max_extent, never a mover) is there in
  // observations 1, 3 and 5 and gone in 2 and 4; a cupboard (10) arrives at 1 and stays. At
  // observation 5 IV-C counts the person in 3 of the 5 window views and adds it; with the rule
  // the views 2 and 4, which saw the wall through its place, refuse it.
  const Box person{{0.2f, 0.9f, 0.f}, {1.5f, 1.5f, 1.2f}, 11};
  const Box cupboard{{-1.5f, 1.5f, 0.f}, {-0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    return person_in_three_of_five(p, room, person, cupboard,
                                   [](const std::vector<Box>& boxes) { return observe(boxes); });
  };
  MetaRoom plain;
  EXPECT_EQ(run(params(), plain), 0u);  // the default: off
  EXPECT_GT(count_label(plain.cloud, 11), 500u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);

  auto on = params();
  on.sliding_window.refuse_came_and_went = true;
  MetaRoom room;
  EXPECT_GE(run(on, room), 1u);
  EXPECT_LT(count_label(room.cloud, 11), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
}

TEST(MetaRoom, WithWentNoReturnAThingSeenInThreeOfFiveViewsAtTheDepthRangesEdgeIsNotAbsorbed) {
  // As above, but the sensor's depth range is 2.6 m (returns farther are dropped, as
  // observation.max_range does): a person sitting (11, on a stool: 0.4-1.2 m) 2.0-2.4 m away,
  // with the walls and the floor behind them beyond 2.6 m. In views 2 and 4 the rays through
  // their place return nothing at all, no evidence for rule 5, and the window absorbs them at
  // observation 5; with went_no_return a missing return within the depth range is seen through.
  const Box person{{1.7f, 1.0f, 0.4f}, {2.0f, 1.4f, 1.2f}, 11};
  const Box cupboard{{-1.5f, 1.2f, 0.f}, {-0.7f, 1.6f, 1.6f}, 10};
  const float depth = 2.6f;
  const auto in_range = [&](const std::vector<Box>& boxes) { return observe_within(boxes, depth); };
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    return person_in_three_of_five(p, room, person, cupboard, in_range);
  };
  auto base = params();
  base.observation.max_range = depth;
  base.sliding_window.refuse_came_and_went = true;
  MetaRoom plain;  // rule 5 alone: views 2 and 4 are no evidence
  EXPECT_EQ(run(base, plain), 0u);
  EXPECT_GT(count_label(plain.cloud, 11), 500u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);

  auto on = base;
  on.sliding_window.went_no_return = true;
  MetaRoom room;
  EXPECT_GE(run(on, room), 1u);
  EXPECT_LT(count_label(room.cloud, 11), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);  // arrived at 1 and stayed: joins
}

// The no-return scenes: a person sitting 2.0-2.4 m from the sensor (11, on a stool), in the
// first view only, which initialises the meta-room (an order that starts with the one view of
// them: office-week seed 2's person 1025 at 4.3 m, BENCHMARKS.md issue 4, "Session 23").
const Box kFarPerson{{1.7f, 1.0f, 0.4f}, {2.0f, 1.4f, 1.2f}, 11};

/// Merges the first view (the person and the cabinet) and then `later` three times; returns
/// the clusters the no-return rule removed.
std::size_t person_then(const Observation& first, const Observation& later,
                        const metaroom::CoreParams& p, MetaRoom& room) {
  EXPECT_TRUE(metaroom::update_metaroom(room, first, p).ok);
  std::size_t removed = 0;
  for (int k = 0; k < 3; ++k) {
    const auto r = metaroom::update_metaroom(room, later, p);
    EXPECT_TRUE(r.ok) << r.failure;
    removed += r.no_return_removed;
  }
  return removed;
}

TEST(MetaRoom, WithNoReturnSeenThroughAPersonBeforeWallsBeyondTheDepthRangeIsRemovedOnceGone) {
  // Depth range 2.6 m: the walls behind the person lie beyond it, so a view without them has no
  // return at all in their directions. The occlusion rule has no evidence (undecidable: kept
  // for good); with the rule those bins are seen through, and the cabinet stays.
  const float depth = 2.6f;
  auto base = params();
  base.observation.max_range = depth;
  base.occlusion.no_return_seen_through = false;
  const Observation first = observe_within({kCabinet, kFarPerson}, depth);
  const Observation later = observe_within({kCabinet}, depth);
  MetaRoom plain;
  EXPECT_EQ(person_then(first, later, base, plain), 0u);
  EXPECT_GT(count_label(plain.cloud, 11), 500u);

  auto on = base;
  on.occlusion.no_return_seen_through = true;  // the default
  MetaRoom room;
  EXPECT_GE(person_then(first, later, on, room), 1u);
  EXPECT_LT(count_label(room.cloud, 11), 20u);
  EXPECT_EQ(count_label(room.cloud, 3), count_label(plain.cloud, 3));
}

TEST(MetaRoom, WithNoReturnSeenThroughADropoutOverAPersonAndTheWallsAroundIsNoEvidence) {
  // Every surface within range (4 m): the later view lost all returns within 12 degrees of the
  // person's direction (a missing region), the walls around them too, which the meta-room holds
  // within range. No evidence: the person stays, with or without the rule.
  const Eigen::Vector3f towards = (Eigen::Vector3f(1.85f, 1.2f, 0.8f) - kOrigin).normalized();
  const Region dropout = [&](const Eigen::Vector3f& q) {
    return (q - kOrigin).normalized().dot(towards) >
           std::cos(12.f * static_cast<float>(M_PI) / 180.f);
  };
  const Observation first = observe({kCabinet, kFarPerson});
  const Observation later = without(observe({kCabinet}), dropout);
  auto on = params();
  on.occlusion.no_return_seen_through = true;
  MetaRoom room;
  EXPECT_EQ(person_then(first, later, on, room), 0u);
  EXPECT_GT(count_label(room.cloud, 11), 500u);
  // The same view without the dropout saw the walls through their place: removed as usual.
  MetaRoom seen;
  EXPECT_EQ(person_then(first, observe({kCabinet}), on, seen), 0u);
  EXPECT_LT(count_label(seen.cloud, 11), 20u);
}

TEST(MetaRoom,
     WithMinShareAfterWholeAPersonGoneFromTheStoolInOneViewIsNotAbsorbedButADynamicCluster) {
  // Office-week seed 2, person 1025 on chair 1015 (BENCHMARKS.md issue 4, "Session 14
  // (window)"): a stool (12) and a person sitting on it (11), 2.0-2.4 m away, with a 2.6 m depth
  // range (the walls behind beyond it: no view ever sees free space there). Views 1-2: nobody;
  // 3 and 5: the person on the stool; 4: the stool alone. At observation 5 the stool alone of
  // view 4 supports the candidate (the smaller side's overlap) and IV-C absorbs the person. With
  // the rule view 4, which finds less than half of what view 3 found, no longer counts, and the
  // person is reported: the refused candidate is change evidence at its place.
  const Box stool{{1.7f, 1.0f, 0.f}, {2.0f, 1.4f, 0.5f}, 12};
  const Box person{{1.7f, 1.0f, 0.5f}, {2.0f, 1.4f, 1.4f}, 11};
  const Box cupboard{{-1.5f, 1.2f, 0.f}, {-0.7f, 1.6f, 1.6f}, 10};
  const float depth = 2.6f;
  const auto in_range = [&](const std::vector<Box>& boxes) { return observe_within(boxes, depth); };
  // Returns the last update's dynamic points of the person.
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, in_range({kCabinet}), p).ok);
    std::size_t reported = 0;
    for (int k = 1; k <= 5; ++k) {
      std::vector<Box> boxes{kCabinet, cupboard};
      if (k >= 3) boxes.push_back(stool);
      if (k == 3 || k == 5) boxes.push_back(person);
      const auto r = metaroom::update_metaroom(room, in_range(boxes), p);
      EXPECT_TRUE(r.ok) << r.failure;
      reported = 0;
      for (const auto& c : r.dynamic.clusters) reported += count_label(c.points, 11);
    }
    return reported;
  };
  auto base = params();
  base.observation.max_range = depth;
  base.sliding_window.min_share_after_whole = 0.0;  // off
  MetaRoom plain;
  run(base, plain);
  EXPECT_GT(count_label(plain.cloud, 11), 500u);
  EXPECT_GT(count_label(plain.cloud, 10), 2000u);

  auto on = base;
  on.sliding_window.min_share_after_whole = 0.5;
  MetaRoom room;
  EXPECT_GT(run(on, room), 500u);
  EXPECT_LT(count_label(room.cloud, 11), 50u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);  // arrived at 1 and stayed: joins
}

/// A view of `boxes` taken at `second` [s] (Observation::stamp_ns).
Observation observe_at(const std::vector<Box>& boxes, int second) {
  Observation o = observe(boxes);
  o.stamp_ns = static_cast<std::int64_t>(second) * 1'000'000'000;
  return o;
}

/// The test parameters with every observation judged as the newest (stamp_order off).
metaroom::CoreParams judged_as_newest() {
  metaroom::CoreParams p = params();
  p.sliding_window.stamp_order = false;
  return p;
}

TEST(MetaRoom, WithStampOrderAViewMergedLateRemovesNoCupboardThatNewerViewsHold) {
  // The cupboard (10) arrives at second 3. Merged as 1, 4, 5, 6 the window adds it; then the
  // view of second 2, which saw the wall through its place, arrives late. Judged as the newest
  // it removes the cupboard; with stamp_order the newer views that hold it keep it.
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe_at({kCabinet}, 1), p).ok);
    for (int t : {4, 5, 6})
      EXPECT_TRUE(metaroom::update_metaroom(room, observe_at({kCabinet, cupboard}, t), p).ok);
    EXPECT_GT(count_label(room.cloud, 10), 2000u);
    const auto late = metaroom::update_metaroom(room, observe_at({kCabinet}, 2), p);
    EXPECT_TRUE(late.ok) << late.failure;
    return late;
  };
  MetaRoom plain;
  const auto judged_newest = run(judged_as_newest(), plain);
  EXPECT_EQ(judged_newest.newer_views, 0u);
  EXPECT_LT(count_label(plain.cloud, 10), 200u);

  ASSERT_TRUE(params().sliding_window.stamp_order);  // the default
  MetaRoom room;
  const auto late = run(params(), room);
  EXPECT_EQ(late.newer_views, 3u);
  EXPECT_GE(late.out_of_order_kept, 1u);
  EXPECT_GT(count_label(room.cloud, 10), 2000u);
  // The window is in stamp order, the view merged last at its end.
  ASSERT_EQ(room.history_stamp_ns.size(), room.history.size());
  EXPECT_EQ(std::vector<std::int64_t>(room.history_stamp_ns.begin(), room.history_stamp_ns.end()),
            (std::vector<std::int64_t>{1'000'000'000, 4'000'000'000, 5'000'000'000, 6'000'000'000,
                                       2'000'000'000}));
}

TEST(MetaRoom, WithStampOrderOldViewsOfABoxThatANewerViewSawGoneDoNotAddIt) {
  // A box (12) stood by the wall at seconds 1-3 and was gone at 6. The view of second 6 comes
  // first; the three old ones then find the box in 3 of the 5 window views and IV-C adds it.
  // With stamp_order the newer view, which saw the wall through the box's place, refuses it.
  const Box box{{-0.4f, -1.95f, 0.f}, {0.4f, -1.5f, 0.8f}, 12};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe_at({kCabinet}, 6), p).ok);
    metaroom::UpdateResult last;
    for (int t : {1, 2, 3}) {
      last = metaroom::update_metaroom(room, observe_at({kCabinet, box}, t), p);
      EXPECT_TRUE(last.ok) << last.failure;
    }
    return last;
  };
  MetaRoom plain;
  run(judged_as_newest(), plain);
  EXPECT_GT(count_label(plain.cloud, 12), 1000u);

  MetaRoom room;
  const auto last = run(params(), room);
  EXPECT_EQ(last.newer_views, 1u);
  EXPECT_GE(last.out_of_order_refused, 1u);
  EXPECT_LT(count_label(room.cloud, 12), 50u);
}

TEST(MetaRoom, WithStampOrderViewsMergedInTimeOrderGiveTheSameMetaRoomBitForBit) {
  // In time order no view is newer than the one merged: the rule changes nothing.
  const Box cupboard{{-0.5f, 1.5f, 0.f}, {0.5f, 1.95f, 1.9f}, 10};
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room;
    for (int t = 1; t <= 7; ++t) {
      std::vector<Box> boxes{kCabinet};
      if (t >= 3) boxes.push_back(cupboard);
      if (t % 2) boxes.push_back(kPerson);
      const auto r = metaroom::update_metaroom(room, observe_at(boxes, t), p);
      EXPECT_TRUE(r.ok) << r.failure;
      EXPECT_EQ(r.newer_views, 0u);
    }
    return room;
  };
  const MetaRoom a = run(judged_as_newest()), b = run(params());
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  EXPECT_TRUE(std::equal(a.cloud.xyz.begin(), a.cloud.xyz.end(), b.cloud.xyz.begin()));
  EXPECT_GT(count_label(b.cloud, 10), 2000u);
}

TEST(MetaRoom, AStaticBoxTheMetaRoomLacksIsADynamicClusterButNoMoverWithoutFreeSpaceSeenThere) {
  // The box (8) stood there at the first observation too, but the meta-room lost it (its points
  // are taken out by hand): the next observation finds it as a dynamic cluster. No earlier
  // observation saw free space there, so nothing moved: it is not remembered as a mover
  // (mover_needs_free_space). Without the rule one such report makes it a mover.
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room = room_that_lost({kCabinet, kChair}, 8, p);
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, kChair}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    std::size_t chair_in_clusters = 0;
    for (const auto& c : r.dynamic.clusters) chair_in_clusters += count_label(c.points, 8);
    EXPECT_GT(chair_in_clusters, 1000u);
    return r.movers_from_dynamic;
  };
  // Without need_change_evidence (on by default since session 9), which drops
  // this cluster altogether (a surface seen there before: WithChangeEvidence... below).
  auto on = params();
  on.dynamic_clusters.need_change_evidence = false;
  ASSERT_TRUE(on.sliding_window.mover_needs_free_space);
  EXPECT_EQ(run(on), 0u);
  auto off = on;
  off.sliding_window.mover_needs_free_space = false;
  EXPECT_EQ(run(off), 1u);
}

TEST(MetaRoom, WithChangeEvidenceAStaticBoxTheMetaRoomLacksIsNoDynamicClusterButAnArrivalIs) {
  // need_change_evidence: the box (8) the meta-room lost was seen there by the earlier
  // observation and never seen through, so it is a surface the meta-room lacks, not a change.
  // The chair (9) that arrives with it stood where the earlier view saw the floor and the wall
  // behind (free space): it stays a dynamic cluster. And the lost box stays one too where the
  // earlier view had no return at all (no evidence either way: a place no view saw).
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  auto run = [&](const metaroom::CoreParams& p, bool blind_earlier_view) {
    MetaRoom room = room_that_lost({kCabinet, kChair}, 8, p);
    if (blind_earlier_view) {  // the earlier sweep saw nothing left of x = -0.9 m
      PointCloud& h = room.history.front();
      std::vector<std::size_t> seen;
      for (std::size_t i = 0; i < h.size(); ++i)
        if (h.xyz[i].x() > -0.9f) seen.push_back(i);
      h = metaroom::select(h, seen);
    }
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, kChair, chair_b}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    return std::make_tuple(in_clusters(r.dynamic, 8), in_clusters(r.dynamic, 9),
                           r.dynamic.unchanged);
  };
  auto on = params();
  on.dynamic_clusters.need_change_evidence = true;
  const auto [box, chair, unchanged] = run(on, false);
  EXPECT_EQ(box, 0u);
  EXPECT_GT(chair, 1000u);
  EXPECT_EQ(unchanged, 1u);
  const auto [box_blind, chair_blind, unchanged_blind] = run(on, true);
  EXPECT_GT(box_blind, 1000u);
  EXPECT_GT(chair_blind, 1000u);
  EXPECT_EQ(unchanged_blind, 0u);
  // Off (the default before session 9): the lost box is a dynamic cluster, as before.
  auto off = params();
  off.dynamic_clusters.need_change_evidence = false;
  const auto [box_off, chair_off, unchanged_off] = run(off, false);
  EXPECT_GT(box_off, 1000u);
  EXPECT_GT(chair_off, 1000u);
  EXPECT_EQ(unchanged_off, 0u);
}

TEST(MetaRoom, TheSizeGateOfAFarSmallObjectFollowsTheObservationsCamera) {
  // A small object (10) of 36 points (3 x 3 x 4 at 2.5 cm: one cluster, not planar) appears in
  // mid-air 2.1 m from the sensor: fewer than min_points (50). Its observation's camera decides
  // whether that is noise: with a pixel pitch whose samples are 1 cm apart (the voxel leaf) at
  // 1.5 m the gate at 2.1 m is ceil(50 (1.5 / 2.1)^2) = 26 and the object is a dynamic cluster;
  // with a camera twice as fine (3 m), or no camera (a registered cloud: pitch 0), or the rule
  // off, the gate is 50.
  auto run = [&](double pitch, bool on) {
    auto p = params();
    p.dynamic_clusters.range_scaled_min_points = on;
    // The camera's gate alone: the object stands off the room where the first view saw free
    // space, which the fractional gate would let through at 25 points.
    p.dynamic_clusters.protruding_gate_fraction = 0.0;
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    Observation o = observe({kCabinet});
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 4; ++k) {
          o.cloud.xyz.push_back(Eigen::Vector3f(1.6f, 1.2f, 0.6f) +
                                0.025f * Eigen::Vector3f(static_cast<float>(i),
                                                         static_cast<float>(j),
                                                         static_cast<float>(k)));
          o.cloud.label.push_back(10);
        }
    o.pixel_pitch = pitch;
    const auto r = metaroom::update_metaroom(room, o, p);
    EXPECT_TRUE(r.ok) << r.failure;
    const std::size_t n = in_clusters(r.dynamic, 10);
    return n;
  };
  const double leaf = params().observation.voxel_leaf;
  EXPECT_EQ(run(leaf / 1.5, true), 36u);
  EXPECT_EQ(run(leaf / 3.0, true), 0u);
  EXPECT_EQ(run(0.0, true), 0u);
  EXPECT_EQ(run(leaf / 1.5, false), 0u);
}

TEST(MetaRoom, AHorizontalPatchIsADynamicClusterOnlyWhereAnEarlierViewSawFreeSpace) {
  // planar_top_needs_free: a 3 cm slab 0.55 x 0.5 m at seat height (11, a chair's seat seen from
  // above: planar and horizontal, the planar test's "table top") arrives where the earlier view
  // saw the floor: it is a dynamic cluster. The same slab that the meta-room lost (taken out by
  // hand) was seen there by the earlier view and never through: a table top the meta-room
  // lacks, no dynamic cluster. Off (the default): horizontal planar clusters are slivers.
  // need_change_evidence is off here: it would drop the lost slab first (seen there before).
  const Box seat{{-0.3f, 1.0f, 0.45f}, {0.25f, 1.5f, 0.48f}, 11};
  auto run = [&](bool on, bool lost) {
    auto p = params();
    p.dynamic_clusters.planar_top_needs_free = on;
    p.dynamic_clusters.need_change_evidence = false;
    // objects_on_slivers would judge the slab's side faces (off its top's plane) as an object
    // standing on the sliver: this test is about the top alone.
    p.dynamic_clusters.objects_on_slivers = false;
    MetaRoom room;
    if (lost) {
      room = room_that_lost({kCabinet, seat}, 11, p);
    } else {
      EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    }
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, seat}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    const std::size_t n = in_clusters(r.dynamic, 11);
    return std::make_pair(n, r.dynamic.planar_top_unconfirmed);
  };
  const auto [arrived, arrived_dropped] = run(true, false);
  EXPECT_GT(arrived, 500u);
  EXPECT_EQ(arrived_dropped, 0u);
  const auto [lost, lost_dropped] = run(true, true);
  EXPECT_EQ(lost, 0u);
  EXPECT_EQ(lost_dropped, 1u);
  EXPECT_EQ(run(false, false).first, 0u);
}

TEST(MetaRoom, WithChangeEvidenceAChairStandingWhereItArrivedStaysDynamicByItsArrival) {
  // need_change_evidence, a window of 2: the chair (9) arrives at the second observation (the
  // first saw free space there) and stands still at the third, whose only earlier view saw it
  // present. Its arrival keeps it a dynamic cluster; with the arrival forgotten nothing
  // says it changed, and it is dropped like a surface the meta-room lacks.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  auto run = [&](bool forget) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.sliding_window.window = 2;
    p.sliding_window.min_points = 100000;  // no window candidate, no mover: the arrival alone
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, chair_b}), p).ok);
    EXPECT_GE(room.arrivals.size(), 1u);
    if (forget) {
      room.arrivals.clear();
      room.movers.clear();
    }
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, chair_b}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    const std::size_t chair = in_clusters(r.dynamic, 9);
    return std::make_pair(chair, r.dynamic.unchanged);
  };
  const auto [kept, unchanged_kept] = run(false);
  EXPECT_GT(kept, 1000u);
  EXPECT_EQ(unchanged_kept, 0u);
  const auto [forgotten, unchanged_forgotten] = run(true);
  EXPECT_LT(forgotten, 50u);
  EXPECT_GE(unchanged_forgotten, 1u);
}

TEST(MetaRoom, ASeatSeenFromAboveWhereAMovedChairArrivedIsADynamicClusterWithPlanarTopInArrival) {
  // planar_top_in_arrival, need_change_evidence, a window of 2. The chair (8) stands in the first
  // observation and moves at the second (the occlusion rule removes it: a moved mover of its
  // shape), where it arrives at a place the first view saw empty (9: an arrival). The third view
  // sees only its seat there (11, a 3 cm slab at seat height: planar and horizontal, the planar
  // test's "table top"), and a slab of the same size arrives where nothing arrived before (12).
  // The window's only earlier view (the second) saw the chair at the seat's place, not free space,
  // so the free-space test of planar_top_needs_free cannot keep the seat; its arrival does. The
  // other slab stays a sliver: nothing of a mover's shape arrived there (office-week seed 3,
  // chair 1018's seat at obs 6-10).
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box seat{{0.4f, -1.6f, 0.45f}, {0.8f, -1.2f, 0.48f}, 11};
  const Box slab{{-1.0f, 0.8f, 0.45f}, {-0.6f, 1.2f, 0.48f}, 12};
  auto run = [&](bool on) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.dynamic_clusters.planar_top_in_arrival = on;
    // objects_on_slivers would judge the slabs' side faces (off their tops' plane) as objects
    // standing on a sliver: this test is about the tops alone.
    p.dynamic_clusters.objects_on_slivers = false;
    p.sliding_window.window = 2;
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, kChair}), p).ok);
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, chair_b}), p).ok);
    EXPECT_GE(room.arrivals.size(), 1u);
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, seat, slab}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    return std::make_tuple(in_clusters(r.dynamic, 11), in_clusters(r.dynamic, 12),
                           count_label(room.cloud, 11));
  };
  const auto [seat_on, slab_on, absorbed_on] = run(true);
  EXPECT_GT(seat_on, 300u);
  EXPECT_EQ(slab_on, 0u);
  EXPECT_EQ(absorbed_on, 0u);  // rule 4c keeps the seat out of the meta-room, on or off
  const auto [seat_off, slab_off, absorbed_off] = run(false);
  EXPECT_EQ(seat_off, 0u);
  EXPECT_EQ(slab_off, 0u);
  EXPECT_EQ(absorbed_off, 0u);
}

TEST(MetaRoom, ATopThatContinuesAFaceTheMetaRoomHoldsAroundItIsNoArrivalWithHeldFaceReach) {
  // The seat test above with a counter (13) the meta-room holds from the first view, its top at
  // the seat's height, 3 cm from the seat on three sides: the seat (11) continues a held face.
  // With planar_top_held_face_reach it is that face's uncovered part, no arrival's top, and
  // stays a sliver; without it the chair's arrival keeps it (office-week seed 2 with desk-top
  // patches: a desk top uncovered where a laptop stood fits in the laptop's footprint, obs 13
  // and 20). A held face on one side only (a chair that moved a little, its old seat beside the
  // new one: seed 3, chair 1015 at obs 5) keeps the seat.
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box seat{{0.4f, -1.6f, 0.45f}, {0.8f, -1.2f, 0.48f}, 11};
  const std::vector<Box> around{{{0.83f, -1.9f, 0.45f}, {1.1f, -1.1f, 0.48f}, 13},
                                {{0.1f, -1.9f, 0.45f}, {0.37f, -1.1f, 0.48f}, 13},
                                {{0.4f, -1.9f, 0.45f}, {0.8f, -1.63f, 0.48f}, 13}};
  auto run = [&](double reach, std::size_t sides) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.dynamic_clusters.planar_top_in_arrival = true;
    p.dynamic_clusters.planar_top_held_face_reach = reach;
    p.dynamic_clusters.objects_on_slivers = false;  // the tops alone, as above
    p.sliding_window.window = 2;
    auto with = [&](std::vector<Box> boxes) {
      boxes.insert(boxes.end(), around.begin(), around.begin() + static_cast<long>(sides));
      return observe(boxes);
    };
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, with({kCabinet, kChair}), p).ok);
    EXPECT_GT(count_label(room.cloud, 13), 300u);
    EXPECT_TRUE(metaroom::update_metaroom(room, with({kCabinet, chair_b}), p).ok);
    EXPECT_GE(room.arrivals.size(), 1u);
    const auto r = metaroom::update_metaroom(room, with({kCabinet, seat}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    return std::make_pair(in_clusters(r.dynamic, 11), count_label(room.cloud, 11));
  };
  const auto [seat_off, absorbed_off] = run(0.0, 3);
  EXPECT_GT(seat_off, 300u);
  EXPECT_EQ(absorbed_off, 0u);
  // The seat is now a hole in the counter's top, which the furniture-hole rule may fill.
  const std::size_t seat_on = run(0.05, 3).first;
  EXPECT_EQ(seat_on, 0u);
  const auto [seat_one_side, absorbed_one_side] = run(0.05, 1);
  EXPECT_GT(seat_one_side, 300u);
  EXPECT_EQ(absorbed_one_side, 0u);
}

TEST(MetaRoom, AChairThatMovedToAPlaceNoViewSawStaysDynamicWithArrivalWhereUnseen) {
  // need_change_evidence, a window of 2. The chair (8) stands in the first observation, which has
  // no return at all towards the place it moves to (every ray through that place dropped, as
  // beyond the depth range); at the second it stands there (9) and the occlusion rule removes it
  // where it stood (a moved mover of its shape). No earlier view could judge the new place, so
  // nothing records an arrival; at the third observation the second view saw the chair present
  // and nothing says it came: dropped like a surface the meta-room lacks. With
  // arrival_where_unseen the chair's shape (a moved mover's) at an unseen place is an arrival,
  // and it stays a dynamic cluster (office-week seed 2, chair 1015 at 3.9 m, obs 12-17).
  const Box chair_b{{0.4f, -1.6f, 0.f}, {0.8f, -1.2f, 0.9f}, 9};
  const Box around{chair_b.lo - Eigen::Vector3f::Constant(0.08f),
                   chair_b.hi + Eigen::Vector3f::Constant(0.08f), 0};
  const Region through_new_place = [&](const Eigen::Vector3f& p) {
    const float d = (p - kOrigin).norm();
    return metaroom::test::ray_hits(around, kOrigin, (p - kOrigin) / d, d + 0.01f);
  };
  auto run = [&](bool on) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.dynamic_clusters.arrival_where_unseen = on;
    p.sliding_window.window = 2;
    MetaRoom room;
    EXPECT_TRUE(
        metaroom::update_metaroom(room, without(observe({kCabinet, kChair}), through_new_place), p)
            .ok);
    const auto second = metaroom::update_metaroom(room, observe({kCabinet, chair_b}), p);
    EXPECT_TRUE(second.ok) << second.failure;
    EXPECT_GE(second.occlusion.c1_removed, 1u);  // the chair left its first place
    const std::size_t arrivals = room.arrivals.size();
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, chair_b}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    const std::size_t chair = in_clusters(r.dynamic, 9);
    return std::make_tuple(chair, r.dynamic.unchanged, arrivals);
  };
  const auto [kept, unchanged_on, arrivals_on] = run(true);
  (void)unchanged_on;  // another piece of the scene may be dropped so too
  EXPECT_GT(kept, 1000u);
  EXPECT_GE(arrivals_on, 1u);
  const auto [dropped, unchanged_off, arrivals_off] = run(false);
  EXPECT_LT(dropped, 50u);
  EXPECT_GE(unchanged_off, 1u);  // the chair, dropped without its arrival
  EXPECT_EQ(arrivals_off, 0u);
}

TEST(MetaRoom, WithChangeEvidenceFromRemovalsABinThatMovedALittleStaysDynamic) {
  // need_change_evidence: the bin (11) of the first observation is replaced by a narrower, lower
  // one (12) 2 cm nearer the sensor, in front of its middle. The new bin is the dynamic cluster;
  // the only earlier view saw the old bin's face 2 cm behind its face (present, within the range
  // margin) and no free space there, so by the earlier views alone nothing changed and the
  // cluster is dropped. But the occlusion rule removes the old bin (the new view sees past it
  // on both sides and above): with change_from_removal that removal is the change, and the new
  // bin stays a dynamic cluster (office-week seed 1, obs 1: a jacket and a laptop).
  const Box bin_a{{1.0f, -0.3f, 0.f}, {1.3f, 0.3f, 0.6f}, 11};
  const Box bin_b{{0.98f, -0.1f, 0.f}, {1.28f, 0.1f, 0.5f}, 12};
  auto run = [&](bool from_removal) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.dynamic_clusters.change_from_removal = from_removal;
    p.dynamic_clusters.present_margin = -1.0;  // the range margin: the old face is "present"
    p.sliding_window.min_points = 100000;      // no window candidate, no mover: the removal alone
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, bin_a}), p).ok);
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, bin_b}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    EXPECT_GE(r.occlusion.c1_removed, 1u);
    EXPECT_TRUE(room.movers.empty());
    const std::size_t bin = in_clusters(r.dynamic, 12);
    return std::make_pair(bin, r.dynamic.unchanged);
  };
  const auto [kept, unchanged_kept] = run(true);
  EXPECT_GT(kept, 200u);
  EXPECT_EQ(unchanged_kept, 0u);
  const auto [dropped, unchanged_dropped] = run(false);
  EXPECT_LT(dropped, 50u);
  EXPECT_GE(unchanged_dropped, 1u);
}

TEST(MetaRoom, WithChangeEvidenceAJacketLaidOnACabinetFaceIsNoSurfaceSeenThereBefore) {
  // need_change_evidence: a jacket (13), a 3 cm slab, hangs on the cabinet's face towards the
  // sensor. The earlier view's returns there are the cabinet's face, 3.9 cm beyond the jacket
  // along the rays: within the 5 cm range margin, so they count as "present" and the jacket is
  // dropped as a surface the meta-room lacks. With present_margin 2 cm a return that far behind
  // is what the jacket now covers, and the jacket stays a dynamic cluster.
  const Box jacket{{1.57f, -1.4f, 0.3f}, {1.6f, -1.0f, 0.9f}, 13};
  auto run = [&](double present_margin) {
    auto p = params();
    p.dynamic_clusters.need_change_evidence = true;
    p.dynamic_clusters.present_margin = present_margin;
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, jacket}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    const std::size_t n = in_clusters(r.dynamic, 13);
    return std::make_pair(n, r.dynamic.unchanged);
  };
  const auto [kept, unchanged_kept] = run(0.02);
  EXPECT_GT(kept, 300u);
  EXPECT_EQ(unchanged_kept, 0u);
  const auto [dropped, unchanged_dropped] = run(-1.0);  // < 0: the range margin
  EXPECT_LT(dropped, 50u);
  EXPECT_GE(unchanged_dropped, 1u);
}

TEST(MetaRoom, ABinMovedBehindItsOldPlaceIsNotAddedWithTheFloorItUncovered) {
  // The bin (11) stood at A when the meta-room was initialised and moved 0.2 m away from the
  // sensor and 0.2 m aside to B (12): B lies behind where A stood, so the occlusion rule would
  // add it, and the floor A uncovered joins B's difference cluster. The mover A left matches B
  // only without that floor patch (off_shell in update_metaroom).
  const Box bin_a{{0.8f, -0.15f, 0.f}, {1.1f, 0.15f, 0.4f}, 11};
  const Box bin_b{{1.0f, 0.05f, 0.f}, {1.3f, 0.35f, 0.4f}, 12};
  auto run = [&](const metaroom::CoreParams& p, MetaRoom& room) {
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, bin_a}), p).ok);
    const auto r = metaroom::update_metaroom(room, observe({kCabinet, bin_b}), p);
    EXPECT_TRUE(r.ok) << r.failure;
    return r;
  };
  MetaRoom room;
  const auto r = run(params(), room);
  const Observation seen_b = observe({kCabinet, bin_b});
  const std::size_t b_seen = count_label(seen_b.cloud, 12);
  ASSERT_GT(b_seen, 1000u);
  EXPECT_LT(count_label(room.cloud, 11), 150u);  // A was removed (but its foot) and remembered
  ASSERT_EQ(room.movers.size(), 1u);
  EXPECT_GE(r.occlusion_mover_rejected, 1u);
  // B stays out (but the ring within 2 cm of the floor that the shell rule fills) and is a
  // dynamic cluster.
  EXPECT_LT(count_label(room.cloud, 12), b_seen / 10);
  std::size_t b_in_clusters = 0;
  for (const auto& c : r.dynamic.clusters) b_in_clusters += count_label(c.points, 12);
  EXPECT_GT(b_in_clusters, b_seen / 2);
  // With the floor patch in the descriptor (shell distance 0) B is wider than A and is added.
  auto whole = params();
  whole.occlusion.structure_distance = 0.0;
  MetaRoom plain;
  const auto w = run(whole, plain);
  EXPECT_EQ(w.occlusion_mover_rejected, 0u);
  EXPECT_GT(count_label(plain.cloud, 12), b_seen / 2);
}

TEST(MetaRoom, FillsAHoleInTheWallButAddsNothingOfANewPerson) {
  // The first observation lost a 0.6 x 0.6 m patch of the wall y = -2 m (dropouts); the second
  // sees it, and a person who stands in the open.
  Observation first = observe({kCabinet});
  auto in_patch = [](const Eigen::Vector3f& p) {
    return p.y() < -1.95f && std::abs(p.x() + 0.5f) < 0.3f && std::abs(p.z() - 1.2f) < 0.3f;
  };
  Observation holed;
  for (std::size_t i = 0; i < first.cloud.size(); ++i)
    if (!in_patch(first.cloud.xyz[i])) holed.cloud.push_from(first.cloud, i);
  holed.cloud.sensor_origin = first.cloud.sensor_origin;
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, holed, params()).ok);
  auto patch_points = [&](const PointCloud& c) {
    std::size_t n = 0;
    for (const auto& p : c.xyz) n += in_patch(p);
    return n;
  };
  ASSERT_EQ(patch_points(room.cloud), 0u);
  const std::size_t seen = patch_points(first.cloud);
  ASSERT_GT(seen, 500u);
  const auto r = metaroom::update_metaroom(room, observe({kCabinet, kPerson}), params());
  ASSERT_TRUE(r.ok) << r.failure;
  // The hole is filled but for a rim of structure_hole (3 cm) around it; the person is not added.
  EXPECT_GT(patch_points(room.cloud), seen * 7 / 10);
  EXPECT_GT(r.points_added_structure, seen * 7 / 10);
  EXPECT_LT(count_label(room.cloud, 7), 30u);  // at most its feet on the floor
  // Off: the hole stays (nothing occluded it, so Algorithm 1 cannot decide it).
  auto off = params();
  off.occlusion.structure_distance = 0.0;
  MetaRoom plain;
  ASSERT_TRUE(metaroom::update_metaroom(plain, holed, off).ok);
  ASSERT_TRUE(metaroom::update_metaroom(plain, observe({kCabinet, kPerson}), off).ok);
  EXPECT_LT(patch_points(plain.cloud), seen / 10);
}

TEST(MetaRoom, AWallPatchSeenAgainInItsDepthNoiseIsNotAddedWithTheShellBand) {
  // Every later observation sees a 1.0 x 0.8 m patch of the wall y = -2 m 1.5 cm beyond it (its
  // depth noise at range): farther than the difference threshold from the meta-room's wall, so a
  // C2 cluster that lies behind meta-room content (the occlusion rule adds it) and recurs (the
  // window would). With structure_band (3 cm) none of it is added; the wall was there all along.
  const WallPatch patch{-1.2f, -0.2f, 0.8f, 1.6f};
  auto noisy = [&] {
    Observation o = observe({kCabinet});
    patch.push_beyond(o);
    return o;
  };
  const std::size_t seen = patch.beyond(noisy().cloud);
  ASSERT_GT(seen, 1000u);
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t left_out = 0;
    for (int k = 0; k < 4; ++k) {
      const auto r = metaroom::update_metaroom(room, noisy(), p);
      EXPECT_TRUE(r.ok) << r.failure;
      left_out += r.points_shell_band;
    }
    return std::make_pair(patch.beyond(room.cloud), left_out);
  };
  auto with = params();
  with.occlusion.structure_band = 0.03;
  expect_band_kept_out_only_with_the_rule(run(with), run(params()), seen);
}

TEST(MetaRoom, AWindowClusterWhollyInTheShellsBandIsRefusedButANewCabinetOnTheWallJoins) {
  // Every later observation sees a 1.0 x 0.8 m patch of the wall y = -2 m 1.5 cm beyond it (its
  // depth noise at range) and a new cabinet standing against the wall x = -2.5 m. Both recur,
  // so the window adds both without the rule. With window_band_share (0.9) the patch, a
  // cluster wholly on the shell within 3 cm of the meta-room, is refused; the cabinet, whose
  // sides only touch the wall, still joins.
  const Box cabinet{{-2.5f, 0.5f, 0.f}, {-2.1f, 1.1f, 1.0f}, 9};
  const WallPatch patch{-1.2f, -0.2f, 0.8f, 1.6f};
  auto later = [&] {
    Observation o = observe({kCabinet, cabinet});
    patch.push_beyond(o);
    return o;
  };
  const std::size_t seen = patch.beyond(later().cloud);
  const std::size_t cabinet_seen = count_label(later().cloud, 9);
  ASSERT_GT(seen, 1000u);
  ASSERT_GT(cabinet_seen, 1000u);
  struct Run {
    std::size_t band, cabinet, refused;
  };
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t refused = 0;
    for (int k = 0; k < 4; ++k) {
      const auto r = metaroom::update_metaroom(room, later(), p);
      EXPECT_TRUE(r.ok) << r.failure;
      refused += r.points_window_band;
    }
    return Run{patch.beyond(room.cloud), count_label(room.cloud, 9), refused};
  };
  auto with = params();
  with.occlusion.window_band_share = 0.9;
  const Run on = run(with);
  const Run off = run(params());  // the default: the band joins the meta-room with the cabinet
  expect_band_kept_out_only_with_the_rule({on.band, on.refused}, {off.band, off.refused}, seen);
  EXPECT_GT(on.cabinet, cabinet_seen * 9 / 10);
  EXPECT_GT(off.cabinet, cabinet_seen * 9 / 10);
}

TEST(MetaRoom, AWindowBandClusterASeenSpotTheLayerHoldsIsRefusedButANewSpotOrCabinetJoins) {
  // Every other view sees a wall patch 1.5 cm beyond the wall (its depth noise at range, which
  // recurs now and then), and every view after the first a new cabinet against the wall x =
  // -2.5 m. The shell layer publishes the patch's samples at the second such view (2 of 4 views
  // of the spot); the window adds the patch at the third, the sixth view, when 5 views had seen
  // the spot before. With window_layer_band (2 cm) that cluster is refused: the published
  // meta-room holds the spot, and more views than the window holds (5) had seen it. Where the
  // layer lacks the spot (it needs ten views here), or where the patch recurs in every view from
  // the second on (the window adds it at the fourth, a spot seen by 3 views: the core's own
  // band), it joins the core as without the rule; the cabinet joins either way.
  const Box cabinet{{-2.5f, 0.5f, 0.f}, {-2.1f, 1.1f, 1.0f}, 9};
  const WallPatch patch{-1.2f, -0.2f, 0.8f, 1.6f};
  auto later = [&](bool band) {
    Observation o = observe({kCabinet, cabinet});
    if (band) patch.push_beyond(o);
    return o;
  };
  const std::size_t seen = patch.beyond(later(true).cloud);
  const std::size_t cabinet_seen = count_label(later(false).cloud, 9);
  ASSERT_GT(seen, 1000u);
  ASSERT_GT(cabinet_seen, 1000u);
  struct Run {
    std::size_t band, cabinet, refused, published;
  };
  // `views`: one letter per view after the first, 'b' with the patch beyond, '.' without.
  auto run = [&](const metaroom::CoreParams& p, const std::string& views) {
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    std::size_t refused = 0;
    for (char v : views) {
      const auto r = metaroom::update_metaroom(room, later(v == 'b'), p);
      EXPECT_TRUE(r.ok) << r.failure;
      refused += r.points_window_layer_band;
    }
    return Run{patch.beyond(room.cloud), count_label(room.cloud, 9), refused,
               patch.beyond(room.shell_layer.points)};
  };
  const std::string now_and_then = "b.b.b.b";
  auto with = params();
  with.occlusion.window_layer_band = 0.02;
  const Run on = run(with, now_and_then);
  auto without = params();
  without.occlusion.window_layer_band = 0.0;  // off: the band joins the core
  const Run off = run(without, now_and_then);
  expect_band_kept_out_only_with_the_rule({on.band, on.refused}, {off.band, off.refused}, seen);
  EXPECT_GT(on.published, seen / 2);  // the published meta-room still holds the patch
  EXPECT_GT(on.cabinet, cabinet_seen * 9 / 10);
  EXPECT_GT(off.cabinet, cabinet_seen * 9 / 10);
  auto unheld = with;
  unheld.occlusion.shell_layer_min_observations = 10;
  const Run lacking = run(unheld, now_and_then);
  EXPECT_GT(lacking.band, seen / 2);
  EXPECT_EQ(lacking.refused, 0u);
  const Run young = run(with, "bbb");
  EXPECT_GT(young.band, seen / 2);
  EXPECT_EQ(young.refused, 0u);
  EXPECT_GT(young.cabinet, cabinet_seen * 9 / 10);
}

TEST(MetaRoom, TheWallsBandBehindABoxThatLeftIsNotAddedWithTheOcclusionBandShare) {
  // The meta-room holds the whole room and a box standing 0.3 m in front of the wall y = -2 m.
  // The next observation sees the box gone and the wall patch behind it 1.5 cm beyond the wall
  // (its depth noise): a C2 cluster behind removed content, which Algorithm 1 adds. With
  // occlusion_band_share (0.9) it is not added (the wall is held within 3 cm); without it is.
  const Box box{{-1.f, -1.7f, 0.6f}, {0.f, -1.5f, 1.8f}, 9};
  const WallPatch patch{-0.9f, -0.1f, 0.9f, 1.5f};
  Observation gone = observe({kCabinet});
  patch.push_beyond(gone);
  const std::size_t seen = patch.beyond(gone.cloud);
  ASSERT_GT(seen, 1000u);
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
    const Observation with_box = observe({kCabinet, box});
    for (std::size_t i = 0; i < with_box.cloud.size(); ++i)
      if (with_box.cloud.label[i] == 9) room.cloud.push_from(with_box.cloud, i);
    const auto r = metaroom::update_metaroom(room, gone, p);
    EXPECT_TRUE(r.ok) << r.failure;
    EXPECT_LT(count_label(room.cloud, 9), 30u);  // the box is removed either way
    return std::make_pair(patch.beyond(room.cloud), r.points_occlusion_band);
  };
  auto with = params();
  with.occlusion.occlusion_band_share = 0.9;
  // Off (the default), the band joins as "behind" the box.
  expect_band_kept_out_only_with_the_rule(run(with), run(params()), seen);
}

TEST(MetaRoom, ABoxThatLeftIsRemovedWithoutTheFloorItTouchedWhenRemovalsKeepTheShell) {
  // A box stands on the floor; the next observation sees it gone and did not sample a 6 cm rim
  // of floor around its footprint, so the meta-room's rim is in the box's C1 cluster (connected
  // to its sides) and the free space seen through the box removes it all. With
  // removal_keeps_shell the floor rim (static, paper IV-A) stays; the box goes either way.
  const Box box{{-1.4f, 0.6f, 0.f}, {-1.0f, 1.0f, 0.6f}, 9};
  auto in_rim = [&](const Eigen::Vector3f& p) {
    return std::abs(p.z()) < 0.005f && p.x() > box.lo.x() - 0.06f && p.x() < box.hi.x() + 0.06f &&
           p.y() > box.lo.y() - 0.06f && p.y() < box.hi.y() + 0.06f &&
           !(p.x() > box.lo.x() && p.x() < box.hi.x() && p.y() > box.lo.y() && p.y() < box.hi.y());
  };
  auto rim_points = [&](const PointCloud& c) {
    std::size_t n = 0;
    for (const auto& p : c.xyz) n += in_rim(p);
    return n;
  };
  Observation gone;
  {
    const Observation all = observe({kCabinet});
    for (std::size_t i = 0; i < all.cloud.size(); ++i)
      if (!in_rim(all.cloud.xyz[i])) gone.cloud.push_from(all.cloud, i);
    gone.cloud.sensor_origin = all.cloud.sensor_origin;
  }
  struct Run {
    std::size_t rim, box, kept;
  };
  auto run = [&](const metaroom::CoreParams& p) {
    MetaRoom room;
    EXPECT_TRUE(metaroom::update_metaroom(room, observe({kCabinet, box}), p).ok);
    EXPECT_GT(count_label(room.cloud, 9), 1000u);
    const std::size_t rim_before = rim_points(room.cloud);
    EXPECT_GT(rim_before, 200u);
    const auto r = metaroom::update_metaroom(room, gone, p);
    EXPECT_TRUE(r.ok) << r.failure;
    return std::make_pair(
        rim_before, Run{rim_points(room.cloud), count_label(room.cloud, 9), r.points_shell_kept});
  };
  auto with = params();
  with.occlusion.removal_keeps_shell = true;
  const auto [rim_before, on] = run(with);
  EXPECT_GT(on.rim, rim_before * 95 / 100);
  EXPECT_GT(on.kept, rim_before * 9 / 10);
  EXPECT_LT(on.box, 200u);  // at most its lowest 2 cm (on the floor's shell)
  // Off (the default before session 17): the rim goes with the box.
  auto without = params();
  without.occlusion.removal_keeps_shell = false;
  const auto [rim_before_off, off] = run(without);
  EXPECT_LT(off.rim, rim_before_off / 10);
  EXPECT_LT(off.box, 30u);
  EXPECT_EQ(off.kept, 0u);
}

TEST(MetaRoom, DensifiesTheShellWithANewSamplingButAddsNothingOfANewPerson) {
  // The second observation samples the room's shell half a sample step (7.5 mm) along each
  // surface from the first's, so its samples fall between them (as two sweeps' do); a person
  // stands in the open. After the update every shell sample of the second lies within
  // structure_densify (+1 mm for the registration) of the meta-room; without densification
  // most lie farther.
  Observation second = observe({kCabinet, kPerson});
  shift_shell_samples(second.cloud);
  auto shell_share = [&](const MetaRoom& room, double d) {
    PointCloud shell;
    for (std::size_t i = 0; i < second.cloud.size(); ++i) {
      const Eigen::Vector3f& p = second.cloud.xyz[i];
      const bool on = std::abs(p.z()) < 0.01f || std::abs(p.z() - 2.5f) < 0.01f ||
                      std::abs(std::abs(p.x()) - 2.5f) < 0.01f ||
                      std::abs(std::abs(p.y()) - 2.f) < 0.01f;
      if (on && second.cloud.label[i] != 7) shell.push_from(second.cloud, i);
    }
    metaroom::DifferenceParams dp;
    dp.distance = d;
    return 1.0 - static_cast<double>(metaroom::difference(shell, room.cloud, dp).indices.size()) /
                     static_cast<double>(shell.size());
  };
  auto p = params();
  p.occlusion.structure_densify = 0.008;  // off by default (BENCHMARKS.md issue 4, session 4)
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
  const auto r = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_GT(r.points_added_densify, 1000u);
  EXPECT_GT(shell_share(room, p.occlusion.structure_densify + 0.001), 0.99);
  // At most its feet on the floor, its lowest 2 cm of 1.75 m (50 points with the pose exact, as
  // the shell polish leaves it; none 0.5 mm higher, as NDT alone did).
  EXPECT_LT(count_label(room.cloud, 7), 100u);
  EXPECT_LT(top_of_label(room.cloud, 7), 0.02f);
  auto off = params();
  off.occlusion.structure_densify = 0.0;
  MetaRoom plain;
  ASSERT_TRUE(metaroom::update_metaroom(plain, observe({kCabinet}), off).ok);
  const auto r_off = metaroom::update_metaroom(plain, second, off);
  ASSERT_TRUE(r_off.ok) << r_off.failure;
  EXPECT_EQ(r_off.points_added_densify, 0u);
  EXPECT_LT(shell_share(plain, p.occlusion.structure_densify + 0.001), 0.5);
}

/// Depth noise on the room's own faces (label 0): a normal offset of sigma `s` [m] on each
/// sample, deterministic (`seed`), as a far wall's samples scatter along the view ray.
void add_shell_noise(PointCloud& cloud, float s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, s);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.label[i] != 0) continue;
    Eigen::Vector3f& p = cloud.xyz[i];
    const float e = noise(rng);
    if (std::abs(p.z()) < 1e-3f || std::abs(p.z() - 2.5f) < 1e-3f)
      p.z() += e;
    else if (std::abs(std::abs(p.x()) - 2.5f) < 1e-3f)
      p.x() += e;
    else
      p.y() += e;
  }
}

/// Mean distance of the meta-room's points on the wall x = 2.5 (within 2 cm, away from its
/// edges) from that wall.
double wall_error(const PointCloud& c) {
  double sum = 0;
  std::size_t n = 0;
  for (const Eigen::Vector3f& p : c.xyz)
    if (std::abs(p.x() - 2.5f) < 0.02f && std::abs(p.y()) < 1.9f && p.z() > 0.1f && p.z() < 2.4f) {
      sum += std::abs(p.x() - 2.5f);
      ++n;
    }
  return n ? sum / static_cast<double>(n) : 1.0;
}

TEST(MetaRoom, TheSurfaceIsADenoisedSheetWhoseGapsFillOnceButNotWithANewPerson) {
  // Shell samples carry 4 mm of depth noise. With the surface on, the first observation's wall
  // becomes a sheet within ~1 mm of the true wall; a second observation sampled half a step
  // (7.5 mm) along each surface fills the sheet's gaps (its samples lie 10.6 mm from the
  // first's) but not with the person standing in the open; a third with that second sampling
  // and new noise fills far less (the fill saturates, unlike structure_densify).
  auto p = params();
  p.occlusion.surface_radius = 0.04;  // off by default (BENCHMARKS.md issue 4, session 7)
  p.occlusion.surface_max_curvature = 0.08;
  p.occlusion.surface_fill = 0.008;
  Observation first = observe({kCabinet});
  add_shell_noise(first.cloud, 0.004f, 1);
  Observation second = observe({kCabinet, kPerson});
  shift_shell_samples(second.cloud);
  const PointCloud second_true = second.cloud;
  add_shell_noise(second.cloud, 0.004f, 2);
  Observation third = observe({kCabinet});
  shift_shell_samples(third.cloud);
  add_shell_noise(third.cloud, 0.004f, 3);

  EXPECT_GT(wall_error(first.cloud), 0.003);  // 4 mm sigma: mean |noise| 3.2 mm
  MetaRoom room;
  const auto r0 = metaroom::update_metaroom(room, first, p);
  ASSERT_TRUE(r0.ok) << r0.failure;
  EXPECT_GT(r0.surface.projected, first.cloud.size() * 8 / 10);
  EXPECT_LT(wall_error(room.cloud), 0.0015);

  const auto r1 = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  EXPECT_GT(r1.points_added_fill, 1000u);
  EXPECT_LT(count_label(room.cloud, 7), 30u);  // at most its feet on the floor
  EXPECT_LT(wall_error(room.cloud), 0.0015);   // the gaps are filled on the sheet
  // Most true shell samples of the second observation now have a meta-room point within the
  // fill spacing (+2 mm for the sheet's own error); before the update none had one (their
  // lattice lies 10.6 mm from the first's).
  PointCloud shell;
  for (std::size_t i = 0; i < second_true.size(); ++i)
    if (second_true.label[i] == 0) shell.push_from(second_true, i);  // the room's own faces
  metaroom::DifferenceParams dp;
  dp.distance = p.occlusion.surface_fill + 0.002;
  const std::size_t missing = metaroom::difference(shell, room.cloud, dp).indices.size();
  EXPECT_LT(missing, shell.size() / 3) << "of " << shell.size();

  // The same lattice again, with new noise: the fill shrinks (measured: 256k, then 42k).
  const auto r2 = metaroom::update_metaroom(room, third, p);
  ASSERT_TRUE(r2.ok) << r2.failure;
  EXPECT_LT(r2.points_added_fill, r1.points_added_fill / 4);
  EXPECT_LT(wall_error(room.cloud), 0.0015);
}

TEST(MetaRoom, FillEvidenceAdmitsAGapOnceEnoughOfTheViewsThatSawItsSpotSampledIt) {
  // Cubes of 8 mm, cells of 4 cm, a gap needs 2 observations and half of those that saw its
  // cell. g and g2 share one cube (counted once per update); `spot` lies in their cell only.
  PointCloud g, g2, spot, none;
  g.xyz = {Eigen::Vector3f(0.101f, 0.101f, 0.101f)};
  g2.xyz = {Eigen::Vector3f(0.101f, 0.101f, 0.101f), Eigen::Vector3f(0.102f, 0.102f, 0.102f)};
  spot.xyz = {Eigen::Vector3f(0.09f, 0.11f, 0.09f)};
  auto admit = [](metaroom::FillEvidence& e, const PointCloud& seen, const PointCloud& gaps,
                  std::uint64_t v) {
    return metaroom::admit_fill_samples(e, seen, gaps, 0.008, 0.04, 2, 0.5, v);
  };
  metaroom::FillEvidence e;
  EXPECT_EQ(admit(e, spot, g2, 2), std::vector<char>({0, 0}));  // 1 observation of 2 needed
  EXPECT_EQ(e.gap.size(), 1u);
  EXPECT_EQ(e.gap.begin()->second.observations, 1u);      // one cube, counted once
  EXPECT_EQ(admit(e, spot, g, 2), std::vector<char>{0});  // the same update again
  EXPECT_EQ(e.gap.begin()->second.observations, 1u);
  EXPECT_EQ(admit(e, spot, g, 3), std::vector<char>{1});  // 2 observations, 2 of 2 views
  // The share's boundary: 2 of 4 views enters, 2 of 5 does not (seen-only updates in between).
  metaroom::FillEvidence at;
  admit(at, spot, g, 2);
  admit(at, spot, none, 3);
  admit(at, spot, none, 4);
  EXPECT_EQ(admit(at, spot, g, 5), std::vector<char>{1});  // 2 >= 0.5 * 4
  metaroom::FillEvidence below;
  admit(below, spot, g, 2);
  admit(below, spot, none, 3);
  admit(below, spot, none, 4);
  admit(below, spot, none, 5);
  EXPECT_EQ(admit(below, spot, g, 6), std::vector<char>{0});  // 2 < 0.5 * 5
  // A gap whose cell no view reported (only the gap itself) counts its own view as seen.
  metaroom::FillEvidence alone;
  EXPECT_EQ(admit(alone, none, g, 2), std::vector<char>{0});
  EXPECT_EQ(admit(alone, none, g, 3), std::vector<char>{1});  // 2 of 2
}

TEST(MetaRoom, TheFillWaitsForASecondViewOfAGapAndThenSaturates) {
  // The scene of the test above: with two observations needed, the second sampling's gaps are
  // held (one view), filled when it is seen again, and a fourth view adds almost nothing.
  auto p = params();
  p.occlusion.surface_radius = 0.04;
  p.occlusion.surface_max_curvature = 0.08;
  p.occlusion.surface_fill = 0.008;
  p.occlusion.surface_fill_min_observations = 2;
  p.occlusion.surface_fill_min_fraction = 0.5;
  Observation first = observe({kCabinet});
  add_shell_noise(first.cloud, 0.004f, 1);
  Observation second = observe({kCabinet});
  shift_shell_samples(second.cloud);
  Observation third = second, fourth = second;
  add_shell_noise(second.cloud, 0.004f, 2);
  add_shell_noise(third.cloud, 0.004f, 3);
  add_shell_noise(fourth.cloud, 0.004f, 4);
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, first, p).ok);
  const auto r1 = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  EXPECT_EQ(r1.points_added_fill, 0u);
  EXPECT_GT(r1.fill_gaps_held, 1000u);
  const auto r2 = metaroom::update_metaroom(room, third, p);
  ASSERT_TRUE(r2.ok) << r2.failure;
  EXPECT_GT(r2.points_added_fill, r1.fill_gaps_held / 2);  // the same spots, seen again
  EXPECT_LT(wall_error(room.cloud), 0.0015);
  const auto r3 = metaroom::update_metaroom(room, fourth, p);
  ASSERT_TRUE(r3.ok) << r3.failure;
  EXPECT_LT(r3.points_added_fill, r2.points_added_fill / 4);
}

TEST(MetaRoom, TheFillBeyondTheShellFillsAFurnitureFaceButAddsNoNewObject) {
  // The second observation samples the shell half a step (7.5 mm) off the first's and the
  // cabinet's faces 6.5 mm off along both axes (9.2 mm from the first's samples: within the 1 cm
  // of the difference, so no dynamic cluster, and a gap at 8 mm), and a person stands in the
  // open. The shell fill alone leaves the cabinet's faces as the first observation sampled them;
  // beyond the shell the second sampling fills them too, and the person still does not enter.
  auto p = params();
  p.occlusion.surface_radius = 0.04;  // off by default (BENCHMARKS.md issue 4, session 7)
  p.occlusion.surface_max_curvature = 0.08;
  p.occlusion.surface_fill = 0.008;
  const Observation first = observe({kCabinet});
  Observation second = observe({kCabinet, kPerson});
  shift_shell_samples(second.cloud);
  const float h = 0.0065f;
  for (std::size_t i = 0; i < second.cloud.size(); ++i) {  // the cabinet's faces
    if (second.cloud.label[i] != 3) continue;
    Eigen::Vector3f& q = second.cloud.xyz[i];
    if (std::abs(q.x() - kCabinet.lo.x()) < 1e-3f)
      q += Eigen::Vector3f(0.f, h, h);
    else if (std::abs(q.y() - kCabinet.hi.y()) < 1e-3f)
      q += Eigen::Vector3f(h, 0.f, h);
    else
      q += Eigen::Vector3f(h, h, 0.f);
  }
  PointCloud faces;  // the second sampling of the cabinet, away from its edges
  for (std::size_t i = 0; i < second.cloud.size(); ++i) {
    const Eigen::Vector3f& q = second.cloud.xyz[i];
    if (second.cloud.label[i] == 3 && q.z() > 0.1f && q.z() < 1.1f && q.y() < -0.95f &&
        q.y() > -1.45f && q.x() < 2.05f)
      faces.push_from(second.cloud, i);
  }
  ASSERT_GT(faces.size(), 300u);
  auto within = [&](const MetaRoom& room, double d) {
    metaroom::DifferenceParams dp;
    dp.distance = d;
    return 1.0 - static_cast<double>(metaroom::difference(faces, room.cloud, dp).indices.size()) /
                     static_cast<double>(faces.size());
  };
  MetaRoom shell_only;
  ASSERT_TRUE(metaroom::update_metaroom(shell_only, first, p).ok);
  const auto r_shell = metaroom::update_metaroom(shell_only, second, p);
  ASSERT_TRUE(r_shell.ok) << r_shell.failure;
  EXPECT_LT(within(shell_only, 0.005), 0.05);

  p.occlusion.surface_fill_beyond_shell = true;
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, first, p).ok);
  const auto r = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_GT(r.points_added_fill, r_shell.points_added_fill + faces.size() / 2);
  EXPECT_GT(within(room, 0.005), 0.9);
  EXPECT_LT(count_label(room.cloud, 7), 30u);  // at most its feet on the floor
}

TEST(MetaRoom, KeepsANewShellSamplingInALayerApartFromTheCoreOnceSeenTwice) {
  // As above, a second sampling of the shell half a step off the first's; a person in the open.
  Observation second = observe({kCabinet, kPerson});
  shift_shell_samples(second.cloud);
  PointCloud shell;  // the second sampling's shell points (not the person's)
  for (std::size_t i = 0; i < second.cloud.size(); ++i) {
    const Eigen::Vector3f& p = second.cloud.xyz[i];
    const bool on = std::abs(p.z()) < 0.01f || std::abs(p.z() - 2.5f) < 0.01f ||
                    std::abs(std::abs(p.x()) - 2.5f) < 0.01f ||
                    std::abs(std::abs(p.y()) - 2.f) < 0.01f;
    if (on && second.cloud.label[i] != 7) shell.push_from(second.cloud, i);
  }
  auto share_within = [&](const PointCloud& cloud, double d) {
    metaroom::DifferenceParams dp;
    dp.distance = d;
    return 1.0 - static_cast<double>(metaroom::difference(shell, cloud, dp).indices.size()) /
                     static_cast<double>(shell.size());
  };
  auto p = params();
  p.occlusion.shell_layer_voxel = 0.01;
  p.occlusion.shell_layer_hole = 0.0;  // the count rule alone (the test sheets are sampled at
                                       // 1.5 cm: a half-step shifted sample is a 1 cm hole)
  MetaRoom room;
  ASSERT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
  const std::size_t core_before = room.cloud.size();
  // Seen once: counted, not published.
  const auto once = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(once.ok) << once.failure;
  EXPECT_EQ(once.points_added_layer, 0u);
  EXPECT_TRUE(room.shell_layer.points.empty());
  EXPECT_GT(room.shell_layer.candidates.size(), 1000u);
  // Seen twice: published, and the core (the registration's target) still lacks it.
  const auto twice = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(twice.ok) << twice.failure;
  EXPECT_EQ(twice.layer_points_before, 0u);
  EXPECT_EQ(twice.points_added_layer, room.shell_layer.points.size());
  EXPECT_GT(twice.points_added_layer, 1000u);
  EXPECT_GT(share_within(metaroom::published_cloud(room, kUndenoised), 0.009), 0.99);
  EXPECT_LT(share_within(room.cloud, 0.009), 0.5);
  EXPECT_LT(room.cloud.size(), core_before + 100);
  EXPECT_EQ(metaroom::published_cloud(room, kUndenoised).size(),
            room.cloud.size() + room.shell_layer.points.size());
  // At most its feet on the floor (its lowest 2 cm, as above).
  EXPECT_LT(count_label(room.shell_layer.points, 7), 100u);
  EXPECT_LT(top_of_label(room.shell_layer.points, 7), 0.02f);
  // Saturated: the same sampling again publishes nothing new.
  const auto again = metaroom::update_metaroom(room, second, p);
  ASSERT_TRUE(again.ok) << again.failure;
  EXPECT_EQ(again.points_added_layer, 0u);
}

/// A 1 m x 1 m wall at x = 3 sampled every `step` in y and z (offset by `shift`), with depth
/// noise of `sigma` along x: a far wall's band as one observation samples it.
PointCloud noisy_wall(double sigma, float step, float shift, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, static_cast<float>(sigma));
  PointCloud c;
  for (float y = shift; y < 1.f; y += step)
    for (float z = 1.f + shift; z < 2.f; z += step) c.xyz.emplace_back(3.f + noise(rng), y, z);
  return c;
}

TEST(MetaRoom, ThePublishedMetaRoomIsTheCoreAndLayerOnTheirLocalPlanesAndTheCoreIsLeftRaw) {
  MetaRoom room;
  room.initialised = true;
  room.cloud = noisy_wall(0.006, 0.01f, 0.f, 1);                  // the core's band
  room.shell_layer.points = noisy_wall(0.006, 0.01f, 0.005f, 2);  // the layer's, between
  const PointCloud core = room.cloud;
  auto within_of_plane = [](const PointCloud& c, float d) {
    std::size_t n = 0;
    for (const auto& p : c.xyz) n += std::abs(p.x() - 3.f) <= d;
    return static_cast<double>(n) / static_cast<double>(c.size());
  };
  // Off: exactly core + layer, as before.
  const PointCloud off = metaroom::published_cloud(room, kUndenoised);
  ASSERT_EQ(off.size(), room.cloud.size() + room.shell_layer.points.size());
  EXPECT_LT(within_of_plane(off, 0.002f), 0.35);  // the noise band: about 26 % within 2 mm
  // On: the same points, moved onto the wall's plane (the ground truth x = 3).
  metaroom::PublishParams publish;
  publish.surface_radius = 0.04;
  metaroom::SurfaceProjectionResult r;
  const PointCloud on = metaroom::published_cloud(room, publish, &r);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(on.size(), off.size());
  EXPECT_GT(r.projected, on.size() * 9 / 10);
  EXPECT_GT(within_of_plane(on, 0.002f), 0.95);
  // The core the update works on is untouched.
  EXPECT_EQ(room.cloud.xyz, core.xyz);
  // Order-free: the planes are fitted to the published cloud as it is, so the core's points in
  // another order (another order of the observations merging the same samples) publish the same
  // points.
  MetaRoom reversed = room;
  std::reverse(reversed.cloud.xyz.begin(), reversed.cloud.xyz.end());
  std::swap(reversed.cloud, reversed.shell_layer.points);  // even core and layer swapped
  PointCloud other = metaroom::published_cloud(reversed, publish);
  auto sorted = [](std::vector<Eigen::Vector3f> v) {
    // By the sample's grid place (5 mm apart; a projection moves it along the wall far less).
    auto key = [](const Eigen::Vector3f& p) {
      return std::make_pair(std::lround(p.y() * 1000.f), std::lround(p.z() * 1000.f));
    };
    std::sort(v.begin(), v.end(),
              [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return key(a) < key(b); });
    return v;
  };
  const auto a = sorted(on.xyz), b = sorted(other.xyz);
  ASSERT_EQ(a.size(), b.size());
  float worst = 0.f;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  EXPECT_EQ(worst, 0.f);  // the planes' sums in an order fixed by position: bit for bit
}

// Every version published from the previous publication equals the full published cloud bit
// for bit: after adds and removals in the core and the layer, with the core reordered between
// updates (the daemon's store gives it back in key order), and with another room's publication.
TEST(MetaRoom, EveryVersionPublishedIncrementallyIsTheFullPublishedCloudBitForBit) {
  auto p = params();
  p.occlusion.shell_layer_voxel = 0.01;
  metaroom::PublishParams publish;
  publish.surface_radius = 0.04;
  Observation shifted = observe({kCabinet});
  shift_shell_samples(shifted.cloud);
  const std::vector<Observation> seq = {
      observe({kCabinet}),        observe({kCabinet, kPerson}), shifted, observe({kChair}), shifted,
      observe({kCabinet, kChair})};
  MetaRoom room;
  metaroom::Publication last;
  int incremental = 0;
  for (std::size_t k = 0; k < seq.size(); ++k) {
    ASSERT_TRUE(metaroom::update_metaroom(room, seq[k], p).ok) << k;
    if (k == 3) std::reverse(room.cloud.xyz.begin(), room.cloud.xyz.end());  // xyz only: a test
    const PointCloud full = metaroom::published_cloud(room, publish);
    metaroom::SurfaceProjectionResult r;
    const PointCloud inc = metaroom::published_cloud_incremental(room, publish, last, &r);
    ASSERT_TRUE(r.ok) << r.failure;
    ASSERT_EQ(inc.size(), full.size()) << k;
    for (std::size_t i = 0; i < full.size(); ++i)
      ASSERT_EQ(std::memcmp(inc.xyz[i].data(), full.xyz[i].data(), 12), 0) << k << " " << i;
    EXPECT_EQ(inc.rgb, full.rgb);
    EXPECT_EQ(last.version, room.version);
    if (k == 0) {
      EXPECT_EQ(r.note, "no previous projection");
    }
    incremental += r.incremental;
    if (r.incremental) {
      EXPECT_GT(r.reused, 0u) << k;
    }
  }
  EXPECT_GE(incremental, 3);
  EXPECT_GT(room.shell_layer.points.size(), 100u);
  // Other params: the full path, said so.
  metaroom::PublishParams wider = publish;
  wider.surface_radius = 0.05;
  metaroom::SurfaceProjectionResult r;
  metaroom::published_cloud_incremental(room, wider, last, &r);
  EXPECT_FALSE(r.incremental);
  EXPECT_EQ(r.note, "the previous publication had other params");
  // Off: the full path, nothing kept.
  metaroom::PublishParams off = publish;
  off.incremental = false;
  metaroom::published_cloud_incremental(room, off, last, &r);
  EXPECT_FALSE(r.incremental);
  EXPECT_TRUE(last.raw.empty());
}

TEST(MetaRoom, AShellLayerCubeNeedsTheShareOfObservationsAndARestoredLayerContinuesTheSame) {
  // The shifted sampling seen by the 2nd and 3rd of three observations (2 of 3 merged, a share
  // of 0.67) enters at a share of 0.6, not at 0.7; seen by the 2nd only it never enters at 0.6.
  Observation shifted = observe({kCabinet});
  shift_shell_samples(shifted.cloud);
  const Observation plain = observe({kCabinet});
  auto run = [&](double share, const std::vector<const Observation*>& seq) {
    auto p = params();
    p.occlusion.shell_layer_voxel = 0.01;
    p.occlusion.shell_layer_min_observations = 1;
    p.occlusion.shell_layer_min_fraction = share;
    p.occlusion.shell_layer_hole = 0.0;  // the share rule alone (the shifted sampling lies 1.06 cm
                                         // from the plain one: every sample a 1 cm hole)
    MetaRoom room;
    for (const Observation* o : seq) EXPECT_TRUE(metaroom::update_metaroom(room, *o, p).ok);
    return room;
  };
  const MetaRoom at_06 = run(0.6, {&plain, &shifted, &shifted});
  const MetaRoom at_07 = run(0.7, {&plain, &shifted, &shifted});
  const MetaRoom once = run(0.6, {&plain, &shifted, &plain});
  EXPECT_GT(at_06.shell_layer.points.size(), 1000u);
  EXPECT_TRUE(at_07.shell_layer.points.empty());
  EXPECT_GT(at_07.shell_layer.candidates.size(), 1000u);  // counted all the same
  // Seen once of 2 merged (0.5) and of 3 (0.33): under 0.6 both times.
  EXPECT_LT(once.shell_layer.points.size(), 30u);

  // What the daemon's store keeps (samples, counts, entered) restores a layer that goes on
  // exactly as the original: the same update publishes the same points.
  auto p = params();
  p.occlusion.shell_layer_voxel = 0.01;
  MetaRoom live;
  ASSERT_TRUE(metaroom::update_metaroom(live, plain, p).ok);
  ASSERT_TRUE(metaroom::update_metaroom(live, shifted, p).ok);
  ASSERT_GT(live.shell_layer.candidates.size(), 1000u);
  MetaRoom restored = live;
  const std::vector<std::uint8_t> entered(live.shell_layer.entered.begin(),
                                          live.shell_layer.entered.end());
  ASSERT_TRUE(metaroom::restore_shell_layer(restored.shell_layer, live.shell_layer.candidates,
                                            live.shell_layer.seen, entered, 0.01));
  EXPECT_EQ(restored.shell_layer.points.size(), live.shell_layer.points.size());
  const auto a = metaroom::update_metaroom(live, shifted, p);
  const auto b = metaroom::update_metaroom(restored, shifted, p);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_GT(a.points_added_layer, 1000u);  // seen twice now
  EXPECT_EQ(b.points_added_layer, a.points_added_layer);
  EXPECT_EQ(restored.shell_layer.seen, live.shell_layer.seen);
  EXPECT_EQ(metaroom::published_cloud(restored, kUndenoised).size(),
            metaroom::published_cloud(live, kUndenoised).size());
  // Parts that do not match are refused.
  EXPECT_FALSE(metaroom::restore_shell_layer(restored.shell_layer, live.shell_layer.candidates,
                                             {1, 2}, entered, 0.01));
  EXPECT_TRUE(restored.shell_layer.candidates.empty());
}

// A floor patch that only two views reach (the others lack it, as the far floor past the
// furniture): with the share over every merged observation it enters only in the order that
// merges those two views early; counted over the views that saw the patch it enters in both
// orders (its inside: within a view cell of its rim the other views count too), and where every
// view saw the shell the late order publishes nothing (the shifted sampling seen by 2 of 7).
TEST(MetaRoom, AShellSpotOnlySomeViewsReachEntersTheLayerWhateverTheOrderWithTheShareOfViews) {
  auto in_patch = [](const Eigen::Vector3f& q, float rim) {
    return std::abs(q.z()) < 0.03f && q.x() > -2.3f + rim && q.x() < -1.6f - rim &&
           q.y() > 0.3f + rim && q.y() < 1.6f - rim;
  };
  auto without_patch = [&](const Observation& o) {
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < o.cloud.size(); ++i)
      if (!in_patch(o.cloud.xyz[i], 0.f)) keep.push_back(i);
    Observation out = o;
    out.cloud = metaroom::select(o.cloud, keep);
    return out;
  };
  const Observation plain = without_patch(observe({kCabinet}));
  Observation shifted = observe({kCabinet});  // the view that reaches the patch
  shift_shell_samples(shifted.cloud);
  auto layer_in_patch = [&](const MetaRoom& room, float rim) {
    std::size_t n = 0;
    for (const Eigen::Vector3f& q : room.shell_layer.points.xyz) n += in_patch(q, rim);
    return n;
  };
  auto run = [&](double view_cell, bool views_first) {
    auto p = params();
    p.occlusion.structure_hole = 0.0;       // the patch stays out of the core: the layer's alone
    p.sliding_window.min_points = 1000000;  // (the window would re-add it in the early order)
    p.occlusion.shell_layer_voxel = 0.01;
    p.occlusion.shell_layer_min_fraction = 0.4;
    p.occlusion.shell_layer_view_cell = view_cell;
    p.occlusion.shell_layer_hole = 0.0;  // the share rule alone (the shifted sampling lies 1.06 cm
                                         // from the plain one: every sample a 1 cm hole)
    std::vector<const Observation*> seq = {&plain, &plain, &plain, &plain, &plain};
    seq.insert(views_first ? seq.begin() + 1 : seq.end(), {&shifted, &shifted});
    MetaRoom room;
    for (const Observation* o : seq) EXPECT_TRUE(metaroom::update_metaroom(room, *o, p).ok);
    return room;
  };
  const float inside = 0.1f;  // two view cells from the patch's rim
  // Today's share: 2 of 3 merged in one order, 2 of 7 in the other.
  const MetaRoom early = run(0.0, true), late = run(0.0, false);
  EXPECT_GT(layer_in_patch(early, inside), 1000u);
  EXPECT_EQ(layer_in_patch(late, 0.f), 0u);
  // The share of the views that saw the patch: 2 of 2 in both orders.
  const MetaRoom early_v = run(0.05, true), late_v = run(0.05, false);
  EXPECT_GT(layer_in_patch(late_v, inside), 1000u);
  EXPECT_EQ(layer_in_patch(late_v, inside), layer_in_patch(early_v, inside));
  EXPECT_EQ(layer_in_patch(early_v, inside), layer_in_patch(early, inside));
  // Elsewhere every view saw the shell: 2 of 7, and the late order publishes nothing there.
  EXPECT_LT(late_v.shell_layer.points.size(), layer_in_patch(late_v, 0.f) + 100u);
}

// A floor patch that one view alone samples (the others lack it, as a far spot of the floor only
// some views reach): merged first, the view's samples of it are the core's; merged last, they
// reach the shell layer seen once and the count rule holds them back, so the two orders publish
// different shells. As lateral holes of the published sheet (shell_layer_hole) they enter the
// late order's layer at once, and both orders publish the patch.
TEST(MetaRoom, ASpotOneViewAloneSamplesIsPublishedWhetherThatViewCameFirstOrLast) {
  auto in_patch = [](const Eigen::Vector3f& q, float rim) {
    return std::abs(q.z()) < 0.03f && q.x() > -2.3f + rim && q.x() < -1.6f - rim &&
           q.y() > 0.3f + rim && q.y() < 1.6f - rim;
  };
  const Observation plain =
      without(observe({kCabinet}), [&](const Eigen::Vector3f& q) { return in_patch(q, 0.f); });
  Observation reaching = observe({kCabinet});  // the view that samples the patch
  shift_shell_samples(reaching.cloud);
  auto published = [&](double hole, bool reaching_first) {
    auto p = params();
    p.occlusion.structure_hole = 0.0;       // the patch enters the core only as a first view's
    p.sliding_window.min_points = 1000000;  // (nor through the window)
    p.occlusion.shell_layer_hole = hole;
    return metaroom::published_cloud(merged_with_one_view(plain, reaching, reaching_first, p),
                                     p.publish);
  };
  auto missing_in_patch = [&](const PointCloud& a, const PointCloud& b) {
    return missing_in(a, b, [&](const Eigen::Vector3f& q) { return in_patch(q, 0.05f); });
  };
  std::size_t patch = 0;
  const PointCloud first = published(0.0, true), last = published(0.0, false);
  for (const Eigen::Vector3f& q : first.xyz) patch += in_patch(q, 0.05f);
  ASSERT_GT(patch, 2000u);
  EXPECT_GT(missing_in_patch(first, last), patch / 2);  // the late order lacks the patch
  // With the rule (1.5 cm: the reaching view's samples lie 1.06 cm from the others' elsewhere,
  // so only the patch is a hole) both orders publish it.
  const PointCloud first_h = published(0.015, true), last_h = published(0.015, false);
  EXPECT_LT(missing_in_patch(first_h, last_h), patch / 100);
  EXPECT_LT(missing_in_patch(last_h, first_h), patch / 100);
  // Where every view sampled the shell nothing more enters: the orders differ by the patch only.
  auto beyond_patch = [&](const PointCloud& c) {
    std::size_t n = 0;
    for (const Eigen::Vector3f& q : c.xyz) n += !in_patch(q, -0.05f);
    return n;
  };
  EXPECT_LT(beyond_patch(last_h), beyond_patch(last) + patch / 100);
}

// A strip of a cabinet's front that one view alone samples (the others drop two rows of it, as
// two views sample a furniture face 1-3 cm apart at range): merged first, the view's samples
// of it are the core's; merged last, they lie 1.5 cm from the core's rows, too few to be a new
// cluster the window re-adds, so the late order publishes the face without them. As lateral
// holes of a face the core holds (furniture_hole) they join the late order's core, and both
// orders publish the strip; a person standing in the open in the last view still does not.
TEST(MetaRoom, AFurnitureFaceOneViewAloneSamplesIsPublishedWhetherThatViewCameFirstOrLast) {
  auto in_strip = [](const Eigen::Vector3f& q, float rim) {
    return std::abs(q.x() - 1.6f) < 0.005f && q.y() > -1.5f + rim && q.y() < -0.9f - rim &&
           q.z() > 0.5f + rim && q.z() < 0.53f - rim;
  };
  const auto in_the_strip = [&](const Eigen::Vector3f& q) { return in_strip(q, 0.f); };
  const Observation plain = without(observe({kCabinet}), in_the_strip);
  const Observation reaching = observe({kCabinet});  // the view that samples the strip
  const Observation with_person = observe({kCabinet, kPerson});
  auto published = [&](double hole, bool reaching_first, std::size_t* person = nullptr) {
    auto p = params();
    p.sliding_window.min_points = 1000000;  // the strip enters only as a first view's
    p.occlusion.furniture_hole = hole;
    p.occlusion.furniture_hole_min_size = 0.0;  // every held face: the rule itself, not its gate
    const MetaRoom room =
        merged_with_one_view(plain, reaching, reaching_first, p, person ? &with_person : nullptr);
    if (person) *person = count_label(room.cloud, kPerson.label);
    return metaroom::published_cloud(room, p.publish);
  };
  auto missing_in_strip = [&](const PointCloud& a, const PointCloud& b) {
    return missing_in(a, b, in_the_strip);
  };
  std::size_t strip = 0;
  const PointCloud first = published(0.0, true), last = published(0.0, false);
  for (const Eigen::Vector3f& q : first.xyz) strip += in_strip(q, 0.f);
  ASSERT_GT(strip, 60u);
  EXPECT_GT(missing_in_strip(first, last), strip / 2);  // the late order lacks the strip
  const PointCloud first_h = published(0.01, true), last_h = published(0.01, false);
  EXPECT_LT(missing_in_strip(first_h, last_h), strip / 20);
  EXPECT_LT(missing_in_strip(last_h, first_h), strip / 20);
  // Where every view sampled the face nothing more enters: the orders differ by the strip only.
  EXPECT_EQ(first_h.size(), first.size());
  EXPECT_LE(last_h.size(), last.size() + strip);
  // Nor does a person standing in the open (no face the core holds within reach).
  std::size_t person = 0;
  published(0.01, false, &person);
  EXPECT_EQ(person, 0u);
}

// A desk top that each view samples in its own patch (at a grazing angle the depth drops out
// elsewhere): every view samples its near part, one view also a 30 cm patch at its far end.
// Merged first, that view's patch is the core's; merged last, the patch is a new cluster behind
// nothing that no other view samples again, so neither the occlusion rule nor the window adds
// it and the late order publishes the top without it. As a patch coplanar with the held top
// beside it (coplanar_patch) it joins the late order's core, and both orders publish the same
// top; a box standing on the top in the last view stands off the plane and does not enter.
TEST(MetaRoom, ADeskTopPatchOneViewAloneSamplesIsPublishedWhetherThatViewCameFirstOrLast) {
  const Box desk{{-1.2f, 0.9f, 0.f}, {0.4f, 1.7f, 0.72f}, 9};
  const Box book{{-0.3f, 1.25f, 0.72f}, {-0.1f, 1.4f, 0.78f}, 10};
  auto in_patch = [](const Eigen::Vector3f& q, float rim) {
    return q.z() > 0.715f && q.z() < 0.725f && q.y() > 1.4f + rim && q.y() < 1.7f - rim &&
           q.x() > -1.2f + rim && q.x() < 0.4f - rim;
  };
  const auto in_the_patch = [&](const Eigen::Vector3f& q) { return in_patch(q, 0.f); };
  const Observation plain = without(observe({desk}), in_the_patch);
  const Observation reaching = observe({desk});  // the view that samples the far patch
  const Observation with_book = without(observe({desk, book}), in_the_patch);
  auto published = [&](double plane, bool reaching_first, std::size_t* on_top = nullptr) {
    auto p = params();
    p.occlusion.coplanar_patch = plane;
    const MetaRoom room =
        merged_with_one_view(plain, reaching, reaching_first, p, on_top ? &with_book : nullptr);
    if (on_top) *on_top = count_label(room.cloud, book.label);
    return metaroom::published_cloud(room, p.publish);
  };
  auto missing_in_patch = [&](const PointCloud& a, const PointCloud& b) {
    return missing_in(a, b, in_the_patch);
  };
  std::size_t patch = 0;
  const PointCloud first = published(0.0, true), last = published(0.0, false);
  for (const Eigen::Vector3f& q : first.xyz) patch += in_patch(q, 0.f);
  ASSERT_GT(patch, 1000u);
  EXPECT_GT(missing_in_patch(first, last), patch / 2);  // the late order lacks the patch
  const PointCloud first_c = published(0.01, true), last_c = published(0.01, false);
  EXPECT_LT(missing_in_patch(first_c, last_c), patch / 50);
  EXPECT_LT(missing_in_patch(last_c, first_c), patch / 50);
  // Where every view sampled the top nothing more enters: the orders differ by the patch only.
  EXPECT_EQ(first_c.size(), first.size());
  EXPECT_LE(last_c.size(), last.size() + patch + patch / 50);
  // Nor does a box standing on the top (off its plane).
  std::size_t on_top = 0;
  published(0.01, false, &on_top);
  EXPECT_EQ(on_top, 0u);
}

// As ADeskTopPatchOneViewAloneSamplesIsPublishedWhetherThatViewCameFirstOrLast, with the held top
// beside the patch rough: every view samples a third of it 2 cm high (the core's grazing-angle top
// lies 71-81 % on one plane at 1 cm in office-week; BENCHMARKS.md issue 4, "Session 16
// (patches)"). A face share of 0.9 then refuses the patch and the late order lacks it; a share
// of 0.5 admits it, and both orders publish it.
TEST(MetaRoom, ADeskTopPatchBesideARoughHeldTopNeedsALowerFaceShare) {
  const Box desk{{-1.2f, 0.9f, 0.f}, {0.4f, 1.7f, 0.72f}, 9};
  auto in_patch = [](const Eigen::Vector3f& q) {
    return q.z() > 0.715f && q.z() < 0.725f && q.y() > 1.4f && q.y() < 1.7f && q.x() > -1.2f &&
           q.x() < 0.4f;
  };
  // The top's samples within 10 cm of the patch in every third 10 cm stripe across it, lifted
  // 2 cm, the same in every view (whole stripes: sparse lifted samples would be outliers).
  auto roughen = [](Observation o) {
    for (Eigen::Vector3f& q : o.cloud.xyz)
      if (std::abs(q.z() - 0.72f) < 0.005f && q.y() > 1.3f && q.y() <= 1.4f &&
          static_cast<int>(std::floor((q.x() + 2.f) / 0.1f)) % 3 == 0)
        q.z() += 0.02f;
    return o;
  };
  const Observation plain = roughen(without(observe({desk}), in_patch));
  const Observation reaching = roughen(observe({desk}));
  auto published = [&](double face_share, bool reaching_first) {
    auto p = params();
    p.occlusion.coplanar_patch = 0.01;
    p.occlusion.coplanar_patch_face_share = face_share;
    return metaroom::published_cloud(merged_with_one_view(plain, reaching, reaching_first, p),
                                     p.publish);
  };
  std::size_t patch = 0;
  const PointCloud first = published(0.9, true);
  for (const Eigen::Vector3f& q : first.xyz) patch += in_patch(q);
  ASSERT_GT(patch, 1000u);
  EXPECT_GT(missing_in(first, published(0.9, false), in_patch), patch / 2);  // refused
  const PointCloud first_h = published(0.5, true), last_h = published(0.5, false);
  EXPECT_LT(missing_in(first_h, last_h, in_patch), patch / 50);
  EXPECT_LT(missing_in(last_h, first_h, in_patch), patch / 50);
}

// As AFurnitureFaceOneViewAloneSamplesIsPublishedWhetherThatViewCameFirstOrLast, with a desk (1.4 m
// long) and a chair (0.4 m across, 0.9 m high) the first view absorbed, each with a strip of its
// front face that one view alone samples. With furniture_hole_min_size the desk's hole is filled
// whichever view came first, the chair's is not: a chair moves, and its filled face would stay
// where it stood (BENCHMARKS.md issue 4, "Session 16 (furniture)").
TEST(MetaRoom, AFurnitureHoleIsFilledOnADeskButNotOnAChairWhicheverViewCameFirst) {
  const Box desk{{-1.8f, 0.8f, 0.f}, {-0.4f, 1.5f, 0.75f}, 12};
  auto in_desk_strip = [](const Eigen::Vector3f& q) {
    return std::abs(q.y() - 0.8f) < 0.005f && q.x() > -1.5f && q.x() < -0.9f && q.z() > 0.5f &&
           q.z() < 0.53f;
  };
  auto in_chair_strip = [](const Eigen::Vector3f& q) {  // kChair's face towards the sensor
    return std::abs(q.y() + 0.4f) < 0.005f && q.x() > -1.35f && q.x() < -1.05f && q.z() > 0.5f &&
           q.z() < 0.53f;
  };
  const Observation reaching = observe({desk, kChair});
  const Observation plain = without(
      reaching, [&](const Eigen::Vector3f& q) { return in_desk_strip(q) || in_chair_strip(q); });
  std::size_t desk_strip = 0, chair_strip = 0;
  for (const Eigen::Vector3f& q : reaching.cloud.xyz) {
    desk_strip += in_desk_strip(q);
    chair_strip += in_chair_strip(q);
  }
  ASSERT_GT(desk_strip, 60u);
  ASSERT_GT(chair_strip, 25u);
  // The strip points of the view that samples them with no published point within 1 cm.
  auto missing = [&](double min_size, bool reaching_first, bool chair) {
    auto p = params();
    p.sliding_window.min_points = 1000000;  // the strips enter only as a first view's
    p.occlusion.furniture_hole = 0.01;
    p.occlusion.furniture_hole_min_size = min_size;
    const PointCloud published = metaroom::published_cloud(
        merged_with_one_view(plain, reaching, reaching_first, p), p.publish);
    return chair ? missing_in(reaching.cloud, published, in_chair_strip)
                 : missing_in(reaching.cloud, published, in_desk_strip);
  };
  // Every held face (min_size 0): the chair's strip is filled too.
  EXPECT_LT(missing(0.0, false, true), chair_strip / 5);
  for (const bool first : {true, false}) {
    EXPECT_LT(missing(1.2, first, false), desk_strip / 20) << first;
  }
  EXPECT_LT(missing(1.2, true, true), chair_strip / 20);  // the view that came first: the core's
  EXPECT_GT(missing(1.2, false, true), chair_strip / 2);  // a later view's: not filled
}

TEST(MetaRoom, AFailedRegistrationLeavesTheMetaRoomUntouchedAndSaysWhy) {
  MetaRoom room;
  const auto p = params();
  ASSERT_TRUE(metaroom::update_metaroom(room, observe({kCabinet}), p).ok);
  const PointCloud before = room.cloud;
  // A few points of nonsense inside the room: nothing to register.
  Observation junk;
  for (int i = 0; i < 30; ++i)
    junk.cloud.xyz.emplace_back(0.01f * static_cast<float>(i), 0.3f, 1.f);
  junk.cloud.label.assign(junk.cloud.size(), 0);
  junk.cloud.sensor_origin = kOrigin;
  const auto r = metaroom::update_metaroom(room, junk, p);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("registration"), std::string::npos) << r.failure;
  EXPECT_EQ(room.version, 1u);
  EXPECT_EQ(room.cloud.xyz, before.xyz);
  EXPECT_EQ(room.history.size(), 1u);
}

TEST(MetaRoom, RejectsEmptyAndInconsistentObservations) {
  MetaRoom room;
  EXPECT_FALSE(metaroom::update_metaroom(room, Observation{}, params()).ok);
  Observation bad;
  bad.cloud.xyz = {{0, 0, 0}, {1, 0, 0}};
  bad.cloud.label = {1};
  const auto r = metaroom::update_metaroom(room, bad, params());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("channels"), std::string::npos);
  EXPECT_FALSE(room.initialised);
}

// Real data: two laser scans of one hall from two poses (the second turned ~40 deg and moved
// ~1.8 m), with the initial guess the issue gives.
TEST(MetaRoom, RegistersTwoRealScansOfAHallAndReportsSaneNumbers) {
  // Laser-scan settings as tests/real_data_test.cpp (engineer B's stages) uses them.
  metaroom::CoreParams p;
  p.observation.min_range = 0.5;
  p.observation.max_range = 30.0;
  p.observation.outlier_mean_k = 0;  // density falls with range: no global SOR
  p.room_bounds.fallback_range = 8.0;
  p.room_bounds.plane_distance = 0.05;
  p.room_bounds.min_wall_points = 150;
  p.registration.max_correspondence = 0.3;
  p.registration.max_fitness = 0.03;
  p.registration.max_translation = 1.0;  // the tutorial's guess is rough
  // Laser returns are centimetres to decimetres apart, not a 1 cm RGB-D observation.
  p.difference.distance = 0.05;
  p.clustering.tolerance = 0.15;
  auto load = [&](const char* name, std::int64_t stamp) {
    pcl::PointCloud<pcl::PointXYZ> raw;
    EXPECT_EQ(pcl::io::loadPCDFile(std::string(METAROOM_REAL_DATA_DIR) + "/" + name, raw), 0);
    PointCloud c;
    for (const auto& q : raw)
      if (std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z))
        c.xyz.emplace_back(q.x, q.y, q.z);
    c.sensor_origin = Eigen::Vector3f::Zero();
    auto o = metaroom::observation_from_cloud(c, stamp, p.observation);
    EXPECT_TRUE(o.ok) << o.failure;
    return o.observation;
  };
  const Observation scan1 = load("room_scan1.pcd", 1);
  const Observation scan2 = load("room_scan2.pcd", 2);
  ASSERT_GT(scan1.cloud.size(), 40000u);
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.rotate(Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()));
  guess.translation() = Eigen::Vector3d(1.79387, 0.720047, 0);
  MetaRoom room;
  const auto r1 = metaroom::update_metaroom(room, scan1, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  std::printf("init: %zu points, %zu cropped outside; bounds: %s walls %zu, note: %s\n",
              room.cloud.size(), r1.cropped_outside, r1.room_bounds.walls_found ? "from" : "no",
              r1.room_bounds.bounding_walls, r1.room_bounds.note.c_str());
  const auto r2 = metaroom::update_metaroom(room, scan2, p, guess);
  ASSERT_TRUE(r2.ok) << r2.failure;
  std::printf(
      "update: registration %s fitness %.5f correction %.3f m %.3f rad; cropped %zu; "
      "S1 %zu S2 %zu; removed %zu added %zu (window %zu); %zu -> %zu points; "
      "dynamic clusters %zu; %.2f s\n",
      r2.registration.method.c_str(), r2.registration.fitness,
      r2.registration.correction_translation, r2.registration.correction_rotation,
      r2.cropped_outside, r2.s1_points, r2.s2_points, r2.points_removed, r2.points_added,
      r2.points_added_window, r2.metaroom_points_before, r2.metaroom_points_after,
      r2.dynamic.clusters.size(), r2.seconds.total);
  EXPECT_TRUE(r2.registration.converged);
  EXPECT_LT(r2.registration.correction_translation, 1.0);
  EXPECT_GT(r1.cropped_outside + r2.cropped_outside, 0u);  // openings let outside points in
  // Sane: the update changes a minority of the meta-room, and the books balance.
  EXPECT_LT(r2.points_added + r2.points_removed, r2.metaroom_points_before / 2);
  // (points_added counts the shell layer's entries too, which the core does not hold; after
  // one update only lateral holes of the sheet enter it, shell_layer_hole.)
  EXPECT_EQ(r2.metaroom_points_after + r2.points_added_layer,
            r2.metaroom_points_before + r2.points_added - r2.points_removed);
  EXPECT_EQ(room.shell_layer.points.size(), r2.points_added_layer);
  EXPECT_EQ(room.version, 2u);
}

}  // namespace
