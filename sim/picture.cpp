#include "sim/picture.hpp"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace metaroom::sim {

namespace {
using Colour = std::array<std::uint8_t, 3>;

Colour class_colour(const GtObject& o) {
  if (o.kind == "floor") return {205, 205, 205};
  switch (o.cls) {
    case ObjectClass::Structure:
      return {90, 90, 90};
    case ObjectClass::Static:
      return {40, 90, 210};
    case ObjectClass::SemiDynamic:
      return {245, 150, 20};
    case ObjectClass::Dynamic:
      return {220, 30, 30};
    case ObjectClass::Outside:
      return {40, 160, 60};
  }
  return {0, 0, 0};
}
}  // namespace

PictureResult write_topdown_png(const Sweep& sweep, const GroundTruth* gt,
                                const std::filesystem::path& png, const PictureOptions& opt) {
  if (!(opt.pixel > 0.0)) throw std::runtime_error("picture: pixel size must be positive");
  std::map<std::uint32_t, const GtObject*> by_id;
  if (gt) {
    for (const GtObject& o : gt->objects) by_id[o.id] = &o;
  }
  // Points in the map frame, without the ceiling.
  struct P {
    Eigen::Vector3d p;
    std::uint32_t label;
  };
  std::vector<P> pts;
  double z_top = std::numeric_limits<double>::lowest();
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    const Frame& fr = sweep.frames[f];
    Eigen::Isometry3d T = fr.T_map_camera;
    if (gt && opt.true_poses && f < gt->frames.size()) T = gt->frames[f].T_map_camera;
    for (std::size_t i = 0; i < fr.cloud_camera.size(); ++i) {
      const Eigen::Vector3f& q = fr.cloud_camera.xyz[i];
      if (!q.allFinite()) continue;
      const std::uint32_t label = fr.cloud_camera.has_label() ? fr.cloud_camera.label[i] : 0u;
      auto it = by_id.find(label);
      if (it != by_id.end() && it->second->kind == "ceiling") continue;
      const Eigen::Vector3d m = T * q.cast<double>();
      z_top = std::max(z_top, m.z());
      pts.push_back({m, label});
    }
  }
  if (pts.empty()) throw std::runtime_error("picture: the sweep has no points");
  Eigen::Vector2d lo = pts[0].p.head<2>(), hi = lo;
  for (const P& p : pts) {
    lo = lo.cwiseMin(p.p.head<2>());
    hi = hi.cwiseMax(p.p.head<2>());
  }
  lo.array() -= 0.2;
  hi.array() += 0.2;
  const int W = static_cast<int>(std::ceil((hi.x() - lo.x()) / opt.pixel));
  const int H = static_cast<int>(std::ceil((hi.y() - lo.y()) / opt.pixel));
  if (W <= 0 || H <= 0 || W > 8000 || H > 8000) {
    throw std::runtime_error("picture: image would be " + std::to_string(W) + "x" +
                             std::to_string(H) + " px; choose a larger pixel size");
  }
  std::vector<std::uint8_t> img(static_cast<std::size_t>(W) * H * 3, 255);
  std::vector<double> zbuf(static_cast<std::size_t>(W) * H, std::numeric_limits<double>::lowest());
  auto pixel_of = [&](const Eigen::Vector2d& xy, int& px, int& py) {
    px = static_cast<int>((xy.x() - lo.x()) / opt.pixel);
    py = H - 1 - static_cast<int>((xy.y() - lo.y()) / opt.pixel);  // north up
    return px >= 0 && py >= 0 && px < W && py < H;
  };
  auto put = [&](int px, int py, const Colour& c) {
    std::uint8_t* d = &img[(static_cast<std::size_t>(py) * W + px) * 3];
    d[0] = c[0];
    d[1] = c[1];
    d[2] = c[2];
  };
  PictureResult r;
  r.width = W;
  r.height = H;
  // Skip the top 15 cm when there is no ground truth to find the ceiling with.
  const double z_cut = gt ? std::numeric_limits<double>::max() : z_top - 0.15;
  for (const P& p : pts) {
    if (p.p.z() > z_cut) continue;
    int px, py;
    if (!pixel_of(p.p.head<2>(), px, py)) continue;
    double& zb = zbuf[static_cast<std::size_t>(py) * W + px];
    if (p.p.z() <= zb) continue;
    zb = p.p.z();
    Colour c;
    auto it = by_id.find(p.label);
    const double shade = std::clamp(0.55 + 0.45 * p.p.z() / 2.5, 0.4, 1.0);
    if (it != by_id.end()) {
      const Colour base = class_colour(*it->second);
      const bool flat = it->second->kind == "floor";
      for (int k = 0; k < 3; ++k) {
        c[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(
            flat ? base[static_cast<std::size_t>(k)] : base[static_cast<std::size_t>(k)] * shade);
      }
    } else {
      const std::uint8_t v =
          static_cast<std::uint8_t>(std::clamp(255.0 * p.p.z() / 2.5, 0.0, 255.0));
      c = {v, static_cast<std::uint8_t>(255 - v), 128};
    }
    put(px, py, c);
    ++r.points;
  }
  if (gt && opt.object_outlines) {
    for (const GtObject& o : gt->objects) {
      if (!o.present || o.cls == ObjectClass::Structure || o.cls == ObjectClass::Outside) continue;
      const Colour c = class_colour(o);
      const Colour dark = {static_cast<std::uint8_t>(c[0] / 2), static_cast<std::uint8_t>(c[1] / 2),
                           static_cast<std::uint8_t>(c[2] / 2)};
      const Eigen::Vector3d h = 0.5 * o.box_size;
      const Eigen::Vector3d corners[4] = {
          {-h.x(), -h.y(), 0}, {h.x(), -h.y(), 0}, {h.x(), h.y(), 0}, {-h.x(), h.y(), 0}};
      for (int e = 0; e < 4; ++e) {
        const Eigen::Vector3d a = o.T_map_object * (o.box_center + corners[e]);
        const Eigen::Vector3d b = o.T_map_object * (o.box_center + corners[(e + 1) % 4]);
        const int steps = std::max(2, static_cast<int>((b - a).norm() / (0.5 * opt.pixel)));
        for (int s = 0; s <= steps; ++s) {
          int px, py;
          if (pixel_of((a + (b - a) * s / steps).head<2>(), px, py)) put(px, py, dark);
        }
      }
    }
  }
  // The robot: a black disc of 0.15 m and a 0.4 m heading line.
  const Eigen::Isometry3d base =
      gt ? gt->T_map_base : sweep.frames.front().T_map_camera;  // approximate
  const Eigen::Vector2d rc = base.translation().head<2>();
  const Eigen::Vector2d heading = (base.linear() * Eigen::Vector3d::UnitX()).head<2>();
  const int rad = std::max(2, static_cast<int>(0.15 / opt.pixel));
  int cxp, cyp;
  if (pixel_of(rc, cxp, cyp)) {
    for (int dy = -rad; dy <= rad; ++dy) {
      for (int dx = -rad; dx <= rad; ++dx) {
        if (dx * dx + dy * dy <= rad * rad && cxp + dx >= 0 && cxp + dx < W && cyp + dy >= 0 &&
            cyp + dy < H) {
          put(cxp + dx, cyp + dy, {0, 0, 0});
        }
      }
    }
    for (double t = 0; t <= 0.4; t += 0.5 * opt.pixel) {
      int px, py;
      if (gt && pixel_of(rc + heading * t, px, py)) put(px, py, {0, 0, 0});
    }
  }
  if (!stbi_write_png(png.string().c_str(), W, H, 3, img.data(), W * 3)) {
    throw std::runtime_error("picture: cannot write " + png.string());
  }
  return r;
}

}  // namespace metaroom::sim
