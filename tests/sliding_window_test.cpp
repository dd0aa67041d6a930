#include "core/sliding_window.hpp"
#include "core/vfh.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace {

using metaroom::PointCloud;

/// Surface samples of an axis-aligned box (no bottom), with noise; label on every point.
PointCloud box_surface(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, std::uint32_t label,
                       std::uint32_t seed, int n = 20000) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> noise(0.f, 0.002f);
  const Eigen::Vector3f s = hi - lo;
  const float areas[5] = {s.x() * s.y(), s.x() * s.z(), s.x() * s.z(), s.y() * s.z(),
                          s.y() * s.z()};
  float total = 0;
  for (float a : areas) total += a;
  PointCloud c;
  for (int i = 0; i < n; ++i) {
    float r = u(rng) * total;
    int f = 0;
    while (f < 4 && r > areas[f]) r -= areas[f++];
    Eigen::Vector3f p(u(rng), u(rng), u(rng));
    if (f == 0) p.z() = 1.f;
    if (f == 1) p.y() = 0.f;
    if (f == 2) p.y() = 1.f;
    if (f == 3) p.x() = 0.f;
    if (f == 4) p.x() = 1.f;
    c.xyz.push_back(lo + p.cwiseProduct(s) + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
    c.label.push_back(label);
  }
  return c;
}

PointCloud scene(bool cupboard, int chair_place, std::uint32_t seed) {
  PointCloud c;
  if (cupboard) metaroom::append(c, box_surface({1.f, 1.f, 0.f}, {1.5f, 1.4f, 1.2f}, 5, seed));
  const float x = -2.f + 0.7f * static_cast<float>(chair_place);
  metaroom::append(c, box_surface({x, -1.f, 0.f}, {x + 0.4f, -0.6f, 0.8f}, 9, seed + 50));
  c.sensor_origin = {0.f, 0.f, 1.2f};
  return c;
}

/// What the meta-room holds: a floor patch far from the objects (the window's differences are
/// then exactly the objects).
PointCloud floor_patch() {
  PointCloud c;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) c.xyz.emplace_back(-4.f + i * 0.01f, 3.f + j * 0.01f, 0.f);
  c.label.assign(c.size(), 0);
  return c;
}

TEST(SlidingWindow, AddsAClusterThatRecursInMostOfTheWindowAndNothingThatMoves) {
  std::deque<PointCloud> window;
  window.push_back(scene(false, 0, 1));
  window.push_back(scene(false, 1, 2));
  window.push_back(scene(true, 2, 3));
  window.push_back(scene(true, 3, 4));
  window.push_back(scene(true, 4, 5));
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, {});
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.window_size, 5u);
  EXPECT_EQ(r.required_support, 3u);  // ceil(0.6 * 5)
  EXPECT_EQ(r.candidates, 2u);        // the cupboard and this time's chair
  ASSERT_GT(r.to_add.size(), 0u);
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);  // only the cupboard
  EXPECT_EQ(r.added_clusters, 1u);
}

TEST(SlidingWindow, WaitsUntilTheClusterHasRecurredOftenEnough) {
  std::deque<PointCloud> window;
  window.push_back(scene(false, 0, 1));
  window.push_back(scene(false, 1, 2));
  window.push_back(scene(false, 2, 3));
  window.push_back(scene(true, 3, 4));
  window.push_back(scene(true, 4, 5));
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, {});
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.to_add.empty());
  // Fewer observations than the support needs: nothing can be added yet.
  std::deque<PointCloud> young(window.begin() + 3, window.end());
  const auto y = metaroom::analyse_sliding_window(young, floor_patch(), {}, {}, {});
  ASSERT_TRUE(y.ok);
  EXPECT_TRUE(y.to_add.empty());
}

TEST(SlidingWindow, ClustersAtTheSamePlaceThatLookDifferentAreNotTheSameCluster) {
  // Same centroid, different shape: a tall cupboard before, a flat wide crate now.
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 4; ++k) {
    PointCloud c = box_surface({1.f, 1.f, 0.f}, {1.4f, 1.4f, 1.2f}, 5, 10 + k);
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  PointCloud crate = box_surface({0.6f, 0.6f, 0.f}, {1.8f, 1.8f, 0.1f}, 6, 20);
  // Shift so its centroid matches the cupboard's within 5 cm.
  const Eigen::Vector3f shift = metaroom::centroid(window.back()) - metaroom::centroid(crate);
  for (auto& p : crate.xyz) p += shift;
  crate.sensor_origin = {0.f, 0.f, 1.2f};
  window.push_back(crate);
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, {});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.centroid_matches, 4u);
  EXPECT_EQ(r.vfh_rejected, 4u);
  EXPECT_TRUE(r.to_add.empty());
}

/// The points of `c` on the faces the view sees: the front face (y at lo.y) and, by `side`,
/// the left (x at lo.x, -1), the right (x at hi.x, +1) or no side face (0).
PointCloud view_of(const PointCloud& c, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                   int side) {
  PointCloud v;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f& p = c.xyz[i];
    const bool front = std::abs(p.y() - lo.y()) < 0.01f;
    const bool left = side < 0 && std::abs(p.x() - lo.x()) < 0.01f;
    const bool right = side > 0 && std::abs(p.x() - hi.x()) < 0.01f;
    if (front || left || right) v.push_from(c, i);
  }
  v.sensor_origin = {0.f, -2.f, 1.2f};
  return v;
}

TEST(SlidingWindow, ANewCupboardSeenFromThreeViewpointsIsAddedBecauseItsSurfacesOverlap) {
  // A 1.2 x 0.6 x 2 m cupboard arrives at the third observation; the robot sees its front with
  // the left side, then with the right side, then the front alone. The three views' centroids
  // lie 20-40 cm apart (the paper's 5 cm centroid test never matches them), yet each view's
  // surface lies on the others'.
  const Eigen::Vector3f lo(1.f, 1.f, 0.f), hi(2.2f, 1.6f, 2.f);
  std::deque<PointCloud> window;
  window.push_back(scene(false, 0, 1));
  window.push_back(scene(false, 1, 2));
  for (int k = 0; k < 3; ++k) {
    PointCloud v = view_of(box_surface(lo, hi, 5, 30 + k, 200000), lo, hi,
                           k == 0   ? -1
                           : k == 1 ? 1
                                    : 0);
    v.sensor_origin = {0.f, -2.f, 1.2f};
    window.push_back(v);
  }
  ASSERT_GT((metaroom::centroid(window[2]) - metaroom::centroid(window[4])).norm(), 0.15f);
  ASSERT_GT((metaroom::centroid(window[3]) - metaroom::centroid(window[4])).norm(), 0.15f);
  metaroom::SlidingWindowParams paper;
  paper.min_overlap = 0.0;  // centroid and VFH only: never added
  const auto p = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, paper);
  ASSERT_TRUE(p.ok) << p.failure;
  EXPECT_EQ(p.centroid_matches, 0u);
  EXPECT_TRUE(p.to_add.empty());
  metaroom::SlidingWindowParams overlap;
  overlap.min_overlap = 0.5;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, overlap);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.overlap_matches, 2u);  // the front view lies on both older views
  ASSERT_EQ(r.added_clusters, 1u);
  EXPECT_EQ(r.to_add.size(), window.back().size());
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);
}

