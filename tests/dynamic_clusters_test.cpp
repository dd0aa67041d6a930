#include "core/dynamic_clusters.hpp"
#include "core/observation.hpp"
#include "core/oriented_box.hpp"
#include "core/pcl_adapters.hpp"
#include "core/pickup.hpp"
#include "core/voxel_grid.hpp"

#include "tests/scene_raycast.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <random>
#include <set>

namespace {

using metaroom::PointCloud;
using metaroom::test::Box;

/// The bounds of the tests' 4 x 12 x 2.5 m room {-2..2, -6..6, 0..2.5}, found from its walls.
metaroom::RoomBounds room_bounds_4x12() {
  metaroom::RoomBounds bounds;
  bounds.floor_z = 0.0;
  bounds.ceiling_z = 2.5;
  bounds.from_walls = true;
  bounds.walls = {{1, 0, 0, 2}, {-1, 0, 0, 2}, {0, 1, 0, 6}, {0, -1, 0, 6}};  // n.p + d = 0
  return bounds;
}

/// What a sensor at `origin` sees of the labelled points `pts`: those `occluder` (when given)
/// hides dropped (its own far faces included), the rest moved along their rays by the Kinect's
/// axial noise at their range, 15 frames averaged (sigma = 0.0019 r^2 / sqrt(15)).
PointCloud seen_with_axial_noise(const std::vector<Eigen::Vector3f>& pts,
                                 const std::vector<std::uint32_t>& labels,
                                 const Eigen::Vector3f& origin, const Box* occluder,
                                 std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> unit(0.f, 1.f);
  PointCloud c;
  c.sensor_origin = origin;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f ray = pts[i] - origin;
    const float r = ray.norm();
    if (occluder && metaroom::test::ray_hits(*occluder, origin, ray / r, r - 0.005f)) continue;
    const float sigma = 0.0019f * r * r / std::sqrt(15.f);
    c.xyz.push_back(pts[i] + ray / r * (sigma * unit(rng)));
    c.label.push_back(labels[i]);
  }
  return c;
}

TEST(OrientedBox, RecoversTheSidesOfARotatedCuboid) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const Eigen::Vector3f sides(0.8f, 0.4f, 0.1f);
  const Eigen::Matrix3f R = (Eigen::AngleAxisf(0.7f, Eigen::Vector3f::UnitZ()) *
                             Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitX()))
                                .toRotationMatrix();
  const Eigen::Vector3f t(1.f, -2.f, 0.5f);
  PointCloud c;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3f p(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f);
    p[i % 3] = (i % 2) ? -0.5f : 0.5f;  // on the surface
    c.xyz.push_back(R * p.cwiseProduct(sides) + t);
  }
  const auto box = metaroom::oriented_box(c);
  ASSERT_TRUE(box.valid);
  EXPECT_NEAR(box.sides[0], 0.8f, 0.01f);
  EXPECT_NEAR(box.sides[1], 0.4f, 0.01f);
  EXPECT_NEAR(box.sides[2], 0.1f, 0.01f);
  EXPECT_LT((box.centre - t).norm(), 0.01f);
  EXPECT_NEAR(std::abs(box.axes.col(0).dot(R.col(0))), 1.f, 1e-3f);
  EXPECT_NEAR(box.axes.determinant(), 1.f, 1e-4f);
  const auto a = metaroom::box_features(box.sides.cast<double>());
  EXPECT_NEAR(a[0], 0.8 * 0.4 * 0.1, 0.002);  // volume
  EXPECT_NEAR(a[1], 0.32, 0.01);              // largest face
  EXPECT_NEAR(a[4], 0.8, 0.01);               // longest side
  EXPECT_NEAR(a[7], 2.0, 0.06);               // a / b
  EXPECT_NEAR(a[8], 8.0, 0.8);                // a / c
  EXPECT_FALSE(metaroom::oriented_box(PointCloud{}).valid);
}

TEST(DynamicClusters, KeepsObjectsAndRejectsTinyFarAndPlanarClusters) {
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(0.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.015f);
  const Box chair{{0.8f, 0.8f, 0.f}, {1.2f, 1.2f, 0.9f}, 11};
  const Box far_box{{-0.2f, 4.6f, 0.f}, {0.2f, 5.0f, 0.8f}, 12};
  const Box poster{{1.94f, -1.f, 1.f}, {1.96f, -0.2f, 1.8f}, 13};  // thin: planar
  PointCloud obs = metaroom::test::observe(room, {chair, far_box, poster}, origin, 0.015f);
  for (int i = 0; i < 5; ++i) {  // a speck of 5 points in mid-air
    obs.xyz.emplace_back(-1.f + 0.01f * static_cast<float>(i), -1.f, 1.5f);
    obs.label.push_back(14);
  }
  const auto r = metaroom::extract_dynamic_clusters(
      obs, metaroom_cloud, metaroom::DifferenceParams{}, metaroom::DynamicClusterParams{});
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  const auto& c = r.clusters[0];
  for (std::size_t i = 0; i < c.points.size(); ++i) EXPECT_EQ(c.points.label[i], 11u);
  EXPECT_EQ(c.point_count, c.points.size());
  EXPECT_EQ(c.indices.size(), c.points.size());
  EXPECT_EQ(obs.xyz[c.indices[0]], c.points.xyz[0]);
  EXPECT_LT((c.centroid - Eigen::Vector3f(1.f, 1.f, 0.5f)).norm(), 0.25f);
  EXPECT_NEAR(c.box.sides[0], std::sqrt(0.4f * 0.4f + 0.9f * 0.9f), 0.35f);
  EXPECT_GE(r.too_far, 1u);
  EXPECT_GE(r.planar, 1u);
  EXPECT_GE(r.too_small, 1u);
}

TEST(DynamicClusters, KeepsAScreenInsideTheRoomButRejectsAPosterOnTheWall) {
  // Both are thin slabs (> 90 % on one plane); the poster lies 4 cm from the wall x = 2 m, the
  // screen stands 1 m inside the room at desk height.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(0.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box poster{{1.94f, -1.f, 1.f}, {1.96f, -0.2f, 1.6f}, 13};
  const Box screen{{0.98f, 0.6f, 0.75f}, {1.f, 1.1f, 1.1f}, 15};
  const PointCloud obs = metaroom::test::observe(room, {poster, screen}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  const auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, {}, &bounds);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  for (auto l : r.clusters[0].points.label) EXPECT_EQ(l, 15u);
  EXPECT_GT(r.clusters[0].planar_fraction, 0.9);
  EXPECT_EQ(r.planar, 1u);
  EXPECT_EQ(r.planar_kept, 1u);
  // Without the bounds (or with planar_keep_extent 0) both are rejected, as before.
  const auto plain = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, {});
  ASSERT_TRUE(plain.ok);
  EXPECT_TRUE(plain.clusters.empty());
  EXPECT_EQ(plain.planar, 2u);
}

TEST(DynamicClusters, KeepsABoxSeenFaceOnOnTheFloorWhereAMoverStoodButNotAPanelElsewhere) {
  // Two thin 0.4 x 0.4 m slabs standing on the floor, facing the sensor: a cardboard box seen
  // face-on where a box was seen standing before (a mover), and a panel 1.6 m away.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box box_face{{0.98f, 0.6f, 0.f}, {1.f, 1.f, 0.4f}, 15};
  const Box panel{{0.98f, -1.f, 0.f}, {1.f, -0.6f, 0.4f}, 16};
  const PointCloud obs = metaroom::test::observe(room, {box_face, panel}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::Mover box;
  box.centroid = {1.2f, 0.8f, 0.2f};
  box.z_max = 0.4f;
  box.extent = std::hypot(0.4f, 0.4f);
  box.seen_standing = true;
  const std::vector<metaroom::Mover> movers = {box};
  metaroom::DynamicClusterParams p;  // planar_mover_keep on
  p.planar_floor_keep = false;       // (with it every small upright patch may touch the floor)
  const auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds, &movers);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  for (auto l : r.clusters[0].points.label) EXPECT_EQ(l, 15u);
  EXPECT_EQ(r.planar, 1u);  // the panel: on the floor, where nothing stood
  EXPECT_EQ(r.planar_kept, 1u);
  // Without the movers (or with planar_mover_keep off) both touch the floor: slivers.
  const auto plain = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(plain.ok);
  EXPECT_TRUE(plain.clusters.empty());
  EXPECT_EQ(plain.planar, 2u);
  metaroom::DynamicClusterParams off = p;
  off.planar_mover_keep = false;
  EXPECT_TRUE(metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, off, &bounds, &movers)
                  .clusters.empty());
}

