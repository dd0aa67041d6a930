#include "core/occlusion.hpp"
#include "core/clustering.hpp"
#include "core/difference.hpp"

#include "tests/scene_raycast.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace {

using metaroom::PointCloud;
using metaroom::test::Box;

const Eigen::Vector3f kOrigin(0.f, 0.f, 1.2f);
const Box kRoom{{-2.5f, -2.f, 0.f}, {3.f, 2.f, 2.5f}, 0};
constexpr float kStep = 0.015f;

struct Verdicts {
  metaroom::OcclusionResult occ;
  std::vector<std::vector<std::size_t>> c1, c2;
  PointCloud s1, s2;
};

/// The real pipeline up to the occlusion check: difference both ways, cluster, check.
Verdicts run(const PointCloud& mr, const PointCloud& room) {
  Verdicts v;
  metaroom::DifferenceParams dp;
  v.s1 = metaroom::difference_cloud(mr, room, dp);
  v.s2 = metaroom::difference_cloud(room, mr, dp);
  metaroom::ClusteringParams cp;
  cp.tolerance = 0.025;
  v.c1 = metaroom::cluster_euclidean(v.s1, cp).clusters;
  v.c2 = metaroom::cluster_euclidean(v.s2, cp).clusters;
  v.occ = metaroom::check_occlusions(v.s1, v.c1, v.s2, v.c2, room, room.sensor_origin,
                                     metaroom::OcclusionParams{});
  EXPECT_TRUE(v.occ.ok) << v.occ.failure;
  return v;
}

/// The label most points of a cluster carry.
std::uint32_t label_of(const PointCloud& c, const std::vector<std::size_t>& idx) {
  std::map<std::uint32_t, int> n;
  for (std::size_t i : idx) ++n[c.label[i]];
  return std::max_element(n.begin(), n.end(), [](auto& a, auto& b) { return a.second < b.second; })
      ->first;
}

TEST(Occlusion, RemovesWhatTheNewObservationSawThrough) {
  // A person (label 7) stood in front of the wall; now the wall behind is seen.
  const Box person{{1.2f, -0.2f, 0.f}, {1.5f, 0.2f, 1.7f}, 7};
  const PointCloud mr = metaroom::test::observe(kRoom, {person}, kOrigin, kStep);
  const PointCloud room = metaroom::test::observe(kRoom, {}, kOrigin, kStep);
  const Verdicts v = run(mr, room);
  ASSERT_FALSE(v.c1.empty());
  std::size_t person_removed = 0;
  for (std::size_t k = 0; k < v.c1.size(); ++k)
    if (label_of(v.s1, v.c1[k]) == 7 && v.occ.remove[k]) ++person_removed;
  EXPECT_GE(person_removed, 1u);
  EXPECT_EQ(v.occ.c1_removed, person_removed);  // nothing else was removed
  // The wall patch the person hid is added: it lay behind meta-room content.
  ASSERT_FALSE(v.c2.empty());
  for (std::size_t k = 0; k < v.c2.size(); ++k) {
    EXPECT_EQ(label_of(v.s2, v.c2[k]), 0u);
    EXPECT_TRUE(v.occ.add[k]) << "cluster " << k << " of " << v.c2[k].size() << " points";
  }
}

TEST(Occlusion, KeepsWhatIsHiddenBehindANewObjectAndDoesNotAddTheObject) {
  // The meta-room has a cabinet (3); now a person (7) stands in front of it, hiding all of it.
  const Box cabinet{{2.2f, -0.3f, 0.f}, {2.6f, 0.3f, 1.0f}, 3};
  const Box person{{1.0f, -0.4f, 0.f}, {1.2f, 0.4f, 1.8f}, 7};
  const PointCloud mr = metaroom::test::observe(kRoom, {cabinet}, kOrigin, kStep);
  const PointCloud room = metaroom::test::observe(kRoom, {cabinet, person}, kOrigin, kStep);
  const Verdicts v = run(mr, room);
  ASSERT_FALSE(v.c1.empty());
  EXPECT_EQ(v.occ.c1_removed, 0u);  // the hidden cabinet and wall stay
  ASSERT_FALSE(v.c2.empty());
  for (std::size_t k = 0; k < v.c2.size(); ++k)
    if (label_of(v.s2, v.c2[k]) == 7) {
      EXPECT_FALSE(v.occ.add[k]);  // in front, not behind
    }
  EXPECT_EQ(v.occ.c2_added, 0u);
}

