#include "sim/scene.hpp"

#include "sim/rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace metaroom::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }

std::uint32_t pick(Rng& rng, std::initializer_list<std::uint32_t> colours) {
  const int i = rng.integer(0, static_cast<int>(colours.size()) - 1);
  return *(colours.begin() + i);
}

// Corners of a part's own bounding box, in the object frame.
void part_corners(const GtPart& p, std::vector<Eigen::Vector3d>& out) {
  const Eigen::Vector3d h = 0.5 * p.size;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                            (i & 4) ? h.z() : -h.z());
    out.push_back(p.T_object_part * c);
  }
}

SceneObject object(const char* kind, ObjectClass cls, const char* detector) {
  SceneObject o;
  o.kind = kind;
  o.cls = cls;
  o.detector_class = detector;
  return o;
}

}  // namespace

void SceneObject::local_box(Eigen::Vector3d& center, Eigen::Vector3d& size) const {
  std::vector<Eigen::Vector3d> pts;
  for (const GtPart& p : parts) part_corners(p, pts);
  if (pts.empty()) {
    center.setZero();
    size.setZero();
    return;
  }
  Eigen::Vector3d lo = pts[0], hi = pts[0];
  for (const auto& q : pts) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  center = 0.5 * (lo + hi);
  size = hi - lo;
}

Eigen::Vector4d SceneObject::footprint_map() const {
  std::vector<Eigen::Vector3d> pts;
  for (const GtPart& p : parts) part_corners(p, pts);
  Eigen::Vector4d f(std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                    std::numeric_limits<double>::lowest(), std::numeric_limits<double>::lowest());
  for (const auto& q : pts) {
    const Eigen::Vector3d m = T_map_object * q;
    f[0] = std::min(f[0], m.x());
    f[1] = std::min(f[1], m.y());
    f[2] = std::max(f[2], m.x());
    f[3] = std::max(f[3], m.y());
  }
  return f;
}

Eigen::Isometry3d pose_xy_yaw(double x, double y, double yaw, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

GtPart box_part(const Eigen::Vector3d& center, const Eigen::Vector3d& size, std::uint32_t colour,
                const Eigen::Matrix3d& R) {
  GtPart p;
  p.shape = Shape::Box;
  p.T_object_part.linear() = R;
  p.T_object_part.translation() = center;
  p.size = size;
  p.rgb = colour;
  return p;
}

GtPart cylinder_part(const Eigen::Vector3d& center, double radius, double height,
                     std::uint32_t colour, const Eigen::Matrix3d& R) {
  GtPart p;
  p.shape = Shape::Cylinder;
  p.T_object_part.linear() = R;
  p.T_object_part.translation() = center;
  p.size = Eigen::Vector3d(2 * radius, 2 * radius, height);
  p.rgb = colour;
  return p;
}

GtPart sphere_part(const Eigen::Vector3d& center, double radius, std::uint32_t colour) {
  GtPart p;
  p.shape = Shape::Sphere;
  p.T_object_part.translation() = center;
  p.size = Eigen::Vector3d::Constant(2 * radius);
  p.rgb = colour;
  return p;
}

// Furniture frames: x along the width, the front faces +y, the back (towards a wall) is -y.

SceneObject make_desk(Rng& rng) {
  SceneObject o = object("desk", ObjectClass::Static, "desk");
  const double w = rng.uniform(1.2, 1.6), d = rng.uniform(0.7, 0.8), h = 0.72;
  const std::uint32_t top = pick(rng, {rgb(200, 170, 120), rgb(235, 235, 230), rgb(150, 110, 70)});
  const std::uint32_t leg = rgb(90, 90, 95);
  o.parts.push_back(box_part({0, 0, h - 0.015}, {w, d, 0.03}, top));
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      o.parts.push_back(box_part({sx * (w / 2 - 0.05), sy * (d / 2 - 0.05), (h - 0.03) / 2},
                                 {0.05, 0.05, h - 0.03}, leg));
    }
  }
  o.support_height = h;
  return o;
}

SceneObject make_cupboard(Rng& rng) {
  SceneObject o = object("cupboard", ObjectClass::Static, "");
  const double w = rng.uniform(0.8, 1.2), d = rng.uniform(0.45, 0.6), h = rng.uniform(1.8, 2.0);
  const std::uint32_t body = pick(rng, {rgb(220, 220, 215), rgb(170, 130, 90), rgb(120, 140, 160)});
  o.parts.push_back(box_part({0, 0, h / 2}, {w, d, h}, body));
  for (int s : {-1, 1}) {  // door handles
    o.parts.push_back(
        box_part({s * 0.05, d / 2 + 0.015, h * 0.5}, {0.02, 0.03, 0.18}, rgb(60, 60, 60)));
  }
  o.support_height = h;
  return o;
}

