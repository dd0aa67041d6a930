#include "core/observation.hpp"
#include "core/pcl_adapters.hpp"
#include "core/voxel_grid.hpp"
#include "synthetic_room.hpp"

#include <gtest/gtest.h>
#include <pcl/filters/statistical_outlier_removal.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>

namespace metaroom {
namespace {

using namespace metaroom::testing;

Intrinsics small_camera() {
  Intrinsics K;  // a 640x480 Kinect scaled down by 4: the same field of view
  K.width = 160;
  K.height = 120;
  K.fx = K.fy = 525.0 / 4.0;
  K.cx = 79.5;
  K.cy = 59.5;
  return K;
}

const Eigen::Vector3d kPosition(0.3, -0.2, 1.6);  // the paper's camera height

Sweep sweep_of(const RoomSpec& spec, std::uint32_t seed) {
  return render_sweep(spec, kPosition, 8, {-0.5, 0.0, 0.5}, small_camera(), 0.002, seed);
}

ObservationParams params() {
  ObservationParams p;
  p.max_range = 8.0;  // the synthetic room is 6.5 m long and the outside wall 2 m beyond
  return p;
}

double mean_surface_error(const RoomSpec& spec, const PointCloud& c) {
  double sum = 0.0;
  for (const auto& p : c.xyz) sum += surface_distance(spec, p.cast<double>());
  return sum / static_cast<double>(c.size());
}

Eigen::Isometry3d perturbation(std::mt19937& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * sigma_t;
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  T.linear() = Eigen::AngleAxisd(sigma_r * n(rng), axis).toRotationMatrix();
  return T;
}

TEST(Observation, MergesASweepOntoTheTrueSurfacesKeepingLabels) {
  RoomSpec spec;
  const Sweep sweep = sweep_of(spec, 1);
  const ObservationResult r = build_observation(sweep, params());
  ASSERT_TRUE(r.ok) << r.failure;
  ASSERT_EQ(r.frames.size(), sweep.frames.size());
  const PointCloud& c = r.observation.cloud;
  EXPECT_GT(c.size(), 20000u);
  EXPECT_EQ(r.merged_points, c.size() + r.outliers_removed);
  EXPECT_LT((c.sensor_origin.cast<double>() - kPosition).norm(), 1e-3);
  // The camera's pixel, for the dynamic clusters' range-scaled size gate.
  EXPECT_NEAR(r.observation.pixel_pitch, 4.0 / 525.0, 1e-12);
  // Exact poses: every point on a true surface within depth noise and voxel averaging.
  std::size_t far = 0;
  for (const auto& p : c.xyz) far += surface_distance(spec, p.cast<double>()) > 0.02;
  EXPECT_LT(static_cast<double>(far) / static_cast<double>(c.size()), 0.001);
  // Labels came through: structure, furniture and what is seen through the door.
  ASSERT_EQ(c.label.size(), c.size());
  std::set<std::uint32_t> labels(c.label.begin(), c.label.end());
  EXPECT_TRUE(labels.count(kStructure));
  EXPECT_TRUE(labels.count(kFurniture));
  EXPECT_TRUE(labels.count(kOutside));
  // One point per 1 cm voxel at most.
  EXPECT_EQ(count_voxels(c, 0.01), c.size());
  EXPECT_GT(r.seconds_total, 0.0);
}

TEST(Observation, GatedIcpRefinementOfPerturbedFramesDoesNotDegradeTheCloud) {
  RoomSpec spec;
  Sweep sweep = sweep_of(spec, 2);
  std::mt19937 rng(7);
  for (std::size_t f = 1; f < sweep.frames.size(); ++f) {
    sweep.frames[f].T_map_camera = perturbation(rng, 0.02, 0.01) * sweep.frames[f].T_map_camera;
  }
  ObservationParams no_icp = params();
  no_icp.icp_max_iterations = 0;
  const ObservationResult before = build_observation(sweep, no_icp);
  const ObservationResult after = build_observation(sweep, params());
  ASSERT_TRUE(before.ok && after.ok) << before.failure << after.failure;
  EXPECT_EQ(before.frames_refined, 0u);
  EXPECT_GT(after.frames_refined, sweep.frames.size() / 2);
  const double e_before = mean_surface_error(spec, before.observation.cloud);
  const double e_after = mean_surface_error(spec, after.observation.cloud);
  // Measured: the gated refinement does not (yet) reduce the error of 2 cm / 0.01 rad frame
  // perturbations on this low-overlap sweep (docs/observation.md); it must not make it worse.
  EXPECT_LT(e_after, 1.05 * e_before) << "before " << e_before << " after " << e_after;
  for (const auto& fr : after.frames) {
    if (fr.used_prior) continue;
    EXPECT_TRUE(fr.converged);
    EXPECT_LE(fr.correction_translation, params().icp_max_translation);
    EXPECT_LE(fr.correction_rotation, params().icp_max_rotation);
    EXPECT_LE(fr.fitness, params().icp_max_fitness);
  }
}

TEST(Observation, KeepsThePriorWhenTheIcpCorrectionIsImplausible) {
  RoomSpec spec;
  Sweep sweep = sweep_of(spec, 3);
  // Frame 1 is 0.4 m and 0.3 rad off: whatever ICP finds is beyond the plausible correction.
  Eigen::Isometry3d off = Eigen::Isometry3d::Identity();
  off.translation() = Eigen::Vector3d(0.4, 0.0, 0.0);
  off.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  sweep.frames[1].T_map_camera = off * sweep.frames[1].T_map_camera;
  const ObservationResult r = build_observation(sweep, params());
  ASSERT_TRUE(r.ok) << r.failure;
  const FrameRefinement& fr = r.frames[1];
  EXPECT_TRUE(fr.used_prior);
  EXPECT_FALSE(fr.note.empty());
  EXPECT_TRUE(fr.T_map_camera.isApprox(sweep.frames[1].T_map_camera));
}

TEST(Observation, ReportsBadSweepsClearly) {
  RoomSpec spec;
  EXPECT_NE(build_observation(Sweep{}, params()).failure.find("no frames"), std::string::npos);

  Sweep sweep = sweep_of(spec, 4);
  sweep.frames.resize(2);
  sweep.frames[0].T_map_camera.translation().x() = std::numeric_limits<double>::quiet_NaN();
  sweep.frames[1].cloud_camera.label.pop_back();
  ObservationResult r = build_observation(sweep, params());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("no usable frame"), std::string::npos) << r.failure;
  EXPECT_NE(r.failure.find("not finite"), std::string::npos) << r.failure;
  EXPECT_NE(r.failure.find("channel lengths"), std::string::npos) << r.failure;

