#pragma once
// A sweep as the robot records it: organized RGB-D frames in the camera optical frame
// (x right, y down, z forward), each with the robot's estimate of T_map_camera.

#include "core/cloud.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace metaroom {

/// Pinhole intrinsics of one frame [px].
struct Intrinsics {
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  int width = 640;
  int height = 480;
};

/// What a 2D object detector reports for one frame (the semi-dynamic paper's input).
struct Detection {
  std::string class_name;  ///< detector class ("person", "chair", "box", ...)
  int x_min = 0;           ///< box in pixels, inclusive [px]
  int y_min = 0;
  int x_max = 0;
  int y_max = 0;
  double score = 0.0;  ///< detector confidence [0, 1]
};

/// Wheel odometry at a frame: the robot base pose in the odometry frame.
struct Odometry {
  Eigen::Isometry3d T_odom_base = Eigen::Isometry3d::Identity();
  std::int64_t stamp_ns = 0;
};

/// One organized frame. `cloud_camera` is row-major, width x height, NaN where there is no return.
struct Frame {
  PointCloud cloud_camera;
  int width = 0;
  int height = 0;
  std::int64_t stamp_ns = 0;  ///< [ns since the Unix epoch, UTC]
  Eigen::Isometry3d T_map_camera = Eigen::Isometry3d::Identity();  ///< the robot's estimate
  Intrinsics intrinsics;
  std::vector<Detection> detections;
  std::optional<Odometry> odometry;
};

/// A pan-tilt sweep at one waypoint: the frames that become one room observation.
struct Sweep {
  std::string room;      ///< waypoint / room id
  std::string robot;     ///< robot id
  std::string sweep_id;  ///< unique per robot; resends carry the same id
  std::int64_t start_ns = 0;
  std::vector<Frame> frames;
};

}  // namespace metaroom
