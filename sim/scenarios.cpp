#include "sim/scenarios.hpp"

#include "sim/rng.hpp"
#include "sim/sweep_dir.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

namespace metaroom::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kSec = 1000000000LL;
constexpr std::int64_t kMonday = 1767571200LL * kSec;  // 2026-01-05T00:00:00Z
constexpr double kWallThickness = 0.12;

using Rect = Eigen::Vector4d;  // min x, min y, max x, max y (map frame)

bool overlaps(const Rect& a, const Rect& b, double margin) {
  return a[0] < b[2] + margin && b[0] < a[2] + margin && a[1] < b[3] + margin &&
         b[1] < a[3] + margin;
}

// ---------------------------------------------------------------------------------------------
// Room geometry: an axis-aligned rectangle (convex, as in the paper) with one door and one
// window. Wall k runs from its start corner along its direction with the room on its left.

struct Opening {
  int wall = 0;
  double s0 = 0, s1 = 0, z0 = 0, z1 = 0;  // along the wall from its start corner, and heights
};

struct RoomGeom {
  std::string name;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0, H = 2.7;
  Opening door, window;
  Eigen::Vector2d centre() const { return {0.5 * (x0 + x1), 0.5 * (y0 + y1)}; }
  double wall_length(int k) const { return (k % 2 == 0) ? x1 - x0 : y1 - y0; }
  // Wall frame: x along the wall, y into the room, z up; origin at the start corner.
  Eigen::Isometry3d wall_frame(int k) const {
    const double xs[4] = {x0, x1, x1, x0}, ys[4] = {y0, y0, y1, y1};
    return pose_xy_yaw(xs[k], ys[k], k * kPi / 2);
  }
};

SceneObject structure(const char* kind, ObjectClass cls) {
  SceneObject o;
  o.kind = kind;
  o.cls = cls;
  return o;
}

// Floor, ceiling, four walls with their openings, and what is seen through them (outside).
std::vector<SceneObject> build_structure(const RoomGeom& g, Rng& rng, std::uint32_t& next_id) {
  const double T = kWallThickness;
  const std::uint32_t wall_c =
      std::vector<std::uint32_t>{rgb(235, 232, 220), rgb(220, 225, 232),
                                 rgb(238, 228, 205)}[static_cast<std::size_t>(rng.integer(0, 2))];
  const std::uint32_t floor_c =
      std::vector<std::uint32_t>{rgb(150, 140, 130), rgb(120, 100, 80),
                                 rgb(100, 110, 120)}[static_cast<std::size_t>(rng.integer(0, 2))];
  std::vector<SceneObject> out;
  const Eigen::Vector2d c = g.centre();
  const double W = g.x1 - g.x0, D = g.y1 - g.y0;
  SceneObject floor = structure("floor", ObjectClass::Structure);
  floor.parts.push_back(box_part({0, 0, -0.025}, {W + 2 * T, D + 2 * T, 0.05}, floor_c));
  floor.T_map_object = pose_xy_yaw(c.x(), c.y(), 0.0);
  SceneObject ceiling = structure("ceiling", ObjectClass::Structure);
  ceiling.parts.push_back(
      box_part({0, 0, g.H + 0.025}, {W + 2 * T, D + 2 * T, 0.05}, rgb(245, 245, 245)));
  ceiling.T_map_object = floor.T_map_object;
  floor.id = next_id++;
  ceiling.id = next_id++;
  out.push_back(floor);
  out.push_back(ceiling);

  for (int k = 0; k < 4; ++k) {
    SceneObject wall = structure("wall", ObjectClass::Structure);
    const double L = g.wall_length(k);
    auto piece = [&](double s0, double s1, double z0, double z1) {
      if (s1 - s0 < 1e-3 || z1 - z0 < 1e-3) return;
      wall.parts.push_back(
          box_part({0.5 * (s0 + s1), -T / 2, 0.5 * (z0 + z1)}, {s1 - s0, T, z1 - z0}, wall_c));
    };
    const Opening* op = nullptr;
    if (g.door.wall == k) op = &g.door;
    if (g.window.wall == k) op = &g.window;
    if (op) {
      piece(-T, op->s0, 0, g.H);
      piece(op->s1, L + T, 0, g.H);
      piece(op->s0, op->s1, op->z1, g.H);
      piece(op->s0, op->s1, 0, op->z0);
    } else {
      piece(-T, L + T, 0, g.H);
    }
    wall.T_map_object = g.wall_frame(k);
    wall.id = next_id++;
    out.push_back(wall);
  }

  // Through the door: a hallway floor and its far wall.
  {
    SceneObject hall = structure("hallway", ObjectClass::Outside);
    const Opening& d = g.door;
    const double a = d.s0 - 1.5, b = d.s1 + 1.5, depth = 2.0;
    hall.parts.push_back(
        box_part({0.5 * (a + b), -T - depth / 2, -0.025}, {b - a, depth, 0.05}, floor_c));
    hall.parts.push_back(box_part({0.5 * (a + b), -T - depth - 0.05, g.H / 2}, {b - a, 0.1, g.H},
                                  rgb(200, 205, 190)));
    hall.parts.push_back(box_part({0.5 * (a + b) + 0.4, -T - depth + 0.02, 1.4}, {0.6, 0.03, 0.8},
                                  rgb(60, 90, 150)));  // a notice board
    hall.T_map_object = g.wall_frame(d.wall);
    hall.id = next_id++;
    out.push_back(hall);
  }
  // Through the window: the building opposite and a tree.
  {
    SceneObject view = structure("outside_view", ObjectClass::Outside);
    const Opening& w = g.window;
    const double a = w.s0 - 3.0, b = w.s1 + 3.0;
    view.parts.push_back(
        box_part({0.5 * (a + b), -T - 3.25, 2.0}, {b - a, 0.5, 8.0}, rgb(170, 120, 100)));
    view.parts.push_back(
        cylinder_part({0.5 * (w.s0 + w.s1), -T - 1.6, -0.5}, 0.12, 3.0, rgb(90, 70, 50)));
    view.parts.push_back(sphere_part({0.5 * (w.s0 + w.s1), -T - 1.6, 2.2}, 0.9, rgb(60, 120, 50)));
    view.T_map_object = g.wall_frame(w.wall);
    view.id = next_id++;
    out.push_back(view);
  }
  return out;
}

RoomGeom random_room(const std::string& name, const Eigen::Vector2d& centre, Rng& rng,
                     double min_side = 4.0, double max_side = 8.0) {
  RoomGeom g;
  g.name = name;
  const double W = rng.uniform(min_side, max_side), D = rng.uniform(min_side, max_side);
  g.x0 = centre.x() - W / 2;
  g.x1 = centre.x() + W / 2;
  g.y0 = centre.y() - D / 2;
  g.y1 = centre.y() + D / 2;
  g.H = rng.uniform(2.5, 3.0);
  g.door.wall = rng.integer(0, 3);
  g.window.wall = (g.door.wall + rng.integer(1, 3)) % 4;
  const double Ld = g.wall_length(g.door.wall);
  g.door.s0 = rng.uniform(0.3, Ld - 1.2);
  g.door.s1 = g.door.s0 + 0.9;
  g.door.z0 = 0.0;
  g.door.z1 = 2.1;
  const double Lw = g.wall_length(g.window.wall);
  const double ww = rng.uniform(1.2, std::min(2.2, Lw - 1.0));
  g.window.s0 = rng.uniform(0.5, Lw - ww - 0.5);
  g.window.s1 = g.window.s0 + ww;
  g.window.z0 = rng.uniform(0.8, 1.0);
  g.window.z1 = std::min(g.H - 0.3, 2.2);
  return g;
}