/// A wall x in [x0, x1), z in [0, 2.5) m at y = `y` (the plane), sampled every 1.5 cm; label 1.
PointCloud wall(float x0, float x1, float y) {
  PointCloud c;
  const float step = 0.015f;
  for (int i = 0; x0 + step * static_cast<float>(i) < x1; ++i)
    for (int j = 0; step * static_cast<float>(j) < 2.5f; ++j)
      c.xyz.emplace_back(x0 + step * static_cast<float>(i), y, step * static_cast<float>(j));
  c.label.assign(c.size(), 1);
  c.sensor_origin = {2.f, 0.f, 1.2f};
  return c;
}

TEST(SlidingWindow, AWallSlippedByAMisregistrationIsNotSupportedByASmallPatchOnIt) {
  // The meta-room holds the wall x in [0, 4] m. Every observation also sees its last 30 cm
  // (x in [4, 4.3]), which the meta-room lacks: a small difference cluster on the wall. The
  // newest observation is registered 3 cm off along the wall's normal, so its whole wall
  // differs from the meta-room: one 4.3 m candidate. Each older patch lies within 5 cm of it,
  // all of the patch (the smaller side), but covers 7 % of the candidate.
  const PointCloud metaroom = wall(0.f, 4.f, 3.f);
  std::deque<PointCloud> window;
  for (int k = 0; k < 4; ++k) window.push_back(wall(0.f, 4.3f, 3.f));
  window.push_back(wall(0.f, 4.3f, 3.03f));    // slipped
  metaroom::SlidingWindowParams smaller_side;  // the default: min_candidate_overlap 0
  const auto r = metaroom::analyse_sliding_window(window, metaroom, {}, {}, smaller_side);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.candidates, 1u);
  EXPECT_EQ(r.centroid_matches, 0u);  // the patch's centroid is 2 m from the candidate's
  EXPECT_EQ(r.overlap_matches, 4u);
  EXPECT_EQ(r.to_add.size(), window.back().size());  // the whole slipped wall, a ghost
  metaroom::SlidingWindowParams guard;
  guard.min_candidate_overlap = 0.5;
  const auto g = metaroom::analyse_sliding_window(window, metaroom, {}, {}, guard);
  ASSERT_TRUE(g.ok) << g.failure;
  EXPECT_EQ(g.overlap_matches, 0u);
  EXPECT_EQ(g.overlap_guarded, 4u);
  EXPECT_TRUE(g.to_add.empty());
}

TEST(SlidingWindow, TheCandidateSideOverlapStillAddsANewCupboardFromThreeViewpoints) {
  // The cupboard of the test above, newest view front + left, older views front + right and
  // front alone: the front (2.4 of 3.6 m^2 in the newest view) lies on both older views.
  const Eigen::Vector3f lo(1.f, 1.f, 0.f), hi(2.2f, 1.6f, 2.f);
  std::deque<PointCloud> window;
  window.push_back(scene(false, 0, 1));
  window.push_back(scene(false, 1, 2));
  for (int side : {1, 0, -1})
    window.push_back(view_of(box_surface(lo, hi, 5, 60 + side, 200000), lo, hi, side));
  metaroom::SlidingWindowParams guard;
  guard.min_candidate_overlap = 0.5;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, guard);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.overlap_matches, 2u);
  EXPECT_EQ(r.overlap_guarded, 0u);
  ASSERT_EQ(r.added_clusters, 1u);
  EXPECT_EQ(r.to_add.size(), window.back().size());
}

TEST(SlidingWindow, ClustersSideBySideDoNotOverlap) {
  // Two chairs' worth of boxes 0.3 m apart in successive observations: nearby, not the same.
  std::deque<PointCloud> window;
  for (int k = 0; k < 5; ++k) {
    const float x = 0.3f * static_cast<float>(k);
    PointCloud c = box_surface({x, 1.f, 0.f}, {x + 0.25f, 1.25f, 0.8f}, 9, 40 + k);
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  metaroom::SlidingWindowParams overlap;
  overlap.min_overlap = 0.5;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, overlap);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.overlap_matches, 0u);
  EXPECT_TRUE(r.to_add.empty());
}

TEST(Vfh, SameShapeIsCloseAndDifferentShapeIsFar) {
  const Eigen::Vector3f view(0.f, 0.f, 1.2f);
  const auto a = metaroom::vfh_signature(box_surface({1, 1, 0}, {1.4f, 1.4f, 1.2f}, 1, 1), view);
  const auto b = metaroom::vfh_signature(box_surface({1, 1, 0}, {1.4f, 1.4f, 1.2f}, 1, 2), view);
  const auto c = metaroom::vfh_signature(box_surface({1, 1, 0}, {2.2f, 2.2f, 0.1f}, 1, 3), view);
  const double same = metaroom::vfh_distance(a, b), diff = metaroom::vfh_distance(a, c);
  std::printf("VFH distance same shape %.3f, different shape %.3f\n", same, diff);
  EXPECT_LT(same, metaroom::SlidingWindowParams{}.max_vfh_distance);
  EXPECT_GT(diff, metaroom::SlidingWindowParams{}.max_vfh_distance);
  EXPECT_NEAR(metaroom::vfh_distance(a, a), 0.0, 1e-9);
}

TEST(SlidingWindow, AThingThatMovedBeforeIsNotAddedWhereItStandsStillButANewCupboardIs) {
  // The chair (9) stands still at place 4 through the whole window, the cupboard (5) too: IV-C
  // alone adds both. The chair left its first place earlier (the occlusion rule removed it
  // there: it is a remembered mover), the cupboard never moved.
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) window.push_back(scene(true, 4, 30 + k));
  const auto plain = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, {});
  ASSERT_TRUE(plain.ok) << plain.failure;
  EXPECT_EQ(plain.added_clusters, 2u);

  // Where it stood before: the same chair shape at place 0 (as the meta-room held it).
  const PointCloud before = box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77);
  const std::vector<metaroom::Mover> movers = {metaroom::describe_mover(before)};
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, {}, movers);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.added_clusters, 1u);
  EXPECT_EQ(r.mover_rejected, 1u);
  ASSERT_GT(r.to_add.size(), 0u);
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);  // only the cupboard
}

