#pragma once
// The RGB-D camera on its pan-tilt unit, with the noise of a Kinect-class sensor:
//  - axial noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 [m] (Nguyen et al. 2012, the model the
//    issue names), divided by sqrt(averaged_frames) because each position averages 15 frames;
//  - lateral noise sigma_L = (0.8 + 0.035 theta / (pi/2 - theta)) px at the Kinect's 585 px focal
//    length (same paper), also averaged;
//  - no return outside [min_range, max_range], on grazing surfaces (incidence past
//    grazing_start_deg, none past grazing_end_deg), on dark surfaces (low reflectance), a few
//    random holes, and per frame occasionally whole elliptic regions of missing data (the
//    meta-rooms paper's Fig. 2b);
//  - localisation error: the robot's belief of its base pose is off by N(0, loc_sigma_xy) per axis
//    and N(0, loc_sigma_yaw) in yaw; the pan-tilt angles are exact, so every frame of a sweep
//    shares the error. True poses go to gt.json.

#include "core/sweep.hpp"
#include "sim/raycast.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <map>
#include <vector>

namespace metaroom::sim {

struct SensorParams {
  int width = 640;            ///< [px]
  int height = 480;           ///< [px]
  double hfov_deg = 58.0;     ///< horizontal field of view [deg]
  double vfov_deg = 45.0;     ///< vertical field of view [deg]
  double min_range = 0.5;     ///< nearer returns are missing [m] (depth z)
  double max_range = 4.5;     ///< farther returns are missing [m] (depth z)
  double mount_height = 1.6;  ///< pan-tilt centre above the floor [m]
  int pan_steps = 7;          ///< pan positions over 360 degrees [count]
  std::vector<double> tilts_deg = {-50.0, -20.0, 10.0, 40.0};  ///< tilt positions, + is up [deg]
  double frame_period = 1.0;          ///< time between frames of a sweep [s]
  bool noise = true;                  ///< false: exact depth, no dropouts (for tests)
  int averaged_frames = 15;           ///< frames averaged per position [count]
  double grazing_start_deg = 70.0;    ///< incidence where dropouts start [deg]
  double grazing_end_deg = 87.0;      ///< incidence past which nothing returns [deg]
  double dark_luminance = 0.12;       ///< surfaces darker than this lose returns [0, 1]
  double dark_dropout = 0.7;          ///< dropout probability of a black surface [0, 1]
  double random_dropout = 0.003;      ///< isolated holes [0, 1]
  double missing_region_rate = 0.12;  ///< probability per frame of elliptic missing regions
  double loc_sigma_xy = 0.03;         ///< localisation error per axis [m]
  double loc_sigma_yaw_deg = 1.0;     ///< localisation error in yaw [deg]
};

/// Pinhole intrinsics from the resolution and field of view.
Intrinsics make_intrinsics(const SensorParams& s);

/// T_base_camera for each pan-tilt position, in sweep order (tilt-major, pan serpentine).
std::vector<Eigen::Isometry3d> pan_tilt_poses(const SensorParams& s);

/// T_base_camera for one pan and tilt [rad]: optical frame (x right, y down, z forward) on top of
/// the pan-tilt unit at mount_height. Base frame: x forward, y left, z up.
Eigen::Isometry3d base_to_camera(double pan, double tilt, double mount_height);

/// Why a pixel has a return or not, in the order render_frame() decides it (bench/dropout_trace
/// tallies these to tell the sensor's losses from the pipeline's).
enum class PixelFate : std::uint8_t {
  kReturned = 0,  ///< a return was produced
  kNoSurface,     ///< the cast (to max_range + 0.1 m) hit nothing
  kTooDeep,       ///< z > max_range after noise
  kTooNear,       ///< z < min_range after noise
  kGrazing,       ///< dropped by the incidence rule
  kDark,          ///< dropped by the low-reflectance rule
  kRandom,        ///< dropped by the isolated random holes
  kRegion,        ///< inside an elliptic missing region of the frame
};

/// One rendered frame: the organized cloud in the camera frame (NaN = no return, label 0), for
/// the detector the object id each pixel sees regardless of depth dropouts, and each pixel's fate.
struct RenderedFrame {
  PointCloud cloud_camera;
  std::vector<std::uint32_t> visible_label;
  std::vector<PixelFate> fate;
};

/// Casts and applies the noise model. `T_map_camera` is the true pose; `seed` drives all noise.
RenderedFrame render_frame(const RayCaster& caster, const Intrinsics& k,
                           const Eigen::Isometry3d& T_map_camera, const SensorParams& s,
                           std::uint64_t seed, bool accelerate = true);

/// What a 2D detector reports, derived from the visible labels: objects with a detector class
/// seen by at least min_pixels pixels, missed with a probability that grows for small and
/// truncated objects, box edges jittered.
struct DetectorParams {
  double min_pixel_fraction = 0.001;  ///< smaller objects are never detected [share of image]
  double miss_rate = 0.07;            ///< base miss probability [0, 1]
  double small_miss_rate = 0.4;       ///< extra miss probability for objects under 1 % of the image
  double jitter = 0.05;               ///< box edge jitter, share of box size (1 sigma)
};
struct SimDetection {
  Detection detection;
  std::uint32_t object_id = 0;  ///< the ground truth behind it (gt.json)
};
std::vector<SimDetection> detect(const RenderedFrame& frame, const Intrinsics& k,
                                 const std::map<std::uint32_t, std::string>& detector_class,
                                 const DetectorParams& p, std::uint64_t seed);

/// The error the robot makes in believing where its base is.
Eigen::Isometry3d localisation_error(const SensorParams& s, std::uint64_t seed);

/// Axial noise sigma of one averaged depth measurement at depth z [m].
double axial_sigma(double z, int averaged_frames);

}  // namespace metaroom::sim
