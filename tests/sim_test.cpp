// The simulator checked against itself and against analytic answers: ray casting of known
// shapes, the accelerated cast against brute force, noise statistics of a flat wall, labels and
// flags of generated datasets against gt.json and the schedule, byte-identical reruns.

#include "sim/picture.hpp"
#include "sim/raycast.hpp"
#include "sim/rng.hpp"
#include "sim/scenarios.hpp"
#include "sim/sensor.hpp"
#include "sim/sweep_dir.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace metaroom;
using namespace metaroom::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Every directory a test makes is removed when the process ends.
struct Cleanup {
  std::vector<fs::path> dirs;
  ~Cleanup() {
    std::error_code ec;
    for (const fs::path& d : dirs) fs::remove_all(d, ec);
  }
};

fs::path fresh_dir(const std::string& name) {
  // Per process: ctest runs each test in its own process, possibly in parallel.
  const fs::path d =
      fs::temp_directory_path() / ("metaroom_sim_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  static Cleanup cleanup;
  cleanup.dirs.push_back(d);
  return d;
}

SceneObject single(GtPart part, std::uint32_t id, const Eigen::Isometry3d& T) {
  SceneObject o;
  o.id = id;
  o.kind = "thing";
  o.parts.push_back(part);
  o.T_map_object = T;
  return o;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A small generated dataset shared by several tests (generated once per process).
// Removes its directory when the process ends.
struct TempRoot {
  fs::path path;
  ~TempRoot() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

const fs::path& small_office_week() {
  static const TempRoot root{[] {
    const fs::path d = fresh_dir("office_week_small");
    GenerateOptions opt;
    opt.scenario = "office-week";
    opt.seed = 11;
    opt.out = d;
    opt.rooms = 3;
    opt.observations = 6;
    opt.sensor.width = 80;
    opt.sensor.height = 60;
    generate(opt);
    return d;
  }()};
  return root.path;
}

nlohmann::json read_json(const fs::path& f) {
  std::ifstream in(f);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(RayCast, HitsABoxFaceAtItsAnalyticDistance) {
  // Unit cube centred at (5, 0, 0), rotated 30 degrees about z; a ray along +x from the origin
  // hits its rotated face where the face plane crosses the x axis.
  const double a = 30.0 * kPi / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(5, 0, 0);
  const RayCaster rc({single(box_part({0, 0, 0}, {1, 1, 1}, 0xff0000), 7, T)});
  const Hit h = rc.cast(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), 100.0f);
  ASSERT_TRUE(h.hit());
  EXPECT_EQ(h.label, 7u);
  // The near face is at distance 0.5 from the centre along its normal (-cos a, -sin a).
  EXPECT_NEAR(h.t, 5.0 - 0.5 / std::cos(a), 1e-5);
  EXPECT_NEAR(h.cos_incidence, std::cos(a), 1e-5);
  // Missing it: a ray above the box.
  EXPECT_FALSE(rc.cast(Eigen::Vector3f(0, 0, 2), Eigen::Vector3f::UnitX(), 100.0f).hit());
  // t_max limits the hit.
  EXPECT_FALSE(rc.cast(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), 4.0f).hit());
}

TEST(RayCast, HitsCylinderSidesCapsAndSpheres) {
  const RayCaster rc(
      {single(cylinder_part({0, 0, 0}, 0.5, 2.0, 1), 1, Eigen::Isometry3d::Identity()),
       single(sphere_part({0, 0, 0}, 0.25, 2), 2,
              Eigen::Isometry3d(Eigen::Translation3d(0, 5, 0)))});
  // Side: from (-3, 0, 0.3) along +x hits x = -0.5.
  Hit h = rc.cast(Eigen::Vector3f(-3, 0, 0.3f), Eigen::Vector3f::UnitX(), 10.0f);
  ASSERT_TRUE(h.hit());
  EXPECT_NEAR(h.t, 2.5, 1e-5);
  EXPECT_EQ(h.label, 1u);
  // Off-centre side hit: y = 0.3 gives x = -sqrt(0.25 - 0.09) = -0.4.
  h = rc.cast(Eigen::Vector3f(-3, 0.3f, 0), Eigen::Vector3f::UnitX(), 10.0f);
  EXPECT_NEAR(h.t, 2.6, 1e-5);
  EXPECT_NEAR(h.cos_incidence, 0.4 / 0.5, 1e-5);
  // Cap: straight down from z = 3 hits the top cap at z = 1.
  h = rc.cast(Eigen::Vector3f(0.2f, 0.1f, 3), -Eigen::Vector3f::UnitZ(), 10.0f);
  EXPECT_NEAR(h.t, 2.0, 1e-5);
  EXPECT_NEAR(h.cos_incidence, 1.0, 1e-6);
  // Just outside the radius the cap is missed.
  EXPECT_FALSE(rc.cast(Eigen::Vector3f(0.51f, 0, 3), -Eigen::Vector3f::UnitZ(), 10.0f).hit());
  // Rays starting inside a primitive do not see it (the camera is never inside furniture):
  // from the cylinder's centre towards +y the sphere at y = 5 is the hit, at y = 4.75.
  h = rc.cast(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f::UnitY(), 10.0f);
  ASSERT_TRUE(h.hit());
  EXPECT_EQ(h.label, 2u);
  EXPECT_NEAR(h.t, 4.75, 1e-5);
  h = rc.cast(Eigen::Vector3f(0, 1, 0), Eigen::Vector3f::UnitY(), 10.0f);
  EXPECT_EQ(h.label, 2u);
  EXPECT_NEAR(h.t, 3.75, 1e-5);
  // A non-unit direction: t scales inversely.
  h = rc.cast(Eigen::Vector3f(0, 1, 0), 2.0f * Eigen::Vector3f::UnitY(), 10.0f);
  EXPECT_NEAR(h.t, 1.875, 1e-5);
}

TEST(RayCast, NearerObjectsOccludeFartherOnes) {
  Eigen::Isometry3d near = Eigen::Isometry3d(Eigen::Translation3d(2, 0, 0));
  Eigen::Isometry3d far = Eigen::Isometry3d(Eigen::Translation3d(4, 0, 0));
  const RayCaster rc({single(box_part({0, 0, 0}, {0.2, 3, 3}, 1), 20, far),
                      single(box_part({0, 0, 0}, {0.2, 0.5, 0.5}, 1), 10, near)});
  EXPECT_EQ(rc.cast(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), 10.f).label, 10u);
  EXPECT_EQ(rc.cast(Eigen::Vector3f::Zero(), Eigen::Vector3f(1, 0.3f, 0), 10.f).label, 20u);
}

TEST(RayCast, AcceleratedImageEqualsBruteForceOnAFurnishedRoom) {
  Eigen::Isometry3d T_map_base;
  const std::vector<SceneObject> room = example_room(3, &T_map_base);
  const RayCaster rc(room);
  SensorParams s;
  s.width = 96;
  s.height = 72;
  const Intrinsics k = make_intrinsics(s);
  std::size_t hits = 0, compared = 0;
  for (const Eigen::Isometry3d& T_base_camera : pan_tilt_poses(s)) {
    const Eigen::Isometry3d T = T_map_base * T_base_camera;
    std::vector<Hit> fast, slow;
    rc.cast_image(k, T, 4.6f, fast, true);
    rc.cast_image(k, T, 4.6f, slow, false);
    ASSERT_EQ(fast.size(), slow.size());
    for (std::size_t i = 0; i < fast.size(); ++i) {
      ASSERT_EQ(fast[i].primitive, slow[i].primitive) << "pixel " << i;
      ASSERT_EQ(fast[i].t, slow[i].t);
      hits += fast[i].hit() ? 1 : 0;
      ++compared;
    }
  }
  EXPECT_GT(hits, compared / 2);  // most rays hit something within range in a room
}

TEST(Sensor, FlatWallNoiseMatchesTheAxialModelAtSeveralRanges) {
  for (double range : {1.0, 2.0, 3.0, 4.0}) {
    // A large grey wall facing the camera (camera looks along map +x).
    Eigen::Isometry3d T_wall = Eigen::Isometry3d(Eigen::Translation3d(range + 0.05, 0, 0));
    const RayCaster rc({single(box_part({0, 0, 0}, {0.1, 20, 20}, 0x808080), 5, T_wall)});
    SensorParams s;
    s.width = 160;
    s.height = 120;
    s.random_dropout = 0.0;
    s.missing_region_rate = 0.0;
    const Intrinsics k = make_intrinsics(s);
    const Eigen::Isometry3d T_map_camera = base_to_camera(0.0, 0.0, 0.0);
    const RenderedFrame f = render_frame(rc, k, T_map_camera, s,
                                         derive_seed(1, "wall", static_cast<std::uint64_t>(range)));
    double sum = 0, sum2 = 0;
    std::size_t n = 0;
    for (const auto& p : f.cloud_camera.xyz) {
      if (!p.allFinite()) continue;
      // The true depth of every pixel is `range` (the wall is perpendicular to the axis).
      const double e = p.z() - range;
      sum += e;
      sum2 += e * e;
      ++n;
    }
    ASSERT_GT(n, 0.95 * k.width * k.height) << range;
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    const double expected = (0.0012 + 0.0019 * (range - 0.4) * (range - 0.4)) / std::sqrt(15.0);
    EXPECT_NEAR(sd, expected, 0.05 * expected) << "range " << range;
    EXPECT_LT(std::abs(mean), 4.0 * expected / std::sqrt(static_cast<double>(n))) << range;
  }
}

TEST(Sensor, ExactModeHasNoNoiseAndRespectsTheRangeLimits) {
  Eigen::Isometry3d T_wall = Eigen::Isometry3d(Eigen::Translation3d(2.0, 0, 0));
  const RayCaster rc({single(box_part({0, 0, 0}, {0.1, 20, 20}, 0x808080), 5, T_wall)});
  SensorParams s;
  s.width = 40;
  s.height = 30;
  s.noise = false;
  const Intrinsics k = make_intrinsics(s);
  const RenderedFrame f = render_frame(rc, k, base_to_camera(0, 0, 0), s, 1);
  for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
    ASSERT_NEAR(f.cloud_camera.xyz[i].z(), 1.95, 1e-5);
    ASSERT_EQ(f.cloud_camera.label[i], 5u);
  }
  s.max_range = 1.5;  // the wall is now too far: no returns, but the detector still sees it
  const RenderedFrame g = render_frame(rc, k, base_to_camera(0, 0, 0), s, 1);
  for (std::size_t i = 0; i < g.cloud_camera.size(); ++i) {
    ASSERT_FALSE(g.cloud_camera.xyz[i].allFinite());
    ASSERT_EQ(f.fate[i], PixelFate::kReturned);
    ASSERT_EQ(g.fate[i], PixelFate::kNoSurface);  // the cast stops at max_range + 0.1 m
  }
  s.max_range = 1.9;  // within the cast, beyond the limit: each pixel says why it has no return
  const RenderedFrame h = render_frame(rc, k, base_to_camera(0, 0, 0), s, 1);
  for (std::size_t i = 0; i < h.cloud_camera.size(); ++i) ASSERT_EQ(h.fate[i], PixelFate::kTooDeep);
}

