#pragma once
// The project's own point cloud: positions, colours and labels in parallel arrays.
// Core algorithms work on this type; PCL conversions live in core/pcl_adapters.* so that
// PCL headers stay out of every header that is widely included.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace metaroom {

/// A point cloud in one frame (the frame is named by whoever holds it: `cloud_map`,
/// `cloud_camera`). `rgb` and `label` are either empty or exactly as long as `xyz`.
struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;  ///< positions [m]
  std::vector<std::uint32_t> rgb;    ///< packed 0x00RRGGBB, optional
  std::vector<std::uint32_t> label;  ///< object label (simulator ground truth), optional
  Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();  ///< where the sensor was [m]

  std::size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool has_rgb() const { return !rgb.empty(); }
  bool has_label() const { return !label.empty(); }
  void clear();
  void reserve(std::size_t n);
  /// True when the optional channels are empty or match `xyz` in length.
  bool consistent() const;
  /// Appends point `i` of `other` (channels present in this cloud are copied when `other` has
  /// them).
  void push_from(const PointCloud& other, std::size_t i);
};

/// The points of `cloud` at `indices`, with their channels.
PointCloud select(const PointCloud& cloud, const std::vector<std::size_t>& indices);

/// `T_b_a * cloud_a`, channels kept; the sensor origin moves with the points.
PointCloud transformed(const PointCloud& cloud_a, const Eigen::Isometry3d& T_b_a);

/// Appends every point of `extra` to `cloud` (channels are kept when both have them).
void append(PointCloud& cloud, const PointCloud& extra);

/// The indices (ascending) of the points of `cloud` in the 3 x 3 x 3 cubic cells of side `reach`
/// around the cell of some finite point of `around`: every point within `reach` of `around`, and
/// some up to twice that far. A stage whose result for `around` depends only on the points within
/// `reach` of it, as a set (a difference at that distance, a plane fitted to a radius), gives
/// the same result on select(cloud, indices_near(...)) and skips the rest of a large cloud (the
/// meta-room's million points around a few thousand samples). Non-finite points of `cloud` are
/// left out. Every index when `reach` is not a positive finite number.
std::vector<std::size_t> indices_near(const PointCloud& cloud, const PointCloud& around,
                                      double reach);

/// Removes non-finite points (NaN/Inf: "no return" in organized clouds).
PointCloud finite_only(const PointCloud& cloud);

/// Axis-aligned bounds of the finite points; `valid` is false for an empty cloud.
struct Bounds {
  Eigen::Vector3f min = Eigen::Vector3f::Zero();
  Eigen::Vector3f max = Eigen::Vector3f::Zero();
  bool valid = false;
};
Bounds bounds(const PointCloud& cloud);

/// Mean of the points; zero for an empty cloud.
Eigen::Vector3f centroid(const PointCloud& cloud);

}  // namespace metaroom