TEST(SlidingWindow, AMoverLikeClusterWhosePlaceWasNeverSeenEmptyIsAddedWithMoverNeedsSeenEmpty) {
  // The chair shape (9) recurs at place 4 through the whole window; a chair of its shape was
  // removed at place 0 (a remembered mover). The rule asks whether the candidate's place was
  // ever seen empty; here the evidence is the window itself: no older observation without
  // points there. Always there: nothing moved at its place, so it is added, whatever it looks
  // like (a shelf's lower boards the meta-room lacks).
  const auto seen_empty_in = [](const std::deque<PointCloud>& w) {
    return [&w](const PointCloud& candidate) {
      const Eigen::Vector3f c = metaroom::centroid(candidate);
      for (std::size_t k = 0; k + 1 < w.size(); ++k) {
        bool occupied = false;
        for (const auto& q : w[k].xyz) occupied = occupied || (q - c).head<2>().norm() < 0.1f;
        if (!occupied) return true;
      }
      return false;
    };
  };
  const PointCloud elsewhere = box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77);
  const std::vector<metaroom::Mover> movers = {metaroom::describe_mover(elsewhere)};
  std::deque<PointCloud> always;
  for (std::uint32_t k = 0; k < 5; ++k) always.push_back(scene(true, 4, 130 + k));
  const auto a = metaroom::analyse_sliding_window(always, floor_patch(), {}, {}, {}, movers,
                                                  nullptr, 0.0, seen_empty_in(always));
  ASSERT_TRUE(a.ok) << a.failure;
  EXPECT_EQ(a.added_clusters, 2u);  // the cupboard and the chair
  EXPECT_EQ(a.never_seen_empty, 1u);
  EXPECT_EQ(a.mover_rejected, 0u);
  // Without a seen_empty test (analyse_sliding_window's default) the chair is refused, as before.
  EXPECT_EQ(
      metaroom::analyse_sliding_window(always, floor_patch(), {}, {}, {}, movers).mover_rejected,
      1u);

  // The chair arrived at the third observation: its place was seen empty before, refused.
  std::deque<PointCloud> arrived;
  for (std::uint32_t k = 0; k < 5; ++k) arrived.push_back(scene(true, k < 2 ? 0 : 4, 140 + k));
  const auto b = metaroom::analyse_sliding_window(arrived, floor_patch(), {}, {}, {}, movers,
                                                  nullptr, 0.0, seen_empty_in(arrived));
  ASSERT_TRUE(b.ok) << b.failure;
  EXPECT_EQ(b.mover_rejected, 1u);
  EXPECT_EQ(b.never_seen_empty, 0u);
  ASSERT_EQ(b.added_clusters, 1u);
  for (auto l : b.to_add.label) EXPECT_EQ(l, 5u);  // only the cupboard

  // A mover of its shape remembered at its place is evidence too (every mover's place was seen
  // free), whatever the history says: refused.
  const PointCloud there = box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 78);
  const std::vector<metaroom::Mover> here = {metaroom::describe_mover(there)};
  const auto c = metaroom::analyse_sliding_window(always, floor_patch(), {}, {}, {}, here, nullptr,
                                                  0.0, seen_empty_in(always));
  ASSERT_TRUE(c.ok) << c.failure;
  EXPECT_EQ(c.mover_rejected, 1u);
  EXPECT_EQ(c.never_seen_empty, 0u);
}

TEST(SlidingWindow,
     APartialViewOfAChairWhereItArrivedIsNotAddedWithMoverArrivedHereButTheCupboardIs) {
  // Rule 4c (mover_arrived_here). The lower part of a chair (9, top 0.5 m) stands still at place
  // 4 through the whole window, the cupboard (5) too; a chair (top 0.8 m) moved elsewhere (a
  // moved mover at place 0). The partial view matches no mover (rule 4 compares tops), and no
  // window view saw its place empty: both are added without the rule. Both were seen arriving
  // where they stand (MetaRoom::arrivals: a dynamic cluster where an earlier view saw free
  // space), the chair whole: the partial view fits in that arrival, which has a moved mover's
  // shape, so it is refused with the rule; nothing of the cupboard's shape ever moved, so it is
  // added either way.
  const auto never_seen_empty = [](const PointCloud&) { return false; };
  const PointCloud elsewhere = box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77);
  const std::vector<metaroom::Mover> movers = {metaroom::describe_mover(elsewhere)};
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud c = box_surface({1.f, 1.f, 0.f}, {1.5f, 1.4f, 1.2f}, 5, 150 + k);
    metaroom::append(c, box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.5f}, 9, 160 + k));
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  const PointCloud chair_arrived = box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 79);
  const PointCloud cupboard_arrived = box_surface({1.f, 1.f, 0.f}, {1.5f, 1.4f, 1.2f}, 5, 80);
  const std::vector<metaroom::Mover> arrivals = {metaroom::describe_mover(chair_arrived),
                                                 metaroom::describe_mover(cupboard_arrived)};
  metaroom::SlidingWindowParams off;
  off.mover_arrived_here = false;
  const auto a = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, off, movers,
                                                  nullptr, 0.0, never_seen_empty, {}, {}, arrivals);
  ASSERT_TRUE(a.ok) << a.failure;
  EXPECT_EQ(a.added_clusters, 2u);  // without the rule: the chair's part and the cupboard
  EXPECT_EQ(a.mover_rejected, 0u);
  EXPECT_EQ(a.mover_arrival_rejected, 0u);

  metaroom::SlidingWindowParams on;
  on.mover_arrived_here = true;
  on.mover_arrival_object_sized = false;  // plain 4c (the default asks object-sized arrivals)
  const auto b = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on, movers,
                                                  nullptr, 0.0, never_seen_empty, {}, {}, arrivals);
  ASSERT_TRUE(b.ok) << b.failure;
  EXPECT_EQ(b.mover_arrival_rejected, 1u);
  ASSERT_EQ(b.added_clusters, 1u);
  for (auto l : b.to_add.label) EXPECT_EQ(l, 5u);  // only the cupboard

  // No evidence, the part joins: an arrival elsewhere; an arrival it does not fit in (a laptop
  // 0.15 m across at a chair's top height: the desk's front below it is wider); nothing of the
  // arrival's shape that moved.
  const auto added_with = [&](const std::vector<metaroom::Mover>& ms,
                              const std::vector<metaroom::Mover>& as) {
    const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on, ms, nullptr,
                                                    0.0, never_seen_empty, {}, {}, as);
    EXPECT_TRUE(r.ok) << r.failure;
    EXPECT_EQ(r.mover_arrival_rejected, 0u);
    return r.added_clusters;
  };
  const PointCloud far_arrival = box_surface({-1.f, 1.5f, 0.f}, {-0.6f, 1.9f, 0.8f}, 9, 81);
  EXPECT_EQ(added_with(movers, {metaroom::describe_mover(far_arrival)}), 2u);
  const PointCloud laptop = box_surface({0.93f, -0.87f, 0.6f}, {1.07f, -0.73f, 0.8f}, 9, 82);
  EXPECT_EQ(added_with(movers, {metaroom::describe_mover(laptop)}), 2u);
  EXPECT_EQ(added_with({}, arrivals), 2u);
}