TEST(DynamicClusters, KeepsAChairSeenFromBehindOnTheFloorButNotAWidePanelOrOneOnTheWall) {
  // A chair seen from behind: its back (0.46 x 0.44 m, z 0.5-0.94) and its two rear legs in one
  // plane down to the floor, 0.94 m tall (office-week, seed 2: planar 0.99). A 1.2 m wide panel
  // on the floor and a panel against the wall x = 2 m are furniture faces / slivers.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const std::vector<Box> chair = {{{0.98f, 0.6f, 0.5f}, {1.f, 1.06f, 0.94f}, 15},
                                  {{0.98f, 0.6f, 0.f}, {1.f, 0.63f, 0.5f}, 15},
                                  {{0.98f, 1.03f, 0.f}, {1.f, 1.06f, 0.5f}, 15}};
  const Box wide{{0.98f, -2.4f, 0.f}, {1.f, -1.2f, 0.6f}, 16};
  const Box on_wall{{1.96f, -0.6f, 0.f}, {1.98f, -0.2f, 0.9f}, 17};
  std::vector<Box> boxes = chair;
  boxes.push_back(wide);
  boxes.push_back(on_wall);
  const PointCloud obs = metaroom::test::observe(room, boxes, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  const metaroom::DynamicClusterParams p;  // planar_floor_keep on, planar_keep_extent 1.05 m
  ASSERT_TRUE(p.planar_floor_keep);
  const auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  for (auto l : r.clusters[0].points.label) EXPECT_EQ(l, 15u);
  EXPECT_GT(r.clusters[0].planar_fraction, 0.9);
  EXPECT_GT(r.clusters[0].box.sides[0], 0.8f);  // taller than session 5's 0.8 m limit
  EXPECT_EQ(r.planar_kept, 1u);
  EXPECT_EQ(r.planar, 2u);
  // Without floor contact allowed the chair is a floor sliver too.
  metaroom::DynamicClusterParams off = p;
  off.planar_floor_keep = false;
  const auto plain = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, off, &bounds);
  ASSERT_TRUE(plain.ok);
  EXPECT_TRUE(plain.clusters.empty());
  EXPECT_EQ(plain.planar, 3u);
}

TEST(DynamicClusters, AHorizontalPatchOffTheFloorIsKeptForTheChangeEvidenceOnlyWithPlanarTops) {
  // A 3 cm slab 0.55 x 0.5 m at seat height (a chair's seat seen from above) is planar and
  // horizontal: a sliver by default; with planar_top_needs_free it is kept, marked for
  // update_metaroom's free-space test (with planar_top_in_arrival, for its arrival test). The
  // same slab on the floor stays a sliver.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box seat{{0.3f, 0.5f, 0.45f}, {0.85f, 1.0f, 0.48f}, 11};
  const Box on_floor{{0.3f, -1.5f, 0.f}, {0.85f, -1.0f, 0.03f}, 12};
  const PointCloud obs = metaroom::test::observe(room, {seat, on_floor}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.planar_top_in_arrival = false;  // on by default: judged alone below
  const auto off = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(off.ok) << off.failure;
  EXPECT_TRUE(off.clusters.empty());
  p.planar_top_needs_free = true;
  const auto on = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(on.ok) << on.failure;
  ASSERT_EQ(on.clusters.size(), 1u);
  EXPECT_TRUE(on.clusters[0].needs_free_before);
  EXPECT_TRUE(on.clusters[0].horizontal_top);
  EXPECT_GT(on.clusters[0].planar_fraction, 0.9);
  for (auto l : on.clusters[0].points.label) EXPECT_EQ(l, 11u);
  // planar_top_in_arrival alone keeps the same patch where it fits in an arrival (the caller's
  // arrived_top, rule 4c's test in update_metaroom), with no free-space test to follow; where it
  // fits in none it is a sliver, as without the key.
  p.planar_top_needs_free = false;
  p.planar_top_in_arrival = true;
  const auto arrival =
      metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds, nullptr, 0.1, 0.0,
                                         [](const PointCloud& top) { return top.size() > 100; });
  ASSERT_TRUE(arrival.ok) << arrival.failure;
  ASSERT_EQ(arrival.clusters.size(), 1u);
  EXPECT_TRUE(arrival.clusters[0].horizontal_top);
  EXPECT_FALSE(arrival.clusters[0].needs_free_before);
  for (auto l : arrival.clusters[0].points.label) EXPECT_EQ(l, 11u);
  const auto none =
      metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds, nullptr, 0.1, 0.0,
                                         [](const PointCloud&) { return false; });
  ASSERT_TRUE(none.ok) << none.failure;
  EXPECT_TRUE(none.clusters.empty());
}

TEST(DynamicClusters, ATopKeptForItsArrivalJoinsTheClusterBesideItAsAPieceAndStaysAloneElsewhere) {
  // planar_top_in_arrival keeps horizontal tops that fit in an arrival (here every top: the
  // caller's test says yes). A top 5 cm beside a box (its own 3 cm component, as a chair's seat
  // beside its back or a box's lid beside its sides) is a piece of that box: without the key it
  // was a refused sliver that join_pieces gave to the box, and so it is with the key (one object,
  // one cluster). A seat far from any cluster stays a cluster of its own.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box body{{0.5f, -0.2f, 0.f}, {0.9f, 0.2f, 0.5f}, 21};
  const Box lid{{0.95f, -0.2f, 0.45f}, {1.25f, 0.1f, 0.48f}, 23};
  const Box seat{{-0.5f, 2.0f, 0.45f}, {-0.2f, 2.3f, 0.48f}, 24};
  const PointCloud obs = metaroom::test::observe(room, {body, lid, seat}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.planar_top_in_arrival = true;
  p.objects_on_slivers = false;  // the tops alone
  const auto every_top = [](const PointCloud&) { return true; };
  const auto clusters_with = [&](std::uint32_t label, const metaroom::DynamicClustersResult& r) {
    std::vector<std::size_t> out;  // per cluster holding the label: its size
    for (const auto& c : r.clusters) {
      std::size_t n = 0;
      for (std::size_t i : c.indices) n += obs.label[i] == label;
      if (n) out.push_back(c.point_count);
    }
    return out;
  };
  auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds, nullptr, 0.1,
                                              0.0, every_top);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 3u);  // the body and the two tops, kept for their arrival
  auto plain = r;
  metaroom::join_pieces(r, obs, metaroom_cloud, p);
  ASSERT_EQ(r.clusters.size(), 2u);
  const auto lid_in = clusters_with(23, r), body_in = clusters_with(21, r);
  ASSERT_EQ(lid_in.size(), 1u);
  ASSERT_EQ(body_in.size(), 1u);
  EXPECT_EQ(lid_in[0], body_in[0]);  // the lid is in the body's cluster
  EXPECT_EQ(r.pieces_joined, 1u);
  EXPECT_EQ(clusters_with(24, r).size(), 1u);  // the seat alone
  // The pieces step without the key's part: the lid stays a cluster beside the body.
  p.planar_top_in_arrival = false;
  metaroom::join_pieces(plain, obs, metaroom_cloud, p);
  EXPECT_EQ(plain.clusters.size(), 3u);
}