// ---------------------------------------------------------------------------------------------
// Free-space bookkeeping on the floor of one room.

struct FloorPlan {
  const RoomGeom* g = nullptr;
  std::vector<Rect> occupied;
  std::vector<Rect> keepout_tall;  // in front of the window: nothing taller than its sill
  std::vector<Rect> keepout;       // the door's swing and the robot at the waypoint

  explicit FloorPlan(const RoomGeom& geom) : g(&geom) {
    const Eigen::Vector2d c = geom.centre();
    keepout.push_back(Rect(c.x() - 0.6, c.y() - 0.6, c.x() + 0.6, c.y() + 0.6));
    keepout.push_back(opening_rect(geom.door, 1.1, 0.15));
    keepout_tall.push_back(opening_rect(geom.window, 0.5, 0.0));
  }
  Rect opening_rect(const Opening& o, double depth, double extra) const {
    const Eigen::Isometry3d F = g->wall_frame(o.wall);
    const Eigen::Vector3d a = F * Eigen::Vector3d(o.s0 - extra, 0, 0);
    const Eigen::Vector3d b = F * Eigen::Vector3d(o.s1 + extra, depth, 0);
    return Rect(std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::max(a.x(), b.x()),
                std::max(a.y(), b.y()));
  }
  bool free(const Rect& r, bool tall, double margin = 0.05) const {
    if (r[0] < g->x0 + 0.01 || r[1] < g->y0 + 0.01 || r[2] > g->x1 - 0.01 || r[3] > g->y1 - 0.01) {
      return false;
    }
    for (const Rect& k : keepout) {
      if (overlaps(r, k, 0.0)) return false;
    }
    if (tall) {
      for (const Rect& k : keepout_tall) {
        if (overlaps(r, k, 0.0)) return false;
      }
    }
    for (const Rect& o : occupied) {
      if (overlaps(r, o, margin)) return false;
    }
    return true;
  }
};

bool is_tall(const SceneObject& o) {
  Eigen::Vector3d c, s;
  o.local_box(c, s);
  return c.z() + s.z() / 2 > 0.85;
}

// Places `o` with its back against a random wall; false when no free spot was found.
bool place_on_wall(SceneObject& o, FloorPlan& fp, Rng& rng, int tries = 200) {
  Eigen::Vector3d c, s;
  o.local_box(c, s);
  const bool tall = is_tall(o);
  for (int t = 0; t < tries; ++t) {
    const int k = rng.integer(0, 3);
    const double L = fp.g->wall_length(k);
    if (L < s.x() + 0.1) continue;
    const double along = rng.uniform(s.x() / 2 + 0.05, L - s.x() / 2 - 0.05) - c.x();
    const double off = 0.01 - (c.y() - s.y() / 2);
    o.T_map_object = fp.g->wall_frame(k) * pose_xy_yaw(along, off, 0.0);
    const Rect r = o.footprint_map();
    if (fp.free(r, tall)) {
      fp.occupied.push_back(r);
      return true;
    }
  }
  return false;
}

// Places `o` freely on the floor; `near`/`radius` limit where (radius <= 0: anywhere).
bool place_on_floor(SceneObject& o, FloorPlan& fp, Rng& rng, const Eigen::Vector2d* near,
                    double radius, int tries = 60) {
  const bool tall = is_tall(o);
  for (int t = 0; t < tries; ++t) {
    double x, y;
    if (near && radius > 0) {
      const double a = rng.uniform(0, 2 * kPi), r = radius * std::sqrt(rng.uniform(0.05, 1.0));
      x = near->x() + r * std::cos(a);
      y = near->y() + r * std::sin(a);
    } else {
      x = rng.uniform(fp.g->x0, fp.g->x1);
      y = rng.uniform(fp.g->y0, fp.g->y1);
    }
    o.T_map_object = pose_xy_yaw(x, y, rng.uniform(-kPi, kPi));
    const Rect r = o.footprint_map();
    if (fp.free(r, tall)) {
      fp.occupied.push_back(r);
      return true;
    }
  }
  return false;
}

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() < 1e-4 &&
         (a.linear() - b.linear()).cwiseAbs().maxCoeff() < 1e-6;
}

// ---------------------------------------------------------------------------------------------
// Schedules: every object's state at every observation of its room.

struct ObjState {
  bool present = false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::string anomaly;
  bool carried = false;
};

enum class Behaviour {
  Static,         // always there
  AppearsAt,      // a new cupboard: absent before `at`, then stays
  MovesOnceAt,    // a desk moved once at `at` to pose1 (anomaly static_moved)
  VanishesAt,     // a static thing gone from `at` on (anomaly static_vanished)
  SemiDynamic,    // present often, moves sometimes
  DynamicFloor,   // comes and goes, anywhere on the floor
  DynamicOnDesk,  // comes and goes, on a desk
  OnChair,        // a sitting person or a jacket, with the chair `chair`
  OutOfPlaceAt,   // only at `at`, somewhere it never is (anomaly out_of_place)
};

struct Entry {
  SceneObject obj;
  Behaviour b = Behaviour::Static;
  int at = -1;
  Eigen::Isometry3d pose0 = Eigen::Isometry3d::Identity(), pose1 = Eigen::Isometry3d::Identity();
  double p_present = 1.0, p_move = 0.0, move_radius = 2.0;
  int chair = -1;
  std::vector<ObjState> states;
};

struct RoomPlan {
  RoomGeom geom;
  std::vector<SceneObject> fixed;  // structure and outside
  std::vector<Entry> entries;
  std::vector<GtAnomaly> anomalies;
  std::vector<int> desks;  // entry indices
};

int event_index(double share, int n_obs) {
  if (n_obs < 2) return n_obs + 1000;  // never
  return std::clamp(static_cast<int>(std::lround(share * n_obs)), 1, n_obs - 1);
}

// A pose in front of a desk, facing it.
Eigen::Isometry3d chair_at_desk(const SceneObject& desk, const Eigen::Isometry3d& T_desk,
                                Rng& rng) {
  Eigen::Vector3d c, s;
  desk.local_box(c, s);
  const double x = rng.uniform(-s.x() / 4, s.x() / 4);
  const double y = s.y() / 2 + rng.uniform(0.3, 0.55);
  return T_desk * pose_xy_yaw(x, y, kPi + rng.normal(0.0, 0.3));
}