/// Rule 4c's refinements (each test's window holds two candidates, both fitting in an arrival
/// of a moved mover's shape): `plain` (4c alone) refuses both; `variant` (4c with one
/// refinement) adds only the one labelled `kept` and still refuses the other.
void expect_only_the_variant_adds(const std::deque<PointCloud>& window,
                                  const std::vector<metaroom::Mover>& movers,
                                  const std::vector<metaroom::Mover>& arrivals,
                                  const metaroom::SlidingWindowParams& plain,
                                  const metaroom::SlidingWindowParams& variant, std::uint32_t kept,
                                  std::uint64_t version = 0) {
  const auto never_seen_empty = [](const PointCloud&) { return false; };
  const auto a =
      metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, plain, movers, nullptr, 0.0,
                                       never_seen_empty, {}, {}, arrivals, version);
  ASSERT_TRUE(a.ok) << a.failure;
  EXPECT_EQ(a.mover_rejected, 0u);
  EXPECT_EQ(a.mover_arrival_rejected, 2u);
  EXPECT_EQ(a.added_clusters, 0u);
  const auto b =
      metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, variant, movers, nullptr, 0.0,
                                       never_seen_empty, {}, {}, arrivals, version);
  ASSERT_TRUE(b.ok) << b.failure;
  EXPECT_EQ(b.mover_arrival_rejected, 1u);
  ASSERT_EQ(b.added_clusters, 1u);
  for (auto l : b.to_add.label) EXPECT_EQ(l, kept);
}

TEST(SlidingWindow,
     ADeskFrontUnderAnArrivedLaptopIsAddedWithMoverArrivalSpanButTheChairsPartIsNot) {
  // Rule 4c with mover_arrival_span. The lower part of a chair (9, 0-0.5 m) and a desk's front
  // (3, 0.35-0.65 m, a box 0.3 x 0.1 m: not planar) stand still through the window. The chair
  // arrived whole (0-0.8 m) where its part stands; a laptop arrived on the desk above the front
  // (0.72-0.8 m, 0.4 x 0.3 m), at a chair's top height and narrower than the moved chair (0.4 x
  // 0.4 m, elsewhere), so it has a moved mover's shape, and the front fits under its top, within
  // its width and footprint: plain 4c refuses both. The front's bottom lies 0.37 m below the
  // laptop's, so it is not within what arrived (it was there before, as seed 2's desk 1009 under
  // laptop 1028); the chair's part lies within the chair.
  const PointCloud elsewhere = box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77);
  const std::vector<metaroom::Mover> movers = {metaroom::describe_mover(elsewhere)};
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud c = box_surface({2.f, 0.8f, 0.35f}, {2.3f, 0.9f, 0.65f}, 3, 250 + k);
    metaroom::append(c, box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.5f}, 9, 260 + k));
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  const PointCloud chair_arrived = box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 279);
  const PointCloud laptop_arrived = box_surface({1.95f, 0.7f, 0.72f}, {2.35f, 1.f, 0.8f}, 4, 280);
  const std::vector<metaroom::Mover> arrivals = {metaroom::describe_mover(chair_arrived),
                                                 metaroom::describe_mover(laptop_arrived)};
  metaroom::SlidingWindowParams plain;
  plain.mover_arrived_here = true;
  plain.mover_arrival_object_sized = false;  // plain 4c
  metaroom::SlidingWindowParams span = plain;
  span.mover_arrival_span = true;
  // plain 4c: the chair's part and the desk's front; with the key only the desk's front
  expect_only_the_variant_adds(window, movers, arrivals, plain, span, 3u);
}

TEST(SlidingWindow,
     AnUprightRailBesideAnArrivedBoxIsAddedWithMoverArrivalPlanesStandingButASeatIsNot) {
  // Rule 4c with mover_arrival_planes_standing. A desk's rail (3: an upright plane 0.6 x 0.07 m,
  // 0.25-0.32 m above the floor) stands beside where a box arrived (0-0.4 m, 0.7 x 0.4 m; a box
  // of its shape moved elsewhere), and a chair's seat (9: a horizontal plane at 0.45 m) where a
  // chair arrived (a chair moved elsewhere). Both fit in their arrival: plain 4c refuses both.
  // Asking planes only lying flat or standing on the floor keeps the rail, refuses the seat.
  const std::vector<metaroom::Mover> movers = {
      metaroom::describe_mover(box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77)),
      metaroom::describe_mover(box_surface({-2.f, 1.f, 0.f}, {-1.3f, 1.4f, 0.4f}, 6, 78))};
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud c = box_surface({2.f, 0.8f, 0.25f}, {2.6f, 0.8f, 0.32f}, 3, 350 + k);
    metaroom::append(c, box_surface({0.8f, -1.f, 0.45f}, {1.2f, -0.6f, 0.45f}, 9, 360 + k));
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  const std::vector<metaroom::Mover> arrivals = {
      metaroom::describe_mover(box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 379)),
      metaroom::describe_mover(box_surface({1.9f, 0.6f, 0.f}, {2.6f, 1.f, 0.4f}, 6, 380))};
  metaroom::SlidingWindowParams plain;
  plain.mover_arrived_here = true;
  plain.mover_arrival_object_sized = false;  // plain 4c
  metaroom::SlidingWindowParams standing = plain;
  standing.mover_arrival_planes_standing = true;
  // plain 4c: the rail and the seat; with the key only the rail
  expect_only_the_variant_adds(window, movers, arrivals, plain, standing, 3u);
}

TEST(SlidingWindow,
     ADeskPartSeenBeforeAChairShapedArrivalIsAddedWithMoverArrivalSeenBeforeButTheChairIsNot) {
  // Rule 4c with mover_arrival_seen_before. The window holds versions 6-10. A desk's part (3,
  // 0.35-0.65 m, a box 0.3 x 0.1 m: not planar) is in every view; a chair's lower part (9, 0-0.5
  // m) only from version 8 on, when the chair arrived whole (0-0.8 m) where it stands. At the
  // desk's part two things of a chair's shape (a chair of that shape, 0.4 x 0.4 m and 0.8 m tall,
  // moved elsewhere) were seen arriving: one 0-0.8 m first seen at version 9, after views 6-8
  // had found the part (as seed 2's far desk front, its own sliver remembered as an arrival a
  // view later), and a laptop on the desk, 0.72-0.8 m, at version 6 with the part (as laptop
  // 1028 on desk 1009, both moved there at obs 13). Plain 4c refuses both candidates. Asking only
  // arrivals first seen no later than the oldest view that found the candidate, and reaching down
  // to its top, adds the desk's part (the first arrived after it was seen, the laptop lies wholly
  // above it) and still refuses the chair's (first found at version 8, its arrival's).
  const auto never_seen_empty = [](const PointCloud&) { return false; };
  const std::vector<metaroom::Mover> movers = {
      metaroom::describe_mover(box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77))};
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud c = box_surface({2.f, 0.8f, 0.35f}, {2.3f, 0.9f, 0.65f}, 3, 450 + k);
    if (k >= 2)
      metaroom::append(c, box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.5f}, 9, 460 + k));
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  metaroom::Mover chair =
      metaroom::describe_mover(box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 479));
  chair.version = 8;
  metaroom::Mover at_desk =
      metaroom::describe_mover(box_surface({1.95f, 0.65f, 0.f}, {2.35f, 1.05f, 0.8f}, 4, 480));
  at_desk.version = 9;
  metaroom::Mover laptop =
      metaroom::describe_mover(box_surface({1.95f, 0.7f, 0.72f}, {2.35f, 1.f, 0.8f}, 4, 481));
  laptop.version = 6;
  const std::vector<metaroom::Mover> arrivals = {chair, at_desk, laptop};
  metaroom::SlidingWindowParams plain;
  plain.mover_arrived_here = true;
  plain.mover_arrival_object_sized = false;  // plain 4c
  metaroom::SlidingWindowParams before = plain;
  before.mover_arrival_seen_before = true;
  // plain 4c: the chair's part and the desk's; with the key only the desk's part
  expect_only_the_variant_adds(window, movers, arrivals, plain, before, 3u, 10);

  // Versions unknown (0): every arrival is asked (the one first seen at version 9 holds it).
  const auto c = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, before, movers,
                                                  nullptr, 0.0, never_seen_empty, {}, {}, arrivals);
  ASSERT_TRUE(c.ok) << c.failure;
  EXPECT_EQ(c.mover_arrival_rejected, 2u);
}