TEST(DynamicClusters, AJacketLyingOnAChairSeatIsSplitOffWhereTheColourChangesNotTheShading) {
  // A red jacket (12) lying on a brown seat (11): one 3 cm component, so one cluster, which the
  // harness counts for the seat only. Each point's intensity is shaded by a random factor
  // 0.55-1.0 (the simulator's Lambertian range), which moves RGB by up to 90 levels within one
  // object but leaves the chromaticity; at 0.05 the cluster splits into the seat and the jacket,
  // each of one label, with every point kept. Off (0) it stays whole; a single-colour box next
  // to them is never split. (The split is a separate step: extract_dynamic_clusters never
  // splits.)
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box seat{{0.3f, 0.5f, 0.33f}, {0.8f, 1.0f, 0.45f}, 11};
  const Box jacket{{0.4f, 0.6f, 0.45f}, {0.7f, 0.9f, 0.55f}, 12};
  const Box box{{0.3f, -1.5f, 0.6f}, {0.6f, -1.2f, 0.9f}, 13};
  PointCloud obs = metaroom::test::observe(room, {seat, jacket, box}, origin, 0.01f);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> shade(0.55f, 1.f);
  const auto pack = [](float r, float g, float b) {
    return (static_cast<std::uint32_t>(r) << 16) | (static_cast<std::uint32_t>(g) << 8) |
           static_cast<std::uint32_t>(b);
  };
  obs.rgb.resize(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const float k = shade(rng);
    const std::uint32_t l = obs.label[i];
    obs.rgb[i] = l == 11   ? pack(170 * k, 130 * k, 90 * k)
                 : l == 12 ? pack(150 * k, 30 * k, 30 * k)
                 : l == 13 ? pack(60 * k, 140 * k, 70 * k)
                           : pack(230 * k, 230 * k, 225 * k);
  }
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.colour_split_history_share = 0.0;  // the colour split alone (no history here)
  auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 2u);  // seat + jacket, and the box
  const std::size_t before = r.clusters[0].point_count + r.clusters[1].point_count;
  auto whole = r;
  p.colour_split_distance = 0.0;  // off
  metaroom::split_by_colour(whole, p, origin);
  EXPECT_EQ(whole.clusters.size(), 2u);
  EXPECT_EQ(whole.colour_split, 0u);
  p.colour_split_distance = 0.05;
  metaroom::split_by_colour(r, p, origin);
  ASSERT_EQ(r.clusters.size(), 3u);
  EXPECT_EQ(r.colour_split, 1u);
  EXPECT_EQ(r.colour_parts, 2u);
  std::set<std::uint32_t> seen;
  std::size_t after = 0;
  for (const auto& c : r.clusters) {
    after += c.point_count;
    EXPECT_EQ(c.point_count, c.points.size());
    EXPECT_EQ(c.indices.size(), c.points.size());
    std::map<std::uint32_t, std::size_t> votes;
    for (auto l : c.points.label) ++votes[l];
    ASSERT_EQ(votes.size(), 1u);  // every part is one object
    seen.insert(votes.begin()->first);
    for (std::size_t i = 0; i < c.indices.size(); ++i)
      EXPECT_EQ(obs.label[c.indices[i]], c.points.label[i]);
  }
  EXPECT_EQ(seen, (std::set<std::uint32_t>{11, 12, 13}));
  EXPECT_EQ(after, before);  // no point dropped
}

TEST(DynamicClusters, AFloorPatchSplitOffABoxByItsColourIsASliverAndDropped) {
  // A green box with a strip of tape across its top, on a patch of floor the meta-room lacks:
  // one component (not planar: the box's faces), kept. Split by colour, the grey floor patch
  // alone is a horizontal plane in the room's shell, static by definition: dropped. The tape
  // alone is a flat strip inside the room, no object: it stays with the box.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  PointCloud full = metaroom::test::observe(room, {}, origin, 0.01f);
  PointCloud metaroom_cloud;  // the floor around the box was never seen
  for (std::size_t i = 0; i < full.size(); ++i) {
    const Eigen::Vector3f& q = full.xyz[i];
    if (!(q.z() < 0.005f && q.x() > 0.2f && q.x() < 0.8f && q.y() > 0.2f && q.y() < 0.8f))
      metaroom_cloud.push_from(full, i);
  }
  const Box box{{0.35f, 0.35f, 0.f}, {0.65f, 0.65f, 0.3f}, 13};
  PointCloud obs = metaroom::test::observe(room, {box}, origin, 0.01f);
  obs.rgb.resize(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i)
    obs.rgb[i] = obs.label[i] != 13 ? 0xB4B4AFu  // grey floor
                 : obs.xyz[i].z() > 0.295f && std::abs(obs.xyz[i].y() - 0.5f) < 0.03f
                     ? 0xC8B48Cu   // tape
                     : 0x3C8C46u;  // green box
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  const auto box_points =
      std::count(r.clusters[0].points.label.begin(), r.clusters[0].points.label.end(), 13u);
  ASSERT_LT(box_points, static_cast<std::ptrdiff_t>(r.clusters[0].points.size()));  // and floor
  p.colour_split_distance = 0.05;
  metaroom::split_by_colour(r, p, origin, &bounds);
  EXPECT_EQ(r.colour_split, 1u);
  EXPECT_EQ(r.colour_parts_planar, 1u);
  ASSERT_EQ(r.clusters.size(), 1u);
  EXPECT_EQ(static_cast<std::ptrdiff_t>(r.clusters[0].point_count), box_points);  // tape too
  for (auto l : r.clusters[0].points.label) EXPECT_EQ(l, 13u);
}

TEST(DynamicClusters, ACupsPartHiddenNearTheDeskByTheRangeScaledThresholdCountsForTheSizeGate) {
  // A 6 x 6 x 8 cm cup on a desk 3.2 m from the sensor: the range-scaled threshold (0.002 r^2,
  // 2.1 cm there) hides its lowest rows, which lie within that of the desk top, so the
  // difference holds only part of it. With the gate set just above that part, the cup is too
  // small; with gate_near_distance 1 cm the rows between 1 and 2.1 cm above the desk count and
  // it is kept, its cluster unchanged (the difference's points only). The desk around it does
  // not count: with the gate above all the cup's visible points it stays too small.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(0.f, -3.5f, 1.2f);
  const Box desk{{-0.4f, -0.4f, 0.f}, {0.4f, 0.4f, 0.72f}, 20};
  const Box cup{{-0.03f, -0.3f, 0.72f}, {0.03f, -0.24f, 0.80f}, 21};
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {desk}, origin, 0.01f);
  const PointCloud obs = metaroom::test::observe(room, {desk, cup}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.protruding_gate_fraction = 0.0;  // the near-surface gate alone (the cup stands off the desk)
  p.min_points = 1;
  const auto all = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(all.ok) << all.failure;
  ASSERT_EQ(all.clusters.size(), 1u);
  for (auto l : all.clusters[0].points.label) ASSERT_EQ(l, 21u);
  const std::size_t cup_in_diff = all.clusters[0].point_count;
  const auto cup_visible =
      static_cast<std::size_t>(std::count(obs.label.begin(), obs.label.end(), 21u));
  ASSERT_GT(cup_in_diff, 0u);
  ASSERT_LT(cup_in_diff + 3, cup_visible);  // its lowest rows are hidden
  p.min_points = static_cast<int>(cup_in_diff) + 3;
  const auto off = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(off.ok) << off.failure;
  EXPECT_TRUE(off.clusters.empty());
  p.gate_near_distance = 0.01;
  const auto on = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(on.ok) << on.failure;
  ASSERT_EQ(on.clusters.size(), 1u);
  EXPECT_EQ(on.near_gated, 1u);
  EXPECT_EQ(on.clusters[0].point_count, cup_in_diff);
  for (auto l : on.clusters[0].points.label) EXPECT_EQ(l, 21u);
  p.min_points = static_cast<int>(cup_visible) + 1;
  const auto above = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(above.ok) << above.failure;
  EXPECT_TRUE(above.clusters.empty());
}

