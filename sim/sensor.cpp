#include "sim/sensor.hpp"

#include "sim/rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace metaroom::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kKinectFocal = 585.0;  // [px], the focal length of Nguyen et al.'s lateral model

std::uint8_t clamp8(double v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

struct Ellipse {
  double cu, cv, a, b, c, s;
  bool contains(double u, double v) const {
    const double du = u - cu, dv = v - cv;
    const double x = c * du + s * dv, y = -s * du + c * dv;
    return (x * x) / (a * a) + (y * y) / (b * b) <= 1.0;
  }
};
}  // namespace

Intrinsics make_intrinsics(const SensorParams& s) {
  Intrinsics k;
  k.width = s.width;
  k.height = s.height;
  k.fx = 0.5 * s.width / std::tan(0.5 * s.hfov_deg * kDeg);
  k.fy = 0.5 * s.height / std::tan(0.5 * s.vfov_deg * kDeg);
  k.cx = 0.5 * (s.width - 1);
  k.cy = 0.5 * (s.height - 1);
  return k;
}

Eigen::Isometry3d base_to_camera(double pan, double tilt, double mount_height) {
  // Optical axes in the unit's body frame (x forward, y left, z up): x_opt = -y, y_opt = -z,
  // z_opt = x.
  Eigen::Matrix3d R_body_optical;
  R_body_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Pan about z, then tilt about the panned y axis (a negative pitch about y looks up).
  T.linear() = Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()).matrix() *
               Eigen::AngleAxisd(-tilt, Eigen::Vector3d::UnitY()).matrix() * R_body_optical;
  T.translation() = Eigen::Vector3d(0, 0, mount_height);
  return T;
}

std::vector<Eigen::Isometry3d> pan_tilt_poses(const SensorParams& s) {
  std::vector<Eigen::Isometry3d> out;
  for (std::size_t t = 0; t < s.tilts_deg.size(); ++t) {
    for (int i = 0; i < s.pan_steps; ++i) {
      const int p = (t % 2 == 0) ? i : s.pan_steps - 1 - i;  // serpentine, as a PTU sweeps
      const double pan = 2.0 * kPi * p / s.pan_steps;
      out.push_back(base_to_camera(pan, s.tilts_deg[t] * kDeg, s.mount_height));
    }
  }
  return out;
}

double axial_sigma(double z, int averaged_frames) {
  const double single = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
  return single / std::sqrt(static_cast<double>(std::max(1, averaged_frames)));
}

Eigen::Isometry3d localisation_error(const SensorParams& s, std::uint64_t seed) {
  Rng rng(seed);
  const double dx = rng.normal(0.0, s.loc_sigma_xy);
  const double dy = rng.normal(0.0, s.loc_sigma_xy);
  const double yaw = rng.normal(0.0, s.loc_sigma_yaw_deg * kDeg);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(dx, dy, 0.0);
  return T;
}

RenderedFrame render_frame(const RayCaster& caster, const Intrinsics& k,
                           const Eigen::Isometry3d& T_map_camera, const SensorParams& s,
                           std::uint64_t seed, bool accelerate) {
  const int W = k.width, H = k.height;
  const std::size_t n = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  // Cast a little beyond max_range so noise can carry a return across the limit either way.
  const float cast_depth = static_cast<float>(s.max_range + 0.1);
  std::vector<Hit> hits;
  caster.cast_image(k, T_map_camera, cast_depth, hits, accelerate);

  RenderedFrame out;
  out.visible_label.resize(n);
  out.fate.assign(n, PixelFate::kNoSurface);
  PointCloud& c = out.cloud_camera;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.xyz.assign(n, Eigen::Vector3f(nan, nan, nan));
  c.rgb.assign(n, 0u);
  c.label.assign(n, 0u);

  Rng rng(seed);
  std::vector<Ellipse> holes;
  if (s.noise && rng.chance(s.missing_region_rate)) {
    const int count = rng.integer(1, 2);
    for (int i = 0; i < count; ++i) {
      const double ang = rng.uniform(0.0, kPi);
      holes.push_back({rng.uniform(0.0, W), rng.uniform(0.0, H), rng.uniform(0.06, 0.2) * W,
                       rng.uniform(0.04, 0.12) * W, std::cos(ang), std::sin(ang)});
    }
  }
  const double cos_start = std::cos(s.grazing_start_deg * kDeg);
  const double cos_end = std::cos(s.grazing_end_deg * kDeg);
  const double avg = std::sqrt(static_cast<double>(std::max(1, s.averaged_frames)));

  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const Hit& h = hits[i];
      out.visible_label[i] = h.label;
      // A fixed number of draws per pixel keeps every pixel's noise independent of the others'
      // hits (and the accelerated and brute-force casts byte-identical).
      double n_lat_u = 0, n_lat_v = 0, n_axial = 0, n_colour = 0, u_drop = 1.0;
      if (s.noise) {
        n_lat_u = rng.normal();
        n_lat_v = rng.normal();
        n_axial = rng.normal();
        n_colour = rng.normal();
        u_drop = rng.uniform();
      }
      if (!h.hit()) continue;
      double z = h.t;
      const double cos_i = std::clamp(static_cast<double>(h.cos_incidence), 0.0, 1.0);
      double du = 0.0, dv = 0.0;
      if (s.noise) {
        // Dropouts: grazing incidence, dark (low-reflectance) surfaces, random holes, regions.
        double p_graze = 0.0;
        if (cos_i <= cos_end) {
          p_graze = 1.0;
        } else if (cos_i < cos_start) {
          p_graze = (cos_start - cos_i) / (cos_start - cos_end);
        }
        const double lum =
            (0.299 * ((h.rgb >> 16) & 255) + 0.587 * ((h.rgb >> 8) & 255) + 0.114 * (h.rgb & 255)) /
            255.0;
        double p_dark = 0.0;
        if (lum < s.dark_luminance) {
          p_dark = s.dark_dropout * (s.dark_luminance - lum) / s.dark_luminance;
        }
        if (u_drop < std::max({s.random_dropout, p_graze, p_dark})) {
          out.fate[i] = u_drop < s.random_dropout ? PixelFate::kRandom
                        : u_drop < p_graze        ? PixelFate::kGrazing
                                                  : PixelFate::kDark;
          continue;
        }
        bool in_hole = false;
        for (const Ellipse& e : holes) in_hole = in_hole || e.contains(u, v);
        if (in_hole) {
          out.fate[i] = PixelFate::kRegion;
          continue;
        }
        z += axial_sigma(h.t, s.averaged_frames) * n_axial;
        const double theta = std::min(std::acos(cos_i), 85.0 * kDeg);
        const double lat_px = (0.8 + 0.035 * theta / (0.5 * kPi - theta)) / avg;
        du = lat_px * k.fx / kKinectFocal * n_lat_u;
        dv = lat_px * k.fy / kKinectFocal * n_lat_v;
      }
      if (z < s.min_range || z > s.max_range) {
        out.fate[i] = z < s.min_range ? PixelFate::kTooNear : PixelFate::kTooDeep;
        continue;
      }
      out.fate[i] = PixelFate::kReturned;
      c.xyz[i] =
          Eigen::Vector3f(static_cast<float>((u + du - k.cx) / k.fx * z),
                          static_cast<float>((v + dv - k.cy) / k.fy * z), static_cast<float>(z));
      const double shade = 0.55 + 0.45 * cos_i;
      const double cn = 4.0 * n_colour;
      c.rgb[i] = (static_cast<std::uint32_t>(clamp8(((h.rgb >> 16) & 255) * shade + cn)) << 16) |
                 (static_cast<std::uint32_t>(clamp8(((h.rgb >> 8) & 255) * shade + cn)) << 8) |
                 static_cast<std::uint32_t>(clamp8((h.rgb & 255) * shade + cn));
      c.label[i] = h.label;
    }
  }
  return out;
}