void simulate_schedule(RoomPlan& plan, int n_obs, Rng& rng) {
  for (Entry& e : plan.entries) e.states.assign(static_cast<std::size_t>(n_obs), ObjState{});
  for (int n = 0; n < n_obs; ++n) {
    FloorPlan fp(plan.geom);
    auto st = [&](Entry& e) -> ObjState& { return e.states[static_cast<std::size_t>(n)]; };
    // Static furniture first, with the spots of later arrivals reserved all along.
    for (Entry& e : plan.entries) {
      ObjState& s = st(e);
      switch (e.b) {
        case Behaviour::Static:
          s.present = true;
          s.T = e.pose0;
          break;
        case Behaviour::AppearsAt:
          s.present = n >= e.at;
          s.T = e.pose0;
          break;
        case Behaviour::MovesOnceAt:
          s.present = true;
          s.T = n >= e.at ? e.pose1 : e.pose0;
          if (n == e.at) s.anomaly = "static_moved";
          break;
        case Behaviour::VanishesAt:
          s.present = n < e.at;
          s.T = e.pose0;
          if (n == e.at) s.anomaly = "static_vanished";
          break;
        default:
          continue;
      }
      SceneObject o = e.obj;
      o.T_map_object = e.pose0;
      fp.occupied.push_back(o.footprint_map());
      if (e.b == Behaviour::MovesOnceAt) {
        o.T_map_object = e.pose1;
        fp.occupied.push_back(o.footprint_map());
      }
    }
    // Semi-dynamic things keep their place unless they move (or something now stands there).
    for (Entry& e : plan.entries) {
      if (e.b != Behaviour::SemiDynamic) continue;
      ObjState& s = st(e);
      const Eigen::Isometry3d prev = n == 0 ? e.pose0 : e.states[static_cast<std::size_t>(n - 1)].T;
      const double u_present = rng.uniform(), u_move = rng.uniform();
      s.present = n == 0 || u_present < e.p_present;
      s.T = prev;
      if (!s.present) continue;
      SceneObject o = e.obj;
      o.T_map_object = prev;
      const bool wants_move = n > 0 && u_move < e.p_move;
      if (!wants_move && fp.free(o.footprint_map(), is_tall(o))) {
        fp.occupied.push_back(o.footprint_map());
        continue;
      }
      bool placed = false;
      if (e.obj.kind == "chair" && !plan.desks.empty() && rng.chance(0.5)) {
        const Entry& d = plan.entries[static_cast<std::size_t>(plan.desks[static_cast<std::size_t>(
            rng.integer(0, static_cast<int>(plan.desks.size()) - 1))])];
        const ObjState& ds = d.states[static_cast<std::size_t>(n)];
        for (int t = 0; t < 20 && !placed && ds.present; ++t) {
          o.T_map_object = chair_at_desk(d.obj, ds.T, rng);
          if ((o.T_map_object.translation() - prev.translation()).norm() <= e.move_radius &&
              fp.free(o.footprint_map(), false)) {
            fp.occupied.push_back(o.footprint_map());
            placed = true;
          }
        }
      }
      if (!placed) {
        const Eigen::Vector2d here = prev.translation().head<2>();
        placed = place_on_floor(o, fp, rng, &here, e.move_radius);
      }
      if (placed) {
        s.T = o.T_map_object;
        continue;
      }
      o.T_map_object = prev;  // could not move: stays, if its old place is still free
      if (fp.free(o.footprint_map(), is_tall(o))) {
        fp.occupied.push_back(o.footprint_map());
      } else {
        s.present = false;  // nowhere to stand: taken out of the room this time
      }
    }
    // Things that come and go.
    for (Entry& e : plan.entries) {
      ObjState& s = st(e);
      const double u = rng.uniform();
      switch (e.b) {
        case Behaviour::DynamicFloor: {
          s.present = u < e.p_present;
          if (!s.present) break;
          SceneObject o = e.obj;
          s.present = place_on_floor(o, fp, rng, nullptr, 0.0);
          s.T = o.T_map_object;
          break;
        }
        case Behaviour::OutOfPlaceAt: {
          s.present = n == e.at;
          if (!s.present) break;
          SceneObject o = e.obj;
          s.present = place_on_floor(o, fp, rng, nullptr, 0.0, 400);
          s.T = o.T_map_object;
          if (s.present) s.anomaly = "out_of_place";
          break;
        }
        case Behaviour::OnChair: {
          const Entry& chair = plan.entries[static_cast<std::size_t>(e.chair)];
          const ObjState& cs = chair.states[static_cast<std::size_t>(n)];
          s.present = cs.present && u < e.p_present;
          s.T = cs.T;
          break;
        }
        default:
          break;
      }
    }
    // Things on desks: each desk keeps its own list of occupied top areas.
    std::map<int, std::vector<Rect>> tops;
    for (Entry& e : plan.entries) {
      if (e.b != Behaviour::DynamicOnDesk) continue;
      ObjState& s = st(e);
      s.present = rng.uniform() < e.p_present;
      if (!s.present || plan.desks.empty()) {
        s.present = false;
        continue;
      }
      const int di = plan.desks[static_cast<std::size_t>(
          rng.integer(0, static_cast<int>(plan.desks.size()) - 1))];
      const Entry& desk = plan.entries[static_cast<std::size_t>(di)];
      const ObjState& ds = desk.states[static_cast<std::size_t>(n)];
      Eigen::Vector3d dc, dsz, ic, isz;
      desk.obj.local_box(dc, dsz);
      e.obj.local_box(ic, isz);
      const double r = 0.5 * std::hypot(isz.x(), isz.y());
      s.present = false;
      if (!ds.present || dsz.x() < 2 * r + 0.05 || dsz.y() < 2 * r + 0.05) continue;
      for (int t = 0; t < 30 && !s.present; ++t) {
        const double x = rng.uniform(-dsz.x() / 2 + r + 0.02, dsz.x() / 2 - r - 0.02);
        const double y = rng.uniform(-dsz.y() / 2 + r + 0.02, dsz.y() / 2 - r - 0.02);
        const Rect local(x - r, y - r, x + r, y + r);
        bool clear = true;
        for (const Rect& q : tops[di]) clear = clear && !overlaps(local, q, 0.02);
        if (!clear) continue;
        tops[di].push_back(local);
        const double yaw = (e.obj.kind == "monitor" || e.obj.kind == "laptop")
                               ? rng.normal(0.0, 0.25)
                               : rng.uniform(-kPi, kPi);
        s.T = ds.T * pose_xy_yaw(x, y, yaw, desk.obj.support_height);
        s.present = true;
      }
    }
  }
}