  Sweep dark = sweep_of(spec, 5);
  dark.frames.resize(1);
  for (auto& p : dark.frames[0].cloud_camera.xyz) p.setConstant(std::nanf(""));
  r = build_observation(dark, params());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("no returns within range"), std::string::npos) << r.failure;

  ObservationParams bad = params();
  bad.min_range = 5.0;
  bad.max_range = 1.0;
  r = build_observation(sweep_of(spec, 6), bad);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find("invalid observation parameters"), std::string::npos);
}

TEST(Observation, AcceptsOnePreRegisteredCloudAndRemovesOutliers) {
  RoomSpec spec;
  PointCloud cloud = sample_room(spec, 3000.0, 0.002, 8);
  cloud.sensor_origin = kPosition.cast<float>();
  const std::size_t surface = voxel_downsample(cloud, 0.01).size();
  // Isolated specks in the air: what statistical outlier removal is for.
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> ux(-2.5f, 3.0f), uy(-2.0f, 2.0f), uz(0.3f, 2.5f);
  for (int i = 0; i < 300; ++i) {
    cloud.xyz.emplace_back(ux(rng), uy(rng), uz(rng));
    cloud.label.push_back(99);
  }
  ObservationParams p = params();
  const ObservationResult r = observation_from_cloud(cloud, 42, p);
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_EQ(r.observation.stamp_ns, 42);
  EXPECT_EQ(r.observation.cloud.sensor_origin, cloud.sensor_origin);
  EXPECT_EQ(r.observation.pixel_pitch, 0.0);  // no camera: the size gate is min_points
  std::size_t specks = 0;
  for (auto l : r.observation.cloud.label) specks += l == 99;
  EXPECT_LT(specks, 30u);  // at least 90 % of the specks removed
  EXPECT_GT(static_cast<double>(r.observation.cloud.size()), 0.9 * static_cast<double>(surface));
  // Range filter around the sensor origin.
  p.max_range = 2.0;
  const ObservationResult near = observation_from_cloud(cloud, 42, p);
  ASSERT_TRUE(near.ok);
  for (const auto& q : near.observation.cloud.xyz) {
    EXPECT_LE((q - cloud.sensor_origin).norm(), 2.0f + 1e-3f);
  }
  // Bad input.
  PointCloud bad = cloud;
  bad.sensor_origin.x() = std::nanf("");
  EXPECT_FALSE(observation_from_cloud(bad, 0, params()).ok);
  EXPECT_FALSE(observation_from_cloud(PointCloud{}, 0, params()).ok);
}