TEST(Sensor, GrazingAndDarkSurfacesLoseReturns) {
  SensorParams s;
  s.width = 80;
  s.height = 60;
  s.random_dropout = 0.0;
  s.missing_region_rate = 0.0;
  const Intrinsics k = make_intrinsics(s);
  auto finite_share = [&](std::uint32_t colour, double yaw) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
    T.translation() = Eigen::Vector3d(2.5, 0, 0);
    const RayCaster rc({single(box_part({0, 0, 0}, {0.02, 30, 30}, colour), 5, T)});
    const RenderedFrame f = render_frame(rc, k, base_to_camera(0, 0, 0), s, 3);
    std::size_t n = 0, lost = 0, by_rule = 0;
    const PixelFate rule = colour == 0x050505 ? PixelFate::kDark : PixelFate::kGrazing;
    for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
      const bool returned = f.cloud_camera.xyz[i].allFinite();
      EXPECT_EQ(returned, f.fate[i] == PixelFate::kReturned);
      n += returned ? 1 : 0;
      const bool in_range = f.fate[i] != PixelFate::kNoSurface &&
                            f.fate[i] != PixelFate::kTooDeep && f.fate[i] != PixelFate::kTooNear;
      lost += !returned && in_range ? 1 : 0;
      by_rule += f.fate[i] == rule ? 1 : 0;
    }
    // Every return lost on the wall within the range limits is the rule's (dark on the black
    // one, grazing on the edge-on one: random holes and regions are off here).
    EXPECT_EQ(by_rule, lost);
    return static_cast<double>(n) / f.cloud_camera.size();
  };
  EXPECT_GT(finite_share(0x808080, 0.0), 0.99);
  EXPECT_LT(finite_share(0x050505, 0.0), 0.5);                 // black: mostly lost
  EXPECT_LT(finite_share(0x808080, 86.0 * kPi / 180.0), 0.3);  // nearly edge-on: mostly lost
}

