#pragma once
// The nearest return per direction around a sensor, in spherical bins (as Algorithm 1's
// occlusion check bins clouds): "did the sensor see through this point?" Used by the change
// report and anomaly detection. Header-only, Eigen and std only.

#include "core/cloud.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>

namespace metaroom {

class RangeImage {
 public:
  RangeImage(const PointCloud& cloud, const Eigen::Vector3f& origin, double bin)
      : origin_(origin), bin_(bin) {
    for (const auto& p : cloud.xyz) {
      if (!p.allFinite()) continue;
      const Eigen::Vector3f d = p - origin_;
      const float r = d.norm();
      if (!(r > 0.0f)) continue;
      auto [it, fresh] = nearest_.try_emplace(key(d, r), r);
      if (!fresh) it->second = std::min(it->second, r);
    }
  }
  /// The nearest return in the direction of p (negative when there is none); `range` gets |p|.
  float nearest(const Eigen::Vector3f& p, float* range) const {
    const Eigen::Vector3f d = p - origin_;
    *range = d.norm();
    auto it = nearest_.find(key(d, *range));
    return it == nearest_.end() ? -1.0f : it->second;
  }
  /// The nearest return over the (2k+1) x (2k+1) bins around p's direction (negative when none
  /// of them has one); `range` gets |p|. Behind p in every neighbouring bin too means no
  /// occluder edge leaks a ray past p through a gap in its sampling.
  float nearest_around(const Eigen::Vector3f& p, int k, float* range) const {
    const Eigen::Vector3f d = p - origin_;
    *range = d.norm();
    const auto [a, e] = bins(d, *range);
    float best = -1.0f;
    for (std::int64_t da = -k; da <= k; ++da)
      for (std::int64_t de = -k; de <= k; ++de) {
        auto it = nearest_.find((a + da) * 100000 + (e + de));
        if (it != nearest_.end() && (best < 0.0f || it->second < best)) best = it->second;
      }
    return best;
  }
  /// True when the nearest return in p's direction lies more than `margin` behind p.
  bool seen_through(const Eigen::Vector3f& p, double margin) const {
    float r = 0.0f;
    const float n = nearest(p, &r);
    return n >= 0.0f && n > r + static_cast<float>(margin);
  }

 private:
  std::pair<std::int64_t, std::int64_t> bins(const Eigen::Vector3f& d, float r) const {
    const double az = std::atan2(d.y(), d.x());
    const double el = std::asin(std::clamp(static_cast<double>(d.z() / r), -1.0, 1.0));
    return {static_cast<std::int64_t>(std::floor((az + M_PI) / bin_)),
            static_cast<std::int64_t>(std::floor((el + M_PI) / bin_))};
  }
  std::int64_t key(const Eigen::Vector3f& d, float r) const {
    const auto [a, e] = bins(d, r);
    return a * 100000 + e;
  }
  Eigen::Vector3f origin_;
  double bin_;
  std::unordered_map<std::int64_t, float> nearest_;
};

}  // namespace metaroom
