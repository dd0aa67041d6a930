#pragma once
// Drawing surfaces for metaroomctl's pictures: a Painter interface (rectangles, lines, polygons,
// text) with two implementations, an RGB raster written as PNG (stb_image_write) and an SVG
// document written by hand. Coordinates are pixels, origin top-left, y down.
// Text uses stb_easy_font (a small vector font; `scale` 1 is about 7 px high).

#include <cstdint>
#include <string>
#include <vector>

namespace metaroom::client {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
};

struct Pt {
  double x = 0, y = 0;
};

class Painter {
 public:
  virtual ~Painter() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  /// Filled rectangle [x0, x1) x [y0, y1).
  virtual void rect(double x0, double y0, double x1, double y1, Rgb c) = 0;
  virtual void line(Pt a, Pt b, Rgb c, double thickness) = 0;
  virtual void polygon(const std::vector<Pt>& pts, Rgb fill) = 0;
  virtual void disc(Pt centre, double radius, Rgb c) = 0;
  virtual void text(double x, double y, const std::string& s, Rgb c, double scale) = 0;
  /// Width of `s` in pixels at `scale`.
  static double text_width(const std::string& s, double scale);
};

/// An RGB raster.
class Raster final : public Painter {
 public:
  Raster(int width, int height, Rgb background);
  int width() const override { return w_; }
  int height() const override { return h_; }
  void rect(double x0, double y0, double x1, double y1, Rgb c) override;
  void line(Pt a, Pt b, Rgb c, double thickness) override;
  void polygon(const std::vector<Pt>& pts, Rgb fill) override;
  void disc(Pt centre, double radius, Rgb c) override;
  void text(double x, double y, const std::string& s, Rgb c, double scale) override;
  void set(int x, int y, Rgb c);
  Rgb at(int x, int y) const;
  /// Throws std::runtime_error naming the file when it cannot be written.
  void save_png(const std::string& path) const;

 private:
  int w_, h_;
  std::vector<std::uint8_t> px_;
};

/// An SVG document.
class Svg final : public Painter {
 public:
  Svg(int width, int height, Rgb background);
  int width() const override { return w_; }
  int height() const override { return h_; }
  void rect(double x0, double y0, double x1, double y1, Rgb c) override;
  void line(Pt a, Pt b, Rgb c, double thickness) override;
  void polygon(const std::vector<Pt>& pts, Rgb fill) override;
  void disc(Pt centre, double radius, Rgb c) override;
  void text(double x, double y, const std::string& s, Rgb c, double scale) override;
  void save(const std::string& path) const;

 private:
  int w_, h_;
  std::string body_;
};

}  // namespace metaroom::client