TEST(DynamicClusters, ACupStandingOffTheDeskPassesAFractionOfTheGateButASliverOfAFaceDoesNot) {
  // The cup of the test above, and a 6 x 8 cm face (a cupboard's, 22) that the meta-room holds
  // and the observation sees 2.5 cm nearer (a face re-seen a little off: past the 2.1 cm
  // range-scaled threshold, so in the difference, and a small upright patch inside the room,
  // so kept by the planar test). With the gate above both, neither passes; with
  // protruding_gate_fraction the cup, most of whose points stand more than 3 cm off the
  // meta-room, needs only that fraction of the gate and is kept (for the update to confirm by
  // an earlier view's free space there); the face, within 3 cm of the meta-room's face, keeps
  // the full gate.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(0.f, -3.5f, 1.2f);
  const Box desk{{-0.4f, -0.4f, 0.f}, {0.4f, 0.4f, 0.72f}, 20};
  const Box cup{{-0.03f, -0.3f, 0.72f}, {0.03f, -0.24f, 0.80f}, 21};
  const Box face_before{{0.8f, -0.2f, 0.9f}, {0.86f, 0.2f, 0.98f}, 22};
  Box face_now = face_before;
  face_now.lo.y() -= 0.025f;
  face_now.hi.y() -= 0.025f;
  const PointCloud metaroom_cloud =
      metaroom::test::observe(room, {desk, face_before}, origin, 0.01f);
  const PointCloud obs = metaroom::test::observe(room, {desk, cup, face_now}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.protruding_gate_fraction = 0.0;  // off first
  p.min_points = 1;
  const auto all = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(all.ok) << all.failure;
  ASSERT_EQ(all.clusters.size(), 2u);  // both kept without a gate
  std::map<std::uint32_t, std::size_t> size;
  for (const auto& c : all.clusters) {
    std::set<std::uint32_t> labels(c.points.label.begin(), c.points.label.end());
    ASSERT_EQ(labels.size(), 1u);
    size[*labels.begin()] = c.point_count;
  }
  ASSERT_EQ(size.count(21u) + size.count(22u), 2u);
  p.min_points = static_cast<int>(std::max(size[21u], size[22u])) + 1;
  const auto gated = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(gated.ok) << gated.failure;
  EXPECT_TRUE(gated.clusters.empty());
  p.protruding_gate_fraction =
      static_cast<double>(std::min(size[21u], size[22u])) / static_cast<double>(p.min_points);
  const auto on = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(on.ok) << on.failure;
  ASSERT_EQ(on.clusters.size(), 1u);
  EXPECT_EQ(on.protruding_gated, 1u);
  EXPECT_EQ(on.clusters[0].point_count, size[21u]);
  // Half an object's samples: kept by the update only where an earlier view saw free space.
  EXPECT_TRUE(on.clusters[0].needs_free_before);
  for (const auto& c : all.clusters) EXPECT_FALSE(c.needs_free_before);
  for (auto l : on.clusters[0].points.label) EXPECT_EQ(l, 21u);
}

TEST(DynamicClusters, ACupOnADeskTopSliverIsKeptApartFromTheSliverWithObjectsOnSlivers) {
  // The meta-room holds the desk top 3 cm lower than the observation sees it (past the 1.9 cm
  // range-scaled threshold: the whole top is in the difference), and a 6 x 6 x 8 cm cup stands
  // on it: one component, over 90 % on the top's plane, so a horizontal sliver, dropped with
  // the cup. With objects_on_slivers the component's points off that plane are the cup's
  // (its rows more than 2 cm above the top), kept as a cluster of their own; the sliver stays
  // dropped.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(0.f, -3.5f, 1.2f);
  const Box desk_before{{-0.4f, -0.4f, 0.f}, {0.4f, 0.4f, 0.69f}, 20};
  const Box desk{{-0.4f, -0.4f, 0.f}, {0.4f, 0.4f, 0.72f}, 20};
  const Box cup{{-0.03f, -0.3f, 0.72f}, {0.03f, -0.24f, 0.80f}, 21};
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {desk_before}, origin, 0.01f);
  const PointCloud obs = metaroom::test::observe(room, {desk, cup}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.min_points = 30;
  p.objects_on_slivers = false;
  const auto off = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(off.ok) << off.failure;
  EXPECT_TRUE(off.clusters.empty());
  EXPECT_EQ(off.planar, 1u);
  p.objects_on_slivers = true;
  const auto on = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(on.ok) << on.failure;
  EXPECT_EQ(on.planar, 1u);
  EXPECT_EQ(on.sliver_objects, 1u);
  ASSERT_EQ(on.clusters.size(), 1u);
  const auto& c = on.clusters[0];
  EXPECT_GE(c.point_count, 30u);
  EXPECT_EQ(c.indices.size(), c.point_count);
  for (std::size_t i = 0; i < c.indices.size(); ++i) {
    EXPECT_EQ(c.points.label[i], 21u);
    EXPECT_EQ(obs.label[c.indices[i]], 21u);
  }
}

TEST(DynamicClusters, BeyondTheFullDensityRangeTheSizeGateFallsWithTheSquareOfTheRange) {
  // Blobs of 36 points (3 x 3 x 4 at 2.5 cm: one cluster, not planar) in mid-air at 1.5 m and
  // 3.6 m, and one of 18 points at 3.6 m; the meta-room is a patch of floor far from them.
  // min_points 50: at a full-density range of 2.9 m (320 px) the gate at 3.6 m is
  // ceil(50 (2.9 / 3.6)^2) = 33, so the far 36-point blob is kept, the 18-point one and the near
  // blob (gate 50) are not.
  const Eigen::Vector3f origin(0.f, 0.f, 1.f);
  auto blob = [](PointCloud& c, const Eigen::Vector3f& at, int layers, std::uint32_t label) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < layers; ++k) {
          c.xyz.push_back(at + 0.025f * Eigen::Vector3f(static_cast<float>(i),
                                                        static_cast<float>(j),
                                                        static_cast<float>(k)));
          c.label.push_back(label);
        }
  };
  PointCloud obs;
  obs.sensor_origin = origin;
  blob(obs, origin + Eigen::Vector3f(1.5f, 0.f, 0.f), 4, 1);
  blob(obs, origin + Eigen::Vector3f(0.f, 3.6f, 0.f), 4, 2);
  blob(obs, origin + Eigen::Vector3f(0.f, -3.6f, 0.f), 2, 3);
  PointCloud metaroom_cloud;
  for (int i = 0; i < 20; ++i) metaroom_cloud.xyz.emplace_back(-3.f + 0.01f * i, 0.f, 0.f);
  auto kept_labels = [&](double full_density_range, bool on = true) {
    metaroom::DynamicClusterParams p;
    p.protruding_gate_fraction = 0.0;  // the gate alone (these blobs stand off the meta-room)
    p.range_scaled_min_points = on;
    const auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, nullptr, nullptr,
                                                      0.1, full_density_range);
    EXPECT_TRUE(r.ok) << r.failure;
    std::vector<std::uint32_t> out;
    for (const auto& c : r.clusters) out.push_back(c.points.label.front());
    return std::make_pair(out, r.too_small);
  };
  const auto [scaled, scaled_small] = kept_labels(2.9);
  EXPECT_EQ(scaled, std::vector<std::uint32_t>{2u});
  EXPECT_EQ(scaled_small, 2u);
  const auto [plain, plain_small] = kept_labels(0.0);  // unknown camera: min_points everywhere
  EXPECT_TRUE(plain.empty());
  EXPECT_EQ(plain_small, 3u);
  EXPECT_TRUE(kept_labels(2.9, false).first.empty());  // the rule off: likewise
  // The far blob's centroid is 3.63 m away: it is kept up to a full-density range of
  // 3.63 sqrt(36 / 50) = 3.08 m (gate 35 at 3.0 m, 37 at 3.1 m).
  EXPECT_EQ(kept_labels(3.0).first, std::vector<std::uint32_t>{2u});
  EXPECT_TRUE(kept_labels(3.1).first.empty());
}