/// What pcl::StatisticalOutlierRemoval keeps (indices in input order).
std::vector<std::size_t> pcl_sor_kept(const PointCloud& c, int k, double stddev) {
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(to_pcl_xyz(c));
  sor.setMeanK(k);
  sor.setStddevMulThresh(stddev);
  pcl::Indices kept;
  sor.filter(kept);
  return {kept.begin(), kept.end()};
}

TEST(Observation, StatisticalOutlierRemovalKeepsExactlyWhatPclKeeps) {
  RoomSpec spec;
  // A voxelized room surface with specks in the air (the observation case), a sparse uniform
  // cloud (no cell holds k points: the grid's slow path), and tight clusters far apart with
  // duplicates (neighbours beyond many empty cells).
  PointCloud room = voxel_downsample(sample_room(spec, 4000.0, 0.002, 11), 0.01);
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> ux(-2.5f, 3.0f), uy(-2.0f, 2.0f), uz(0.3f, 2.5f);
  for (int i = 0; i < 500; ++i) room.xyz.emplace_back(ux(rng), uy(rng), uz(rng));
  room.label.clear();
  PointCloud sparse;
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  for (int i = 0; i < 3000; ++i) sparse.xyz.emplace_back(u(rng), u(rng), u(rng));
  PointCloud clusters;
  std::normal_distribution<float> g(0.0f, 0.02f);
  for (int c = 0; c < 20; ++c) {
    const Eigen::Vector3f centre(u(rng), u(rng), u(rng));
    const int m = 5 + 10 * c;
    for (int i = 0; i < m; ++i)
      clusters.xyz.push_back(centre + Eigen::Vector3f(g(rng), g(rng), g(rng)));
    clusters.xyz.push_back(clusters.xyz.back());  // a duplicate point
  }
  for (const auto& [cloud, k, stddev] : {std::tuple<const PointCloud&, int, double>{room, 30, 1.0},
                                         {room, 8, 0.5},
                                         {sparse, 30, 1.0},
                                         {clusters, 12, 1.0},
                                         {clusters, 50, 2.0}}) {
    std::size_t removed = 0;
    const PointCloud ours = remove_statistical_outliers(cloud, k, stddev, &removed);
    const std::vector<std::size_t> kept = pcl_sor_kept(cloud, k, stddev);
    ASSERT_EQ(ours.size(), kept.size()) << "k " << k << " of " << cloud.size();
    EXPECT_EQ(removed, cloud.size() - kept.size());
    for (std::size_t i = 0; i < kept.size(); ++i) {
      ASSERT_EQ(ours.xyz[i], cloud.xyz[kept[i]]) << "k " << k << " point " << i;
    }
    EXPECT_GT(removed, 0u);
  }
}