TEST(SlidingWindow, ASliverArrivalHoldsNothingWithMoverArrivalObjectSizedButAChairArrivalDoes) {
  // Rule 4c with mover_arrival_object_sized. A desk panel seen edge-on (3: 5 x 3 cm, 0.05-0.65 m)
  // and a chair's lower part (9, 0-0.5 m) stand still through the window. The panel was itself
  // remembered as an arrival (one view saw free space behind it at the depth range's edge), with
  // the shape of a desk piece that moved elsewhere (0.1 x 0.1 m, 0.65 m tall); the chair arrived
  // whole (0-0.8 m), a chair moved elsewhere. Plain 4c refuses both; asking only arrivals at least
  // mover_tolerance across adds the panel (as seed 2's desk 1009 at 4.3 m) and refuses the chair's.
  const std::vector<metaroom::Mover> movers = {
      metaroom::describe_mover(box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 9, 77)),
      metaroom::describe_mover(box_surface({-2.f, 1.f, 0.05f}, {-1.9f, 1.1f, 0.65f}, 3, 78))};
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud c = box_surface({2.f, 0.8f, 0.05f}, {2.05f, 0.83f, 0.65f}, 3, 550 + k);
    metaroom::append(c, box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.5f}, 9, 560 + k));
    c.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(c);
  }
  const std::vector<metaroom::Mover> arrivals = {
      metaroom::describe_mover(box_surface({0.8f, -1.f, 0.f}, {1.2f, -0.6f, 0.8f}, 9, 579)),
      metaroom::describe_mover(box_surface({2.f, 0.8f, 0.05f}, {2.05f, 0.83f, 0.65f}, 3, 580))};
  ASSERT_LT(arrivals[1].extent, 0.1f);
  metaroom::SlidingWindowParams plain;
  plain.mover_arrived_here = true;
  plain.mover_arrival_object_sized = false;  // plain 4c
  metaroom::SlidingWindowParams sized = plain;
  sized.mover_arrival_object_sized = true;
  // plain 4c: the panel and the chair's part; with the key only the panel
  expect_only_the_variant_adds(window, movers, arrivals, plain, sized, 3u);
}

TEST(SlidingWindow, AnArrivalSeenAgainAtItsPlaceKeepsTheVersionItWasFirstSeen) {
  // A chair that arrived at version 8 and is seen again standing there at 9 and 10 did not
  // arrive at 10: the merged entry is the newest sighting (version 10) first seen at 8, which
  // arrived_by keeps for a candidate first found at 8 and drops for one found at 7.
  metaroom::Mover a;
  a.z_max = 0.8f;
  a.extent = 0.57f;
  a.centroid = {1.f, -0.8f, 0.4f};
  std::vector<metaroom::Mover> arrivals;
  for (std::uint64_t v = 8; v <= 10; ++v) {
    a.version = v;
    metaroom::remember_mover(arrivals, a, 0.1, 8, true);
  }
  ASSERT_EQ(arrivals.size(), 1u);
  EXPECT_EQ(arrivals[0].version, 10u);
  EXPECT_EQ(arrivals[0].since, 8u);
  EXPECT_EQ(metaroom::arrived_by(arrivals, 8).size(), 1u);
  EXPECT_EQ(metaroom::arrived_by(arrivals, 7).size(), 0u);
  EXPECT_EQ(metaroom::arrived_by(arrivals, 0).size(), 1u);  // versions unknown: every arrival
}

TEST(SlidingWindow, AThingThatCameAndWentIsNotAddedButAnArrivalThatStaysIs) {
  // The chair (9) stands at place 4 in observations 0, 2 and 4 and at place 0 in 1 and 3: IV-C
  // counts 3 of 5 and adds it. The cupboard (5) arrives at observation 2 and stays. Seen
  // through (the stand-in for a range image's free-space test): the observation has no point
  // within 0.1 m of the candidate's centroid (horizontally), so its place was empty then.
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) window.push_back(scene(k >= 2, k % 2 ? 0 : 4, 200 + k));
  std::vector<std::size_t> asked;
  const auto seen_through = [&](const PointCloud& candidate, std::size_t j) {
    asked.push_back(j);
    const Eigen::Vector3f c = metaroom::centroid(candidate);
    for (const auto& q : window[j].xyz)
      if ((q - c).head<2>().norm() < 0.1f) return false;
    return true;
  };
  metaroom::SlidingWindowParams off;
  const auto plain = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, off, {},
                                                      nullptr, 0.0, {}, seen_through);
  ASSERT_TRUE(plain.ok) << plain.failure;
  EXPECT_EQ(plain.added_clusters, 2u);  // without the rule: the chair and the cupboard
  EXPECT_EQ(plain.came_and_went, 0u);
  EXPECT_TRUE(asked.empty());

  metaroom::SlidingWindowParams on;
  on.refuse_came_and_went = true;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on, {}, nullptr,
                                                  0.0, {}, seen_through);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.came_and_went, 1u);
  ASSERT_EQ(r.went.size(), 1u);
  for (auto l : r.went_points.label) EXPECT_EQ(l, 9u);  // the chair
  ASSERT_EQ(r.added_clusters, 1u);
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);  // only the cupboard
  // What each view saw (oldest first): the cupboard's place was seen through at observations 0
  // and 1, before its first sighting (its arrival, no evidence against it); the chair's after.
  ASSERT_EQ(r.went_pattern.size(), 1u);
  EXPECT_EQ(r.went_pattern[0], "SoSoS");
  ASSERT_EQ(r.added_pattern.size(), 1u);
  EXPECT_EQ(r.added_pattern[0], "ooSSS");
  EXPECT_FALSE(asked.empty());

  // The rule itself asks only the views after the first sighting: with every view seen through,
  // an arrival (first seen at 2) is kept and a gap after the first sighting refuses.
  const auto always = [](const PointCloud&, std::size_t) { return true; };
  EXPECT_FALSE(metaroom::came_and_went(window[4], {false, false, true, true, true}, 0, always));
  EXPECT_TRUE(metaroom::came_and_went(window[4], {false, true, false, true, true}, 0, always));
  EXPECT_FALSE(metaroom::came_and_went(window[4], {false, true, false, true, true}, 0, {}));

  // The same chair that arrived at observation 2 and stayed is an arrival, as the cupboard.
  std::deque<PointCloud> stayed;
  for (std::uint32_t k = 0; k < 5; ++k) stayed.push_back(scene(k >= 2, k < 2 ? 0 : 4, 210 + k));
  window = stayed;  // seen_through reads `window`
  const auto s = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on, {}, nullptr,
                                                  0.0, {}, seen_through);
  ASSERT_TRUE(s.ok) << s.failure;
  EXPECT_EQ(s.came_and_went, 0u);
  EXPECT_EQ(s.added_clusters, 2u);
}