// One office room: furniture, things and their behaviours. Ids are base + 1, base + 2, ...
RoomPlan plan_office_room(const std::string& name, const Eigen::Vector2d& centre, int room_index,
                          int n_rooms, int n_obs, std::uint64_t seed) {
  Rng rng(derive_seed(seed, "room", static_cast<std::uint64_t>(room_index)));
  RoomPlan plan;
  plan.geom = random_room(name, centre, rng);
  std::uint32_t next_id = static_cast<std::uint32_t>(1000 * (room_index + 1) + 1);
  plan.fixed = build_structure(plan.geom, rng, next_id);
  FloorPlan fp(plan.geom);
  auto add = [&](SceneObject o, Behaviour b) -> Entry& {
    o.id = next_id++;
    Entry e;
    e.obj = std::move(o);
    e.b = b;
    e.pose0 = e.obj.T_map_object;
    plan.entries.push_back(std::move(e));
    return plan.entries.back();
  };
  const double area = (plan.geom.x1 - plan.geom.x0) * (plan.geom.y1 - plan.geom.y0);
  const int n_desks = area > 35 ? 3 : 2;
  for (int i = 0; i < n_desks; ++i) {
    SceneObject d = make_desk(rng);
    if (place_on_wall(d, fp, rng)) {
      plan.desks.push_back(static_cast<int>(plan.entries.size()));
      add(d, Behaviour::Static);
    }
  }
  {
    SceneObject c = make_cupboard(rng);
    if (place_on_wall(c, fp, rng)) add(c, Behaviour::Static);
  }
  {
    SceneObject s = make_shelf(rng);
    if (place_on_wall(s, fp, rng)) {
      // Planted anomaly (issue 7): in the second room a shelf vanishes late in the week.
      const bool vanish = n_rooms > 1 && room_index == 1 % n_rooms;
      Entry& e = add(s, vanish ? Behaviour::VanishesAt : Behaviour::Static);
      if (vanish) e.at = event_index(0.76, n_obs);
    }
  }
  if (room_index % 3 == 2) {
    SceneObject c = make_couch(rng);
    if (place_on_wall(c, fp, rng)) add(c, Behaviour::Static);
  }
  {
    SceneObject c = make_cupboard(rng);
    c.kind = "cupboard";
    if (place_on_wall(c, fp, rng)) {
      Entry& e = add(c, Behaviour::AppearsAt);  // the new cupboard that stays
      e.at = event_index(0.33, n_obs);
    }
  }
  if (!plan.desks.empty()) {  // the desk that is moved once: its new place is reserved
    Entry& d = plan.entries[static_cast<std::size_t>(plan.desks[0])];
    SceneObject moved = d.obj;
    if (place_on_wall(moved, fp, rng)) {
      d.b = Behaviour::MovesOnceAt;
      d.at = event_index(0.62, n_obs);
      d.pose1 = moved.T_map_object;
    }
  }
  // Semi-dynamic things: one chair per desk and one more, bins, cardboard boxes.
  std::vector<int> chairs;
  for (std::size_t i = 0; i <= plan.desks.size(); ++i) {
    SceneObject c = make_chair(rng);
    bool ok = false;
    if (i < plan.desks.size()) {
      const Entry& d = plan.entries[static_cast<std::size_t>(plan.desks[i])];
      for (int t = 0; t < 20 && !ok; ++t) {
        c.T_map_object = chair_at_desk(d.obj, d.pose0, rng);
        ok = fp.free(c.footprint_map(), false);
      }
      if (ok) fp.occupied.push_back(c.footprint_map());
    }
    if (!ok) ok = place_on_floor(c, fp, rng, nullptr, 0.0);
    if (!ok) continue;
    chairs.push_back(static_cast<int>(plan.entries.size()));
    Entry& e = add(c, Behaviour::SemiDynamic);
    e.p_present = 0.93;
    e.p_move = 0.3;
  }
  for (int i = 0, n = rng.integer(1, 2); i < n; ++i) {
    SceneObject b = make_bin(rng);
    if (!place_on_floor(b, fp, rng, nullptr, 0.0)) continue;
    Entry& e = add(b, Behaviour::SemiDynamic);
    e.p_present = 0.97;
    e.p_move = 0.15;
    e.move_radius = 1.0;
  }
  for (int i = 0, n = rng.integer(1, 2); i < n; ++i) {
    SceneObject b = make_cardboard_box(rng);
    if (!place_on_floor(b, fp, rng, nullptr, 0.0)) continue;
    Entry& e = add(b, Behaviour::SemiDynamic);
    e.p_present = 0.85;
    e.p_move = 0.25;
  }
  // Dynamic things.
  add(make_person_standing(rng), Behaviour::DynamicFloor).p_present = 0.35;
  add(make_person_standing(rng), Behaviour::DynamicFloor).p_present = 0.2;
  if (!chairs.empty()) {
    Entry& sit = add(make_person_sitting(rng), Behaviour::OnChair);
    sit.chair = chairs[0];
    sit.p_present = 0.35;
    if (chairs.size() > 1) {
      Entry& jacket = add(make_jacket(rng), Behaviour::OnChair);
      jacket.chair = chairs[1];
      jacket.p_present = 0.3;
    }
  }
  add(make_backpack(rng), Behaviour::DynamicFloor).p_present = 0.3;
  add(make_laptop(rng), Behaviour::DynamicOnDesk).p_present = 0.5;
  add(make_monitor(rng), Behaviour::DynamicOnDesk).p_present = 0.6;
  add(make_cup(rng), Behaviour::DynamicOnDesk).p_present = 0.5;
  add(make_cup(rng), Behaviour::DynamicOnDesk).p_present = 0.4;
  // Planted anomaly (issue 7): a bicycle, a kind never seen indoors, in the third room once.
  if (n_rooms > 2 && room_index == 2) {
    Entry& e = add(make_bicycle(rng), Behaviour::OutOfPlaceAt);
    e.at = event_index(0.86, n_obs);
  }
  Rng srng(derive_seed(seed, "schedule", static_cast<std::uint64_t>(room_index)));
  simulate_schedule(plan, n_obs, srng);
  return plan;
}

// A chair of room `from` visits room `to` at one observation: absent from its own room then,
// present where its history says it never is (anomaly out_of_place, by track).
void plant_visiting_chair(RoomPlan& from, RoomPlan& to, int at, std::uint64_t seed) {
  if (at >= static_cast<int>(to.entries.empty() ? 0 : to.entries[0].states.size())) return;
  for (Entry& e : from.entries) {
    if (e.obj.kind != "chair" || e.b != Behaviour::SemiDynamic) continue;
    Entry guest;
    guest.obj = e.obj;
    guest.b = Behaviour::OutOfPlaceAt;
    guest.at = at;
    guest.states.assign(to.entries[0].states.size(), ObjState{});
    // Find a free spot among everything present in `to` at that observation.
    FloorPlan fp(to.geom);
    for (const Entry& o : to.entries) {
      const ObjState& s = o.states[static_cast<std::size_t>(at)];
      if (!s.present) continue;
      SceneObject so = o.obj;
      so.T_map_object = s.T;
      fp.occupied.push_back(so.footprint_map());
    }
    Rng rng(derive_seed(seed, "visit"));
    SceneObject placed = e.obj;
    if (!place_on_floor(placed, fp, rng, nullptr, 0.0, 400)) return;
    ObjState& gs = guest.states[static_cast<std::size_t>(at)];
    gs.present = true;
    gs.T = placed.T_map_object;
    gs.anomaly = "out_of_place";
    if (static_cast<std::size_t>(at) < e.states.size()) {
      e.states[static_cast<std::size_t>(at)].present = false;
      // Objects on the chair cannot stay without it.
      for (Entry& o : from.entries) {
        if (o.b == Behaviour::OnChair && &from.entries[static_cast<std::size_t>(o.chair)] == &e) {
          o.states[static_cast<std::size_t>(at)].present = false;
        }
      }
    }
    to.entries.push_back(std::move(guest));
    return;
  }
}

// ---------------------------------------------------------------------------------------------
// Ground truth and output.

GtObject gt_object(const SceneObject& o) {
  GtObject g;
  g.id = o.id;
  g.kind = o.kind;
  g.cls = o.cls;
  g.detector_class = o.detector_class;
  g.pickable = o.pickable;
  g.parts = o.parts;
  g.T_map_object = o.T_map_object;
  o.local_box(g.box_center, g.box_size);
  return g;
}

struct ObservationOut {
  std::string room;
  int index = 0;
  std::string sweep_id;
  std::string dir;
  std::int64_t start_ns = 0;
  json events = json::array();
};

std::string sweep_dir_name(int index, const std::string& sweep_id) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d_", index);
  return buf + sweep_id;
}

std::string sweep_id_for(const std::string& room, int index, const char* tag = nullptr) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d", index);
  return room + "-" + (tag ? std::string(tag) : std::string(buf));
}