TEST(Occlusion, KeepsWhatTheObservationCouldNotSee) {
  // Meta-room content in a direction with no return at all (nothing there to observe): kept.
  PointCloud mr;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) mr.xyz.emplace_back(-2.f, i * 0.01f, 1.f + j * 0.01f);
  mr.label.assign(mr.size(), 5);
  PointCloud room;  // only sees a wall in front, at +x
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) room.xyz.emplace_back(3.f, i * 0.01f - 0.25f, 1.f + j * 0.01f);
  room.label.assign(room.size(), 0);
  room.sensor_origin = kOrigin;
  const Verdicts v = run(mr, room);
  ASSERT_EQ(v.c1.size(), 1u);
  EXPECT_FALSE(v.occ.remove[0]);
  EXPECT_EQ(v.occ.c1_kept_undecidable, 1u);
  EXPECT_GT(v.occ.c1_bins[0].unobserved, 0u);
  // And the new wall has nothing of the meta-room in front of it: not added (undecidable).
  ASSERT_EQ(v.c2.size(), 1u);
  EXPECT_FALSE(v.occ.add[0]);
  EXPECT_EQ(v.occ.c2_kept_undecidable, 1u);
}

TEST(Occlusion, KeepsASurfaceSeenAgainWithinTheRangeMargin) {
  // A 2 cm misalignment of a wall puts it into S1, but the observation saw a surface at about
  // the same range: no evidence of free space, keep.
  PointCloud mr, room;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      mr.xyz.emplace_back(3.f, i * 0.01f - 0.3f, 0.9f + j * 0.01f);
      room.xyz.emplace_back(3.02f, i * 0.01f - 0.3f, 0.9f + j * 0.01f);
    }
  mr.label.assign(mr.size(), 0);
  room.label.assign(room.size(), 0);
  room.sensor_origin = kOrigin;
  const Verdicts v = run(mr, room);
  ASSERT_EQ(v.c1.size(), 1u);
  EXPECT_FALSE(v.occ.remove[0]);
  EXPECT_EQ(v.occ.c1_kept_present, 1u);
  EXPECT_GT(v.occ.c1_bins[0].present, 0u);
  EXPECT_EQ(v.occ.c1_bins[0].free_or_behind, 0u);
}

TEST(Occlusion, RemovesAClusterPartlyHiddenWhenTheVisiblePartIsSeenThrough) {
  // The person left; a low box (4) now hides their lower half. Occluded bins do not count,
  // the upper half is seen through: remove.
  const Box person{{1.4f, -0.2f, 0.f}, {1.6f, 0.2f, 1.7f}, 7};
  const Box low{{0.8f, -0.5f, 0.f}, {0.9f, 0.5f, 0.9f}, 4};
  const PointCloud mr = metaroom::test::observe(kRoom, {person, low}, kOrigin, kStep);
  const PointCloud room = metaroom::test::observe(kRoom, {low}, kOrigin, kStep);
  const Verdicts v = run(mr, room);
  bool person_removed = false;
  for (std::size_t k = 0; k < v.c1.size(); ++k)
    if (label_of(v.s1, v.c1[k]) == 7) person_removed = person_removed || v.occ.remove[k];
  EXPECT_TRUE(person_removed);
}