TEST(Sensor, PanTiltPosesCoverTheFullCircleAtTheMountHeight) {
  SensorParams s;
  const auto poses = pan_tilt_poses(s);
  ASSERT_EQ(poses.size(), 28u);
  std::set<long> pans;
  for (const auto& T : poses) {
    EXPECT_NEAR(T.translation().z(), 1.6, 1e-12);
    const Eigen::Vector3d fwd = T.linear() * Eigen::Vector3d::UnitZ();  // optical axis
    pans.insert(std::lround(std::atan2(fwd.y(), fwd.x()) * 180.0 / kPi));
    // Image "down" (optical y) never points up: the camera is not upside down.
    EXPECT_LT((T.linear() * Eigen::Vector3d::UnitY()).z(), 1e-9);
  }
  EXPECT_EQ(pans.size(), 7u);
  // Tilt +40 looks up: the optical axis rises.
  EXPECT_GT((base_to_camera(0, 40 * kPi / 180, 1.6).linear() * Eigen::Vector3d::UnitZ()).z(), 0.6);
}

TEST(Generate, EveryLabelInEveryFrameIsAPresentObjectOfGtJson) {
  const auto dirs = list_sweep_dirs(small_office_week());
  ASSERT_EQ(dirs.size(), 18u);
  for (const fs::path& d : dirs) {
    const Sweep s = read_sweep_dir(d);
    const GroundTruth gt = read_ground_truth(d);
    ASSERT_EQ(gt.frames.size(), s.frames.size());
    std::set<std::uint32_t> seen;
    for (const Frame& f : s.frames) {
      ASSERT_EQ(f.cloud_camera.label.size(), f.cloud_camera.size());
      for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
        const std::uint32_t l = f.cloud_camera.label[i];
        if (!f.cloud_camera.xyz[i].allFinite()) {
          ASSERT_EQ(l, 0u);
          continue;
        }
        seen.insert(l);
      }
    }
    for (std::uint32_t l : seen) {
      const GtObject* o = gt.find(l);
      ASSERT_NE(o, nullptr) << d << ": label " << l;
      EXPECT_TRUE(o->present) << d << ": label " << l << " (" << o->kind << ") is not present";
    }
    // Structure is always seen.
    EXPECT_GT(seen.size(), 6u);
  }
}

