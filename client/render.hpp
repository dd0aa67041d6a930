#pragma once
// metaroomctl's pictures.
//   render_topdown: a meta-room seen from above, shaded by height (the highest point per pixel,
//     dark = low, light = high), the dynamic objects of one observation filled with their class
//     colour (oriented-box footprints), tracks' trajectories as coloured polylines with a dot per
//     sighting, a scale bar and a legend. Written as PNG.
//   plot_convergence: points added (up) and removed (down) per meta-room version, the paper's
//     Fig. 10; PNG or SVG by the file extension.

#include "canvas.hpp"
#include "core/cloud.hpp"
#include "storage/records.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace metaroom::client {

struct RenderObject {
  std::int64_t id = 0;
  std::string object_class;  ///< "static", "semi_dynamic", "dynamic", "unknown"
  storage::OrientedBox box;  ///< map frame
};

struct RenderTrack {
  std::int64_t id = 0;
  std::vector<Eigen::Vector3d> points;  ///< centroids in time order, map frame [m]
};

struct RenderInput {
  std::string title;
  PointCloud metaroom;  ///< map frame
  std::vector<RenderObject> objects;
  std::vector<RenderTrack> tracks;
};

/// Where the map landed in the picture: pixel (u, v) of map point (x, y) is
/// u = map_left + (x - x_min) / resolution, v = map_top + (y_max - y) / resolution.
struct RenderInfo {
  int width = 0, height = 0;
  double resolution = 0;  ///< [m / pixel]
  double x_min = 0, y_max = 0;
  int map_left = 0, map_top = 0;
  Pt to_pixel(double x, double y) const {
    return {map_left + (x - x_min) / resolution, map_top + (y_max - y) / resolution};
  }
};

/// Fill colour of an object class in renders (also the legend's).
Rgb class_colour(const std::string& object_class);
/// Colour of the i-th trajectory.
Rgb track_colour(std::size_t i);

/// Draws and writes `out_png`. `max_map_pixels` bounds the map's longer side. Throws
/// std::runtime_error for an empty meta-room and objects or write failures.
RenderInfo render_topdown(const RenderInput& in, const std::string& out_png,
                          int max_map_pixels = 900);

struct ConvergencePoint {
  int version = 0;
  int added = 0, removed = 0;
};

/// Writes the plot to `out` (.png or .svg). Throws std::runtime_error for no versions, an
/// unknown extension or a write failure.
void plot_convergence(const std::string& title, const std::vector<ConvergencePoint>& versions,
                      const std::string& out);

}  // namespace metaroom::client