/// A chair (label 9) at (2, 1), and with `person` someone sitting on it (label 7): a narrower
/// box from the seat up to 1.4 m, one cluster with the chair; a shelf far away (label 5) so that
/// every view holds something.
PointCloud seated(bool person, std::uint32_t seed) {
  PointCloud c = box_surface({2.f, 1.f, 0.f}, {2.45f, 1.45f, 0.9f}, 9, seed);
  if (person)
    metaroom::append(c,
                     box_surface({2.08f, 1.08f, 0.5f}, {2.37f, 1.37f, 1.4f}, 7, seed + 1, 60000));
  metaroom::append(c, box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 5, seed + 2));
  c.sensor_origin = {0.f, 0.f, 1.2f};
  return c;
}

TEST(SlidingWindow, APersonGoneFromTheChairInALaterViewIsNotAddedWithMinShareAfterWhole) {
  // Office-week seed 2, person 1025 on chair 1015 (BENCHMARKS.md issue 4, "Session 14
  // (window)"): nobody there in views 0-1, the person on the chair in view 2, the chair alone in
  // view 3, the person on it again in view 4 (the candidate). The chair alone lies on the
  // candidate (all of the smaller cluster) and supports it: 3 of 5, added. It covers a fifth of
  // the candidate after view 2 found all of it: with the rule it no longer counts.
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 2; ++k) {  // the shelf alone
    window.push_back(box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.6f, 0.8f}, 5, 300 + k));
    window.back().sensor_origin = {0.f, 0.f, 1.2f};
  }
  window.push_back(seated(true, 310));
  window.push_back(seated(false, 320));
  window.push_back(seated(true, 330));
  metaroom::SlidingWindowParams off;
  off.min_share_after_whole = 0.0;  // off: today's support counting
  const auto plain = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, off);
  ASSERT_TRUE(plain.ok) << plain.failure;
  ASSERT_EQ(plain.added_clusters, 2u);  // the shelf and the person on the chair
  std::size_t person = 0;
  for (auto l : plain.to_add.label) person += l == 7u;
  EXPECT_GT(person, 10000u);
  EXPECT_EQ(plain.shrunk, 0u);
  ASSERT_EQ(plain.added_support.size(), 2u);

  metaroom::SlidingWindowParams on;
  on.min_share_after_whole = 0.5;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.shrunk, 1u);
  ASSERT_EQ(r.added_clusters, 1u);
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);  // only the shelf, there all along
}

TEST(SlidingWindow,
     ASurfaceGrowingFromViewToViewAndTheCupboardAreStillAddedWithMinShareAfterWhole) {
  // Revealed as the robot moves: a wall segment seen 0.6 m, then 1.2 m, then 2 m wide (30 % and
  // 60 % of the candidate). A 2 m surface is no object, so the rule does not ask it at all; the
  // order logic (partial views before a whole one still count) is checked on
  // support_after_whole below.
  std::deque<PointCloud> window;
  window.push_back(scene(false, 0, 1));
  window.push_back(scene(false, 1, 2));
  for (float x1 : {0.6f, 1.2f, 2.0f}) {
    PointCloud w = wall(0.f, x1, 3.f);
    w.sensor_origin = {0.f, 0.f, 1.2f};
    window.push_back(w);
  }
  metaroom::SlidingWindowParams on;
  on.min_share_after_whole = 0.5;
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, on);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.shrunk, 0u);
  ASSERT_EQ(r.added_clusters, 1u);
  EXPECT_EQ(r.to_add.size(), window.back().size());

  // The cupboard seen front+left, front+right, front (ANewCupboardSeenFromThreeViewpoints...):
  // every view finds most of the newest one.
  const Eigen::Vector3f lo(1.f, 1.f, 0.f), hi(2.2f, 1.6f, 2.f);
  std::deque<PointCloud> cupboard;
  cupboard.push_back(scene(false, 0, 1));
  cupboard.push_back(scene(false, 1, 2));
  for (int k = 0; k < 3; ++k)
    cupboard.push_back(view_of(box_surface(lo, hi, 5, 30 + k, 200000), lo, hi,
                               k == 0   ? -1
                               : k == 1 ? 1
                                        : 0));
  const auto c = metaroom::analyse_sliding_window(cupboard, floor_patch(), {}, {}, on);
  ASSERT_TRUE(c.ok) << c.failure;
  EXPECT_EQ(c.shrunk, 0u);
  ASSERT_EQ(c.added_clusters, 1u);
  EXPECT_EQ(c.to_add.size(), cupboard.back().size());

  // The rule itself: a part after a whole view is dropped, a part before one is kept.
  // Whole means matched by centroid + VFH (the same cluster) and covering min_share.
  const std::vector<bool> same = {true, true, true, true, true};
  std::vector<bool> s = {false, true, true, true, true};
  EXPECT_EQ(metaroom::support_after_whole(s, {0.0, 1.0, 0.14, 0.9, 1.0}, same, 0.5), 1u);
  EXPECT_EQ(s, (std::vector<bool>{false, true, false, true, true}));
  s = {true, true, true, false, true};
  EXPECT_EQ(metaroom::support_after_whole(s, {0.07, 0.26, 0.8, 0.0, 1.0}, same, 0.5), 0u);
  EXPECT_EQ(metaroom::support_after_whole(s, {1.0, 0.1, 0.1, 0.0, 1.0}, same, 0.0), 0u);  // off
  // Office-week seed 2's shelf compartment at obs 14: overlap views of 58 % then 30 %, no view
  // matched it whole by centroid + VFH: revealed, not leaving; kept.
  s = {false, false, true, true, true};
  EXPECT_EQ(metaroom::support_after_whole(s, {0.0, 0.0, 0.58, 0.30, 1.0},
                                          {false, false, false, false, true}, 0.5),
            0u);
}

