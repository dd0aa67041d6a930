#include "core/occlusion.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

namespace metaroom {

SphericalRangeImage::SphericalRangeImage(const Eigen::Vector3f& origin, double angular_bin)
    : origin_(origin), bin_(angular_bin) {
  n_az_ = static_cast<int>(std::ceil(2.0 * M_PI / bin_));
  n_pol_ = static_cast<int>(std::ceil(M_PI / bin_));
  nearest_.assign(static_cast<std::size_t>(n_az_) * static_cast<std::size_t>(n_pol_),
                  std::numeric_limits<float>::infinity());
}

bool SphericalRangeImage::bin_of(const Eigen::Vector3f& p, std::uint32_t& bin, float& range) const {
  if (!p.allFinite()) return false;
  const Eigen::Vector3d v = (p - origin_).cast<double>();
  const double r = v.norm();
  if (!(r > 1e-6)) return false;
  const double az = std::atan2(v.y(), v.x()) + M_PI;               // [0, 2 pi]
  const double pol = std::acos(std::clamp(v.z() / r, -1.0, 1.0));  // [0, pi]
  const int ia = std::min(n_az_ - 1, static_cast<int>(az / bin_));
  const int ip = std::min(n_pol_ - 1, static_cast<int>(pol / bin_));
  bin = static_cast<std::uint32_t>(ip * n_az_ + ia);
  range = static_cast<float>(r);
  return true;
}

void SphericalRangeImage::insert(const PointCloud& cloud) {
  for (const auto& p : cloud.xyz) {
    std::uint32_t b = 0;
    float r = 0.f;
    if (bin_of(p, b, r)) nearest_[b] = std::min(nearest_[b], r);
  }
}

namespace {

struct BinRange {
  std::uint32_t bin;
  float min_range, max_range;
};

/// The bins a cluster occupies with its nearest and farthest range in each.
std::vector<BinRange> cluster_bins(const SphericalRangeImage& image, const PointCloud& cloud,
                                   const std::vector<std::size_t>& cluster) {
  std::vector<std::pair<std::uint32_t, float>> br;
  br.reserve(cluster.size());
  for (std::size_t i : cluster) {
    std::uint32_t b = 0;
    float r = 0.f;
    if (image.bin_of(cloud.xyz[i], b, r)) br.emplace_back(b, r);
  }
  std::sort(br.begin(), br.end());
  std::vector<BinRange> out;
  for (std::size_t i = 0; i < br.size();) {
    std::size_t j = i;
    while (j < br.size() && br[j].first == br[i].first) ++j;
    out.push_back({br[i].first, br[i].second, br[j - 1].second});
    i = j;
  }
  return out;
}

}  // namespace

OcclusionResult check_occlusions(const PointCloud& s1,
                                 const std::vector<std::vector<std::size_t>>& c1,
                                 const PointCloud& s2,
                                 const std::vector<std::vector<std::size_t>>& c2,
                                 const PointCloud& room, const Eigen::Vector3f& origin,
                                 const OcclusionParams& params, const PointCloud* metaroom) {
  const auto t0 = std::chrono::steady_clock::now();
  OcclusionResult r;
  if (!(params.angular_bin > 1e-4) || !(params.angular_bin <= M_PI)) {
    r.failure = "occlusion angular_bin must be in [1e-4, pi] rad, got " +
                std::to_string(params.angular_bin);
    return r;
  }
  if (!(params.range_margin >= 0.0) || !std::isfinite(params.range_margin)) {
    r.failure = "occlusion range_margin must be a finite non-negative number of metres";
    return r;
  }
  if (!(params.min_free_fraction > 0.0 && params.min_free_fraction <= 1.0)) {
    r.failure = "occlusion min_free_fraction must be in (0, 1]";
    return r;
  }
  if (!(params.unknown_fraction >= 0.0 && params.unknown_fraction <= 1.0)) {
    r.failure = "occlusion unknown_fraction must be in [0, 1]";
    return r;
  }
  if (!origin.allFinite()) {
    r.failure = "the observation's sensor origin is not finite";
    return r;
  }
  for (const auto* cs : {&c1, &c2}) {
    const PointCloud& cloud = cs == &c1 ? s1 : s2;
    for (const auto& c : *cs)
      for (std::size_t i : c)
        if (i >= cloud.size()) {
          r.failure = "a cluster index lies outside its difference cloud";
          return r;
        }
  }
  const auto m = static_cast<float>(params.range_margin);
  const double f = params.min_free_fraction;

  SphericalRangeImage room_image(origin, params.angular_bin);
  room_image.insert(room);
  SphericalRangeImage s1_image(origin, params.angular_bin);
  s1_image.insert(s1);
  r.azimuth_bins = room_image.azimuth_bins();
  r.polar_bins = room_image.polar_bins();

  r.remove.assign(c1.size(), 0);
  r.c1_bins.resize(c1.size());
  for (std::size_t k = 0; k < c1.size(); ++k) {
    OcclusionBins& t = r.c1_bins[k];
    for (const BinRange& b : cluster_bins(room_image, s1, c1[k])) {
      const float rmin = room_image.nearest(b.bin);
      if (std::isinf(rmin)) {
        ++t.unobserved;
      } else if (rmin > b.max_range + m) {
        ++t.free_or_behind;
      } else if (rmin < b.min_range - m) {
        ++t.occluded;
      } else {
        ++t.present;
      }
    }
    // Unobserved bins count (against removal): a cluster is removed only when most of the
    // directions the observation could have seen it in (all but the occluded ones) show free
    // space, so a huge cluster is not dropped on the evidence of a few of its bins.
    const std::size_t counted = t.free_or_behind + t.present + t.unobserved;
    if (t.free_or_behind + t.present == 0) {
      ++r.c1_kept_undecidable;
    } else if (t.free_or_behind > 0 &&
               static_cast<double>(t.free_or_behind) >= f * static_cast<double>(counted)) {
      r.remove[k] = 1;
      ++r.c1_removed;
    } else {
      ++r.c1_kept_present;
    }
  }

  const bool use_unknown = metaroom && params.unknown_fraction > 0.0;
  SphericalRangeImage mr_image(origin, use_unknown ? params.angular_bin : M_PI);
  if (use_unknown) mr_image.insert(*metaroom);

  r.add.assign(c2.size(), 0);
  r.c2_bins.resize(c2.size());
  for (std::size_t k = 0; k < c2.size(); ++k) {
    OcclusionBins& t = r.c2_bins[k];
    for (const BinRange& b : cluster_bins(s1_image, s2, c2[k])) {
      const float smin = s1_image.nearest(b.bin);
      if (std::isinf(smin)) {
        ++t.unobserved;
      } else if (b.min_range > smin + m) {
        ++t.free_or_behind;
      } else {
        ++t.present;
      }
      if (use_unknown && std::isinf(mr_image.nearest(b.bin))) ++t.unknown;
    }
    const std::size_t counted = t.free_or_behind + t.present;
    const std::size_t bins = t.free_or_behind + t.present + t.unobserved;
    if (counted > 0 && t.free_or_behind > 0 &&
        static_cast<double>(t.free_or_behind) >= f * static_cast<double>(counted)) {
      r.add[k] = 1;
      ++r.c2_added;
    } else if (use_unknown && t.unknown > 0 &&
               static_cast<double>(t.unknown) >=
                   params.unknown_fraction * static_cast<double>(bins)) {
      r.add[k] = 1;
      ++r.c2_added;
      ++r.c2_added_unknown;
    } else if (counted == 0) {
      ++r.c2_kept_undecidable;
    } else {
      ++r.c2_kept_not_behind;
    }
  }
  r.ok = true;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace metaroom