// Renders one observation of a plan and writes it; returns what scenario.json lists.
ObservationOut write_observation(const GenerateOptions& opt, const std::string& scenario,
                                 const RoomPlan& plan, int room_index, int n,
                                 const std::string& sweep_id, std::int64_t start_ns,
                                 GenerateResult& result) {
  const std::size_t ni = static_cast<std::size_t>(n);
  GroundTruth gt;
  gt.scenario = scenario;
  gt.seed = opt.seed;
  gt.room = plan.geom.name;
  gt.sweep_id = sweep_id;
  gt.observation = n;
  std::vector<SceneObject> present = plan.fixed;
  for (const SceneObject& o : plan.fixed) {
    GtObject g = gt_object(o);
    g.present = true;
    gt.objects.push_back(g);
  }
  ObservationOut obs;
  obs.room = plan.geom.name;
  obs.index = n;
  obs.sweep_id = sweep_id;
  obs.dir = plan.geom.name + "/" + sweep_dir_name(n, sweep_id);
  obs.start_ns = start_ns;
  for (const Entry& e : plan.entries) {
    const ObjState& s = e.states[ni];
    const ObjState* prev = n > 0 ? &e.states[ni - 1] : nullptr;
    if (e.b == Behaviour::OutOfPlaceAt && !s.present && s.anomaly.empty()) continue;
    SceneObject o = e.obj;
    o.T_map_object = s.T;
    GtObject g = gt_object(o);
    g.present = s.present;
    g.carried = s.carried;
    g.anomaly = s.anomaly;
    g.appeared = prev && s.present && !prev->present;
    g.moved = prev && s.present && prev->present && !same_pose(s.T, prev->T);
    for (int k = 1; k <= n; ++k) {
      const ObjState& a = e.states[static_cast<std::size_t>(k - 1)];
      const ObjState& b = e.states[static_cast<std::size_t>(k)];
      if (a.present && b.present && !same_pose(a.T, b.T)) ++g.moves_so_far;
    }
    if (s.present) present.push_back(o);
    const char* event = nullptr;
    if (g.appeared) event = "appeared";
    if (g.moved) event = "moved";
    if (prev && prev->present && !s.present) event = "vanished";
    if (event) obs.events.push_back(json{{"object_id", o.id}, {"kind", o.kind}, {"event", event}});
    if (!s.anomaly.empty()) {
      GtAnomaly a;
      a.type = s.anomaly;
      a.object_id = o.id;
      a.room = plan.geom.name;
      a.observation = n;
      a.note = s.anomaly == "static_vanished" ? o.kind + " removed from the room"
               : s.anomaly == "static_moved"  ? o.kind + " moved to another wall"
                                              : o.kind + " where it never is";
      gt.anomalies.push_back(a);
    }
    gt.objects.push_back(std::move(g));
  }
  // The robot stops at the waypoint (room centre) give or take a few cm, facing anywhere.
  Rng prng(derive_seed(opt.seed, "pose", static_cast<std::uint64_t>(room_index), ni));
  const Eigen::Vector2d c = plan.geom.centre();
  gt.T_map_base = pose_xy_yaw(c.x() + prng.normal(0.0, 0.03), c.y() + prng.normal(0.0, 0.03),
                              prng.uniform(-kPi, kPi));
  gt.T_map_base_estimate =
      gt.T_map_base *
      localisation_error(opt.sensor,
                         derive_seed(opt.seed, "loc", static_cast<std::uint64_t>(room_index), ni));
  SimulatedSweep sim =
      simulate_sweep(present, gt.T_map_base, gt.T_map_base_estimate, opt.sensor,
                     derive_seed(opt.seed, "sweep", static_cast<std::uint64_t>(room_index), ni),
                     opt.detections, start_ns);
  sim.sweep.room = plan.geom.name;
  sim.sweep.robot = "sim-robot";
  sim.sweep.sweep_id = sweep_id;
  gt.frames = sim.frames;
  write_sweep_dir(opt.out / obs.dir, sim.sweep, &gt);
  result.sweeps += 1;
  result.frames += static_cast<int>(sim.sweep.frames.size());
  if (opt.progress) opt.progress(obs.dir);
  return obs;
}

json room_json(const RoomGeom& g) {
  return json{{"name", g.name},
              {"polygon", {{g.x0, g.y0}, {g.x1, g.y0}, {g.x1, g.y1}, {g.x0, g.y1}}},
              {"height", g.H},
              {"waypoint", {g.centre().x(), g.centre().y()}},
              {"door", {{"wall", g.door.wall}, {"from", g.door.s0}, {"to", g.door.s1}}},
              {"window", {{"wall", g.window.wall}, {"from", g.window.s0}, {"to", g.window.s1}}}};
}

json sensor_json(const SensorParams& s) {
  return json{{"width", s.width},
              {"height", s.height},
              {"hfov_deg", s.hfov_deg},
              {"vfov_deg", s.vfov_deg},
              {"pan_steps", s.pan_steps},
              {"tilts_deg", s.tilts_deg},
              {"min_range", s.min_range},
              {"max_range", s.max_range},
              {"noise", s.noise},
              {"loc_sigma_xy", s.loc_sigma_xy},
              {"loc_sigma_yaw_deg", s.loc_sigma_yaw_deg}};
}

void write_scenario_json(const GenerateOptions& opt, const std::string& scenario, const json& rooms,
                         const std::vector<ObservationOut>& obs, const json& anomalies,
                         const json& extra) {
  json list = json::array();
  for (const ObservationOut& o : obs) {
    list.push_back(json{{"room", o.room},
                        {"index", o.index},
                        {"sweep_id", o.sweep_id},
                        {"dir", o.dir},
                        {"start_ns", o.start_ns},
                        {"events", o.events}});
  }
  json j{{"format", "metaroom-scenario"},
         {"version", 1},
         {"scenario", scenario},
         {"seed", opt.seed},
         {"sensor", sensor_json(opt.sensor)},
         {"rooms", rooms},
         {"observations", list},
         {"anomalies", anomalies}};
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  std::ofstream out(opt.out / "scenario.json", std::ios::binary | std::ios::trunc);
  out << j.dump(1) << "\n";
  if (!out) throw SweepDirError((opt.out / "scenario.json").string() + ": write failed");
}

