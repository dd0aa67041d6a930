#include "client/render.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

namespace metaroom::client {

namespace {

const Rgb kBackground{255, 255, 255};
const Rgb kInk{20, 20, 20};
const Rgb kAdded{46, 160, 67}, kRemoved{214, 39, 40};

/// Height shade: low points dark blue-grey, high points light grey.
Rgb shade(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return {static_cast<std::uint8_t>(70 + 150 * t), static_cast<std::uint8_t>(78 + 150 * t),
          static_cast<std::uint8_t>(95 + 140 * t)};
}

/// A round number near `x` (1, 2, 5 x 10^k).
double nice(double x) {
  const double e = std::pow(10.0, std::floor(std::log10(x)));
  const double f = x / e;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * e;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

/// Convex hull (monotone chain) of the box corners projected to the floor.
std::vector<Pt> footprint(const storage::OrientedBox& b, const RenderInfo& info) {
  std::vector<Pt> pts;
  const Eigen::Matrix3d R = b.rotation.normalized().toRotationMatrix();
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d s((i & 1) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5);
    const Eigen::Vector3d c = b.center + R * s.cwiseProduct(b.extents);
    pts.push_back(info.to_pixel(c.x(), c.y()));
  }
  std::sort(pts.begin(), pts.end(),
            [](const Pt& a, const Pt& q) { return a.x < q.x || (a.x == q.x && a.y < q.y); });
  auto cross = [](const Pt& o, const Pt& a, const Pt& q) {
    return (a.x - o.x) * (q.y - o.y) - (a.y - o.y) * (q.x - o.x);
  };
  std::vector<Pt> hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k > 0 ? k - 1 : 0);
  return hull;
}

}  // namespace

Rgb class_colour(const std::string& c) {
  if (c == "dynamic") return {230, 30, 30};
  if (c == "semi_dynamic") return {255, 150, 0};
  if (c == "static") return {30, 90, 230};
  return {200, 0, 200};
}

Rgb track_colour(std::size_t i) {
  static const Rgb palette[] = {{0, 150, 136}, {120, 70, 200}, {0, 170, 60},
                                {150, 90, 40}, {0, 120, 190},  {190, 160, 0}};
  return palette[i % (sizeof palette / sizeof palette[0])];
}

