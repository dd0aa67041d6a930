#pragma once
// Analytic ray casting of boxes, cylinders and spheres (each in its own oriented frame).
//
// Speed: a frame is cast tile by tile (16 x 16 pixels). Primitives are culled per frame against
// the view frustum and the depth limit, then per tile against the tile's four side planes using
// bounding spheres, and sorted by the distance to their bounding sphere so a ray stops testing
// once the nearest remaining sphere lies beyond its current hit. The result is exactly the
// brute-force nearest hit (ties broken by primitive index in both paths): tests check it.
//
// Threading: a RayCaster is immutable after construction; cast() and cast_image() may be called
// from several threads at once.

#include "core/sweep.hpp"
#include "sim/scene.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace metaroom::sim {

/// One placed primitive in the map frame, in float for speed.
struct Primitive {
  Shape shape = Shape::Box;
  Eigen::Matrix3f R_part_map;  ///< rotates map vectors into the part frame
  Eigen::Vector3f center;      ///< part centre in the map frame [m]
  Eigen::Vector3f half;        ///< box half extents; cylinder (r, r, h/2); sphere (r, r, r)
  float bound_radius = 0.0f;   ///< bounding sphere radius around `center` [m]
  std::uint32_t label = 0;     ///< object id
  std::uint32_t rgb = 0;
};

/// Nearest hit along a ray o + t d (d need not be unit length).
struct Hit {
  float t = 0.0f;           ///< ray parameter of the hit
  std::uint32_t label = 0;  ///< 0: no hit
  std::uint32_t rgb = 0;
  float cos_incidence = 0.0f;  ///< |cos| of the angle between ray and surface normal
  int primitive = -1;
  bool hit() const { return primitive >= 0; }
};

class RayCaster {
 public:
  explicit RayCaster(const std::vector<SceneObject>& objects);

  const std::vector<Primitive>& primitives() const { return prims_; }

  /// Nearest hit with 0 < t <= t_max against every primitive (the brute-force reference).
  Hit cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float t_max) const;

  /// One hit per pixel (row-major) for a pinhole camera at T_map_camera (optical frame). The ray
  /// of pixel (u, v) is d = R ((u - cx)/fx, (v - cy)/fy, 1), so Hit::t is the depth z [m].
  /// Hits deeper than max_depth are not reported. `accelerate = false` tests every primitive for
  /// every ray (for tests and benchmarks); both give the same hits.
  void cast_image(const Intrinsics& k, const Eigen::Isometry3d& T_map_camera, float max_depth,
                  std::vector<Hit>& hits, bool accelerate = true) const;

 private:
  std::vector<Primitive> prims_;
};

/// Intersection of one primitive with a ray; on a hit sets t (> t_min) and the map-frame normal.
bool intersect(const Primitive& p, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float t_min,
               float& t, Eigen::Vector3f& normal_map);

}  // namespace metaroom::sim