TEST(DynamicClusters, TheFullDensityRangeIsTheVoxelLeafOverTheCamerasPixelPitch) {
  // The simulator's Kinect model, 58 x 45 deg: fx 288.6 / fy 289.7 at 320 x 240, twice that at
  // 640 x 480. Its samples are 1 cm apart (the voxel leaf) at 2.89 m and 5.78 m.
  const double pitch320 = 1.0 / std::sqrt(288.6476 * 289.7056);
  const double pitch640 = 1.0 / std::sqrt(577.2953 * 579.4113);
  EXPECT_NEAR(metaroom::full_density_range(pitch320, 0.01), 2.892, 0.001);
  EXPECT_NEAR(metaroom::full_density_range(pitch640, 0.01), 5.783, 0.001);
  EXPECT_NEAR(metaroom::full_density_range(pitch640, 0.02), 11.566, 0.002);
  EXPECT_EQ(metaroom::full_density_range(0.0, 0.01), 0.0);  // a cloud without a camera
  EXPECT_EQ(metaroom::full_density_range(pitch320, 0.0), 0.0);
}

TEST(DynamicClusters, RejectsBadParameters) {
  PointCloud a;
  a.xyz = {{1, 0, 0}};
  metaroom::DynamicClusterParams p;
  p.max_planar_fraction = 0;
  EXPECT_FALSE(metaroom::extract_dynamic_clusters(a, a, {}, p).ok);
  p = {};
  EXPECT_FALSE(metaroom::extract_dynamic_clusters(a, a, {}, p, nullptr, nullptr, 0.1, -1.0).ok);
  p = {};
  p.tolerance = -1;
  const auto r = metaroom::extract_dynamic_clusters(a, PointCloud{}, {}, p);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("tolerance"), std::string::npos);
}

// Real data: one Kinect frame of five people standing in a hall (camera frame, y down), each
// point with its own colour when `with_rgb`. Floor: RANSAC plane whose normal is within 15
// degrees of the camera's y axis (the largest such plane); its inliers (3 cm) play the
// meta-room, so observation (-) meta-room is the scene without the floor, exactly what the stage
// sees in the product. `up`: the floor plane, normal pointing up.
struct FivePeopleFrame {
  PointCloud cloud, floor;
  Eigen::Vector4f up = Eigen::Vector4f::Zero();
};

void load_five_people(bool with_rgb, FivePeopleFrame& f) {
  pcl::PointCloud<pcl::PointXYZRGBA> raw;
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(METAROOM_REAL_DATA_DIR) + "/five_people.pcd", raw), 0);
  ASSERT_EQ(raw.width, 640u);
  ASSERT_EQ(raw.height, 480u);
  // Kinect "flying pixels": at a depth edge the sensor returns points in mid-air between the
  // front and the back surface, which bridge a person to whoever stands behind. Drop returns
  // whose depth differs from a 4-neighbour by more than `jump` (both sides of every edge).
  const float jump = 0.03f;
  PointCloud cloud;
  for (int v = 1; v + 1 < 480; ++v)
    for (int u = 1; u + 1 < 640; ++u) {
      const auto& p = raw.at(u, v);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      bool edge = false;
      for (const auto& [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const float z = raw.at(u + du, v + dv).z;
        if (!std::isfinite(z) || std::abs(z - p.z) > jump) edge = true;
      }
      if (edge) continue;
      cloud.xyz.emplace_back(p.x, p.y, p.z);
      if (with_rgb)
        cloud.rgb.push_back((std::uint32_t{p.r} << 16) | (std::uint32_t{p.g} << 8) | p.b);
    }
  cloud.sensor_origin = Eigen::Vector3f::Zero();
  ASSERT_GT(cloud.size(), 100000u);
  // As the product prepares every observation: 1 cm voxel grid, statistical outlier removal.
  f.cloud = metaroom::remove_statistical_outliers(metaroom::voxel_downsample(cloud, 0.01), 30, 1.0);
  ASSERT_EQ(f.cloud.has_rgb(), with_rgb);

  auto pc = metaroom::to_pcl_xyz(f.cloud);
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(Eigen::Vector3f::UnitY());
  seg.setEpsAngle(15.0 * M_PI / 180.0);
  seg.setDistanceThreshold(0.03);
  seg.setMaxIterations(500);
  seg.setInputCloud(pc);
  pcl::PointIndices floor;
  pcl::ModelCoefficients plane;
  seg.segment(floor, plane);
  ASSERT_GT(floor.indices.size(), 5000u);
  Eigen::Vector4f n(plane.values[0], plane.values[1], plane.values[2], plane.values[3]);
  if (n[1] > 0) n = -n;  // normal pointing up (-y in the camera frame)
  f.up = n / n.head<3>().norm();
  std::vector<std::size_t> floor_idx(floor.indices.begin(), floor.indices.end());
  f.floor = metaroom::select(f.cloud, floor_idx);
}

// The hall is larger than a room: people stand up to ~6 m away.
metaroom::DynamicClusterParams five_people_params() {
  metaroom::DynamicClusterParams params;
  params.max_range = 8.0;
  return params;
}

// Clusters standing on the floor with a person's height: the head 1.4-2.1 m above it and the
// lowest point near it (the nearest person's feet are below the camera's field of view: 0.3 m
// allows for that).
int person_sized_clusters(const metaroom::DynamicClustersResult& r, const Eigen::Vector4f& up) {
  int people = 0;
  for (const auto& c : r.clusters) {
    float lo = 1e9f, hi = -1e9f;
    for (const auto& p : c.points.xyz) {
      const float h = up.head<3>().dot(p) + up[3];
      lo = std::min(lo, h);
      hi = std::max(hi, h);
    }
    const bool person_sized = hi > 1.4f && hi < 2.1f && c.box.sides[1] < 1.0f;
    const bool on_floor = lo < 0.3f;
    std::printf(
        "cluster %zu points, centroid %.2f %.2f %.2f, height %.2f..%.2f, sides %.2f %.2f %.2f%s\n",
        c.point_count, c.centroid.x(), c.centroid.y(), c.centroid.z(), lo, hi, c.box.sides[0],
        c.box.sides[1], c.box.sides[2], person_sized && on_floor ? "  <- person" : "");
    if (person_sized && on_floor) ++people;
  }
  return people;
}

TEST(DynamicClusters, FindsFivePeopleStandingOnTheFloorInARealKinectFrame) {
  FivePeopleFrame f;
  ASSERT_NO_FATAL_FAILURE(load_five_people(false, f));
  const auto r = metaroom::extract_dynamic_clusters(f.cloud, f.floor, metaroom::DifferenceParams{},
                                                    five_people_params());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.clusters.size(), 5u);
  EXPECT_EQ(person_sized_clusters(r, f.up), 5);
}

// The colour split alone (colour_split_history_share 0) cuts real clothes apart: at 0.05 this
// frame's five people come apart into 43 clusters (heads, shirts, trousers). With the points' own
// colours and the update's report step, the defaults (the split with the history rule, and a
// single frame has no history) keep each person whole.
TEST(DynamicClusters, TheDefaultsKeepFiveRealPeopleWholeWithTheirColours) {
  FivePeopleFrame f;
  ASSERT_NO_FATAL_FAILURE(load_five_people(true, f));
  const auto params = five_people_params();
  auto r =
      metaroom::extract_dynamic_clusters(f.cloud, f.floor, metaroom::DifferenceParams{}, params);
  ASSERT_TRUE(r.ok) << r.failure;
  metaroom::split_by_colour(r, params, f.cloud.sensor_origin);
  EXPECT_EQ(r.colour_split, 0u);
  EXPECT_EQ(r.clusters.size(), 5u);
  EXPECT_EQ(person_sized_clusters(r, f.up), 5);
}