TEST(Generate, PointsLieOnTheirObjectsInTheMapFrame) {
  const fs::path d = list_sweep_dirs(small_office_week()).front();
  const Sweep s = read_sweep_dir(d);
  const GroundTruth gt = read_ground_truth(d);
  std::size_t checked = 0;
  for (std::size_t f = 0; f < s.frames.size(); ++f) {
    const PointCloud& c = s.frames[f].cloud_camera;
    for (std::size_t i = 0; i < c.size(); i += 7) {
      if (!c.xyz[i].allFinite()) continue;
      const GtObject* o = gt.find(c.label[i]);
      ASSERT_NE(o, nullptr);
      const Eigen::Vector3d m = gt.frames[f].T_map_camera * c.xyz[i].cast<double>();
      const Eigen::Vector3d local = o->T_map_object.inverse() * m - o->box_center;
      // Within the object's box, allowing for depth noise (a few mm at these ranges).
      ASSERT_TRUE((local.cwiseAbs() - 0.5 * o->box_size).maxCoeff() < 0.03)
          << o->kind << " at " << m.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
}

TEST(Generate, LocalisationErrorIsSmallAndSharedByTheFramesOfASweep) {
  for (const fs::path& d : list_sweep_dirs(small_office_week())) {
    const Sweep s = read_sweep_dir(d);
    const GroundTruth gt = read_ground_truth(d);
    const Eigen::Isometry3d err = gt.T_map_base.inverse() * gt.T_map_base_estimate;
    EXPECT_LT(err.translation().norm(), 0.2);
    EXPECT_LT(Eigen::AngleAxisd(err.linear()).angle(), 5.0 * kPi / 180.0);
    for (std::size_t f = 0; f < s.frames.size(); ++f) {
      // T_est = T_base_est * T_base_camera and T_true = T_base_true * T_base_camera: the
      // pan-tilt part is exact, so est * true^-1 is the same base error for every frame.
      const Eigen::Isometry3d e = s.frames[f].T_map_camera * gt.frames[f].T_map_camera.inverse();
      const Eigen::Isometry3d e_base = gt.T_map_base_estimate * gt.T_map_base.inverse();
      ASSERT_LT((e.matrix() - e_base.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST(Generate, MovedPresentAndAppearedFlagsAgreeWithTheSchedule) {
  const fs::path root = small_office_week();
  const nlohmann::json scenario = read_json(root / "scenario.json");
  std::map<std::string, std::map<int, GroundTruth>> by_room;
  for (const auto& o : scenario["observations"]) {
    by_room[o["room"]][o["index"]] = read_ground_truth(root / o["dir"].get<std::string>());
  }
  ASSERT_EQ(by_room.size(), 3u);
  int moves = 0, appearances = 0;
  for (const auto& o : scenario["observations"]) {
    const GroundTruth& now = by_room[o["room"]][o["index"]];
    const int n = o["index"];
    std::map<std::uint32_t, std::string> events;
    for (const auto& e : o["events"]) events[e["object_id"]] = e["event"];
    for (const GtObject& g : now.objects) {
      if (n == 0) {
        EXPECT_FALSE(g.moved);
        EXPECT_FALSE(g.appeared);
        continue;
      }
      const GtObject* prev = by_room[o["room"]][n - 1].find(g.id);
      const bool was = prev && prev->present;
      const bool pose_changed =
          prev &&
          (prev->T_map_object.matrix() - g.T_map_object.matrix()).cwiseAbs().maxCoeff() > 1e-6;
      EXPECT_EQ(g.moved, g.present && was && pose_changed) << g.kind << " " << g.id;
      EXPECT_EQ(g.appeared, g.present && !was) << g.kind << " " << g.id;
      if (g.moved) {
        EXPECT_EQ(events[g.id], "moved");
      }
      if (g.appeared) {
        EXPECT_EQ(events[g.id], "appeared");
      }
      if (was && !g.present) {
        EXPECT_EQ(events[g.id], "vanished");
      }
      if (prev) {
        EXPECT_EQ(g.moves_so_far, prev->moves_so_far + (g.moved ? 1 : 0));
      }
      if (g.cls == ObjectClass::Structure || g.cls == ObjectClass::Outside) {
        EXPECT_TRUE(g.present && !g.moved);
      }
      moves += g.moved ? 1 : 0;
      appearances += g.appeared ? 1 : 0;
    }
  }
  EXPECT_GT(moves, 3);
  EXPECT_GT(appearances, 3);
}

TEST(Generate, RoomChangesAndAnomaliesArePlantedAndFlagged) {
  const fs::path root = small_office_week();
  const nlohmann::json scenario = read_json(root / "scenario.json");
  std::set<std::string> types;
  for (const auto& a : scenario["anomalies"]) types.insert(a["type"]);
  EXPECT_EQ(types, (std::set<std::string>{"out_of_place", "static_moved", "static_vanished"}));
  // Each listed anomaly is flagged on its object in that observation's gt.json.
  for (const auto& a : scenario["anomalies"]) {
    char dir[64];
    std::snprintf(dir, sizeof(dir), "%03d_", a["observation"].get<int>());
    const std::string room = a["room"];
    const fs::path d = root / room / (dir + room + "-" + std::string(dir).substr(0, 3));
    const GroundTruth gt = read_ground_truth(d);
    const GtObject* o = gt.find(a["object_id"]);
    ASSERT_NE(o, nullptr) << d;
    EXPECT_EQ(o->anomaly, a["type"].get<std::string>());
    EXPECT_FALSE(gt.anomalies.empty());
    if (a["type"] == "static_vanished") {
      EXPECT_FALSE(o->present);
    }
    if (a["type"] == "out_of_place") {
      EXPECT_TRUE(o->present);
    }
    if (a["type"] == "static_moved") {
      EXPECT_TRUE(o->moved);
    }
  }
  // The new cupboard of every room appears once and then stays.
  for (const char* room : {"office_a", "office_b", "office_c"}) {
    int appeared = 0;
    for (const fs::path& d : list_sweep_dirs(root)) {
      if (d.parent_path().filename() != room) continue;
      for (const GtObject& g : read_ground_truth(d).objects) {
        if (g.kind == "cupboard" && g.appeared) ++appeared;
      }
    }
    EXPECT_EQ(appeared, 1) << room;
  }
}

TEST(Generate, ObjectsRestOnTheFloorOrOnFurniture) {
  for (const fs::path& d : list_sweep_dirs(small_office_week())) {
    const GroundTruth gt = read_ground_truth(d);
    for (const GtObject& o : gt.objects) {
      if (!o.present || o.cls == ObjectClass::Structure || o.cls == ObjectClass::Outside) continue;
      const double base = o.T_map_object.translation().z();
      const double bottom = base + o.box_center.z() - 0.5 * o.box_size.z();
      if (o.kind == "jacket") continue;  // hangs on a chair
      if (std::abs(base) < 1e-9) {
        EXPECT_NEAR(bottom, 0.0, 1e-6) << o.kind;  // stands on the floor
      } else {
        // Stands on a desk top: some present desk has its top at this height under it.
        bool supported = false;
        for (const GtObject& s : gt.objects) {
          if (!s.present || s.kind != "desk") continue;
          const Eigen::Vector3d local = s.T_map_object.inverse() * o.T_map_object.translation();
          supported = supported || (std::abs(local.z() - 0.72) < 1e-6 &&
                                    std::abs(local.x()) <= 0.5 * s.box_size.x() &&
                                    std::abs(local.y()) <= 0.5 * s.box_size.y());
        }
        EXPECT_TRUE(supported) << o.kind << " " << o.id << " at " << base;
      }
    }
  }
}

TEST(Generate, SameSeedGivesByteIdenticalFilesAndAnotherSeedDoesNot) {
  auto run = [](const std::string& name, std::uint64_t seed) {
    GenerateOptions opt;
    opt.scenario = "office-week";
    opt.seed = seed;
    opt.out = fresh_dir(name);
    opt.rooms = 1;
    opt.observations = 2;
    opt.sensor.width = 64;
    opt.sensor.height = 48;
    generate(opt);
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(opt.out)) {
      if (e.is_regular_file()) files[fs::relative(e.path(), opt.out).string()] = slurp(e.path());
    }
    return files;
  };
  const auto a = run("det_a", 5), b = run("det_b", 5), c = run("det_c", 6);
  ASSERT_GT(a.size(), 50u);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
}

TEST(Generate, CorridorHasSixFramesOneMetreApartWithOdometryAndDetections) {
  GenerateOptions opt;
  opt.scenario = "corridor";
  opt.seed = 4;
  opt.out = fresh_dir("corridor");
  opt.sensor.width = 160;
  opt.sensor.height = 120;
  generate(opt);
  const auto dirs = list_sweep_dirs(opt.out);
  ASSERT_EQ(dirs.size(), 1u);
  const Sweep s = read_sweep_dir(dirs[0]);
  const GroundTruth gt = read_ground_truth(dirs[0]);
  ASSERT_EQ(s.frames.size(), 6u);
  std::set<std::string> classes;
  double odo_error = 0.0;
  for (std::size_t f = 0; f < 6; ++f) {
    ASSERT_TRUE(s.frames[f].odometry.has_value());
    if (f > 0) {
      const double step =
          (gt.frames[f].T_map_base.translation() - gt.frames[f - 1].T_map_base.translation())
              .norm();
      EXPECT_NEAR(step, 1.0, 0.05);
    }
    odo_error = std::max(
        odo_error,
        (s.frames[f].T_map_camera.translation() - gt.frames[f].T_map_camera.translation()).norm());
    ASSERT_EQ(gt.frames[f].detection_ids.size(), s.frames[f].detections.size());
    for (std::size_t k = 0; k < s.frames[f].detections.size(); ++k) {
      classes.insert(s.frames[f].detections[k].class_name);
      const GtObject* o = gt.find(gt.frames[f].detection_ids[k]);
      ASSERT_NE(o, nullptr);
      EXPECT_EQ(o->detector_class, s.frames[f].detections[k].class_name);
    }
  }
  EXPECT_GT(odo_error, 0.01);  // odometry drifts
  EXPECT_TRUE(classes.count("person") && classes.count("box")) << classes.size();
  // Two boxes on the floor and a carried one within lambda = 1 m of the person.
  int boxes = 0;
  const GtObject* person = nullptr;
  const GtObject* carried = nullptr;
  for (const GtObject& o : gt.objects) {
    if (o.kind == "cardboard_box") ++boxes;
    if (o.kind == "person") person = &o;
    if (o.carried) carried = &o;
  }
  EXPECT_EQ(boxes, 3);
  ASSERT_TRUE(person && carried);
  const Eigen::Vector3d pc = person->T_map_object * person->box_center;
  const Eigen::Vector3d cc = carried->T_map_object * carried->box_center;
  EXPECT_LT((pc - cc).norm(), 1.0);
}

// corridor_step_sigma: the robot's true step per frame deviates by N(0, sigma) (its speed's
// variation between frames). The default 0.01 is the scenario as before (same poses, same
// odometry); 0.2 spreads the five steps, and the odometry still errs about the true step.
TEST(Generate, TheCorridorStepVariesByTheGivenSigmaAndTheDefaultIsUnchanged) {
  auto steps_of = [](double sigma, const std::string& name, std::vector<double>* odo_minus_true) {
    GenerateOptions opt;
    opt.scenario = "corridor";
    opt.seed = 4;
    opt.out = fresh_dir(name);
    opt.sensor.width = 80;
    opt.sensor.height = 60;
    if (sigma >= 0.0) opt.corridor_step_sigma = sigma;
    generate(opt);
    const auto dirs = list_sweep_dirs(opt.out);
    EXPECT_EQ(dirs.size(), 1u);
    const Sweep s = read_sweep_dir(dirs[0]);
    const GroundTruth gt = read_ground_truth(dirs[0]);
    std::vector<double> steps;
    for (std::size_t f = 1; f < gt.frames.size(); ++f) {
      const double step =
          (gt.frames[f].T_map_base.translation() - gt.frames[f - 1].T_map_base.translation())
              .norm();
      steps.push_back(step);
      const double odo = (s.frames[f].odometry->T_odom_base.translation() -
                          s.frames[f - 1].odometry->T_odom_base.translation())
                             .norm();
      if (odo_minus_true) odo_minus_true->push_back(odo - step);
    }
    return steps;
  };
  std::vector<double> d_default, d_explicit, d_wide;
  const std::vector<double> plain = steps_of(-1.0, "step_default", &d_default);
  const std::vector<double> same = steps_of(0.01, "step_explicit", &d_explicit);
  const std::vector<double> wide = steps_of(0.2, "step_wide", &d_wide);
  ASSERT_EQ(plain.size(), 5u);
  ASSERT_EQ(wide.size(), 5u);
  EXPECT_EQ(plain, same);
  EXPECT_EQ(d_default, d_explicit);
  double spread = 0.0, odo_spread = 0.0;
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(plain[i], 1.0, 0.05) << i;
    spread = std::max(spread, std::abs(wide[i] - 1.0));
    odo_spread = std::max(odo_spread, std::abs(d_wide[i]));
  }
  EXPECT_GT(spread, 0.1) << "the steps vary";
  EXPECT_LT(odo_spread, 0.4) << "the odometry follows the true step, with its own error";
  GenerateOptions bad;
  bad.scenario = "corridor";
  bad.out = fresh_dir("step_bad");
  bad.corridor_step_sigma = -0.1;
  EXPECT_THROW(generate(bad), GenerateError);
}

TEST(Generate, TheCorridorIsThePapersLowFeatureOneAndCorridorRichTheFormerScene) {
  // `corridor` follows the paper's section III-A: plain walls, a couple of doors, two resting
  // boxes and one carried; `corridor-rich` keeps the corridor of sessions 1-5 (doors every
  // 2.2-3.2 m, notice boards, a radiator, an extinguisher). Both drive the same path.
  auto kinds = [](const std::string& scenario, std::vector<GtFrame>* frames) {
    GenerateOptions opt;
    opt.scenario = scenario;
    opt.seed = 4;
    opt.out = fresh_dir(scenario);
    opt.sensor.width = 32;
    opt.sensor.height = 24;
    generate(opt);
    const auto dirs = list_sweep_dirs(opt.out);
    EXPECT_EQ(dirs.size(), 1u);
    const GroundTruth gt = read_ground_truth(dirs.at(0));
    EXPECT_EQ(gt.scenario, scenario);
    *frames = gt.frames;
    std::map<std::string, int> n;
    for (const GtObject& o : gt.objects) ++n[o.kind];
    return n;
  };
  std::vector<GtFrame> plain_frames, rich_frames;
  auto plain = kinds("corridor", &plain_frames);
  auto rich = kinds("corridor-rich", &rich_frames);
  EXPECT_EQ(plain["door"], 2);
  EXPECT_EQ(plain["cardboard_box"], 3);
  EXPECT_EQ(plain["notice_board"] + plain["radiator"] + plain["fire_extinguisher"], 0);
  EXPECT_EQ(plain["outside_view"], 1);  // behind the start wall, out of every frame's view
  EXPECT_GE(rich["door"], 4);
  EXPECT_EQ(rich["radiator"], 1);
  EXPECT_EQ(rich["fire_extinguisher"], 1);
  EXPECT_EQ(rich["cardboard_box"], 3);
  ASSERT_EQ(plain_frames.size(), 6u);
  ASSERT_EQ(rich_frames.size(), 6u);
  for (std::size_t f = 0; f < 6; ++f) {
    EXPECT_TRUE(plain_frames[f].T_map_base.isApprox(rich_frames[f].T_map_base, 1e-12)) << f;
  }
}

TEST(Generate, BeforeAfterHasTenPairsAndOverAHundredIntroducedObjects) {
  GenerateOptions opt;
  opt.scenario = "before-after";
  opt.seed = 2;
  opt.out = fresh_dir("before_after");
  opt.sensor.width = 80;
  opt.sensor.height = 60;
  generate(opt);
  const nlohmann::json scenario = read_json(opt.out / "scenario.json");
  ASSERT_GE(scenario["pairs"].size(), 10u);
  int introduced = 0, pickable = 0;
  for (const auto& p : scenario["pairs"]) {
    const GroundTruth before = read_ground_truth(opt.out / p["before"].get<std::string>());
    const GroundTruth after = read_ground_truth(opt.out / p["after"].get<std::string>());
    // Every introduced object was placed in line of sight: the after sweep has points on it.
    std::map<std::uint32_t, int> points;
    for (const Frame& f : read_sweep_dir(opt.out / p["after"].get<std::string>()).frames) {
      for (std::uint32_t l : f.cloud_camera.label) ++points[l];
    }
    for (const GtObject& a : after.objects) {
      const GtObject* b = before.find(a.id);
      ASSERT_NE(b, nullptr);
      if (a.introduced) {
        ++introduced;
        pickable += a.pickable ? 1 : 0;
        EXPECT_TRUE(a.present && a.appeared && !b->present);
        EXPECT_GT(points[a.id], 0) << a.kind << " " << a.id;
      } else {
        EXPECT_EQ(a.present, b->present);
        EXPECT_TRUE(a.T_map_object.isApprox(b->T_map_object));
      }
    }
  }
  EXPECT_GT(introduced, 100);
  EXPECT_GT(pickable, 30);
  EXPECT_LT(pickable, introduced - 20);  // both classes well represented
}

TEST(Generate, BadOptionsAreClearErrors) {
  GenerateOptions opt;
  opt.scenario = "kitchen";
  opt.out = fresh_dir("bad");
  try {
    generate(opt);
    FAIL();
  } catch (const GenerateError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown scenario \"kitchen\""), std::string::npos);
  }
  opt.scenario = "office-week";
  opt.sensor.width = 0;
  EXPECT_THROW(generate(opt), GenerateError);
  opt.sensor.width = 64;
  opt.sensor.tilts_deg.clear();
  EXPECT_THROW(generate(opt), GenerateError);
  int w = 0, h = 0;
  EXPECT_TRUE(parse_resolution("320x240", w, h));
  EXPECT_EQ(w, 320);
  EXPECT_EQ(h, 240);
  for (const char* bad : {"320", "x240", "320x", "-3x4", "320x240x1", "axb", "0x10", "9999999x1"}) {
    EXPECT_FALSE(parse_resolution(bad, w, h)) << bad;
  }
}

TEST(Picture, WritesAPngOfAnObservation) {
  const fs::path d = list_sweep_dirs(small_office_week()).front();
  const fs::path png = fresh_dir("picture.png");
  const Sweep s = read_sweep_dir(d);
  const GroundTruth gt = read_ground_truth(d);
  const PictureResult r = write_topdown_png(s, &gt, png, PictureOptions{});
  EXPECT_GT(r.points, 1000u);
  const std::string bytes = slurp(png);
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  // Room 4-8 m plus what is seen through the openings, at 2 cm per pixel.
  EXPECT_GT(r.width, 150);
  EXPECT_LT(r.width, 1000);
}
