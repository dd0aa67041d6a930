// Real laser scans (PCL registration tutorial, ../shared/data/real/README.md): room_scan1 and
// room_scan2 are two 360-degree scans of one hall, z up (floor near -1.3 m, ceiling near 1.6 m
// in the scanner frame), VIEWPOINT at the origin. scan2 is the source, scan1 the target; the
// tutorial's guess is a yaw of 0.6931 rad and a translation of (1.79387, 0.720047, 0).
#include "core/metaroom.hpp"
#include "core/observation.hpp"
#include "core/pcl_adapters.hpp"
#include "core/registration.hpp"
#include "core/room_bounds.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

namespace metaroom {
namespace {

PointCloud load(const std::string& name) {
  pcl::PointCloud<pcl::PointXYZ> c;
  const std::string path = std::string(METAROOM_REAL_DATA_DIR) + "/" + name;
  if (pcl::io::loadPCDFile(path, c) != 0) ADD_FAILURE() << "cannot read " << path;
  PointCloud out = from_pcl(c);
  out.sensor_origin = Eigen::Vector3f::Zero();  // VIEWPOINT 0 0 0
  return out;
}

ObservationParams laser_params() {
  ObservationParams p;
  p.min_range = 0.5;   // the scanner's own mount and the operator near it
  p.max_range = 30.0;  // a hall, not a Kinect sweep
  // A laser scan's density falls with range: a global SOR threshold would remove the far walls.
  p.outlier_mean_k = 0;
  return p;
}

RoomBoundsParams laser_bounds() {
  RoomBoundsParams p;
  p.fallback_range = 8.0;   // a hall
  p.plane_distance = 0.05;  // sparser and noisier than a 1 cm Kinect observation
  p.min_wall_points = 150;  // at the 5 cm grid: walls of a few m^2 at this density
  return p;
}

// Where room_scan2 really sits in room_scan1's frame, established independently of the pipeline
// (bench/real_registration_study.cpp, BENCHMARKS.md issue 4 "Session 6 (real)"): point-to-plane
// ICP on the full clouds from the guess (0.3 m reach) refined by GICP (0.1 m); GICP, NDT and ICP
// from ten perturbed guesses land within 1-2 cm of it, 64 % of scan2's points lie within 5 cm of
// a scan1 surface there (39 % at the guess), and the walls seen by both coincide within 5 cm.
// The tutorial's guess is 0.68 m and 1.8 deg from it.
Eigen::Isometry3d established_pose() {
  Eigen::Matrix4d M;
  M << 0.756178, -0.654064, 0.019868, 1.969609,  //
      0.653926, 0.756435, 0.013683, 0.058519,    //
      -0.023978, 0.002645, 0.999709, 0.020226,   //
      0, 0, 0, 1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = M.block<3, 1>(0, 3);
  T.linear() =
      Eigen::Quaterniond(Eigen::Matrix3d(M.block<3, 3>(0, 0))).normalized().toRotationMatrix();
  return T;
}

// Within 5 cm and 1 degree of the established pose.
void expect_established(const Eigen::Isometry3d& T_scan1_scan2, const std::string& what) {
  const Eigen::Isometry3d d = established_pose().inverse() * T_scan1_scan2;
  std::cout << what << " vs established pose: " << d.translation().norm() << " m, "
            << Eigen::AngleAxisd(d.linear()).angle() << " rad\n";
  EXPECT_LT(d.translation().norm(), 0.05) << what;
  EXPECT_LT(Eigen::AngleAxisd(d.linear()).angle(), 1.0 * M_PI / 180.0) << what;
}

Eigen::Isometry3d tutorial_guess() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.79387, 0.720047, 0.0);
  return T;
}