SceneObject make_shelf(Rng& rng) {
  SceneObject o = object("shelf", ObjectClass::Static, "");
  const double w = rng.uniform(0.8, 1.0), d = 0.35, h = rng.uniform(1.8, 2.0), t = 0.02;
  const std::uint32_t wood = pick(rng, {rgb(210, 180, 140), rgb(240, 240, 240)});
  o.parts.push_back(box_part({-w / 2 + t / 2, 0, h / 2}, {t, d, h}, wood));
  o.parts.push_back(box_part({w / 2 - t / 2, 0, h / 2}, {t, d, h}, wood));
  o.parts.push_back(box_part({0, -d / 2 + t / 2, h / 2}, {w - 2 * t, t, h}, wood));
  const int boards = 5;
  for (int b = 0; b < boards; ++b) {
    const double z = 0.05 + b * (h - 0.07) / (boards - 1);
    o.parts.push_back(box_part({0, 0, z}, {w - 2 * t, d, t}, wood));
    if (b + 1 < boards && rng.chance(0.8)) {  // a row of books
      const double bw = rng.uniform(0.25, w - 0.1), bh = rng.uniform(0.18, 0.28);
      const double x0 = rng.uniform(-w / 2 + t + bw / 2, w / 2 - t - bw / 2);
      o.parts.push_back(box_part(
          {x0, -0.02, z + t / 2 + bh / 2}, {bw, d - 0.08, bh},
          pick(rng, {rgb(150, 30, 30), rgb(30, 60, 140), rgb(40, 110, 50), rgb(200, 180, 60)})));
    }
  }
  o.support_height = h;
  return o;
}

SceneObject make_couch(Rng& rng) {
  SceneObject o = object("couch", ObjectClass::Static, "couch");
  const double w = rng.uniform(1.8, 2.2), d = 0.85;
  const std::uint32_t c = pick(rng, {rgb(110, 60, 50), rgb(70, 90, 120), rgb(120, 120, 110)});
  o.parts.push_back(box_part({0, 0.05, 0.21}, {w - 0.4, d - 0.1, 0.42}, c));
  o.parts.push_back(box_part({0, -d / 2 + 0.1, 0.43}, {w, 0.2, 0.86}, c));
  for (int s : {-1, 1})
    o.parts.push_back(box_part({s * (w / 2 - 0.1), 0.05, 0.3}, {0.2, d - 0.1, 0.6}, c));
  return o;
}

SceneObject make_chair(Rng& rng) {
  SceneObject o = object("chair", ObjectClass::SemiDynamic, "chair");
  const std::uint32_t seat =
      pick(rng, {rgb(40, 60, 140), rgb(150, 40, 40), rgb(60, 60, 60), rgb(30, 110, 90)});
  const std::uint32_t metal = rgb(160, 160, 165);
  const double s = 0.46, hs = 0.45;
  o.parts.push_back(box_part({0, 0, hs + 0.025}, {s, s, 0.05}, seat));
  o.parts.push_back(box_part({0, -s / 2 + 0.02, hs + 0.05 + 0.22}, {s, 0.04, 0.44}, seat));
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      o.parts.push_back(
          cylinder_part({sx * (s / 2 - 0.03), sy * (s / 2 - 0.03), hs / 2}, 0.015, hs, metal));
    }
  }
  return o;
}

SceneObject make_bin(Rng& rng) {
  SceneObject o = object("bin", ObjectClass::SemiDynamic, "");
  const double r = rng.uniform(0.13, 0.17), h = rng.uniform(0.32, 0.42);
  o.parts.push_back(cylinder_part(
      {0, 0, h / 2}, r, h, pick(rng, {rgb(70, 70, 70), rgb(40, 120, 60), rgb(200, 200, 200)})));
  return o;
}

SceneObject make_cardboard_box(Rng& rng, double scale) {
  SceneObject o = object("cardboard_box", ObjectClass::SemiDynamic, "box");
  const Eigen::Vector3d size(rng.uniform(0.4, 0.6) * scale, rng.uniform(0.3, 0.45) * scale,
                             rng.uniform(0.25, 0.45) * scale);
  o.parts.push_back(box_part({0, 0, size.z() / 2}, size, rgb(176, 128, 80)));
  o.parts.push_back(box_part({0, 0, size.z() - 0.002}, {size.x() + 0.004, 0.05, 0.006},
                             rgb(200, 180, 140)));  // tape
  return o;
}