json anomalies_json(const std::vector<RoomPlan>& plans) {
  json a = json::array();
  for (const RoomPlan& p : plans) {
    for (const Entry& e : p.entries) {
      for (std::size_t n = 0; n < e.states.size(); ++n) {
        if (e.states[n].anomaly.empty()) continue;
        a.push_back(json{{"type", e.states[n].anomaly},
                         {"object_id", e.obj.id},
                         {"kind", e.obj.kind},
                         {"room", p.geom.name},
                         {"observation", n}});
      }
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// office-week

GenerateResult generate_office_week(const GenerateOptions& opt) {
  GenerateResult result;
  const int n_rooms = opt.rooms > 0 ? opt.rooms : 3;
  const int n_obs = opt.observations > 0 ? opt.observations : 21;
  if (n_rooms > 26) throw GenerateError("office-week: at most 26 rooms");
  std::vector<RoomPlan> plans;
  for (int r = 0; r < n_rooms; ++r) {
    const std::string name = std::string("office_") + static_cast<char>('a' + r);
    plans.push_back(
        plan_office_room(name, Eigen::Vector2d(12.0 * r, 0.0), r, n_rooms, n_obs, opt.seed));
  }
  if (n_rooms > 1) plant_visiting_chair(plans[0], plans[1], event_index(0.71, n_obs), opt.seed);
  // Three visits a day (09:00, 13:00, 17:00 UTC, rooms 15 minutes apart) over the week.
  Rng trng(derive_seed(opt.seed, "times"));
  std::vector<ObservationOut> obs;
  json rooms = json::array();
  for (const RoomPlan& p : plans) rooms.push_back(room_json(p.geom));
  for (int n = 0; n < n_obs; ++n) {
    const std::int64_t day = n / 3, slot = n % 3;
    for (int r = 0; r < n_rooms; ++r) {
      const std::int64_t start = kMonday + day * 86400 * kSec + (9 + 4 * slot) * 3600 * kSec +
                                 r * 900 * kSec +
                                 static_cast<std::int64_t>(trng.uniform(0.0, 300.0)) * kSec;
      const RoomPlan& p = plans[static_cast<std::size_t>(r)];
      obs.push_back(write_observation(opt, "office-week", p, r, n, sweep_id_for(p.geom.name, n),
                                      start, result));
    }
  }
  std::stable_sort(obs.begin(), obs.end(), [](const ObservationOut& a, const ObservationOut& b) {
    return a.start_ns < b.start_ns;
  });
  write_scenario_json(opt, "office-week", rooms, obs, anomalies_json(plans), json::object());
  return result;
}

// ---------------------------------------------------------------------------------------------
// before-after

GenerateResult generate_before_after(const GenerateOptions& opt) {
  GenerateResult result;
  const int n_pairs = opt.pairs > 0 ? opt.pairs : 12;
  std::vector<RoomPlan> plans;
  std::vector<ObservationOut> obs;
  json rooms = json::array();
  json pairs = json::array();
  int introduced_total = 0;
  for (int p = 0; p < n_pairs; ++p) {
    char name[16];
    std::snprintf(name, sizeof(name), "scene_%02d", p);
    Rng rng(derive_seed(opt.seed, "ba-room", static_cast<std::uint64_t>(p)));
    RoomPlan plan;
    plan.geom = random_room(name, Eigen::Vector2d(12.0 * p, 40.0), rng, 4.0, 6.0);
    std::uint32_t next_id = static_cast<std::uint32_t>(1000 * (p + 1) + 1);
    plan.fixed = build_structure(plan.geom, rng, next_id);
    FloorPlan fp(plan.geom);
    auto add = [&](SceneObject o, bool before) {
      o.id = next_id++;
      Entry e;
      e.obj = std::move(o);
      e.b = Behaviour::Static;
      e.states.resize(2);
      e.states[0].present = before;
      e.states[1].present = true;
      e.states[0].T = e.states[1].T = e.obj.T_map_object;
      plan.entries.push_back(std::move(e));
    };
    for (auto make : {make_desk, make_cupboard, make_shelf}) {
      SceneObject o = make(rng);
      if (place_on_wall(o, fp, rng)) add(o, true);
    }
    SceneObject chair = make_chair(rng);
    if (place_on_floor(chair, fp, rng, nullptr, 0.0)) add(chair, true);
    // Introduced between the scans, 0.9-2.6 m from the waypoint so the sweep sees them.
    const int n_new = rng.integer(9, 12);
    const Eigen::Vector2d c = plan.geom.centre();
    int placed = 0;
    json pair_objects = json::array();
    for (int i = 0; i < n_new; ++i) {
      SceneObject o;
      const int kind = rng.integer(0, 9);
      switch (kind) {
        case 0:
        case 1:
          o = make_can(rng);
          break;
        case 2:
        case 3:
          o = make_carton(rng);
          break;
        case 4:
          o = make_bottle(rng);
          break;
        case 5:
          o = make_paper(rng);
          break;
        case 6:
          o = make_chair(rng);
          break;
        case 7:
          o = make_cardboard_box(rng, rng.uniform(1.3, 1.7));
          o.kind = "large_box";
          break;
        case 8:
          o = make_backpack(rng);
          break;
        default:
          o = make_bin(rng);
          break;
      }
      for (int t = 0; t < 100; ++t) {
        const Eigen::Vector2d at = c;
        if (!place_on_floor(o, fp, rng, &at, 2.6, 1)) continue;
        // Near enough to be seen well, and in line of sight of the pan-tilt unit: the ray to
        // its box centre and near its top meets it first, and it hides no earlier arrival.
        bool ok = (o.T_map_object.translation().head<2>() - c).norm() >= 0.9;
        if (ok) {
          o.id = next_id;
          std::vector<SceneObject> scene = plan.fixed;
          for (const Entry& e : plan.entries) scene.push_back(e.obj);
          scene.push_back(o);
          const RayCaster caster(scene);
          const Eigen::Vector3f eye(static_cast<float>(c.x()), static_cast<float>(c.y()),
                                    static_cast<float>(opt.sensor.mount_height));
          auto seen = [&](const SceneObject& x) {
            Eigen::Vector3d bc, bs;
            x.local_box(bc, bs);
            for (const Eigen::Vector3d& q :
                 {bc, Eigen::Vector3d(bc + Eigen::Vector3d(0, 0, 0.4 * bs.z()))}) {
              const Eigen::Vector3f target = (x.T_map_object * q).cast<float>();
              if (caster.cast(eye, target - eye, 1.5f).label != x.id) return false;
            }
            return true;
          };
          ok = seen(o);
          for (const Entry& e : plan.entries) {
            if (ok && !e.states[0].present) ok = seen(e.obj);  // the earlier arrivals
          }
        }
        if (!ok) {
          fp.occupied.pop_back();
          continue;
        }
        add(o, false);
        plan.entries.back().obj.T_map_object = o.T_map_object;
        pair_objects.push_back(json{
            {"object_id", plan.entries.back().obj.id}, {"kind", o.kind}, {"pickable", o.pickable}});
        ++placed;
        break;
      }
    }
    introduced_total += placed;
    rooms.push_back(room_json(plan.geom));
    const std::int64_t start =
        kMonday + static_cast<std::int64_t>(p) * 86400 * kSec + 10 * 3600 * kSec;
    for (int n = 0; n < 2; ++n) {
      const std::string id = sweep_id_for(name, n, n == 0 ? "before" : "after");
      ObservationOut o =
          write_observation(opt, "before-after", plan, p, n, id, start + n * 1800 * kSec, result);
      obs.push_back(o);
    }
    pairs.push_back(json{{"room", name},
                         {"before", obs[obs.size() - 2].dir},
                         {"after", obs.back().dir},
                         {"introduced", pair_objects}});
    plans.push_back(std::move(plan));
  }
  // Mark the introduced objects in the "after" ground truth.
  for (const json& pr : pairs) {
    const fs::path dir = opt.out / pr["after"].get<std::string>();
    GroundTruth gt = read_ground_truth(dir);
    for (GtObject& g : gt.objects) {
      for (const json& io : pr["introduced"]) {
        if (io["object_id"].get<std::uint32_t>() == g.id) g.introduced = true;
      }
    }
    write_ground_truth(dir, gt);
  }
  write_scenario_json(opt, "before-after", rooms, obs, json::array(),
                      json{{"pairs", pairs}, {"introduced_objects", introduced_total}});
  return result;
}

// ---------------------------------------------------------------------------------------------
// corridor

// `corridor` (rich = false) is the paper's condition, section III-A: "a linear corridor ...
// assumed to be dynamic and low geometric feature environments". Each choice and its source:
//  - plain walls, floor and ceiling: "low geometric feature" (III-A; the abstract and I:
//    "environments with few geometric features", "straight corridors"). No notice boards,
//    radiator, extinguisher or side window: the paper names none.
//  - two door leaves: the doors are the paper's static objects (II-B, Fig. 2) and Fig. 5(c)
//    marks doors with blue symbols; the text gives neither their number nor their places, so
//    "a couple": one in each half of the stretch of wall the robot's camera sees while it
//    drives (2-9 m; ours, from the camera's view), each on a random wall.
//  - two cardboard boxes resting on the floor and a third carried by a person walking ahead of
//    the robot (III-A: "three cardboard boxes ... two are placed on the ground and the other was
//    carried by a person along the way"; Fig. 4: the box held by the person). Their placement,
//    the person's start and speed are those of `corridor-rich` (not given by the text).
//  - the robot driving 1.0 m five times, six frames, wheel odometry as ICP's initial guess
//    (III-A, II-E): as `corridor-rich`.
// The corridor's size, the far end's door opening and the sensor (4.5 m depth limit) are those
// of `corridor-rich` (the text gives none of them; the paper's L515 reaches about 9 m).
// `corridor-rich` (rich = true) is the corridor of sessions 1-5: doors every 2.2-3.2 m on both
// walls, notice boards, a radiator, a fire extinguisher and a glass opening: the same scene,
// frames and detections as `corridor` generated before session 6 (only the scenario's name in
// gt.json and scenario.json differs).
GenerateResult generate_corridor(const GenerateOptions& opt, bool rich) {
  GenerateResult result;
  const std::string scenario = rich ? "corridor-rich" : "corridor";
  const int runs = opt.observations > 0 ? opt.observations : 1;
  std::vector<ObservationOut> obs;
  json rooms = json::array();
  json sequences = json::array();
  for (int run = 0; run < runs; ++run) {
    Rng rng(derive_seed(opt.seed, "corridor", static_cast<std::uint64_t>(run)));
    RoomGeom g;
    g.name = "corridor";
    g.x0 = -1.5;
    g.x1 = 13.5;
    g.y0 = -1.1;
    g.y1 = 1.1;
    g.H = 2.6;
    // The "window" is the far end's glass door; the door is a side opening to an office.
    g.door = {1, 0.6, 1.5, 0.0, 2.1};  // end wall (x = x1)
    // Plain: no side opening; the window, of zero width, sits in the wall behind the start.
    g.window = rich ? Opening{0, 9.0, 10.4, 0.9, 2.2} : Opening{3, 1.0, 1.0, 0.9, 2.2};
    std::uint32_t next_id = 1;
    std::vector<SceneObject> present = build_structure(g, rng, next_id);
    for (int i = 0; i < 2 && !rich; ++i) {
      const double x = i == 0 ? rng.uniform(2.0, 5.0) : rng.uniform(5.5, 9.0);
      const bool left = rng.chance(0.5);
      SceneObject door = make_door_leaf(rng);
      door.T_map_object = pose_xy_yaw(x, left ? g.y1 - 0.01 : g.y0 + 0.01, left ? kPi : 0.0);
      door.id = next_id++;
      present.push_back(door);
    }
    // Doors along both walls, a radiator, a fire extinguisher, notice boards: static features.
    for (double x = 0.8; x < 12.5 && rich; x += rng.uniform(2.2, 3.2)) {
      const bool left = rng.chance(0.5);
      SceneObject door = make_door_leaf(rng);
      door.T_map_object = pose_xy_yaw(x, left ? g.y1 - 0.01 : g.y0 + 0.01, left ? kPi : 0.0);
      door.id = next_id++;
      present.push_back(door);
      if (rng.chance(0.6)) {
        SceneObject board = structure("notice_board", ObjectClass::Static);
        board.parts.push_back(
            box_part({0, 0.015, 1.5}, {rng.uniform(0.5, 1.0), 0.03, 0.6}, rgb(60, 90, 150)));
        const double bx = x + rng.uniform(1.0, 1.4);
        board.T_map_object = pose_xy_yaw(bx, left ? g.y0 + 0.0 : g.y1, left ? 0.0 : kPi);
        board.id = next_id++;
        present.push_back(board);
      }
    }
    if (rich) {
      SceneObject rad = structure("radiator", ObjectClass::Static);
      rad.parts.push_back(box_part({0, 0.05, 0.45}, {1.2, 0.1, 0.6}, rgb(230, 230, 230)));
      rad.T_map_object = pose_xy_yaw(rng.uniform(3.0, 8.0), g.y0, 0.0);
      rad.id = next_id++;
      present.push_back(rad);
      SceneObject ext = structure("fire_extinguisher", ObjectClass::Static);
      ext.parts.push_back(cylinder_part({0, 0, 0.3}, 0.08, 0.6, rgb(200, 20, 20)));
      ext.T_map_object = pose_xy_yaw(rng.uniform(2.0, 10.0), g.y1 - 0.1, 0.0);
      ext.id = next_id++;
      present.push_back(ext);
    }
    // Two cardboard boxes on the floor and a person carrying a third ahead of the robot.
    std::vector<SceneObject> boxes;
    for (int i = 0; i < 2; ++i) {
      SceneObject b = make_cardboard_box(rng);
      const double side = i == 0 ? -1.0 : 1.0;
      b.T_map_object =
          pose_xy_yaw(rng.uniform(2.5, 7.0), side * rng.uniform(0.45, 0.7), rng.uniform(-0.4, 0.4));
      b.id = next_id++;
      present.push_back(b);
    }
    SceneObject person = make_person_standing(rng);
    person.id = next_id++;
    SceneObject carried = make_cardboard_box(rng, 0.8);
    carried.id = next_id++;
    const double p0 = rng.uniform(2.2, 2.8), speed = rng.uniform(0.85, 1.1);
    const double py = rng.uniform(-0.3, 0.3);

    Sweep sweep;
    sweep.room = "corridor";
    sweep.robot = "sim-robot";
    sweep.sweep_id = sweep_id_for("corridor", run);
    sweep.start_ns = kMonday + 8 * 3600 * kSec + run * 600 * kSec;
    GroundTruth gt;
    gt.scenario = scenario;
    gt.seed = opt.seed;
    gt.room = "corridor";
    gt.sweep_id = sweep.sweep_id;
    gt.observation = run;
    SensorParams s = opt.sensor;
    const Intrinsics k = make_intrinsics(s);
    // The camera looks ahead, slightly down; the robot drives 1.0 m per frame along x.
    const Eigen::Isometry3d T_base_camera =
        base_to_camera(0.0, -10.0 * kPi / 180.0, s.mount_height);
    Rng mrng(derive_seed(opt.seed, "corridor-motion", static_cast<std::uint64_t>(run)));
    Eigen::Isometry3d T_map_base = pose_xy_yaw(0.0, mrng.normal(0.0, 0.05), mrng.normal(0.0, 0.02));
    const Eigen::Isometry3d T_map_odom = T_map_base;  // odometry starts where the robot is known
    Eigen::Isometry3d T_odom_base_est = Eigen::Isometry3d::Identity();
    std::vector<std::uint32_t> label_ids;
    json frames_gt = json::array();
    const int n_frames = 6;
    for (int f = 0; f < n_frames; ++f) {
      if (f > 0) {
        // True step: 1.0 m forward (its deviation: the speed's variation between frames,
        // opt.corridor_step_sigma) with small heading wobble; odometry: the same step with
        // wheel slip (scale), lateral creep and heading error.
        const Eigen::Isometry3d step = pose_xy_yaw(1.0 + mrng.normal(0.0, opt.corridor_step_sigma),
                                                   mrng.normal(0.0, 0.01), mrng.normal(0.0, 0.015));
        T_map_base = T_map_base * step;
        const Eigen::Isometry3d odo_step =
            step * pose_xy_yaw(mrng.normal(0.0, 0.08), mrng.normal(0.0, 0.04),
                               mrng.normal(0.0, 2.0 * kPi / 180.0));
        T_odom_base_est = T_odom_base_est * odo_step;
      }
      std::vector<SceneObject> scene = present;
      SceneObject pf = person, cf = carried;
      const double px = p0 + f * speed;
      pf.T_map_object = pose_xy_yaw(px, py, mrng.normal(0.0, 0.05));
      // Held at the person's side, as one carries a box with one arm: the robot following them
      // sees it (held in front, 0.38 m ahead, it was hidden behind the torso in every frame).
      cf.T_map_object = pf.T_map_object * pose_xy_yaw(0.05, -0.42, 0.0, 0.85);
      scene.push_back(pf);
      scene.push_back(cf);
      RayCaster caster(scene);
      const Eigen::Isometry3d T_true = T_map_base * T_base_camera;
      RenderedFrame rf =
          render_frame(caster, k, T_true, s,
                       derive_seed(opt.seed, "corridor-frame", static_cast<std::uint64_t>(run),
                                   static_cast<std::uint64_t>(f)));
      Frame fr;
      fr.width = k.width;
      fr.height = k.height;
      fr.intrinsics = k;
      fr.stamp_ns = sweep.start_ns + f * 2 * kSec;
      fr.T_map_camera = T_map_odom * T_odom_base_est * T_base_camera;
      fr.odometry = Odometry{T_odom_base_est, fr.stamp_ns};
      GtFrame gf;
      gf.T_map_camera = T_true;
      gf.T_map_base = T_map_base;
      if (opt.detections) {
        std::map<std::uint32_t, std::string> dc;
        for (const SceneObject& o : scene) dc[o.id] = o.detector_class;
        for (const SimDetection& d :
             detect(rf, k, dc, DetectorParams{},
                    derive_seed(opt.seed, "corridor-detect", static_cast<std::uint64_t>(run),
                                static_cast<std::uint64_t>(f)))) {
          fr.detections.push_back(d.detection);
          gf.detection_ids.push_back(d.object_id);
        }
      }
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%03d.pcd", f);
      gf.file = name;
      fr.cloud_camera = std::move(rf.cloud_camera);
      sweep.frames.push_back(std::move(fr));
      gt.frames.push_back(gf);
      frames_gt.push_back(
          json{{"frame", f}, {"person", {px, py}}, {"carried_box_to_person", 0.42}});
    }
    gt.T_map_base = gt.frames.front().T_map_base;
    gt.T_map_base_estimate = T_map_odom;
    for (const SceneObject& o : present) {
      GtObject go = gt_object(o);
      go.present = true;
      gt.objects.push_back(go);
    }
    // Moving objects: their pose at the last frame (per-frame poses are in scenario.json).
    SceneObject pf = person, cf = carried;
    pf.T_map_object = pose_xy_yaw(p0 + (n_frames - 1) * speed, py, 0.0);
    cf.T_map_object = pf.T_map_object * pose_xy_yaw(0.05, -0.42, 0.0, 0.85);
    GtObject gp = gt_object(pf);
    gp.present = true;
    gp.moved = true;
    GtObject gc = gt_object(cf);
    gc.present = true;
    gc.moved = true;
    gc.carried = true;
    gt.objects.push_back(gp);
    gt.objects.push_back(gc);
    ObservationOut o;
    o.room = "corridor";
    o.index = run;
    o.sweep_id = sweep.sweep_id;
    o.dir = "corridor/" + sweep_dir_name(run, sweep.sweep_id);
    o.start_ns = sweep.start_ns;
    write_sweep_dir(opt.out / o.dir, sweep, &gt);
    result.sweeps += 1;
    result.frames += n_frames;
    if (opt.progress) opt.progress(o.dir);
    obs.push_back(o);
    if (run == 0) rooms.push_back(room_json(g));
    sequences.push_back(json{{"dir", o.dir},
                             {"person_id", person.id},
                             {"carried_box_id", carried.id},
                             {"person_speed", speed},
                             {"frames", frames_gt}});
  }
  write_scenario_json(opt, scenario, rooms, obs, json::array(), json{{"sequences", sequences}});
  return result;
}

}  // namespace

bool parse_resolution(const std::string& s, int& width, int& height) {
  const auto x = s.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= s.size()) return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i != x && (s[i] < '0' || s[i] > '9')) return false;
  }
  if (x > 5 || s.size() - x - 1 > 5) return false;
  width = std::stoi(s.substr(0, x));
  height = std::stoi(s.substr(x + 1));
  return width > 0 && height > 0;
}

