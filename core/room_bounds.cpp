#include "core/room_bounds.hpp"

namespace metaroom {

RoomBoundsResult compute_room_bounds(const PointCloud& cloud_map, const RoomBoundsParams& params) {
  RoomBoundsResult r;
  r.bounds.centre = cloud_map.sensor_origin.head<2>().cast<double>();
  r.bounds.fallback_range = params.fallback_range;
  r.note = "not implemented yet: range cut-off";
  return r;
}

bool inside_room(const RoomBounds& bounds, double x, double y, double margin) {
  const double r = bounds.fallback_range + margin;
  return (Eigen::Vector2d(x, y) - bounds.centre).squaredNorm() <= r * r;
}

CropResult crop_to_room(const PointCloud& cloud_map, const RoomBounds& bounds,
                        const RoomBoundsParams& params) {
  CropResult r;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < cloud_map.size(); ++i) {
    const auto& p = cloud_map.xyz[i];
    if (inside_room(bounds, p.x(), p.y(), params.crop_margin)) keep.push_back(i);
  }
  r.inside = select(cloud_map, keep);
  r.outside = cloud_map.size() - keep.size();
  return r;
}

}  // namespace metaroom