TEST(SlidingWindow, MoversOfOneShapeAtTwoPlacesKeepTwoEntriesWithPerPlace) {
  metaroom::Mover a;
  a.z_max = 0.4f;
  a.extent = 0.45f;
  a.centroid = {1.f, 1.f, 0.2f};
  metaroom::Mover b = a;
  b.centroid = {-1.f, 1.f, 0.2f};  // 2 m away: another bin
  metaroom::Mover a_again = a;
  a_again.centroid = {1.1f, 1.f, 0.2f};  // within a's footprint (0.5 * 0.45 + 0.1 m)
  std::vector<metaroom::Mover> one;
  metaroom::remember_mover(one, a, 0.1, 8);
  metaroom::remember_mover(one, b, 0.1, 8);
  ASSERT_EQ(one.size(), 1u);  // one entry per shape: the newest place
  EXPECT_EQ(one[0].centroid.x(), -1.f);
  std::vector<metaroom::Mover> two;
  metaroom::remember_mover(two, a, 0.1, 8, true);
  metaroom::remember_mover(two, b, 0.1, 8, true);
  ASSERT_EQ(two.size(), 2u);
  metaroom::remember_mover(two, a_again, 0.1, 8, true);
  ASSERT_EQ(two.size(), 2u);  // the same place: replaced
  EXPECT_EQ(two[0].centroid.x(), -1.f);
  EXPECT_FLOAT_EQ(two[1].centroid.x(), 1.1f);
}

TEST(SlidingWindow, ABoxSeenFaceOnWhereItStoodIsNotAddedButTheSameFaceElsewhereIs) {
  // A cardboard box (9) seen face-on is one plane, 0.4 x 0.4 m; a shelf face (5) of the same
  // shape stands 2 m away. Both recur through the whole window. The box was seen standing
  // there before (a dynamic cluster: a mover seen standing), nothing ever stood at the shelf.
  std::deque<PointCloud> window;
  for (std::uint32_t k = 0; k < 5; ++k) {
    PointCloud o = box_surface({0.f, -1.f, 0.f}, {0.4f, -0.99f, 0.4f}, 9, 40 + k, 4000);
    metaroom::append(o, box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.99f, 0.4f}, 5, 60 + k, 4000));
    o.sensor_origin = {0.f, -3.f, 1.2f};
    window.push_back(o);
  }
  metaroom::Mover box = metaroom::describe_mover(
      box_surface({0.f, -1.f, 0.f}, {0.4f, -0.6f, 0.4f}, 9, 80));  // the whole box
  box.seen_standing = true;
  const metaroom::SlidingWindowParams p;  // mover_planar_extent 1.05
  const auto r = metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, p, {box});
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.candidates, 2u);
  EXPECT_EQ(r.mover_rejected, 1u);
  ASSERT_EQ(r.added_clusters, 1u);
  for (auto l : r.to_add.label) EXPECT_EQ(l, 5u);  // only the shelf face
  // A mover only known as a removal (not seen standing) does not claim planes; nor does any
  // mover with mover_planar_extent 0 (every plane is a surface, as before session 5).
  metaroom::Mover removed = box;
  removed.seen_standing = false;
  EXPECT_EQ(
      metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, p, {removed}).added_clusters,
      2u);
  metaroom::SlidingWindowParams all_surfaces;
  all_surfaces.mover_planar_extent = 0.0;
  EXPECT_EQ(metaroom::analyse_sliding_window(window, floor_patch(), {}, {}, all_surfaces, {box})
                .added_clusters,
            2u);
  // The same check for one cluster: the face matches the box where it stood, and anywhere with
  // planar_anywhere (the occlusion rule's additions).
  const PointCloud face = box_surface({0.f, -1.f, 0.f}, {0.4f, -0.99f, 0.4f}, 9, 91, 4000);
  EXPECT_TRUE(metaroom::matches_any_mover(face, {box}, p));
  const PointCloud shelf = box_surface({-2.f, -1.f, 0.f}, {-1.6f, -0.99f, 0.4f}, 5, 90, 4000);
  EXPECT_FALSE(metaroom::matches_any_mover(shelf, {box}, p));
  EXPECT_TRUE(metaroom::matches_any_mover(shelf, {box}, p, true));
}

TEST(SlidingWindow, APartialViewOfARememberedMoverDoesNotShrinkIt) {
  metaroom::Mover full;
  full.z_max = 0.4f;
  full.extent = 0.45f;
  metaroom::Mover partial = full;
  partial.extent = 0.38f;  // the same thing seen from one side: replaces the entry
  partial.seen_standing = true;
  std::vector<metaroom::Mover> movers;
  metaroom::remember_mover(movers, full, 0.1, 8);
  metaroom::remember_mover(movers, partial, 0.1, 8);
  ASSERT_EQ(movers.size(), 1u);
  EXPECT_EQ(movers[0].extent, full.extent);
  EXPECT_TRUE(movers[0].seen_standing);
}

TEST(SlidingWindow, AMoverIsDescribedByItsTopAndItsHorizontalDiagonalWhateverItsYaw) {
  // A 0.6 x 0.3 x 0.8 m box turned by 30 degrees: top 0.8 m, diagonal hypot(0.6, 0.3).
  PointCloud c = box_surface({-0.3f, -0.15f, 0.f}, {0.3f, 0.15f, 0.8f}, 1, 5);
  const Eigen::AngleAxisf yaw(static_cast<float>(M_PI / 6), Eigen::Vector3f::UnitZ());
  for (auto& p : c.xyz) p = yaw * p + Eigen::Vector3f(1.f, 2.f, 0.f);
  const metaroom::Mover m = metaroom::describe_mover(c);
  EXPECT_NEAR(m.z_max, 0.8f, 0.01f);
  EXPECT_NEAR(m.extent, std::hypot(0.6f, 0.3f), 0.03f);
  EXPECT_NEAR(m.centroid.x(), 1.f, 0.05f);
  EXPECT_EQ(m.points, c.size());
  // Matching: the same thing seen partly (narrower) matches, a taller or wider one does not.
  metaroom::Mover partial = m, taller = m, wider = m;
  partial.extent = m.extent - 0.3f;
  taller.z_max = m.z_max + 0.3f;
  wider.extent = m.extent + 0.3f;
  EXPECT_TRUE(metaroom::matches_mover(partial, m, 0.1));
  EXPECT_FALSE(metaroom::matches_mover(taller, m, 0.1));
  EXPECT_FALSE(metaroom::matches_mover(wider, m, 0.1));
  // Memory: the same shape again replaces its entry; the oldest go beyond `memory`.
  std::vector<metaroom::Mover> movers;
  metaroom::remember_mover(movers, m, 0.1, 2);
  metaroom::remember_mover(movers, m, 0.1, 2);
  EXPECT_EQ(movers.size(), 1u);
  metaroom::remember_mover(movers, taller, 0.1, 2);
  metaroom::remember_mover(movers, wider, 0.1, 2);
  ASSERT_EQ(movers.size(), 2u);
  EXPECT_EQ(movers[0].z_max, taller.z_max);
  EXPECT_EQ(movers[1].extent, wider.extent);
}