const std::vector<std::string>& scenario_names() {
  static const std::vector<std::string> names = {"office-week", "corridor", "corridor-rich",
                                                 "before-after"};
  return names;
}

SimulatedSweep simulate_sweep(const std::vector<SceneObject>& present,
                              const Eigen::Isometry3d& T_map_base,
                              const Eigen::Isometry3d& T_map_base_estimate,
                              const SensorParams& sensor, std::uint64_t seed, bool detections,
                              std::int64_t start_ns) {
  SimulatedSweep out;
  out.sweep.start_ns = start_ns;
  const RayCaster caster(present);
  const Intrinsics k = make_intrinsics(sensor);
  std::map<std::uint32_t, std::string> dc;
  for (const SceneObject& o : present) dc[o.id] = o.detector_class;
  const std::vector<Eigen::Isometry3d> poses = pan_tilt_poses(sensor);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Isometry3d T_true = T_map_base * poses[i];
    RenderedFrame rf = render_frame(caster, k, T_true, sensor, derive_seed(seed, "frame", i));
    Frame f;
    f.width = k.width;
    f.height = k.height;
    f.intrinsics = k;
    f.stamp_ns = start_ns + static_cast<std::int64_t>(i) *
                                static_cast<std::int64_t>(sensor.frame_period * 1e9);
    f.T_map_camera = T_map_base_estimate * poses[i];
    GtFrame g;
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03zu.pcd", i);
    g.file = name;
    g.T_map_camera = T_true;
    g.T_map_base = T_map_base;
    if (detections) {
      for (const SimDetection& d :
           detect(rf, k, dc, DetectorParams{}, derive_seed(seed, "detect", i))) {
        f.detections.push_back(d.detection);
        g.detection_ids.push_back(d.object_id);
      }
    }
    f.cloud_camera = std::move(rf.cloud_camera);
    out.sweep.frames.push_back(std::move(f));
    out.frames.push_back(std::move(g));
  }
  return out;
}