TEST(Occlusion, AddsSurfaceSeenWhereTheMetaRoomKnowsNothingButNotANewObjectInFrontOfAWall) {
  // The meta-room never saw the room's end beyond x = 2 m (label 0 there); now the observation
  // sees it, and a person (7) standing in front of the known wall at y = -2 m.
  const Box person{{-0.5f, -1.5f, 0.f}, {-0.2f, -1.2f, 1.7f}, 7};
  PointCloud full = metaroom::test::observe(kRoom, {}, kOrigin, kStep);
  PointCloud mr;
  for (std::size_t i = 0; i < full.size(); ++i)
    if (full.xyz[i].x() <= 2.f) mr.push_from(full, i);
  mr.sensor_origin = kOrigin;
  const PointCloud room = metaroom::test::observe(kRoom, {person}, kOrigin, kStep);
  metaroom::DifferenceParams dp;
  const PointCloud s1 = metaroom::difference_cloud(mr, room, dp);
  const PointCloud s2 = metaroom::difference_cloud(room, mr, dp);
  metaroom::ClusteringParams cp;
  cp.tolerance = 0.025;
  const auto c1 = metaroom::cluster_euclidean(s1, cp).clusters;
  const auto c2 = metaroom::cluster_euclidean(s2, cp).clusters;
  ASSERT_FALSE(c2.empty());
  metaroom::OcclusionParams on;
  on.unknown_fraction = 0.9;  // off by default (BENCHMARKS.md, session 3)
  const auto occ = metaroom::check_occlusions(s1, c1, s2, c2, room, room.sensor_origin, on, &mr);
  ASSERT_TRUE(occ.ok) << occ.failure;
  std::size_t unseen_pts = 0, unseen_added = 0, person_clusters = 0;
  for (std::size_t k = 0; k < c2.size(); ++k) {
    if (label_of(s2, c2[k]) == 7) {
      ++person_clusters;
      EXPECT_FALSE(occ.add[k]) << "the person stands in front of known wall";
      continue;
    }
    // Ground truth: every point of the room's end lies beyond x = 2 m.
    double mean_x = 0;
    for (std::size_t i : c2[k]) mean_x += s2.xyz[i].x();
    mean_x /= static_cast<double>(c2[k].size());
    if (mean_x > 2.0) {
      unseen_pts += c2[k].size();
      if (occ.add[k]) unseen_added += c2[k].size();
    }
  }
  EXPECT_EQ(person_clusters, 1u);
  ASSERT_GT(unseen_pts, 10000u);
  EXPECT_GT(unseen_added, unseen_pts * 95 / 100);
  EXPECT_GE(occ.c2_added_unknown, 1u);
  // With the rule off (the default) the same clusters are undecidable: kept out.
  const auto o2 = metaroom::check_occlusions(s1, c1, s2, c2, room, room.sensor_origin,
                                             metaroom::OcclusionParams{}, &mr);
  ASSERT_TRUE(o2.ok);
  EXPECT_EQ(o2.c2_added, 0u);
  EXPECT_EQ(o2.c2_added_unknown, 0u);
}

TEST(Occlusion, RejectsBadParametersAndIndices) {
  PointCloud a;
  a.xyz = {{1, 0, 0}};
  metaroom::OcclusionParams p;
  p.angular_bin = 0;
  EXPECT_FALSE(metaroom::check_occlusions(a, {{0}}, a, {}, a, kOrigin, p).ok);
  p = {};
  p.min_free_fraction = 1.5;
  EXPECT_FALSE(metaroom::check_occlusions(a, {{0}}, a, {}, a, kOrigin, p).ok);
  p = {};
  const auto r = metaroom::check_occlusions(a, {{3}}, a, {}, a, kOrigin, p);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("index"), std::string::npos);
  const Eigen::Vector3f nan_origin(std::nanf(""), 0.f, 0.f);
  EXPECT_FALSE(metaroom::check_occlusions(a, {{0}}, a, {}, a, nan_origin, p).ok);
}

}  // namespace