// Session 7 (conv), BENCHMARKS.md issue 4: plain SOR cut the far walls' returns out of every
// office-week observation (a different part each time, later re-added as shell holes).
TEST(Observation, RangeScaledOutlierRemovalKeepsTheFarWallsThatPlainSorThinsAndDropsSpecks) {
  RoomSpec spec;
  spec.furniture.clear();
  spec.door = false;
  const Intrinsics K = small_camera();
  const Sweep sweep = render_sweep(spec, kPosition, 8, {-0.5, 0.0, 0.5}, K, 0.002, 21);
  ObservationParams p = params();
  p.outlier_mean_k = 0;  // the voxelized merge, before any outlier removal
  const ObservationResult r = build_observation(sweep, p);
  ASSERT_TRUE(r.ok) << r.failure;
  PointCloud cloud = r.observation.cloud;
  const Eigen::Vector3f origin = cloud.sensor_origin;
  // Specks in the air, at least 0.5 m from every surface and within 4 m of the sensor.
  std::mt19937 rng(22);
  std::uniform_real_distribution<float> ux(-2.5f, 3.0f), uy(-2.0f, 2.0f), uz(0.3f, 2.5f);
  std::size_t specks = 0;
  while (specks < 100) {
    const Eigen::Vector3f q(ux(rng), uy(rng), uz(rng));
    if (surface_distance(spec, q.cast<double>()) < 0.5 || (q - origin).norm() > 4.0f) continue;
    cloud.xyz.push_back(q);
    cloud.label.push_back(99);
    if (cloud.has_rgb()) cloud.rgb.push_back(0);
    ++specks;
  }
  ASSERT_TRUE(cloud.consistent());
  const double pitch = 1.0 / std::sqrt(K.fx * K.fy);
  std::size_t removed = 0;
  const PointCloud scaled =
      remove_range_scaled_outliers(cloud, origin, pitch, p.voxel_leaf, 30, 1.0, &removed);
  const PointCloud plain = remove_statistical_outliers(cloud, 30, 1.0);
  EXPECT_EQ(removed, cloud.size() - scaled.size());
  // Far wall samples (on a true surface, beyond 3 m): the share each rule keeps.
  auto far_wall = [&](const PointCloud& c) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
      n += c.label[i] != 99 && (c.xyz[i] - origin).norm() > 3.0f &&
           surface_distance(spec, c.xyz[i].cast<double>()) < 0.02;
    return static_cast<double>(n);
  };
  const double far_all = far_wall(cloud);
  ASSERT_GT(far_all, 1000.0);
  EXPECT_GT(far_wall(scaled) / far_all, 0.999);
  EXPECT_LT(far_wall(plain) / far_all, 0.9);  // what plain SOR did to office-week's far walls
  // Every speck is still removed by the range-scaled rule.
  for (std::uint32_t l : scaled.label) EXPECT_NE(l, 99u);
}