SceneObject make_person_standing(Rng& rng) {
  SceneObject o = object("person", ObjectClass::Dynamic, "person");
  const double k = rng.uniform(1.6, 1.9) / 1.75;  // body height / 1.75 m
  const std::uint32_t trousers = pick(rng, {rgb(30, 40, 80), rgb(40, 40, 40), rgb(120, 100, 80)});
  const std::uint32_t shirt =
      pick(rng, {rgb(200, 50, 50), rgb(230, 230, 230), rgb(60, 120, 60), rgb(50, 80, 160)});
  const std::uint32_t skin = pick(rng, {rgb(230, 190, 160), rgb(160, 110, 80), rgb(100, 70, 50)});
  const double leg = 0.85 * k, torso = 0.6 * k;
  for (int s : {-1, 1})
    o.parts.push_back(cylinder_part({0, s * 0.1, leg / 2}, 0.075, leg, trousers));
  o.parts.push_back(box_part({0, 0, leg + torso / 2}, {0.25, 0.40, torso}, shirt));
  for (int s : {-1, 1}) {
    o.parts.push_back(cylinder_part({0, s * 0.25, leg + torso - 0.3 * k}, 0.045, 0.6 * k, shirt));
  }
  o.parts.push_back(sphere_part({0, 0, leg + torso + 0.14 * k}, 0.11 * k, skin));
  return o;
}

SceneObject make_person_sitting(Rng& rng) {
  SceneObject o = object("person", ObjectClass::Dynamic, "person");
  const std::uint32_t trousers = pick(rng, {rgb(30, 40, 80), rgb(40, 40, 40), rgb(120, 100, 80)});
  const std::uint32_t shirt = pick(rng, {rgb(200, 50, 50), rgb(230, 230, 230), rgb(240, 200, 60)});
  const std::uint32_t skin = pick(rng, {rgb(230, 190, 160), rgb(160, 110, 80)});
  o.parts.push_back(box_part({0, 0.05, 0.57}, {0.36, 0.42, 0.14}, trousers));  // thighs
  for (int s : {-1, 1}) {
    o.parts.push_back(cylinder_part({s * 0.1, 0.3, 0.26}, 0.06, 0.52, trousers));  // shins
  }
  o.parts.push_back(box_part({0, -0.1, 0.64 + 0.28}, {0.40, 0.24, 0.56}, shirt));
  for (int s : {-1, 1}) {
    o.parts.push_back(box_part({s * 0.24, 0.05, 0.85}, {0.09, 0.36, 0.09}, shirt));  // forearms
  }
  o.parts.push_back(sphere_part({0, -0.08, 1.33}, 0.11, skin));
  return o;
}

SceneObject make_backpack(Rng& rng) {
  SceneObject o = object("backpack", ObjectClass::Dynamic, "backpack");
  const std::uint32_t c = pick(rng, {rgb(25, 25, 30), rgb(30, 40, 90), rgb(150, 30, 30)});
  o.parts.push_back(box_part({0, 0, 0.21}, {0.32, 0.18, 0.42}, c));
  o.parts.push_back(box_part({0, 0.12, 0.14}, {0.26, 0.06, 0.2}, c));
  return o;
}

SceneObject make_jacket(Rng& rng) {
  SceneObject o = object("jacket", ObjectClass::Dynamic, "");
  const std::uint32_t c = pick(rng, {rgb(20, 20, 25), rgb(60, 50, 40), rgb(40, 60, 90)});
  o.parts.push_back(box_part({0, -0.255, 0.76}, {0.5, 0.04, 0.46}, c));  // down the back
  o.parts.push_back(box_part({0, -0.21, 0.99}, {0.5, 0.12, 0.03}, c));   // over the top
  return o;
}

SceneObject make_laptop(Rng& rng) {
  SceneObject o = object("laptop", ObjectClass::Dynamic, "laptop");
  const std::uint32_t c = pick(rng, {rgb(50, 50, 55), rgb(190, 190, 195)});
  o.parts.push_back(box_part({0, 0, 0.01}, {0.33, 0.23, 0.02}, c));
  const double a = -0.26;  // screen opened to about 105 degrees
  Eigen::Vector3d hinge(0, -0.115, 0.02);
  o.parts.push_back(
      box_part(hinge + rot_x(a) * Eigen::Vector3d(0, 0, 0.11), {0.33, 0.008, 0.22}, c, rot_x(a)));
  return o;
}

SceneObject make_monitor(Rng& rng) {
  SceneObject o = object("monitor", ObjectClass::Dynamic, "tv");
  const double w = rng.uniform(0.5, 0.62);
  o.parts.push_back(box_part({0, -0.05, 0.008}, {0.22, 0.18, 0.016}, rgb(30, 30, 30)));
  o.parts.push_back(box_part({0, -0.08, 0.08}, {0.05, 0.03, 0.14}, rgb(30, 30, 30)));
  o.parts.push_back(box_part({0, -0.05, 0.12 + w * 0.3}, {w, 0.04, w * 0.6}, rgb(18, 18, 20)));
  return o;
}