std::vector<SimDetection> detect(const RenderedFrame& frame, const Intrinsics& k,
                                 const std::map<std::uint32_t, std::string>& detector_class,
                                 const DetectorParams& p, std::uint64_t seed) {
  struct Acc {
    int count = 0, x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  };
  std::map<std::uint32_t, Acc> acc;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const std::uint32_t l = frame.visible_label[static_cast<std::size_t>(v) * k.width + u];
      if (l == 0) continue;
      auto it = detector_class.find(l);
      if (it == detector_class.end() || it->second.empty()) continue;
      Acc& a = acc[l];
      ++a.count;
      a.x0 = std::min(a.x0, u);
      a.y0 = std::min(a.y0, v);
      a.x1 = std::max(a.x1, u);
      a.y1 = std::max(a.y1, v);
    }
  }
  Rng rng(seed);
  std::vector<SimDetection> out;
  const double image = static_cast<double>(k.width) * k.height;
  for (const auto& [label, a] : acc) {
    const double frac = a.count / image;
    // Draws happen for every candidate, so one object's fate does not shift another's.
    const double u_miss = rng.uniform(), u_score = rng.uniform();
    const double j0 = rng.normal(), j1 = rng.normal(), j2 = rng.normal(), j3 = rng.normal();
    if (frac < p.min_pixel_fraction) continue;
    double miss = p.miss_rate;
    if (frac < 0.01) miss += p.small_miss_rate * (1.0 - frac / 0.01);
    const bool truncated = a.x0 == 0 || a.y0 == 0 || a.x1 == k.width - 1 || a.y1 == k.height - 1;
    if (truncated) miss += 0.1;
    if (u_miss < miss) continue;
    const double bw = a.x1 - a.x0 + 1, bh = a.y1 - a.y0 + 1;
    Detection d;
    d.class_name = detector_class.at(label);
    d.x_min = static_cast<int>(
        std::clamp(std::lround(a.x0 + j0 * p.jitter * bw), 0L, static_cast<long>(k.width - 1)));
    d.x_max = static_cast<int>(
        std::clamp(std::lround(a.x1 + j1 * p.jitter * bw), 0L, static_cast<long>(k.width - 1)));
    d.y_min = static_cast<int>(
        std::clamp(std::lround(a.y0 + j2 * p.jitter * bh), 0L, static_cast<long>(k.height - 1)));
    d.y_max = static_cast<int>(
        std::clamp(std::lround(a.y1 + j3 * p.jitter * bh), 0L, static_cast<long>(k.height - 1)));
    if (d.x_min > d.x_max) std::swap(d.x_min, d.x_max);
    if (d.y_min > d.y_max) std::swap(d.y_min, d.y_max);
    d.score = std::min(0.99, 0.45 + 0.3 * u_score + 0.25 * std::min(1.0, frac / 0.02));
    out.push_back({d, label});
  }
  return out;
}

}  // namespace metaroom::sim
