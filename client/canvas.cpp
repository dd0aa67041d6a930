#include "client/canvas.hpp"

#define STB_IMAGE_WRITE_IMPLEMENTATION  // the one definition in the project
#include <stb/stb_easy_font.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace metaroom::client {

namespace {

std::string hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '<')
      o += "&lt;";
    else if (ch == '>')
      o += "&gt;";
    else if (ch == '&')
      o += "&amp;";
    else if (ch == '"')
      o += "&quot;";
    else
      o += ch;
  }
  return o;
}

}  // namespace

double Painter::text_width(const std::string& s, double scale) {
  return stb_easy_font_width(const_cast<char*>(s.c_str())) * scale;
}

Raster::Raster(int width, int height, Rgb bg)
    : w_(width), h_(height), px_(static_cast<std::size_t>(width) * height * 3) {
  if (width <= 0 || height <= 0) throw std::runtime_error("raster size must be positive");
  for (std::size_t i = 0; i < px_.size(); i += 3) {
    px_[i] = bg.r;
    px_[i + 1] = bg.g;
    px_[i + 2] = bg.b;
  }
}

void Raster::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
  const auto i = (static_cast<std::size_t>(y) * w_ + x) * 3;
  px_[i] = c.r;
  px_[i + 1] = c.g;
  px_[i + 2] = c.b;
}

Rgb Raster::at(int x, int y) const {
  const auto i = (static_cast<std::size_t>(y) * w_ + x) * 3;
  return {px_[i], px_[i + 1], px_[i + 2]};
}

void Raster::rect(double x0, double y0, double x1, double y1, Rgb c) {
  const int xa = std::max(0, static_cast<int>(std::floor(std::min(x0, x1))));
  const int xb = std::min(w_, static_cast<int>(std::ceil(std::max(x0, x1))));
  const int ya = std::max(0, static_cast<int>(std::floor(std::min(y0, y1))));
  const int yb = std::min(h_, static_cast<int>(std::ceil(std::max(y0, y1))));
  for (int y = ya; y < yb; ++y)
    for (int x = xa; x < xb; ++x) set(x, y, c);
}

void Raster::disc(Pt p, double r, Rgb c) {
  for (int y = static_cast<int>(std::floor(p.y - r)); y <= static_cast<int>(std::ceil(p.y + r));
       ++y)
    for (int x = static_cast<int>(std::floor(p.x - r)); x <= static_cast<int>(std::ceil(p.x + r));
         ++x)
      if ((x + 0.5 - p.x) * (x + 0.5 - p.x) + (y + 0.5 - p.y) * (y + 0.5 - p.y) <= r * r)
        set(x, y, c);
}

void Raster::line(Pt a, Pt b, Rgb c, double thickness) {
  // Stamped discs along the segment: simple, and round caps join polylines cleanly.
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int steps = std::max(1, static_cast<int>(std::ceil(len * 2)));
  const double r = std::max(0.5, thickness / 2);
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    disc({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)}, r, c);
  }
}

void Raster::polygon(const std::vector<Pt>& pts, Rgb fill) {
  if (pts.size() < 3) return;
  double ymin = pts[0].y, ymax = pts[0].y;
  for (const auto& p : pts) ymin = std::min(ymin, p.y), ymax = std::max(ymax, p.y);
  // Scanline fill at pixel centres (even-odd rule).
  for (int y = std::max(0, static_cast<int>(std::floor(ymin)));
       y <= std::min(h_ - 1, static_cast<int>(std::ceil(ymax))); ++y) {
    const double yc = y + 0.5;
    std::vector<double> xs;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Pt& p = pts[i];
      const Pt& q = pts[(i + 1) % pts.size()];
      if ((p.y <= yc && q.y > yc) || (q.y <= yc && p.y > yc))
        xs.push_back(p.x + (yc - p.y) / (q.y - p.y) * (q.x - p.x));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t i = 0; i + 1 < xs.size(); i += 2)
      for (int x = static_cast<int>(std::ceil(xs[i] - 0.5));
           x < static_cast<int>(std::ceil(xs[i + 1] - 0.5)); ++x)
        set(x, y, fill);
  }
}

void Raster::text(double x, double y, const std::string& s, Rgb c, double scale) {
  static char buffer[99999];  // stb_easy_font's vertex buffer (~270 bytes per character)
  const int quads =
      stb_easy_font_print(0, 0, const_cast<char*>(s.c_str()), nullptr, buffer, sizeof buffer);
  for (int q = 0; q < quads; ++q) {
    const float* v = reinterpret_cast<const float*>(buffer + q * 64);  // 4 vertices x 16 bytes
    const float x0 = v[0], y0 = v[1], x1 = v[8], y1 = v[9];
    rect(x + x0 * scale, y + y0 * scale, x + x1 * scale, y + y1 * scale, c);
  }
}

void Raster::save_png(const std::string& path) const {
  if (!stbi_write_png(path.c_str(), w_, h_, 3, px_.data(), w_ * 3))
    throw std::runtime_error("cannot write \"" + path + "\"");
}

Svg::Svg(int width, int height, Rgb bg) : w_(width), h_(height) { rect(0, 0, width, height, bg); }

void Svg::rect(double x0, double y0, double x1, double y1, Rgb c) {
  std::ostringstream o;
  o << "<rect x=\"" << std::min(x0, x1) << "\" y=\"" << std::min(y0, y1) << "\" width=\""
    << std::abs(x1 - x0) << "\" height=\"" << std::abs(y1 - y0) << "\" fill=\"" << hex(c)
    << "\"/>\n";
  body_ += o.str();
}

void Svg::line(Pt a, Pt b, Rgb c, double thickness) {
  std::ostringstream o;
  o << "<line x1=\"" << a.x << "\" y1=\"" << a.y << "\" x2=\"" << b.x << "\" y2=\"" << b.y
    << "\" stroke=\"" << hex(c) << "\" stroke-width=\"" << thickness
    << "\" stroke-linecap=\"round\"/>\n";
  body_ += o.str();
}

void Svg::polygon(const std::vector<Pt>& pts, Rgb fill) {
  std::ostringstream o;
  o << "<polygon points=\"";
  for (const auto& p : pts) o << p.x << ',' << p.y << ' ';
  o << "\" fill=\"" << hex(fill) << "\"/>\n";
  body_ += o.str();
}

void Svg::disc(Pt p, double r, Rgb c) {
  std::ostringstream o;
  o << "<circle cx=\"" << p.x << "\" cy=\"" << p.y << "\" r=\"" << r << "\" fill=\"" << hex(c)
    << "\"/>\n";
  body_ += o.str();
}

void Svg::text(double x, double y, const std::string& s, Rgb c, double scale) {
  // stb_easy_font's glyphs are about 7 units tall from the top; SVG places the baseline.
  std::ostringstream o;
  o << "<text x=\"" << x << "\" y=\"" << y + 7 * scale << "\" font-family=\"sans-serif\" "
    << "font-size=\"" << 9 * scale << "\" fill=\"" << hex(c) << "\">" << xml_escape(s)
    << "</text>\n";
  body_ += o.str();
}

void Svg::save(const std::string& path) const {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot create \"" + path + "\"");
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
      << "width=\"" << w_ << "\" height=\"" << h_ << "\" viewBox=\"0 0 " << w_ << ' ' << h_
      << "\">\n"
      << body_ << "</svg>\n";
  out.close();
  if (!out) throw std::runtime_error("writing \"" + path + "\" failed");
}

}  // namespace metaroom::client