// A wall-and-floor corner 4 m away sampled twice with the sensor's axial noise (sigma = 0.0019
// r^2 / sqrt(15), along the ray), and a box standing in front of it in the second sampling: the
// plain 1 cm difference keeps thousands of noise points; with the range-scaled threshold they
// are not different, and the box is the one cluster left.
TEST(DynamicClusters, NoisyFarWallsAreNotDynamicButAnObjectInFrontOfThemIs) {
  const Eigen::Vector3f origin(0.f, 0.f, 1.6f);
  // Sampled as a 320 x 240 sweep samples a surface 4 m away (1.2 cm), the second time on a grid
  // shifted by half a step (another heading of the pan-tilt unit).
  const float step = 0.012f;
  auto corner = [&](std::uint32_t seed, bool with_box) {
    const float shift = with_box ? 0.5f * step : 0.f;
    std::vector<Eigen::Vector3f> pts;
    std::vector<std::uint32_t> labels;
    for (float y = -1.5f + shift; y <= 1.5f; y += step) {
      for (float z = shift; z <= 2.5f; z += step) pts.emplace_back(4.f, y, z), labels.push_back(1);
      for (float x = 3.f + shift; x < 4.f; x += step)
        pts.emplace_back(x, y, 0.f), labels.push_back(2);
    }
    const Box box{{3.3f, -0.2f, 0.f}, {3.7f, 0.2f, 1.f}, 5};
    if (with_box) metaroom::test::sample_box(box, step, pts, labels);
    return seen_with_axial_noise(pts, labels, origin, with_box ? &box : nullptr, seed);
  };
  const PointCloud metaroom_cloud = corner(1, false);
  const PointCloud obs = corner(2, true);
  metaroom::DynamicClusterParams plain;
  plain.range_coefficient = 0.0;
  const auto noisy = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, plain);
  ASSERT_TRUE(noisy.ok) << noisy.failure;
  // The plain difference keeps thousands of noise points of the corner (here in small pieces;
  // on office-week they join into wall-sized clusters, BENCHMARKS.md issue 4).
  EXPECT_GT(noisy.difference_points, 5000u);

  const auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, {});
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  const auto& box = r.clusters[0];
  const auto box_points = std::count(box.points.label.begin(), box.points.label.end(), 5u);
  EXPECT_GT(static_cast<std::size_t>(box_points), box.points.size() * 95 / 100);
  EXPECT_LT(r.difference_points, noisy.difference_points / 3);
}

TEST(DynamicClusters, ABoxsFootWithinTheDifferenceDistanceOfTheFloorJoinsItWithEdgeGrowing) {
  // A 40 x 40 x 60 cm box on the floor 3.2-3.6 m from the sensor, the floor and the box sampled
  // at 1 cm with the Kinect's axial noise (15 frames averaged); the meta-room is the floor seen
  // before, sampled on a grid shifted by half a step. The range-scaled difference distance there
  // is 2.3-2.8 cm: the box's lowest centimetres lie within it of the floor and are no
  // difference. Ground truth: every observed box point (label 5) is the object, every floor
  // point (2) static.
  const Eigen::Vector3f origin(0.f, 0.f, 1.2f);
  const float step = 0.01f;
  const Box box{{3.2f, -0.2f, 0.f}, {3.6f, 0.2f, 0.6f}, 5};
  auto view = [&](std::uint32_t seed, bool with_box) {
    const float shift = with_box ? 0.f : 0.5f * step;
    std::vector<Eigen::Vector3f> pts;
    std::vector<std::uint32_t> labels;
    for (float x = 2.5f + shift; x < 4.5f; x += step)
      for (float y = -1.f + shift; y <= 1.f; y += step)
        pts.emplace_back(x, y, 0.f), labels.push_back(2);
    if (with_box) metaroom::test::sample_box(box, step, pts, labels);
    return seen_with_axial_noise(pts, labels, origin, with_box ? &box : nullptr, seed);
  };
  const PointCloud metaroom_cloud = view(1, false);
  const PointCloud obs = view(2, true);
  const auto box_points =
      static_cast<std::size_t>(std::count(obs.label.begin(), obs.label.end(), 5u));
  const auto in_clusters = [](const metaroom::DynamicClustersResult& r, std::uint32_t label) {
    std::size_t n = 0;
    for (const auto& c : r.clusters)
      n +=
          static_cast<std::size_t>(std::count(c.points.label.begin(), c.points.label.end(), label));
    return n;
  };
  metaroom::DynamicClusterParams p;
  p.edge_grow_distance = 0.0;
  auto r = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  // The box's points above its lowest row (which lies on the floor: either surface's) that the
  // clusters miss.
  const auto missed_above_floor = [&](const metaroom::DynamicClustersResult& res) {
    std::vector<char> in(obs.size(), 0);
    for (const auto& c : res.clusters)
      for (std::size_t i : c.indices) in[i] = 1;
    std::size_t n = 0;
    for (std::size_t i = 0; i < obs.size(); ++i)
      n += obs.label[i] == 5u && obs.xyz[i].z() > 0.008f && !in[i];
    return n;
  };
  const std::size_t before = in_clusters(r, 5), floor_before = in_clusters(r, 2);
  // Without the rule the foot is lost: a band of the box up to the difference distance.
  EXPECT_GT(missed_above_floor(r), 60u);
  metaroom::grow_into_edges(r, obs, metaroom_cloud, {}, p);  // off: nothing changes
  EXPECT_EQ(in_clusters(r, 5), before);
  EXPECT_EQ(r.edge_points, 0u);

  p.edge_grow_distance = 0.03;
  metaroom::grow_into_edges(r, obs, metaroom_cloud, {}, p);
  ASSERT_EQ(r.clusters.size(), 1u);
  const std::size_t after = in_clusters(r, 5), floor_after = in_clusters(r, 2);
  // The foot joins the box; the floor around it stays static (a few points at the seam).
  EXPECT_LE(missed_above_floor(r), 10u);
  EXPECT_GT(after, box_points * 98 / 100);
  EXPECT_LT(floor_after - floor_before, (after - before) / 8);
  EXPECT_EQ(r.edge_points, after + floor_after - before - floor_before);
  const auto& c = r.clusters[0];
  EXPECT_EQ(c.point_count, c.points.size());
  EXPECT_EQ(c.indices.size(), c.points.size());
  for (std::size_t i = 0; i < c.indices.size(); ++i)
    EXPECT_EQ(obs.xyz[c.indices[i]], c.points.xyz[i]);
}