TEST(SlidingWindow, RejectsBadParameters) {
  metaroom::SlidingWindowParams p;
  p.window = 0;
  EXPECT_FALSE(metaroom::analyse_sliding_window({}, floor_patch(), {}, {}, p).ok);
  p = {};
  p.min_fraction = 0;
  const auto r = metaroom::analyse_sliding_window({}, floor_patch(), {}, {}, p);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("min_fraction"), std::string::npos);
  p = {};
  p.min_overlap = 1.5;
  const auto o = metaroom::analyse_sliding_window({}, floor_patch(), {}, {}, p);
  EXPECT_FALSE(o.ok);
  EXPECT_NE(o.failure.find("min_overlap"), std::string::npos);
  p = {};
  p.min_candidate_overlap = -0.1;
  const auto g = metaroom::analyse_sliding_window({}, floor_patch(), {}, {}, p);
  EXPECT_FALSE(g.ok);
  EXPECT_NE(g.failure.find("min_candidate_overlap"), std::string::npos);
}

}  // namespace

TEST(SlidingWindow, APartOfAMoverFitsInItOnlyWithinItsFootprintAndNotTallerOrWider) {
  // Rule 4b (mover_part_here): a chair seen standing at (0, 0), top 0.94 m, 0.7 m across; a
  // view of its seat and legs (top 0.5 m, 0.5 m across) is a part of it there and nowhere else.
  metaroom::Mover chair;
  chair.centroid = Eigen::Vector3f(0.f, 0.f, 0.45f);
  chair.z_max = 0.94f;
  chair.extent = 0.7f;
  metaroom::Mover seat;
  seat.centroid = Eigen::Vector3f(0.1f, 0.1f, 0.3f);
  seat.z_max = 0.5f;
  seat.extent = 0.5f;
  EXPECT_TRUE(metaroom::part_of_mover_here(seat, {chair}, 0.1));
  EXPECT_FALSE(metaroom::matches_mover(seat, chair, 0.1));  // rule 4 compares the tops
  metaroom::Mover away = seat;
  away.centroid.x() = 0.6f;  // beyond half the chair's extent + tolerance (0.45 m)
  EXPECT_FALSE(metaroom::part_of_mover_here(away, {chair}, 0.1));
  metaroom::Mover taller = seat;
  taller.z_max = 1.1f;
  EXPECT_FALSE(metaroom::part_of_mover_here(taller, {chair}, 0.1));
  metaroom::Mover wider = seat;
  wider.extent = 0.9f;
  EXPECT_FALSE(metaroom::part_of_mover_here(wider, {chair}, 0.1));
  EXPECT_FALSE(metaroom::part_of_mover_here(seat, {}, 0.1));
}

TEST(SlidingWindow, AMoverStandingWhereItMovedIsRefreshedAndOutlivesNewerEntriesInTheMemory) {
  // mover_refresh_standing: a bin (top 0.35 m, 0.4 m across) moved to (2, -0.75) at version 6;
  // three newer movers came since. Seen standing there again (a dynamic cluster of its shape,
  // narrower: a partial view), its entry becomes the newest, so the next new entry drops the
  // oldest other one, not the bin. Without the refresh the bin is the one dropped.
  auto mover = [](float x, float y, float top, float extent, std::uint64_t v) {
    metaroom::Mover m;
    m.centroid = Eigen::Vector3f(x, y, 0.5f * top);
    m.z_max = top;
    m.extent = extent;
    m.version = v;
    return m;
  };
  const metaroom::Mover bin = mover(2.f, -0.75f, 0.35f, 0.4f, 6);
  const std::vector<metaroom::Mover> memory{bin, mover(-1.f, 1.f, 0.94f, 0.7f, 7),
                                            mover(1.f, 2.f, 1.5f, 0.5f, 8),
                                            mover(-2.f, -2.f, 0.6f, 0.3f, 9)};
  const metaroom::Mover seen = mover(2.05f, -0.7f, 0.33f, 0.3f, 0);
  const metaroom::Mover newest = mover(0.f, -2.f, 0.8f, 0.5f, 11);
  auto has_bin = [&](const std::vector<metaroom::Mover>& ms) {
    return std::any_of(ms.begin(), ms.end(), [&](const metaroom::Mover& m) {
      return (m.centroid - bin.centroid).norm() < 1e-6f;
    });
  };
  std::vector<metaroom::Mover> refreshed = memory;
  ASSERT_TRUE(metaroom::refresh_standing_mover(refreshed, seen, 0.1, 10));
  ASSERT_EQ(refreshed.size(), memory.size());
  EXPECT_EQ(refreshed.back().version, 10u);
  EXPECT_FLOAT_EQ(refreshed.back().extent, 0.4f);  // the entry's shape is kept
  metaroom::remember_mover(refreshed, newest, 0.1, 4, true);
  EXPECT_TRUE(has_bin(refreshed));
  std::vector<metaroom::Mover> plain = memory;
  metaroom::remember_mover(plain, newest, 0.1, 4, true);
  EXPECT_FALSE(has_bin(plain));
  // Elsewhere, or of another shape, nothing is refreshed.
  std::vector<metaroom::Mover> other = memory;
  EXPECT_FALSE(
      metaroom::refresh_standing_mover(other, mover(0.5f, -0.75f, 0.33f, 0.3f, 0), 0.1, 10));
  EXPECT_FALSE(metaroom::refresh_standing_mover(other, mover(2.f, -0.75f, 0.9f, 0.3f, 0), 0.1, 10));
}

TEST(SlidingWindow, AChairsBackStandsOnTheFloorAndADesksRailDoesNot) {
  // The planes mover_from_small_planes remembers and rule 4b asks: a chair's back with its rear
  // legs reaches the floor (its lowest 1 % within mover_tolerance of it); a desk's rail at 0.3 m
  // does not.
  metaroom::RoomBounds bounds;
  bounds.floor_z = 0.0;
  PointCloud back;
  PointCloud rail;
  for (int i = 0; i <= 40; ++i)
    for (int k = 0; k <= 90; ++k) {
      back.xyz.push_back(Eigen::Vector3f(0.01f * static_cast<float>(i), 0.f,
                                         0.03f + 0.01f * static_cast<float>(k)));
      if (k < 5)
        rail.xyz.push_back(Eigen::Vector3f(0.015f * static_cast<float>(i), 0.f,
                                           0.30f + 0.01f * static_cast<float>(k)));
    }
  EXPECT_TRUE(metaroom::stands_on_floor(back, bounds, 0.1));
  EXPECT_FALSE(metaroom::stands_on_floor(rail, bounds, 0.1));
  bounds.floor_z = 0.25;  // the same rail over a floor 5 cm below it stands on it
  EXPECT_TRUE(metaroom::stands_on_floor(rail, bounds, 0.1));
  EXPECT_FALSE(metaroom::stands_on_floor(PointCloud{}, bounds, 0.1));
}
