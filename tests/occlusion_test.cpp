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