TEST(RealData, RoomScansBecomeObservationsWithBoundsThatCropTheOpenings) {
  const ObservationResult o1 = observation_from_cloud(load("room_scan1.pcd"), 1, laser_params());
  ASSERT_TRUE(o1.ok) << o1.failure;
  EXPECT_GT(o1.input_points, 100000u);
  EXPECT_GT(o1.range_dropped, 0u);  // the near clutter around the scanner
  EXPECT_GT(o1.observation.cloud.size(), 40000u);
  const RoomBoundsParams bp = laser_bounds();
  const RoomBoundsResult rb = compute_room_bounds(o1.observation.cloud, bp);
  std::cout << "room_scan1 bounds: " << rb.note << "; floor " << rb.bounds.floor_z << " ceiling "
            << rb.bounds.ceiling_z << " (" << rb.seconds << " s)\n";
  EXPECT_TRUE(rb.floor_found);
  EXPECT_TRUE(rb.ceiling_found);
  EXPECT_NEAR(rb.bounds.floor_z, -1.35, 0.2);
  EXPECT_GT(rb.bounds.ceiling_z - rb.bounds.floor_z, 2.0);
  // The hall opens on +x into a corridor (the cloud reaches 15 m): the walls found do not close
  // it, so the result says so and falls back to the range cut-off clipped by those walls.
  EXPECT_FALSE(rb.walls_found);
  EXPECT_NE(rb.note.find("range cut-off"), std::string::npos);
  EXPECT_GE(rb.bounding_walls, 3u);
  EXPECT_GE(rb.bounds.walls.size(), 3u);
  EXPECT_GE(rb.bounds.polygon.size(), 3u);
  for (std::size_t i = 0; i < rb.candidates.size(); ++i) {
    std::cout << "  wall " << rb.candidates[i].transpose() << " points " << rb.candidate_points[i]
              << " role " << rb.candidate_roles[i] << "\n";
  }
  const CropResult crop = crop_to_room(o1.observation.cloud, rb.bounds, bp);
  const double kept =
      static_cast<double>(crop.inside.size()) / static_cast<double>(o1.observation.cloud.size());
  std::cout << "room_scan1 crop: " << crop.outside << " outside, " << kept << " kept\n";
  // Points were seen through the openings (the cloud reaches 15 m; the hall is smaller), and
  // the hall itself stays.
  EXPECT_GT(crop.outside, 500u);
  EXPECT_GT(kept, 0.7);
  EXPECT_LT(kept, 0.995);
}

TEST(RealData, RoomScan2RegistersToRoomScan1WithEveryMethodAndTheyAgree) {
  const ObservationResult o1 = observation_from_cloud(load("room_scan1.pcd"), 1, laser_params());
  const ObservationResult o2 = observation_from_cloud(load("room_scan2.pcd"), 2, laser_params());
  ASSERT_TRUE(o1.ok && o2.ok);
  std::vector<RegistrationResult> results;
  for (const char* method : {"ndt", "gicp", "icp_plane"}) {
    RegistrationParams p;
    p.method = method;
    // Laser returns 10-15 m away are 10-20 cm apart: correspondences must reach that far.
    p.max_correspondence = 0.3;
    p.max_fitness = 0.03;  // the same sparsity leaves 10 cm rms residuals at the right pose
    // The tutorial's guess is a rough one, not a localized robot's: all three methods move it
    // by about 0.69 m, so the plausibility limit is widened for this pair.
    p.max_translation = 1.0;
    const RegistrationResult r =
        register_clouds(o2.observation.cloud, o1.observation.cloud, tutorial_guess(), p);
    std::cout << method << ": converged " << r.converged << " (" << r.failure << "), " << r.seconds
              << " s, " << r.iterations << " iterations, fitness " << r.initial_fitness << " -> "
              << r.fitness << " m^2, inliers " << r.initial_inlier_fraction << " -> "
              << r.inlier_fraction << ", correction " << r.correction_translation << " m "
              << r.correction_rotation << " rad\n";
    EXPECT_TRUE(r.converged) << method << ": " << r.failure;
    EXPECT_LT(r.fitness, r.initial_fitness) << method;
    EXPECT_GT(r.inlier_fraction, 0.6) << method;
    EXPECT_LT(r.correction_translation, 1.0) << method;
    expect_established(r.T_target_source, method);
    results.push_back(r);
  }
  // ... and so on one pose.
  for (std::size_t i = 1; i < results.size(); ++i) {
    const Eigen::Isometry3d d = results[0].T_target_source.inverse() * results[i].T_target_source;
    EXPECT_LT(d.translation().norm(), 0.05) << results[i].method;
    EXPECT_LT(Eigen::AngleAxisd(d.linear()).angle(), 0.01) << results[i].method;
  }
}