std::vector<SceneObject> example_room(std::uint64_t seed, Eigen::Isometry3d* T_map_base) {
  RoomPlan plan = plan_office_room("office_a", Eigen::Vector2d::Zero(), 0, 1, 1, seed);
  std::vector<SceneObject> out = plan.fixed;
  for (const Entry& e : plan.entries) {
    if (!e.states[0].present) continue;
    SceneObject o = e.obj;
    o.T_map_object = e.states[0].T;
    out.push_back(o);
  }
  if (T_map_base) *T_map_base = pose_xy_yaw(plan.geom.centre().x(), plan.geom.centre().y(), 0.0);
  return out;
}

GenerateResult generate(const GenerateOptions& options) {
  const auto& names = scenario_names();
  if (std::find(names.begin(), names.end(), options.scenario) == names.end()) {
    throw GenerateError("unknown scenario \"" + options.scenario +
                        "\" (known: office-week, corridor, corridor-rich, before-after)");
  }
  const SensorParams& s = options.sensor;
  if (s.width < 8 || s.height < 8 || s.width > 4096 || s.height > 4096) {
    throw GenerateError("resolution must be between 8x8 and 4096x4096");
  }
  if (s.pan_steps < 1 || s.tilts_deg.empty())
    throw GenerateError("need at least one pan-tilt position");
  if (!(s.min_range > 0 && s.max_range > s.min_range)) throw GenerateError("bad range limits");
  if (options.rooms < 0 || options.observations < 0 || options.pairs < 0) {
    throw GenerateError("rooms, observations and pairs must not be negative");
  }
  if (!(options.corridor_step_sigma >= 0.0 && options.corridor_step_sigma <= 0.5))
    throw GenerateError("corridor_step_sigma must be in [0, 0.5] m");
  if (options.out.empty()) throw GenerateError("no output directory given");
  std::error_code ec;
  fs::create_directories(options.out, ec);
  if (ec) throw GenerateError(options.out.string() + ": cannot create: " + ec.message());
  const auto t0 = std::chrono::steady_clock::now();
  GenerateResult r;
  if (options.scenario == "office-week") r = generate_office_week(options);
  if (options.scenario == "corridor") r = generate_corridor(options, false);
  if (options.scenario == "corridor-rich") r = generate_corridor(options, true);
  if (options.scenario == "before-after") r = generate_before_after(options);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace metaroom::sim