RenderInfo render_topdown(const RenderInput& in, const std::string& out_png, int max_map_pixels) {
  if (in.metaroom.empty()) throw std::runtime_error("the meta-room has no points to render");
  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  std::vector<float> zs;
  zs.reserve(in.metaroom.size());
  for (const auto& p : in.metaroom.xyz) {
    x0 = std::min<double>(x0, p.x()), x1 = std::max<double>(x1, p.x());
    y0 = std::min<double>(y0, p.y()), y1 = std::max<double>(y1, p.y());
    zs.push_back(p.z());
  }
  for (const auto& o : in.objects) {
    x0 = std::min(x0, o.box.center.x()), x1 = std::max(x1, o.box.center.x());
    y0 = std::min(y0, o.box.center.y()), y1 = std::max(y1, o.box.center.y());
  }
  // A room seen from above is its ceiling: when the cloud spans a storey (over 2 m between its
  // 1st and 99.5th height percentiles), the top 0.3 m are left out so the floor plan shows.
  std::sort(zs.begin(), zs.end());
  const float z_top = zs[zs.size() * 995 / 1000];
  const float z_cut =
      (z_top - zs[zs.size() / 100] > 2.0f) ? z_top - 0.3f : std::numeric_limits<float>::max();
  zs.erase(std::upper_bound(zs.begin(), zs.end(), z_cut), zs.end());
  if (zs.empty()) throw std::runtime_error("the meta-room has no points below its ceiling");
  // Height range from the 2nd to the 98th percentile, so a few outliers do not flatten the shade.
  const double z_lo = zs[zs.size() * 2 / 100],
               z_hi = std::max<double>(zs[zs.size() * 98 / 100], z_lo + 1e-3);

  RenderInfo info;
  const double extent = std::max({x1 - x0, y1 - y0, 0.5});
  info.resolution = std::max(0.005, extent / max_map_pixels);
  info.x_min = x0 - 0.2;  // 20 cm margin around the map
  info.y_max = y1 + 0.2;
  const int map_w = static_cast<int>(std::ceil((x1 - x0 + 0.4) / info.resolution));
  const int map_h = static_cast<int>(std::ceil((y1 - y0 + 0.4) / info.resolution));
  info.map_left = 20;
  info.map_top = 40;
  const int legend_w = 200;
  info.width = info.map_left + map_w + 20 + legend_w;
  info.height = info.map_top + std::max(map_h, 260) + 50;

  Raster img(info.width, info.height, kBackground);
  img.text(info.map_left, 12, in.title, kInk, 2);
  img.rect(info.map_left, info.map_top, info.map_left + map_w, info.map_top + map_h,
           {245, 245, 245});

  // Highest point per pixel, each point splatted over about the mean point spacing on the floor
  // plan (at least a pixel), so that sparse clouds do not render as dots.
  const double spacing = std::sqrt((x1 - x0 + 0.01) * (y1 - y0 + 0.01) / in.metaroom.size());
  const int splat = std::max(0, static_cast<int>(std::lround(0.75 * spacing / info.resolution)));
  std::vector<float> top(static_cast<std::size_t>(map_w) * map_h,
                         -std::numeric_limits<float>::max());
  for (const auto& p : in.metaroom.xyz) {
    if (p.z() > z_cut) continue;
    const Pt q = info.to_pixel(p.x(), p.y());
    const int u0 = static_cast<int>(q.x) - info.map_left, v0 = static_cast<int>(q.y) - info.map_top;
    for (int v = v0 - splat; v <= v0 + splat; ++v)
      for (int u = u0 - splat; u <= u0 + splat; ++u) {
        if (u < 0 || v < 0 || u >= map_w || v >= map_h) continue;
        float& t = top[static_cast<std::size_t>(v) * map_w + u];
        t = std::max(t, p.z());
      }
  }
  for (int v = 0; v < map_h; ++v)
    for (int u = 0; u < map_w; ++u) {
      const float t = top[static_cast<std::size_t>(v) * map_w + u];
      if (t > -std::numeric_limits<float>::max())
        img.set(info.map_left + u, info.map_top + v, shade((t - z_lo) / (z_hi - z_lo)));
    }

  for (std::size_t i = 0; i < in.tracks.size(); ++i) {
    const auto& pts = in.tracks[i].points;
    const Rgb c = track_colour(i);
    for (std::size_t k = 0; k + 1 < pts.size(); ++k)
      img.line(info.to_pixel(pts[k].x(), pts[k].y()), info.to_pixel(pts[k + 1].x(), pts[k + 1].y()),
               c, 3);
    for (const auto& p : pts) img.disc(info.to_pixel(p.x(), p.y()), 4, c);
  }
  for (const auto& o : in.objects) {
    const auto hull = footprint(o.box, info);
    // A dark outline one pixel wider than the fill, then the class colour.
    for (std::size_t k = 0; k < hull.size(); ++k)
      img.line(hull[k], hull[(k + 1) % hull.size()], kInk, 2);
    img.polygon(hull, class_colour(o.object_class));
    const Pt c = info.to_pixel(o.box.center.x(), o.box.center.y());
    img.text(c.x + 6, c.y - 14, std::to_string(o.id), kInk, 1);
  }

  // Scale bar: a round length near a fifth of the map width.
  const double bar_m = nice(map_w * info.resolution / 5);
  const double bar_px = bar_m / info.resolution;
  const int by = info.map_top + map_h + 25;
  img.rect(info.map_left, by, info.map_left + bar_px, by + 5, kInk);
  img.rect(info.map_left, by - 4, info.map_left + 2, by + 9, kInk);
  img.rect(info.map_left + bar_px - 2, by - 4, info.map_left + bar_px, by + 9, kInk);
  img.text(info.map_left + bar_px + 8, by - 2,
           bar_m >= 1 ? fmt("%.0f m", bar_m) : fmt("%.2g m", bar_m), kInk, 1.5);

  // Legend.
  const int lx = info.map_left + map_w + 20;
  int ly = info.map_top;
  img.text(lx, ly, "objects (class)", kInk, 1.5);
  ly += 20;
  for (const char* c : {"dynamic", "semi_dynamic", "static", "unknown"}) {
    img.rect(lx, ly, lx + 16, ly + 12, class_colour(c));
    img.text(lx + 24, ly + 2, c, kInk, 1.2);
    ly += 18;
  }
  ly += 10;
  img.text(lx, ly, "trajectories", kInk, 1.5);
  ly += 20;
  img.line({static_cast<double>(lx), ly + 6.0}, {lx + 30.0, ly + 6.0}, track_colour(0), 3);
  img.disc({lx + 30.0, ly + 6.0}, 4, track_colour(0));
  img.text(lx + 40, ly + 2, std::to_string(in.tracks.size()) + " track(s)", kInk, 1.2);
  ly += 30;
  img.text(lx, ly, "height", kInk, 1.5);
  ly += 20;
  for (int k = 0; k < 100; ++k)
    img.rect(lx + k * 1.5, ly, lx + (k + 1) * 1.5, ly + 12, shade(k / 99.0));
  img.text(lx, ly + 16, fmt("%.2f m", z_lo), kInk, 1);
  img.text(lx + 110, ly + 16, fmt("%.2f m", z_hi), kInk, 1);
  img.save_png(out_png);
  return info;
}