SceneObject make_cup(Rng& rng) {
  SceneObject o = object("cup", ObjectClass::Dynamic, "cup");
  o.parts.push_back(
      cylinder_part({0, 0, 0.0475}, 0.04, 0.095,
                    pick(rng, {rgb(240, 240, 240), rgb(200, 40, 40), rgb(40, 80, 200)})));
  return o;
}

SceneObject make_bicycle(Rng& rng) {
  SceneObject o = object("bicycle", ObjectClass::Dynamic, "bicycle");
  const std::uint32_t frame = pick(rng, {rgb(200, 30, 30), rgb(30, 30, 30), rgb(20, 120, 200)});
  const std::uint32_t tyre = rgb(35, 35, 35);
  const Eigen::Matrix3d axle_y = rot_x(kPi / 2);  // cylinder axis along y
  for (int s : {-1, 1})
    o.parts.push_back(cylinder_part({s * 0.52, 0, 0.34}, 0.34, 0.04, tyre, axle_y));
  o.parts.push_back(box_part({0, 0, 0.72}, {0.6, 0.035, 0.035}, frame));  // top tube
  const Eigen::Matrix3d down = Eigen::AngleAxisd(0.75, Eigen::Vector3d::UnitY()).matrix();
  o.parts.push_back(box_part({0.05, 0, 0.52}, {0.62, 0.04, 0.04}, frame, down));
  o.parts.push_back(box_part({-0.28, 0, 0.6}, {0.035, 0.035, 0.5}, frame));           // seat tube
  o.parts.push_back(box_part({-0.30, 0, 0.9}, {0.24, 0.1, 0.05}, rgb(20, 20, 20)));   // saddle
  o.parts.push_back(box_part({0.45, 0, 0.85}, {0.04, 0.56, 0.03}, rgb(60, 60, 60)));  // handlebar
  o.parts.push_back(box_part({0.46, 0, 0.6}, {0.035, 0.035, 0.52}, frame));           // fork
  return o;
}

SceneObject make_door_leaf(Rng& rng) {
  SceneObject o = object("door", ObjectClass::Static, "door");
  o.parts.push_back(box_part({0, 0, 1.025}, {0.9, 0.04, 2.05},
                             pick(rng, {rgb(140, 90, 50), rgb(200, 200, 190), rgb(90, 110, 140)})));
  o.parts.push_back(box_part({0.35, 0.04, 1.0}, {0.12, 0.04, 0.03}, rgb(180, 180, 180)));  // handle
  return o;
}

SceneObject make_can(Rng& rng) {
  SceneObject o = object("can", ObjectClass::Dynamic, "bottle");
  o.pickable = true;
  o.parts.push_back(
      cylinder_part({0, 0, 0.061}, 0.033, 0.122,
                    pick(rng, {rgb(200, 20, 20), rgb(180, 180, 190), rgb(20, 90, 200)})));
  return o;
}

SceneObject make_carton(Rng& rng) {
  SceneObject o = object("carton", ObjectClass::Dynamic, "");
  o.pickable = true;
  const double s = rng.uniform(0.07, 0.095), h = rng.uniform(0.17, 0.25);
  o.parts.push_back(
      box_part({0, 0, h / 2}, {s, s, h}, pick(rng, {rgb(240, 240, 240), rgb(250, 200, 40)})));
  return o;
}

SceneObject make_bottle(Rng& rng) {
  SceneObject o = object("bottle", ObjectClass::Dynamic, "bottle");
  o.pickable = true;
  const std::uint32_t c = pick(rng, {rgb(60, 140, 70), rgb(120, 170, 210), rgb(230, 230, 235)});
  o.parts.push_back(cylinder_part({0, 0, 0.09}, 0.037, 0.18, c));
  o.parts.push_back(cylinder_part({0, 0, 0.22}, 0.014, 0.08, c));
  return o;
}

SceneObject make_paper(Rng& rng) {
  SceneObject o = object("paper", ObjectClass::Dynamic, "");
  o.pickable = true;
  // A stack of paper or a crumpled ball: both are what the paper's robot picked up.
  if (rng.chance(0.5)) {
    o.parts.push_back(box_part({0, 0, 0.015}, {0.21, 0.297, 0.03}, rgb(245, 245, 240)));
  } else {
    o.parts.push_back(sphere_part({0, 0, 0.045}, 0.045, rgb(240, 240, 230)));
  }
  return o;
}

}  // namespace metaroom::sim