TEST(Observation, BuildObservationWithRangeScaledOutliersIsTheRangeScaledRuleOnTheMergedCloud) {
  // outlier_range_scaled: build_observation applies remove_range_scaled_outliers to the merged
  // voxel grid, around the mean camera position, at the first frame's pixel pitch; plain SOR
  // otherwise. observation_from_cloud has no camera and keeps plain SOR.
  RoomSpec spec;
  const Intrinsics K = small_camera();
  const Sweep sweep = render_sweep(spec, kPosition, 8, {-0.5, 0.0, 0.5}, K, 0.002, 23);
  ObservationParams p = params();
  p.outlier_mean_k = 0;
  const ObservationResult merged = build_observation(sweep, p);
  ASSERT_TRUE(merged.ok) << merged.failure;
  p.outlier_mean_k = 30;
  p.outlier_range_scaled = true;
  const ObservationResult scaled = build_observation(sweep, p);
  ASSERT_TRUE(scaled.ok) << scaled.failure;
  const PointCloud expect =
      remove_range_scaled_outliers(merged.observation.cloud, merged.observation.cloud.sensor_origin,
                                   1.0 / std::sqrt(K.fx * K.fy), p.voxel_leaf, 30, 1.0);
  ASSERT_EQ(scaled.observation.cloud.size(), expect.size());
  EXPECT_EQ(scaled.observation.cloud.xyz, expect.xyz);
  EXPECT_EQ(scaled.outliers_removed, merged.observation.cloud.size() - expect.size());
  p.outlier_range_scaled = false;
  const ObservationResult plain = build_observation(sweep, p);
  ASSERT_TRUE(plain.ok);
  EXPECT_EQ(plain.observation.cloud.xyz,
            remove_statistical_outliers(merged.observation.cloud, 30, 1.0).xyz);
  EXPECT_GT(plain.outliers_removed, scaled.outliers_removed);  // plain SOR cuts its tail
  const ObservationResult from_cloud_sor = observation_from_cloud(merged.observation.cloud, 0, p);
  p.outlier_range_scaled = true;
  const ObservationResult from_cloud = observation_from_cloud(merged.observation.cloud, 0, p);
  ASSERT_TRUE(from_cloud.ok && from_cloud_sor.ok);
  EXPECT_EQ(from_cloud.observation.cloud.xyz, from_cloud_sor.observation.cloud.xyz);
}

TEST(Observation, FramesWithNonFiniteDepthPatchesGiveAFiniteObservation) {
  RoomSpec spec;
  Sweep sweep = sweep_of(spec, 13);
  std::mt19937 rng(14);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    Frame& fr = sweep.frames[f];
    std::uniform_int_distribution<int> ux(0, fr.width - 1), uy(0, fr.height - 1);
    // Patches where the sensor returned NaN (no return) or +-Inf, in single coordinates too.
    for (int patch = 0; patch < 6; ++patch) {
      const int x0 = ux(rng), y0 = uy(rng);
      for (int y = y0; y < std::min(fr.height, y0 + 25); ++y) {
        for (int x = x0; x < std::min(fr.width, x0 + 30); ++x) {
          Eigen::Vector3f& p = fr.cloud_camera.xyz[static_cast<std::size_t>(y * fr.width + x)];
          switch ((patch + static_cast<int>(f)) % 4) {
            case 0:
              p.setConstant(nan);
              break;
            case 1:
              p.z() = nan;
              break;
            case 2:
              p.x() = inf;
              break;
            default:
              p.z() = -inf;
              break;
          }
        }
      }
    }
    // Every third frame keeps only a thin strip: few points for ICP, nearly degenerate.
    if (f % 3 == 2) {
      for (int y = 0; y < fr.height; ++y) {
        for (int x = 0; x < fr.width; ++x) {
          if (x < fr.width / 2 - 2 || x > fr.width / 2 + 2) {
            fr.cloud_camera.xyz[static_cast<std::size_t>(y * fr.width + x)].setConstant(nan);
          }
        }
      }
    }
  }
  // Frame 4 sees nothing at all.
  for (auto& p : sweep.frames[4].cloud_camera.xyz) p.setConstant(nan);
  const ObservationResult r = build_observation(sweep, params());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_FALSE(r.frames[4].note.empty());
  for (const auto& p : r.observation.cloud.xyz) ASSERT_TRUE(p.allFinite());
  EXPECT_TRUE(r.observation.cloud.sensor_origin.allFinite());
  for (const auto& fr : r.frames) EXPECT_TRUE(fr.T_map_camera.matrix().allFinite());
  // What is left still lies on the true surfaces.
  std::size_t far = 0;
  for (const auto& p : r.observation.cloud.xyz)
    far += surface_distance(spec, p.cast<double>()) > 0.02;
  EXPECT_LT(static_cast<double>(far) / static_cast<double>(r.observation.cloud.size()), 0.01);
}

}  // namespace
}  // namespace metaroom