void plot_convergence(const std::string& title, const std::vector<ConvergencePoint>& versions,
                      const std::string& out) {
  if (versions.empty()) throw std::runtime_error("no meta-room versions to plot");
  const auto dot = out.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : out.substr(dot);
  if (ext != ".png" && ext != ".svg")
    throw std::runtime_error("cannot write \"" + out + "\": the extension must be .png or .svg");
  const int W = 900, H = 480, left = 80, right = 20, top = 50, bottom = 60;
  std::unique_ptr<Painter> p;
  if (ext == ".svg")
    p = std::make_unique<Svg>(W, H, kBackground);
  else
    p = std::make_unique<Raster>(W, H, kBackground);

  int max_add = 1, max_rem = 1;
  for (const auto& v : versions)
    max_add = std::max(max_add, v.added), max_rem = std::max(max_rem, v.removed);
  const double plot_h = H - top - bottom, plot_w = W - left - right;
  // Zero line placed so added (up) and removed (down) share one linear scale.
  const double scale = plot_h / (max_add + max_rem);
  const double zero_y = top + max_add * scale;
  const double slot = plot_w / versions.size();
  const double bar = std::max(1.0, slot * 0.35);

  p->text(left, 15, title, kInk, 2);
  // Y ticks.
  const double step = nice((max_add + max_rem) / 6.0);
  for (double t = -std::floor(max_rem / step) * step; t <= max_add; t += step) {
    const double y = zero_y - t * scale;
    p->line({static_cast<double>(left - 5), y}, {static_cast<double>(left), y}, kInk, 1);
    p->line({static_cast<double>(left), y}, {static_cast<double>(W - right), y}, {225, 225, 225},
            1);
    const std::string label = fmt("%.0f", std::abs(t));
    p->text(left - 10 - Painter::text_width(label, 1.2), y - 4, label, kInk, 1.2);
  }
  for (std::size_t i = 0; i < versions.size(); ++i) {
    const double cx = left + (i + 0.5) * slot;
    p->rect(cx - bar, zero_y - versions[i].added * scale, cx, zero_y, kAdded);
    p->rect(cx, zero_y, cx + bar, zero_y + versions[i].removed * scale, kRemoved);
  }
  p->line({static_cast<double>(left), zero_y}, {static_cast<double>(W - right), zero_y}, kInk, 1);
  p->line({static_cast<double>(left), static_cast<double>(top)},
          {static_cast<double>(left), static_cast<double>(H - bottom)}, kInk, 1);
  // X ticks: at most ~15 labels.
  const std::size_t every = std::max<std::size_t>(1, (versions.size() + 14) / 15);
  for (std::size_t i = 0; i < versions.size(); i += every) {
    const double cx = left + (i + 0.5) * slot;
    const std::string label = std::to_string(versions[i].version);
    p->text(cx - Painter::text_width(label, 1.2) / 2, H - bottom + 8, label, kInk, 1.2);
  }
  p->text(left + plot_w / 2 - 60, H - 25, "meta-room version", kInk, 1.5);
  p->text(8, top - 18, "points", kInk, 1.5);
  p->rect(W - 230, 15, W - 218, 27, kAdded);
  p->text(W - 212, 17, "added", kInk, 1.3);
  p->rect(W - 140, 15, W - 128, 27, kRemoved);
  p->text(W - 122, 17, "removed", kInk, 1.3);
  if (auto* r = dynamic_cast<Raster*>(p.get()))
    r->save_png(out);
  else
    static_cast<Svg*>(p.get())->save(out);
}

}  // namespace metaroom::client