// Issue 4, real data: scan1 then scan2 as two observations of one room through the whole update.
// (tests/metaroom_test.cpp has the update's books; this one checks the crop: nothing seen
// through the openings reaches the meta-room.)
TEST(RealData, TwoHallScansAsObservationsRegisterCropTheOpeningsAndUpdateSanely) {
  CoreParams p;
  p.observation = laser_params();
  p.room_bounds = laser_bounds();
  p.registration.max_correspondence = 0.3;  // as in the registration case above
  p.registration.max_fitness = 0.03;
  p.registration.max_translation = 1.0;
  // Laser returns are centimetres to decimetres apart, not a 1 cm RGB-D observation.
  p.difference.distance = 0.05;
  p.clustering.tolerance = 0.15;
  const ObservationResult o1 = observation_from_cloud(load("room_scan1.pcd"), 1, p.observation);
  const ObservationResult o2 = observation_from_cloud(load("room_scan2.pcd"), 2, p.observation);
  ASSERT_TRUE(o1.ok && o2.ok);

  MetaRoom room;
  const UpdateResult r1 = update_metaroom(room, o1.observation, p);
  ASSERT_TRUE(r1.ok) << r1.failure;
  ASSERT_TRUE(r1.initialised);
  const UpdateResult r2 = update_metaroom(room, o2.observation, p, tutorial_guess());
  ASSERT_TRUE(r2.ok) << r2.failure;
  std::cout << "update: cropped " << r1.cropped_outside << " + " << r2.cropped_outside
            << " outside; fitness " << r2.registration.fitness << "; S1 " << r2.s1_points << " S2 "
            << r2.s2_points << "; removed " << r2.points_removed << " added " << r2.points_added
            << "; " << r2.metaroom_points_before << " -> " << r2.metaroom_points_after
            << " points; " << r2.dynamic.clusters.size() << " dynamic clusters\n";

  // Registration converged and improved the fit of the cropped scan.
  EXPECT_TRUE(r2.registration.converged);
  EXPECT_LT(r2.registration.fitness, r2.registration.initial_fitness);
  EXPECT_GT(r2.registration.inlier_fraction, 0.6);
  // The update registers the scan cropped at the tutorial's guess against the cropped hall. NDT
  // at 0.5 m cells cannot reach a pose 0.68 m away (it stopped 0.63 m short before session 6);
  // the coarse-to-fine re-try (registration.ndt_coarse_resolution) does.
  EXPECT_TRUE(r2.registration.coarse_used);
  expect_established(r2.registration.T_target_source * tutorial_guess(), "update");

  // Both scans saw through the openings (the corridor on +x reaches 15 m), and nothing of that
  // is in the meta-room: every point lies inside the bounds found from scan1.
  EXPECT_GT(r1.cropped_outside, 500u);
  EXPECT_GT(r2.cropped_outside, 500u);
  float max_range = 0.f;
  for (const auto& q : room.cloud.xyz) {
    ASSERT_TRUE(inside_room(room.bounds, q.x(), q.y(), p.room_bounds.crop_margin + 1e-6));
    max_range = std::max(max_range, q.head<2>().norm());
  }
  EXPECT_LT(max_range, 10.0f);  // the scans themselves reach 15 m

  // Sane numbers: version 2, the books balance (points_added counts the shell layer's entries,
  // kept beside the core cloud: occlusion.shell_layer_hole lets a hole-filling sample in at the
  // second scan), and the update changes a minority of the meta-room. S1 is 43 % of it at 5 cm (63
  // % when it was 0.63 m off): what the laser's 10-20 cm sample spacing leaves unmatched and what
  // only scan1 saw, not misregistration.
  EXPECT_EQ(room.version, 2u);
  EXPECT_EQ(r2.metaroom_points_after, r2.metaroom_points_before + r2.points_added -
                                          r2.points_removed - r2.points_added_layer);
  EXPECT_EQ(room.shell_layer.points.size(), r2.points_added_layer);
  EXPECT_LT(r2.points_added + r2.points_removed, r2.metaroom_points_before / 2);
  EXPECT_GT(room.cloud.size(), o1.observation.cloud.size() / 2);
}

}  // namespace
}  // namespace metaroom