TEST(DynamicClusters, AChairLegCutOffItsChairJoinsItButAWallSliverBesideABoxDoesNot) {
  // A 40 x 40 x 50 cm box (a chair's body, label 21) with a 2 x 2 x 40 cm leg (21) standing on
  // the floor 6 cm beside it, seen from (-1, 0, 1.2) at 1 cm: the leg is a strip of its own
  // component, refused as planar (office-week at 640: chair legs 4-6 cm from their chair's
  // cluster, 453 of seed 1's lost dynamic points). Beside a second box (22) at the wall x = 2,
  // a 20 x 20 cm panel 4 cm in front of the wall (a sliver of it re-seen off: static, label 2)
  // is refused as a wall sliver 5 cm from that box. Ground truth: the leg is the chair's, the
  // sliver static.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box body{{0.5f, -0.2f, 0.f}, {0.9f, 0.2f, 0.5f}, 21};
  const Box leg{{0.5f, 0.26f, 0.f}, {0.52f, 0.28f, 0.4f}, 21};
  const Box other{{1.5f, -1.2f, 0.f}, {1.9f, -0.8f, 0.6f}, 22};
  const Box sliver{{1.96f, -0.75f, 0.3f}, {1.97f, -0.55f, 0.5f}, 2};
  const PointCloud obs = metaroom::test::observe(room, {body, leg, other, sliver}, origin, 0.01f);
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  const auto count = [&](const metaroom::DynamicClustersResult& r, std::uint32_t label,
                         bool leg_only) {
    std::size_t n = 0;
    for (const auto& c : r.clusters)
      for (std::size_t i : c.indices)
        n += obs.label[i] == label && (!leg_only || obs.xyz[i].y() > 0.25f);
    return n;
  };
  std::size_t leg_points = 0;  // the leg's points above the floor's row
  for (std::size_t i = 0; i < obs.size(); ++i)
    leg_points += obs.label[i] == 21u && obs.xyz[i].y() > 0.25f && obs.xyz[i].z() > 0.005f;
  ASSERT_GT(leg_points, 150u);

  metaroom::DynamicClusterParams p;
  p.piece_join_distance = 0.0;  // off: the leg is lost
  auto off = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(off.ok) << off.failure;
  ASSERT_EQ(off.clusters.size(), 2u);
  EXPECT_TRUE(off.refused.empty());
  metaroom::join_pieces(off, obs, metaroom_cloud, p);
  EXPECT_EQ(count(off, 21, true), 0u);
  EXPECT_EQ(off.pieces_joined, 0u);

  p.piece_join_distance = 0.1;
  auto on = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(on.ok);
  ASSERT_EQ(on.clusters.size(), 2u);
  EXPECT_GE(on.refused.size(), 2u);  // the leg and the sliver at least
  const std::size_t body_points = count(on, 21, false);
  metaroom::join_pieces(on, obs, metaroom_cloud, p);
  ASSERT_EQ(on.clusters.size(), 2u);
  EXPECT_EQ(count(on, 21, true), leg_points);  // the whole leg, in the chair's cluster
  EXPECT_EQ(count(on, 21, false), body_points + leg_points);
  EXPECT_EQ(count(on, 2, false), 0u);  // the sliver lies along the wall: not joined
  EXPECT_EQ(on.pieces_joined, 1u);
  EXPECT_EQ(on.piece_points, leg_points);
  for (const auto& c : on.clusters) {
    EXPECT_EQ(c.point_count, c.indices.size());
    ASSERT_EQ(c.points.size(), c.indices.size());
    for (std::size_t i = 0; i < c.indices.size(); ++i)
      EXPECT_EQ(obs.xyz[c.indices[i]], c.points.xyz[i]);
  }

  // Without the along-a-surface test the sliver joins the box beside it.
  p.piece_surface_reach = 0.0;
  auto unguarded = metaroom::extract_dynamic_clusters(obs, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(unguarded.ok);
  metaroom::join_pieces(unguarded, obs, metaroom_cloud, p);
  EXPECT_GT(count(unguarded, 2, false), 300u);
}

TEST(DynamicClusters, ASmallObjectAmongPiecesLargerThanItTakesNoneOfThem) {
  // A 10 x 10 x 12 cm box (a cup-sized object, label 23) on the floor between two 2 x 2 x 15 cm
  // strips 5 cm either side (static: a desk's edge slivers, label 2; office-week seed 1 obs 14,
  // a cup with 75 desk points joined became a desk cluster). Each strip alone holds under half
  // the box's points, both together more: the box takes neither; with one strip it takes it.
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  const Eigen::Vector3f origin(-1.f, 0.f, 1.2f);
  const PointCloud metaroom_cloud = metaroom::test::observe(room, {}, origin, 0.01f);
  const Box cup{{0.5f, -0.05f, 0.f}, {0.6f, 0.05f, 0.12f}, 23};
  const Box left{{0.5f, -0.12f, 0.f}, {0.52f, -0.1f, 0.15f}, 2};
  const Box right{{0.5f, 0.1f, 0.f}, {0.52f, 0.12f, 0.15f}, 2};
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.piece_join_distance = 0.1;
  const auto static_in_clusters = [](const PointCloud& obs, const auto& r) {
    std::size_t n = 0;
    for (const auto& c : r.clusters)
      for (std::size_t i : c.indices) n += obs.label[i] == 2u;
    return n;
  };
  const PointCloud both = metaroom::test::observe(room, {cup, left, right}, origin, 0.01f);
  auto r = metaroom::extract_dynamic_clusters(both, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.clusters.size(), 1u);
  EXPECT_EQ(r.refused.size(), 2u);
  const std::size_t cup_points = r.clusters[0].point_count;
  metaroom::join_pieces(r, both, metaroom_cloud, p);
  EXPECT_EQ(r.clusters[0].point_count, cup_points);
  EXPECT_EQ(static_in_clusters(both, r), 0u);
  EXPECT_EQ(r.pieces_joined, 0u);

  const PointCloud one = metaroom::test::observe(room, {cup, left}, origin, 0.01f);
  auto r1 = metaroom::extract_dynamic_clusters(one, metaroom_cloud, {}, p, &bounds);
  ASSERT_TRUE(r1.ok);
  ASSERT_EQ(r1.clusters.size(), 1u);
  metaroom::join_pieces(r1, one, metaroom_cloud, p);
  EXPECT_EQ(r1.pieces_joined, 1u);
  EXPECT_GT(static_in_clusters(one, r1), 0u);
  EXPECT_LT(3 * static_in_clusters(one, r1), r1.clusters[0].point_count);
}

// colour_split_history_share: the scenes of the history tests in the 4 x 12 m room, seen from
// (-1, 0, 1.2) at 1 cm, each point's colour its label's shaded by a random Lambertian factor
// 0.55-1.0 (the room's walls grey).
PointCloud shaded_view(const std::vector<Box>& boxes,
                       const std::map<std::uint32_t, Eigen::Vector3f>& colour) {
  const Box room{{-2.f, -6.f, 0.f}, {2.f, 6.f, 2.5f}, 0};
  PointCloud c = metaroom::test::observe(room, boxes, Eigen::Vector3f(-1.f, 0.f, 1.2f), 0.01f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> shade(0.55f, 1.f);
  c.rgb.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto it = colour.find(c.label[i]);
    const Eigen::Vector3f rgb =
        shade(rng) * (it != colour.end() ? it->second : Eigen::Vector3f(230, 230, 225));
    c.rgb[i] = (static_cast<std::uint32_t>(rgb.x()) << 16) |
               (static_cast<std::uint32_t>(rgb.y()) << 8) | static_cast<std::uint32_t>(rgb.z());
  }
  return c;
}

// The report step of the update with the history rule on: the clusters of `now` against the
// empty room, split by colour and re-joined by what `before` (the window's earlier views) saw.
metaroom::DynamicClustersResult split_with_history(const PointCloud& now,
                                                   const std::vector<PointCloud>& before,
                                                   double history_share) {
  const PointCloud empty = shaded_view({}, {});
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  p.colour_split_distance = 0.05;
  p.colour_split_history_share = history_share;
  auto r = metaroom::extract_dynamic_clusters(now, empty, {}, p, &bounds);
  EXPECT_TRUE(r.ok) << r.failure;
  std::vector<metaroom::SphericalRangeImage> earlier;
  for (const PointCloud& b : before) {
    earlier.emplace_back(b.sensor_origin, 0.00873);
    earlier.back().insert(b);
  }
  const std::deque<PointCloud> views(before.begin(), before.end());
  const auto unexplained =
      metaroom::unexplained_views(views, views.size(), empty, r, {}, p, 0.00873, 0.02);
  metaroom::split_by_colour(r, p, now.sensor_origin, &bounds, &earlier, &unexplained);
  return r;
}

// Labels of each cluster, largest cluster first.
std::vector<std::set<std::uint32_t>> cluster_labels(const metaroom::DynamicClustersResult& r) {
  std::vector<std::set<std::uint32_t>> out;
  for (const auto& c : r.clusters) out.emplace_back(c.points.label.begin(), c.points.label.end());
  return out;
}

const Box kSeat{{0.3f, 0.5f, 0.33f}, {0.8f, 1.0f, 0.45f}, 11};
const Box kJacket{{0.4f, 0.6f, 0.45f}, {0.7f, 0.9f, 0.55f}, 12};
const std::map<std::uint32_t, Eigen::Vector3f> kChairAndJacket{{11, {170, 130, 90}},
                                                               {12, {150, 30, 30}}};

TEST(DynamicClusters, AJacketPutOnAChairThatStoodThereIsCutFromTheChairByItsHistory) {
  // The seat (11) stood there in the earlier view (the meta-room has not absorbed it yet); now a
  // jacket (12) lies on it: one cluster, two colours. The earlier view saw the seat's surface
  // where the seat is and the room (or the seat, 10 cm below) beyond the jacket: two parts of
  // different histories, cut apart.
  const PointCloud before = shaded_view({kSeat}, kChairAndJacket);
  const PointCloud now = shaded_view({kSeat, kJacket}, kChairAndJacket);
  const auto r = split_with_history(now, {before}, 0.7);
  EXPECT_EQ(r.colour_split, 1u);
  EXPECT_EQ(cluster_labels(r), (std::vector<std::set<std::uint32_t>>{{11}, {12}}));
  // Without the history rule the colour split alone cuts it too; with the rule and no earlier
  // view nothing is cut.
  EXPECT_EQ(split_with_history(now, {before}, 0.0).clusters.size(), 2u);
  EXPECT_EQ(split_with_history(now, {}, 0.7).clusters.size(), 1u);
}

TEST(DynamicClusters, AJacketAndTheChairItLiesOnArrivingTogetherStayOneCluster) {
  // The same chair and jacket, but the earlier view saw the room empty: both parts arrived
  // since, one history, re-joined (the colour split alone cuts them).
  const PointCloud before = shaded_view({}, kChairAndJacket);
  const PointCloud now = shaded_view({kSeat, kJacket}, kChairAndJacket);
  const auto r = split_with_history(now, {before}, 0.7);
  EXPECT_EQ(r.colour_split, 0u);
  EXPECT_EQ(cluster_labels(r), (std::vector<std::set<std::uint32_t>>{{11, 12}}));
  EXPECT_EQ(split_with_history(now, {before}, 0.0).clusters.size(), 2u);
}

TEST(DynamicClusters, APersonWalkingInStaysWholeThoughHeadShirtAndTrousersDiffer) {
  // Trousers (21), shirt (22) and head (23) of other colours, stacked: one component. The
  // earlier views saw the room empty there (and one of them saw nothing of it: a view turned
  // away), so every part arrived together and the person stays one cluster; the colour split
  // alone makes three.
  const Box trousers{{0.3f, 0.6f, 0.f}, {0.55f, 0.95f, 0.9f}, 21};
  const Box shirt{{0.28f, 0.57f, 0.9f}, {0.58f, 0.98f, 1.5f}, 22};
  const Box head{{0.29f, 0.68f, 1.5f}, {0.49f, 0.88f, 1.75f}, 23};
  const std::map<std::uint32_t, Eigen::Vector3f> colours{
      {21, {40, 50, 110}}, {22, {200, 40, 40}}, {23, {220, 170, 140}}};
  const PointCloud empty = shaded_view({}, colours);
  PointCloud away;  // no return where the person is
  away.sensor_origin = empty.sensor_origin;
  for (std::size_t i = 0; i < empty.size(); ++i)
    if (empty.xyz[i].x() < -1.f) away.push_from(empty, i);
  const PointCloud now = shaded_view({trousers, shirt, head}, colours);
  const auto r = split_with_history(now, {away, empty}, 0.7);
  EXPECT_EQ(r.colour_split, 0u);
  EXPECT_EQ(cluster_labels(r), (std::vector<std::set<std::uint32_t>>{{21, 22, 23}}));
  EXPECT_EQ(split_with_history(now, {away, empty}, 0.0).clusters.size(), 3u);
}

TEST(DynamicClusters, AnExplainedReturnIsPresenceOffTheRoomsShellButTheFloorIsNoEvidence) {
  // The earlier view saw a desk top the meta-room holds: where a part now lies on that top (a
  // sliver of the desk the difference kept, under a laptop), the return is evidence that the
  // desk was there with the furniture rule (room bounds given), none without it. A patch of the
  // floor the meta-room holds is never evidence (under a person's shoes).
  const Box desk{{-0.5f, -1.5f, 0.7f}, {0.5f, -0.9f, 0.75f}, 10};
  const PointCloud before = shaded_view({desk}, {});
  const PointCloud& metaroom_cloud = before;  // it holds the desk and the floor
  PointCloud top, floor;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const Eigen::Vector3f& q = before.xyz[i];
    if (before.label[i] == 10 && q.z() > 0.745f && q.x() > -0.3f && q.x() < 0.1f)
      top.push_from(before, i);
    if (before.label[i] == 0 && q.z() < 0.005f && q.x() > 0.2f && q.x() < 0.6f && q.y() > -0.3f &&
        q.y() < 0.3f)
      floor.push_from(before, i);
  }
  ASSERT_GT(top.size(), 500u);
  ASSERT_GT(floor.size(), 500u);
  metaroom::DynamicClustersResult parts;
  parts.ok = true;
  for (const PointCloud* c : {&top, &floor}) {
    metaroom::DynamicCluster dc;
    dc.points = *c;
    parts.clusters.push_back(dc);
  }
  std::vector<metaroom::SphericalRangeImage> earlier;
  earlier.emplace_back(before.sensor_origin, 0.00873);
  earlier.back().insert(before);
  const std::deque<PointCloud> views{before};
  const metaroom::RoomBounds bounds = room_bounds_4x12();
  metaroom::DynamicClusterParams p;
  const auto with = metaroom::unexplained_views(views, 1, metaroom_cloud, parts, {}, p, 0.00873,
                                                0.02, &bounds, 0.02);
  const auto without =
      metaroom::unexplained_views(views, 1, metaroom_cloud, parts, {}, p, 0.00873, 0.02);
  EXPECT_EQ(metaroom::history_of_part(top, earlier, with, 0.7, 0.02), std::vector<int>{1});
  EXPECT_EQ(metaroom::history_of_part(top, earlier, without, 0.7, 0.02), std::vector<int>{0});
  EXPECT_EQ(metaroom::history_of_part(floor, earlier, with, 0.7, 0.02), std::vector<int>{0});
}

