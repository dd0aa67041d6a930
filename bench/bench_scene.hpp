#pragma once
// Synthetic room-like clouds for the operator benchmarks: noisy walls, floor and boxes, sampled
// uniformly over their surface (deterministic seeds). Header-only, bench use only.

#include "core/cloud.hpp"

#include <random>

namespace metaroom::bench {

/// About `n` points on a 6 x 5 x 3 m room with `boxes` boxes; `shift` moves every box (what a
/// second observation with moved furniture looks like); noise sigma [m].
inline PointCloud room_scene(std::size_t n, std::uint32_t seed, float shift, float noise_sigma,
                             int boxes = 20) {
  std::mt19937 rng(seed);
  std::mt19937 layout(1234);  // same furniture layout for every seed
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> noise(0.f, noise_sigma);
  struct Face {
    Eigen::Vector3f o, a, b;
  };
  std::vector<Face> faces = {
      {{0, 0, 0}, {6, 0, 0}, {0, 5, 0}},  // floor
      {{0, 0, 3}, {6, 0, 0}, {0, 5, 0}},  // ceiling
      {{0, 0, 0}, {6, 0, 0}, {0, 0, 3}}, {{0, 5, 0}, {6, 0, 0}, {0, 0, 3}},
      {{0, 0, 0}, {0, 5, 0}, {0, 0, 3}}, {{6, 0, 0}, {0, 5, 0}, {0, 0, 3}},
  };
  for (int i = 0; i < boxes; ++i) {
    const Eigen::Vector3f o(0.5f + 5.f * u(layout) + shift, 0.5f + 4.f * u(layout), 0.f);
    const Eigen::Vector3f s(0.2f + 0.8f * u(layout), 0.2f + 0.8f * u(layout),
                            0.3f + 1.2f * u(layout));
    const Eigen::Vector3f X(s.x(), 0, 0), Y(0, s.y(), 0), Z(0, 0, s.z());
    faces.push_back({o + Z, X, Y});
    faces.push_back({o, X, Z});
    faces.push_back({o + Y, X, Z});
    faces.push_back({o, Y, Z});
    faces.push_back({o + X, Y, Z});
  }
  std::vector<double> area;
  double total = 0;
  for (const auto& f : faces) {
    total += f.a.cross(f.b).norm();
    area.push_back(total);
  }
  PointCloud c;
  c.xyz.reserve(n);
  std::uniform_real_distribution<double> pick(0.0, total);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = pick(rng);
    const auto k =
        static_cast<std::size_t>(std::lower_bound(area.begin(), area.end(), r) - area.begin());
    const Face& f = faces[std::min(k, faces.size() - 1)];
    c.xyz.push_back(f.o + u(rng) * f.a + u(rng) * f.b +
                    Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
  }
  c.sensor_origin = {3.f, 2.5f, 1.6f};
  return c;
}

}  // namespace metaroom::bench