// The history rule on the real Kinect frame: alone (no earlier view) nothing is cut; with an
// earlier view that saw the hall's floor empty where the five people now stand (the frame's
// own floor), every part of every person arrived together: five people, each whole.
TEST(DynamicClusters, FiveRealPeopleStayFiveWithTheHistorySplitOnWithAndWithoutAnEarlierView) {
  FivePeopleFrame f;
  ASSERT_NO_FATAL_FAILURE(load_five_people(true, f));
  auto params = five_people_params();
  params.colour_split_distance = 0.05;
  params.colour_split_history_share = 0.7;
  const auto fresh = [&] {
    auto r =
        metaroom::extract_dynamic_clusters(f.cloud, f.floor, metaroom::DifferenceParams{}, params);
    EXPECT_TRUE(r.ok) << r.failure;
    return r;
  };
  auto alone = fresh();
  metaroom::split_by_colour(alone, params, f.cloud.sensor_origin, nullptr, nullptr, nullptr);
  EXPECT_EQ(alone.clusters.size(), 5u);
  EXPECT_EQ(person_sized_clusters(alone, f.up), 5);
  std::vector<metaroom::SphericalRangeImage> earlier;
  earlier.emplace_back(f.cloud.sensor_origin, 0.00873);
  earlier.back().insert(f.floor);
  auto seen_empty = fresh();
  const auto unexplained =
      metaroom::unexplained_views({f.floor}, 1, f.floor, seen_empty, {}, params, 0.00873, 0.02);
  metaroom::split_by_colour(seen_empty, params, f.cloud.sensor_origin, nullptr, &earlier,
                            &unexplained);
  EXPECT_EQ(seen_empty.clusters.size(), 5u);
  EXPECT_EQ(person_sized_clusters(seen_empty, f.up), 5);
  params.colour_split_history_share = 0.0;  // the colour split alone
  auto cut = fresh();
  metaroom::split_by_colour(cut, params, f.cloud.sensor_origin, nullptr, &earlier, &unexplained);
  EXPECT_GT(cut.clusters.size(), 20u);
}

}  // namespace
