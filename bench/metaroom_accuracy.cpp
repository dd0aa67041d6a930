// Accuracy of the meta-room update (issue 4, "Accuracy") on the simulator's office-week. A plain
// harness, run by hand (not in ctest):
//
//   metaroom-sim generate --scenario office-week --seed S --out DIR --resolution 320x240 --quiet
//   metaroom_accuracy --data DIR [--data DIR2 ...] [--rooms office_a,office_c] [--orderings 6]
//                     [--cache DIR] [--frame-icp-iterations N] [--verbose] [--change-detail]
//
// Everything runs through the real pipeline: build_observation() on the sweep's frames at the
// robot's pose ESTIMATES (localisation error included), then update_metaroom() with the default
// CoreParams, identity registration guess. Ground truth (gt.json, the per-point `label` channel
// the pipeline carries but never reads) is used only to score. Observations are cached (--cache)
// because building them is stage 1's cost, not the meta-room's.
//
// Frames. The meta-room lives in the estimated frame of its first observation. For scoring, an
// observation k is mapped to the true map frame by C_k = T_map_base(true) * T_map_base_estimate^-1
// (the pan-tilt angles are exact, so one correction holds for the whole sweep), and a meta-room by
// the C of its first observation. The registration's ideal result for observation k is then
// C_first^-1 * C_k; its error is reported.
//
// Measures (definitions as in issue 4):
//   consistency   `--orderings` random orders of each room's observations -> meta-rooms; table
//                 row A column B = |A (-) B| / |A| at 1 cm (paper Table I), both in the true frame.
//   per point     room's last observation: static accuracy = share of structure/static points
//                 NOT in a dynamic cluster; dynamic accuracy = share of dynamic points (class
//                 dynamic, or semi_dynamic that has moved at least once before, i.e. was present
//                 at an earlier observation at another pose) IN a dynamic cluster.
//   completeness  seen static surface = union (1 cm voxels) over the room's observations of
//                 structure/static points within 2 cm of the FINAL static ground truth (so the
//                 desk's old place does not count); share within 2 cm of the final meta-room.
//                 Meta-room points within 2 cm of the final static ground-truth geometry (box /
//                 cylinder / sphere parts); meta-room points labelled `outside`.
//   convergence   (added + removed) / size before, for every update after the 10th observation;
//                 "room changed" = a structure/static object appeared, moved or vanished at that
//                 observation or at one of the 2 before it (the sliding window needs 3 to
//                 re-add). The new cupboard: share of its observed points within 2 cm of the
//                 meta-room after each update from its arrival; "in" at >= 90 %.
//   objects       every update: GT objects present with >= `min_points` points in the
//                 observation (DynamicClusterParams::min_points), dynamic as above, largest
//                 box side >= 10 cm; found when a dynamic cluster has >= half its points with the
//                 object's label. Precision: clusters whose majority label is a dynamic or
//                 semi-dynamic object (clusters of static objects that just arrived or moved are
//                 counted apart). Cups (8 cm) separately.

#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/metaroom.hpp"
#include "core/observation.hpp"
#include "core/plane_fit.hpp"
#include "core/surface.hpp"
#include "core/voxel_grid.hpp"
#include "daemon/config.hpp"
#include "sim/sweep_dir.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <tuple>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace fs = std::filesystem;
using namespace metaroom;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---------------------------------------------------------------------------------------------
// Observation cache: a plain binary dump (magic, count, origin, stamp, xyz, rgb, label).

constexpr std::uint32_t kMagic = 0x4d524f31;  // "MRO1"

bool save_observation(const fs::path& file, const Observation& o) {
  fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  const std::uint64_t n = o.cloud.size();
  const std::uint8_t has_rgb = o.cloud.has_rgb(), has_label = o.cloud.has_label();
  out.write(reinterpret_cast<const char*>(&kMagic), sizeof kMagic);
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(&has_rgb), 1);
  out.write(reinterpret_cast<const char*>(&has_label), 1);
  out.write(reinterpret_cast<const char*>(o.cloud.sensor_origin.data()), 3 * sizeof(float));
  out.write(reinterpret_cast<const char*>(&o.stamp_ns), sizeof o.stamp_ns);
  out.write(reinterpret_cast<const char*>(o.cloud.xyz.data()),
            static_cast<std::streamsize>(n * sizeof(Eigen::Vector3f)));
  if (has_rgb)
    out.write(reinterpret_cast<const char*>(o.cloud.rgb.data()),
              static_cast<std::streamsize>(n * sizeof(std::uint32_t)));
  if (has_label)
    out.write(reinterpret_cast<const char*>(o.cloud.label.data()),
              static_cast<std::streamsize>(n * sizeof(std::uint32_t)));
  return static_cast<bool>(out);
}

/// The pixel pitch build_observation gives the sweep in `dir` (1 / sqrt(fx fy) of its first
/// frame), read from sweep.json alone: the cache does not hold it (the cache files stay in the
/// format other binaries share). 0 when sweep.json has no intrinsics.
double sweep_pixel_pitch(const fs::path& dir) {
  std::ifstream in(dir / "sweep.json");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("frames") || j["frames"].empty()) return 0.0;
  const auto& k = j["frames"][0].value("intrinsics", nlohmann::json::object());
  const double fx = k.value("fx", 0.0), fy = k.value("fy", 0.0);
  return fx > 0.0 && fy > 0.0 ? 1.0 / std::sqrt(fx * fy) : 0.0;
}

bool load_observation(const fs::path& file, Observation& o) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::uint32_t magic = 0;
  std::uint64_t n = 0;
  std::uint8_t has_rgb = 0, has_label = 0;
  in.read(reinterpret_cast<char*>(&magic), sizeof magic);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  in.read(reinterpret_cast<char*>(&has_rgb), 1);
  in.read(reinterpret_cast<char*>(&has_label), 1);
  if (!in || magic != kMagic || n > 100000000ull) return false;
  in.read(reinterpret_cast<char*>(o.cloud.sensor_origin.data()), 3 * sizeof(float));
  in.read(reinterpret_cast<char*>(&o.stamp_ns), sizeof o.stamp_ns);
  o.cloud.xyz.resize(n);
  in.read(reinterpret_cast<char*>(o.cloud.xyz.data()),
          static_cast<std::streamsize>(n * sizeof(Eigen::Vector3f)));
  o.cloud.rgb.resize(has_rgb ? n : 0);
  o.cloud.label.resize(has_label ? n : 0);
  if (has_rgb)
    in.read(reinterpret_cast<char*>(o.cloud.rgb.data()),
            static_cast<std::streamsize>(n * sizeof(std::uint32_t)));
  if (has_label)
    in.read(reinterpret_cast<char*>(o.cloud.label.data()),
            static_cast<std::streamsize>(n * sizeof(std::uint32_t)));
  return static_cast<bool>(in);
}

// ---------------------------------------------------------------------------------------------
// Ground-truth geometry: distance from a point to the solids of a set of objects, with a grid
// of 10 cm cells listing the parts whose (grown) bounding box touches each cell.

struct Part {
  Eigen::Isometry3f T_part_map;
  Shape shape;
  Eigen::Vector3f half;  ///< half extents (cylinder: r, r, h/2; sphere: r, r, r)
};

float distance_to_part(const Part& p, const Eigen::Vector3f& x) {
  const Eigen::Vector3f q = p.T_part_map * x;
  switch (p.shape) {
    case Shape::Box:
      return (q.cwiseAbs() - p.half).cwiseMax(0.f).norm();
    case Shape::Cylinder: {
      const float radial = std::max(0.f, std::hypot(q.x(), q.y()) - p.half.x());
      const float axial = std::max(0.f, std::abs(q.z()) - p.half.z());
      return std::hypot(radial, axial);
    }
    case Shape::Sphere:
      return std::max(0.f, q.norm() - p.half.x());
  }
  return 1e9f;
}

/// Distance from `x` to the SURFACE of a part (inside a solid too, where distance_to_part() is 0):
/// how far a meta-room sample lies from the true wall, on either side of it.
float surface_distance_to_part(const Part& p, const Eigen::Vector3f& x) {
  const Eigen::Vector3f q = p.T_part_map * x;
  switch (p.shape) {
    case Shape::Box: {
      const Eigen::Vector3f d = q.cwiseAbs() - p.half;
      return d.maxCoeff() > 0.f ? d.cwiseMax(0.f).norm() : -d.maxCoeff();
    }
    case Shape::Cylinder: {
      const float radial = std::hypot(q.x(), q.y()) - p.half.x();
      const float axial = std::abs(q.z()) - p.half.z();
      if (radial > 0.f || axial > 0.f)
        return std::hypot(std::max(0.f, radial), std::max(0.f, axial));
      return -std::max(radial, axial);
    }
    case Shape::Sphere:
      return std::abs(q.norm() - p.half.x());
  }
  return 1e9f;
}

class GtGeometry {
 public:
  GtGeometry(const std::vector<const GtObject*>& objects, float reach) : reach_(reach) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
    std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> boxes;
    for (const GtObject* o : objects) {
      for (const GtPart& gp : o->parts) {
        const Eigen::Isometry3d T_map_part = o->T_map_object * gp.T_object_part;
        Part p;
        p.T_part_map = T_map_part.inverse().cast<float>();
        p.shape = gp.shape;
        p.half = (0.5 * gp.size).cast<float>();
        Eigen::Vector3f blo = Eigen::Vector3f::Constant(1e9f), bhi = -blo;
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3d corner((c & 1 ? 0.5 : -0.5) * gp.size.x(),
                                       (c & 2 ? 0.5 : -0.5) * gp.size.y(),
                                       (c & 4 ? 0.5 : -0.5) * gp.size.z());
          const Eigen::Vector3f w = (T_map_part * corner).cast<float>();
          blo = blo.cwiseMin(w);
          bhi = bhi.cwiseMax(w);
        }
        blo.array() -= reach;
        bhi.array() += reach;
        lo = lo.cwiseMin(blo);
        hi = hi.cwiseMax(bhi);
        parts_.push_back(p);
        boxes.emplace_back(blo, bhi);
      }
    }
    if (parts_.empty()) return;
    origin_ = lo;
    for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>((hi[a] - lo[a]) / kCell) + 1;
    cells_.resize(static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2]);
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      int c0[3], c1[3];
      for (int a = 0; a < 3; ++a) {
        c0[a] = std::clamp(static_cast<int>((boxes[i].first[a] - lo[a]) / kCell), 0, dims_[a] - 1);
        c1[a] = std::clamp(static_cast<int>((boxes[i].second[a] - lo[a]) / kCell), 0, dims_[a] - 1);
      }
      for (int x = c0[0]; x <= c1[0]; ++x)
        for (int y = c0[1]; y <= c1[1]; ++y)
          for (int z = c0[2]; z <= c1[2]; ++z)
            cells_[(static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0] + x].push_back(
                static_cast<std::uint32_t>(i));
    }
  }

  /// True when `x` is within `reach` of one of the solids.
  bool near(const Eigen::Vector3f& x) const {
    if (parts_.empty()) return false;
    int c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = static_cast<int>(std::floor((x[a] - origin_[a]) / kCell));
      if (c[a] < 0 || c[a] >= dims_[a]) return false;
    }
    for (std::uint32_t i :
         cells_[(static_cast<std::size_t>(c[2]) * dims_[1] + c[1]) * dims_[0] + c[0]])
      if (distance_to_part(parts_[i], x) <= reach_) return true;
    return false;
  }

  /// Distance from `x` to the nearest solid's surface (inside or out) among the parts near its
  /// cell; a large value when none is within `reach`.
  float surface_distance(const Eigen::Vector3f& x) const {
    float best = 1e9f;
    if (parts_.empty()) return best;
    int c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = static_cast<int>(std::floor((x[a] - origin_[a]) / kCell));
      if (c[a] < 0 || c[a] >= dims_[a]) return best;
    }
    for (std::uint32_t i :
         cells_[(static_cast<std::size_t>(c[2]) * dims_[1] + c[1]) * dims_[0] + c[0]])
      best = std::min(best, surface_distance_to_part(parts_[i], x));
    return best;
  }

 private:
  static constexpr float kCell = 0.1f;
  float reach_;
  std::vector<Part> parts_;
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  int dims_[3] = {0, 0, 0};
  std::vector<std::vector<std::uint32_t>> cells_;
};

bool is_static(const GtObject* o) {
  return o && (o->cls == ObjectClass::Structure || o->cls == ObjectClass::Static);
}

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() < 1e-4 &&
         (a.linear() - b.linear()).cwiseAbs().maxCoeff() < 1e-6;
}

// ---------------------------------------------------------------------------------------------
// One room's data.

struct RoomObs {
  fs::path dir;
  GroundTruth gt;
  Observation obs;
  Eigen::Isometry3d C = Eigen::Isometry3d::Identity();  ///< estimated map -> true map
  /// Object id -> "dynamic" for scoring (class dynamic, or semi-dynamic seen before elsewhere).
  std::set<std::uint32_t> dynamic_ids;
  std::set<std::uint32_t> static_changed;  ///< static objects that appeared/moved/vanished here
};

/// --range-scaled-outliers: the same as --set observation.outlier_range_scaled=1
/// (remove_range_scaled_outliers() instead of SOR in build_observation); use your own --cache.
bool g_range_scaled_outliers = false;
/// --publish-surface R: the same as --set publish.surface_radius=R (the meta-room as published
/// by the daemon, core/metaroom.hpp published_cloud(): what consistency and completeness
/// measure; the update, its registration target and the per-update measures keep the raw core).
double g_publish_surface = 0.0;

/// The meta-room as the daemon stores and publishes it (core + shell layer, denoised with
/// PublishParams), the same core function the daemon calls.
PointCloud published_as_measured(const MetaRoom& m, const PublishParams& publish) {
  return published_cloud(m, publish);
}

std::vector<RoomObs> load_room(const std::string& room, const std::vector<fs::path>& dirs,
                               const fs::path& cache, const CoreParams& params, double& seconds) {
  std::vector<RoomObs> out;
  for (const fs::path& d : dirs) {
    RoomObs o;
    o.dir = d;
    o.gt = read_ground_truth(d);
    const fs::path file = cache / room / (d.filename().string() + ".obs");
    if (cache.empty() || !load_observation(file, o.obs)) {
      const auto t0 = Clock::now();
      const Sweep sweep = read_sweep_dir(d);
      ObservationParams op = params.observation;
      if (g_range_scaled_outliers) op.outlier_range_scaled = true;
      ObservationResult r = build_observation(sweep, op);
      seconds += since(t0);
      std::fprintf(stderr, "  built %s: %zu points, %.1f s\n", d.filename().c_str(),
                   r.observation.cloud.size(), since(t0));
      if (!r.ok) {
        std::fprintf(stderr, "%s: observation failed: %s\n", d.c_str(), r.failure.c_str());
        continue;
      }
      o.obs = r.observation;
      if (!cache.empty()) save_observation(file, o.obs);
    } else {
      o.obs.pixel_pitch = sweep_pixel_pitch(d);
    }
    o.C = o.gt.T_map_base * o.gt.T_map_base_estimate.inverse();
    out.push_back(std::move(o));
  }
  std::sort(out.begin(), out.end(),
            [](const RoomObs& a, const RoomObs& b) { return a.gt.observation < b.gt.observation; });
  // Dynamic ids and static changes need the history of each object.
  std::map<std::uint32_t, std::vector<Eigen::Isometry3d>> seen_at;  // poses where it was present
  std::map<std::uint32_t, bool> was_present;
  for (RoomObs& o : out) {
    for (const GtObject& g : o.gt.objects) {
      const bool before = was_present.count(g.id) && was_present[g.id];
      if (g.cls == ObjectClass::Dynamic && g.present) o.dynamic_ids.insert(g.id);
      if (g.cls == ObjectClass::SemiDynamic && g.present) {
        bool moved = g.moves_so_far > 0;
        for (const auto& T : seen_at[g.id]) moved = moved || !same_pose(T, g.T_map_object);
        if (moved) o.dynamic_ids.insert(g.id);
      }
      if (is_static(&g) && &o != &out.front() && (g.present != before || g.moved))
        o.static_changed.insert(g.id);
      if (g.present) seen_at[g.id].push_back(g.T_map_object);
      was_present[g.id] = g.present;
    }
  }
  return out;
}

PointCloud to_true(const PointCloud& c, const Eigen::Isometry3d& C) { return transformed(c, C); }

double share_within(const PointCloud& p, const PointCloud& q, double d) {
  if (p.empty()) return 1.0;
  DifferenceParams dp;
  dp.distance = d;
  const DifferenceResult r = difference(p, q, dp);
  return 1.0 - static_cast<double>(r.indices.size()) / static_cast<double>(p.size());
}

struct Stats {
  double sum = 0, max = 0;
  std::size_t n = 0;
  void add(double v) {
    sum += v;
    max = std::max(max, v);
    ++n;
  }
  double mean() const { return n ? sum / static_cast<double>(n) : 0.0; }
};

struct Totals {
  // per point, last observation of each room
  std::size_t static_pts = 0, static_ok = 0, dyn_pts = 0, dyn_ok = 0;
  // per point, every update from the 11th observation on
  std::size_t static_pts_all = 0, static_ok_all = 0, dyn_pts_all = 0, dyn_ok_all = 0;
  // objects
  std::size_t obj = 0, obj_found = 0, cups = 0, cups_found = 0;
  std::size_t clusters = 0, clusters_dynamic = 0, clusters_static_change = 0;
  std::size_t semi_unmoved_clusters = 0;
  // completeness
  Stats seen_covered, mr_near_static, mr_outside;
  // convergence
  Stats change_quiet, change_changed;
  std::size_t quiet_over = 0;
  std::vector<int> cupboard_delay;  // observations after arrival until "in" (-1 never)
  // consistency
  Stats consistency;
  // registration
  Stats reg_err_t, reg_err_r;
  std::size_t reg_failed = 0, updates = 0;
  double update_seconds = 0, registration_seconds = 0;
  // the random orders' registrations against the truth (the summary above is the chronological
  // run's): a misregistered update leaves a ghost surface that the window can absorb
  Stats order_reg_err;
  std::size_t order_reg_off = 0;  // updates off by more than 5 mm
};

struct Options {
  std::vector<fs::path> data;
  std::set<std::string> rooms;
  int orderings = 6;
  fs::path cache;
  int frame_icp_iterations = -1;
  bool verbose = false;
  std::set<std::uint32_t> trace;    ///< --trace: object ids followed through every update
  bool hole_detail = false;         ///< --hole-detail: where the shell's lateral holes come from
  bool consistency_detail = false;  ///< --consistency-detail: decompose each pair's A (-) B
  bool edge_trace = false;   ///< --edge-trace: the last observation's lost dynamic points by cause
  bool piece_trace = false;  ///< --piece-trace: the last observation's unreported components
  bool furniture_detail = false;        ///< --furniture-detail: the never-moved furniture's A (-) B
  std::set<std::uint32_t> patch_trace;  ///< --patch-trace: these objects' tops per update
  /// --check-incremental: the chronological run publishes every version both ways
  /// (published_cloud vs published_cloud_incremental) and compares them bit for bit.
  bool check_incremental = false;
  std::vector<std::string> sets;  ///< --set section.key=value: any config key (daemon/config.cpp)
  std::set<int>
      only_orders;  ///< --only-orders: build just these random orders (0-based; empty: all)
  /// --layer-ks: with the shell layer on, also score the layer as if it published a cube once
  /// seen by K observations, for each K (the layer never feeds back into the core, so one run
  /// gives every K: convergence of the chronological run and the consistency table).
  /// Each rule "K" or "K:F": a cube enters once seen by >= K observations and by >= F of the
  /// observations merged so far (F 0 when omitted); entered cubes stay.
  std::vector<std::pair<int, double>> layer_ks;
  /// --dump-holes: write every shell-hole point added after the 10th observation, in the true
  /// frame ("observation x y z label" per line), for bench/dropout_trace.
  fs::path dump_holes;
  bool change_detail = false;  ///< --change-detail: each update's additions/removals by label
};

/// --layer-ks: a layer rule replayed on the layer's counts after every update (the layer never
/// feeds back into the core, so one run scores every rule). Entered cubes stay entered.
struct LayerRule {
  int K = 2;
  double F = 0;
  std::vector<char> entered;
  std::size_t count = 0;
  /// Enters the cubes that now qualify (`merged`: observations merged so far); returns how many.
  std::size_t update(const ShellLayer& l, std::uint64_t merged) {
    entered.resize(l.candidates.size(), 0);
    std::size_t fresh = 0;
    for (std::size_t i = 0; i < l.seen.size(); ++i)
      if (!entered[i] && l.seen[i] >= static_cast<std::uint32_t>(K) &&
          static_cast<double>(l.seen[i]) >= F * static_cast<double>(merged)) {
        entered[i] = 1;
        ++fresh;
      }
    count += fresh;
    return fresh;
  }
  PointCloud published(const MetaRoom& m) const {
    PointCloud out = m.cloud;
    for (std::size_t i = 0; i < entered.size(); ++i)
      if (entered[i]) out.push_from(m.shell_layer.candidates, i);
    return out;
  }
  std::string name() const {
    char b[64];
    std::snprintf(b, sizeof b, "K=%d F=%.2f", K, F);
    return b;
  }
};

/// Runs the room's observations in `order` through update_metaroom(); returns the meta-room.
MetaRoom build(const std::vector<RoomObs>& obs, const std::vector<std::size_t>& order,
               const CoreParams& params, Totals& t,
               const std::function<void(std::size_t, const UpdateResult&, const MetaRoom&)>& each) {
  MetaRoom mr;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const RoomObs& o = obs[order[k]];
    const auto t0 = Clock::now();
    const UpdateResult r = update_metaroom(mr, o.obs, params);
    t.update_seconds += since(t0);
    t.registration_seconds += r.seconds.registration;
    ++t.updates;
    if (!r.ok) {
      ++t.reg_failed;
      std::printf("    update %zu (obs %d) failed: %s\n", k, o.gt.observation, r.failure.c_str());
      continue;
    }
    if (each) each(k, r, mr);
  }
  return mr;
}

/// --change-detail: what one chronological update added (per stage) and removed, by GT label,
/// to tell a quiet update's real content from noise (issue 4, convergence). Per slice: share
/// within 2 cm of the static GT at this observation; how many earlier observations had a sample
/// in the same or a neighbouring 2 cm voxel (a surface seen long ago vs one seen for the first
/// time); share that lands where an earlier update removed meta-room points (came back).
/// --edge-trace: the last observation's dynamic points that no dynamic cluster holds, per object
/// and by cause (issue 4's dynamic accuracy): cropped; within the range-scaled difference
/// distance of the updated meta-room (its own label there: absorbed; the floor: the foot;
/// another surface: a side), and whether within tolerance of a cluster holding the object; or in
/// the difference, in a component under the size gate, planar, far, cut (part of it reported),
/// or dropped after the filters (change evidence).
void edge_trace(const RoomObs& o, const UpdateResult& r, const MetaRoom& room,
                const CoreParams& params) {
  const DynamicClusterParams& dp = params.dynamic_clusters;
  const PointCloud obs_mr = transformed(o.obs.cloud, r.registration.T_target_source);
  PointCloud clustered;
  for (const DynamicCluster& c : r.dynamic.clusters) append(clustered, c.points);
  std::vector<std::size_t> dyn;
  for (std::size_t i = 0; i < obs_mr.size(); ++i)
    if (o.dynamic_ids.count(obs_mr.label[i])) dyn.push_back(i);
  DifferenceParams exact;
  exact.distance = 0.001;
  const PointCloud dyn_pts = select(obs_mr, dyn);
  const DifferenceResult lost_r = difference(dyn_pts, clustered, exact);
  PointCloud lost = select(dyn_pts, lost_r.indices);
  lost.sensor_origin = obs_mr.sensor_origin;
  const CropResult crop = crop_to_room(lost, room.bounds, params.room_bounds);
  PointCloud inside = crop.inside;
  inside.sensor_origin = obs_mr.sensor_origin;
  // In the difference (the extraction's) or within its distance of the meta-room.
  const DifferenceResult in_d = difference_range_scaled(inside, room.cloud, params.difference,
                                                        dp.range_coefficient, inside.sensor_origin);
  std::vector<char> far_from_mr(inside.size(), 0);
  for (std::size_t i : in_d.indices) far_from_mr[i] = 1;
  // Near points: which meta-room surface explains them.
  std::vector<std::size_t> own_idx, floor_idx;
  for (std::size_t i = 0; i < room.cloud.size(); ++i) {
    if (o.dynamic_ids.count(room.cloud.label[i]) ||
        (o.gt.find(room.cloud.label[i]) && !is_static(o.gt.find(room.cloud.label[i]))))
      own_idx.push_back(i);
    else if (room.cloud.xyz[i].z() < room.bounds.floor_z + 0.03)
      floor_idx.push_back(i);
  }
  const auto near_set = [&](const std::vector<std::size_t>& sub) {
    std::vector<char> near(inside.size(), 1);
    const DifferenceResult d =
        difference_range_scaled(inside, select(room.cloud, sub), params.difference,
                                dp.range_coefficient, inside.sensor_origin);
    for (std::size_t i : d.indices) near[i] = 0;
    return near;
  };
  const std::vector<char> near_own = near_set(own_idx), near_floor = near_set(floor_idx);
  DifferenceParams adj;
  adj.distance = dp.tolerance;
  std::vector<char> adjacent(inside.size(), 0), within10(inside.size(), 1);
  {
    const DifferenceResult d = difference(inside, clustered, adj);
    std::fill(adjacent.begin(), adjacent.end(), 1);
    for (std::size_t i : d.indices) adjacent[i] = 0;
    DifferenceParams ten;
    ten.distance = 0.10;
    for (std::size_t i : difference(inside, clustered, ten).indices) within10[i] = 0;
  }
  // Difference points: their components in the extraction's difference.
  const DifferenceResult dd = difference_range_scaled(obs_mr, room.cloud, params.difference,
                                                      dp.range_coefficient, obs_mr.sensor_origin);
  const PointCloud dpts = select(obs_mr, dd.indices);
  const ClusteringResult cl = cluster_euclidean(dpts, dp.tolerance, 1, 100000000);
  const double full_range = full_density_range(o.obs.pixel_pitch, params.observation.voxel_leaf);
  enum Cause { kSmall, kPlanar, kFar, kLarge, kCut, kDropped, kCauses };
  const char* names[kCauses] = {"small", "planar", "far", "large", "cut", "dropped"};
  // Each lost difference point's component cause, by matching positions (exact).
  std::vector<int> cause_of_dpt(dpts.size(), -1);
  for (const auto& comp : cl.clusters) {
    const PointCloud cp = select(dpts, comp);
    const Eigen::Vector3f c = centroid(cp);
    const double range = (c - obs_mr.sensor_origin).norm();
    std::size_t gate = static_cast<std::size_t>(dp.min_points);
    if (dp.range_scaled_min_points && full_range > 0 && range > full_range)
      gate = static_cast<std::size_t>(
          std::ceil(dp.min_points * (full_range / range) * (full_range / range)));
    const double in_clusters = clustered.empty() ? 0.0 : share_within(cp, clustered, 0.001);
    int cause = kDropped;
    if (in_clusters > 0.0)
      cause = kCut;
    else if (comp.size() < gate)
      cause = kSmall;
    else if (comp.size() > static_cast<std::size_t>(dp.max_points))
      cause = kLarge;
    else if (range > dp.max_range)
      cause = kFar;
    else if (planar_fraction(cp, dp.plane_distance) > dp.max_planar_fraction)
      cause = kPlanar;
    for (std::size_t i : comp) cause_of_dpt[i] = cause;
  }
  // inside's far points -> their dpts index (exact position).
  std::map<std::tuple<float, float, float>, std::size_t> at;
  for (std::size_t i = 0; i < dpts.size(); ++i)
    at[{dpts.xyz[i].x(), dpts.xyz[i].y(), dpts.xyz[i].z()}] = i;
  struct Row {
    std::size_t total = 0, lost = 0, cropped = 0, own = 0, foot = 0, side = 0, near_adj = 0;
    std::size_t diff_near = 0;  // in the difference, within 10 cm of a cluster
    std::size_t diff[kCauses + 1] = {};
  };
  std::map<std::uint32_t, Row> rows;
  for (std::uint32_t l : dyn_pts.label) ++rows[l].total;
  for (std::uint32_t l : lost.label) ++rows[l].lost;
  // cropped by label: lost minus inside
  for (std::uint32_t l : inside.label) --rows[l].cropped;
  for (auto& [l, row] : rows) row.cropped += row.lost;
  for (std::size_t i = 0; i < inside.size(); ++i) {
    Row& row = rows[inside.label[i]];
    if (!far_from_mr[i]) {
      if (near_own[i])
        ++row.own;
      else if (near_floor[i])
        ++row.foot;
      else
        ++row.side;
      row.near_adj += adjacent[i];
    } else {
      const auto it = at.find({inside.xyz[i].x(), inside.xyz[i].y(), inside.xyz[i].z()});
      const int cause = it == at.end() ? -1 : cause_of_dpt[it->second];
      ++row.diff[cause < 0 ? kCauses : cause];
      row.diff_near += within10[i];
    }
  }
  std::printf("    edge trace, last observation %d: lost dynamic points per object\n",
              o.gt.observation);
  Row sum;
  for (const auto& [l, row] : rows) {
    const GtObject* g = o.gt.find(l);
    std::printf(
        "      %s %u: %zu of %zu lost | cropped %zu | near meta-room: absorbed %zu foot %zu side "
        "%zu (within %.0f cm of a cluster %zu) | in difference:",
        g ? g->kind.c_str() : "?", l, row.lost, row.total, row.cropped, row.own, row.foot, row.side,
        100 * dp.tolerance, row.near_adj);
    for (int c = 0; c <= kCauses; ++c)
      std::printf(" %s %zu", c < kCauses ? names[c] : "?", row.diff[c]);
    std::printf(" (within 10 cm of a cluster %zu)\n", row.diff_near);
    sum.total += row.total, sum.lost += row.lost, sum.cropped += row.cropped, sum.own += row.own;
    sum.foot += row.foot, sum.side += row.side, sum.near_adj += row.near_adj;
    for (int c = 0; c <= kCauses; ++c) sum.diff[c] += row.diff[c];
    sum.diff_near += row.diff_near;
  }
  std::printf(
      "      all: %zu of %zu lost | cropped %zu | near meta-room: absorbed %zu foot %zu side %zu "
      "(adjacent %zu) | in difference:",
      sum.lost, sum.total, sum.cropped, sum.own, sum.foot, sum.side, sum.near_adj);
  for (int c = 0; c <= kCauses; ++c)
    std::printf(" %s %zu", c < kCauses ? names[c] : "?", sum.diff[c]);
  std::printf(" (within 10 cm of a cluster %zu)\n", sum.diff_near);
}

/// --piece-trace: the last observation's components of obs (-) meta-room that no reported cluster
/// holds (the extraction's size gate or planar test refused them; issue 4's dynamic accuracy),
/// each with its labels, size and gate, planarity, distance to the nearest reported cluster, and
/// whether it lies along a meta-room surface: of the meta-room points within 5 cm of it, how many
/// and what share lie within plane_distance of the component's plane (its RANSAC inliers' PCA
/// plane; a wall or desk-top sliver re-seen a little off has the meta-room on its plane, a chair
/// back seen edge-on does not).
void piece_trace(const RoomObs& o, const UpdateResult& r, const MetaRoom& room,
                 const CoreParams& params) {
  const DynamicClusterParams& dp = params.dynamic_clusters;
  const PointCloud obs_mr = transformed(o.obs.cloud, r.registration.T_target_source);
  PointCloud clustered;
  for (const DynamicCluster& c : r.dynamic.clusters) append(clustered, c.points);
  const DifferenceResult dd = difference_range_scaled(obs_mr, room.cloud, params.difference,
                                                      dp.range_coefficient, obs_mr.sensor_origin);
  const PointCloud dpts = select(obs_mr, dd.indices);
  const ClusteringResult cl = cluster_euclidean(dpts, dp.tolerance, 1, 100000000);
  const double full_range = full_density_range(o.obs.pixel_pitch, params.observation.voxel_leaf);
  std::printf("    piece trace, last observation %d: unreported components of >= 10 points\n",
              o.gt.observation);
  std::size_t sum_dyn = 0, sum_stat = 0, sum_none = 0;
  for (const auto& comp : cl.clusters) {
    if (comp.size() < 10) continue;
    const PointCloud cp = select(dpts, comp);
    if (!clustered.empty() && share_within(cp, clustered, 0.001) > 0.0) continue;  // reported
    const Eigen::Vector3f c = centroid(cp);
    const double range = (c - obs_mr.sensor_origin).norm();
    std::size_t gate = static_cast<std::size_t>(dp.min_points);
    if (dp.range_scaled_min_points && full_range > 0 && range > full_range)
      gate = static_cast<std::size_t>(
          std::ceil(dp.min_points * (full_range / range) * (full_range / range)));
    std::map<std::uint32_t, std::size_t> dyn_by;
    std::size_t stat = 0, none = 0;
    for (std::uint32_t l : cp.label) {
      if (o.dynamic_ids.count(l))
        ++dyn_by[l];
      else if (is_static(o.gt.find(l)))
        ++stat;
      else
        ++none;
    }
    std::size_t dyn = 0;
    std::uint32_t top = 0;
    for (const auto& [l, n] : dyn_by) {
      dyn += n;
      if (!top || n > dyn_by[top]) top = l;
    }
    const double pf = planar_fraction(cp, dp.plane_distance);
    const OrientedBox box = oriented_box(cp);
    // Nearest reported cluster point (brute force over those within 1 m of the box).
    Eigen::AlignedBox3f bb;
    for (const auto& q : cp.xyz) bb.extend(q);
    bb.min().array() -= 1.f;
    bb.max().array() += 1.f;
    double nearest = 1e9;
    for (const auto& q : clustered.xyz) {
      if (!bb.contains(q)) continue;
      for (const auto& p : cp.xyz) nearest = std::min(nearest, double((p - q).squaredNorm()));
    }
    nearest = nearest < 1e8 ? std::sqrt(nearest) : -1.0;
    // Along a meta-room surface: the meta-room within 5 cm, on the component's plane?
    std::vector<Eigen::Vector3f> in;
    for (int i : plane_inliers(cp, dp.plane_distance))
      in.push_back(cp.xyz[static_cast<std::size_t>(i)]);
    const PlaneFit plane = fit_plane(in);
    std::vector<std::size_t> crop;
    bb.min().array() += 0.95f;
    bb.max().array() -= 0.95f;
    for (std::size_t i = 0; i < room.cloud.size(); ++i)
      if (bb.contains(room.cloud.xyz[i])) crop.push_back(i);
    const PointCloud mr = select(room.cloud, crop);
    DifferenceParams five;
    five.distance = 0.05;
    const DifferenceResult far = difference(mr, cp, five);
    std::vector<char> is_far(mr.size(), 0);
    for (std::size_t i : far.indices) is_far[i] = 1;
    std::size_t near_mr = 0, on_plane = 0;
    for (std::size_t i = 0; i < mr.size(); ++i) {
      if (is_far[i]) continue;
      ++near_mr;
      if (plane.ok &&
          std::abs(plane.normal.dot(mr.xyz[i].cast<double>() - plane.centre)) < dp.plane_distance)
        ++on_plane;
    }
    const double within5 = share_within(cp, mr, 0.05);
    const GtObject* g = o.gt.find(top);
    std::printf(
        "      comp %zu pts (gate %zu) %s | dyn %zu (%s %u) static %zu none %zu | planar %.2f "
        "box %.2f x %.2f x %.2f normal z %.2f | range %.2f m | floor +%.2f m | nearest cluster "
        "%.3f m | meta-room within 5 cm: %zu points, %.0f %% on its plane; its points with the "
        "meta-room within 5 cm %.0f %%\n",
        comp.size(), gate,
        comp.size() < gate ? "SMALL" : (pf > dp.max_planar_fraction ? "PLANAR" : "OTHER"), dyn,
        g ? g->kind.c_str() : "-", top, stat, none, pf, box.sides[0], box.sides[1], box.sides[2],
        std::abs(box.axes.col(2).z()), range,
        [&] {
          float z = 1e9f;
          for (const auto& q : cp.xyz) z = std::min(z, q.z());
          return double(z) - room.bounds.floor_z;
        }(),
        nearest, near_mr, near_mr ? 100.0 * on_plane / near_mr : 0.0, 100.0 * within5);
    sum_dyn += dyn, sum_stat += stat, sum_none += none;
  }
  std::printf("      all unreported components >= 10: dyn %zu static %zu none %zu\n", sum_dyn,
              sum_stat, sum_none);
}

struct ChangeDetail {
  std::vector<std::unordered_set<std::uint64_t>> seen;        ///< per observation: its 2 cm voxels
  std::unordered_map<std::uint64_t, std::size_t> removed_at;  ///< 2 cm voxel -> last removal k
  PointCloud before;                                          ///< the meta-room before the update

  static std::uint64_t key(const Eigen::Vector3f& p, int dx = 0, int dy = 0, int dz = 0) {
    auto q = [](float v, int d) {
      return static_cast<std::uint64_t>(std::floor(v / 0.02f) + d + (1 << 20)) & 0x1fffffull;
    };
    return (q(p.x(), dx) << 42) | (q(p.y(), dy) << 21) | q(p.z(), dz);
  }
  static bool near_set(const std::unordered_set<std::uint64_t>& s, const Eigen::Vector3f& p) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          if (s.count(key(p, dx, dy, dz))) return true;
    return false;
  }

  void slice(const char* name, const PointCloud& pts_mr, const std::vector<RoomObs>& obs,
             std::size_t k, const GtGeometry& geom, bool removal, const RoomBounds& bounds,
             const PointCloud& reference) const {
    if (pts_mr.empty()) return;
    const PointCloud pts_true = to_true(pts_mr, obs[0].C);
    // On the room's shell (2 cm of the floor, ceiling or a bounding wall) and within 3 cm of
    // `reference` (the meta-room before the update): the shell's depth-noise band.
    std::size_t band = 0, within3 = 0;
    {
      DifferenceParams d3;
      d3.distance = 0.03;
      const DifferenceResult far = difference(pts_mr, reference, d3);
      std::vector<char> is_far(pts_mr.size(), 0);
      for (std::size_t i : far.indices) is_far[i] = 1;
      for (std::size_t i = 0; i < pts_mr.size(); ++i) {
        if (is_far[i]) continue;
        ++within3;
        const Eigen::Vector3d x = pts_mr.xyz[i].cast<double>();
        bool shell =
            std::abs(x.z() - bounds.floor_z) < 0.02 || std::abs(x.z() - bounds.ceiling_z) < 0.02;
        if (bounds.from_walls)
          for (const Eigen::Vector4d& w : bounds.walls)
            shell = shell || std::abs(w.head<3>().dot(x) + w.w()) < 0.02;
        band += shell;
      }
    }
    std::size_t near = 0, s0 = 0, s12 = 0, s3 = 0, back = 0;
    std::map<std::uint32_t, std::size_t> by_label;
    std::map<std::uint32_t, std::pair<Eigen::Vector3f, Eigen::Vector3f>> box;
    std::map<std::uint32_t, std::vector<std::size_t>> seen_by;  // per label, per earlier obs
    for (std::size_t i = 0; i < pts_true.size(); ++i) {
      const Eigen::Vector3f& p = pts_true.xyz[i];
      near += geom.near(p);
      std::size_t n = 0;
      const std::uint32_t lab = pts_true.has_label() ? pts_true.label[i] : 0;
      std::vector<std::size_t>& sb = seen_by[lab];
      sb.resize(k, 0);
      for (std::size_t j = 0; j < k && j < seen.size(); ++j) {
        const bool there = near_set(seen[j], p);
        n += there;
        sb[j] += there;
      }
      (n == 0 ? s0 : n <= 2 ? s12 : s3)++;
      if (!removal) {
        bool b = false;
        for (int dx = -1; dx <= 1 && !b; ++dx)
          for (int dy = -1; dy <= 1 && !b; ++dy)
            for (int dz = -1; dz <= 1 && !b; ++dz) b = removed_at.count(key(p, dx, dy, dz)) > 0;
        back += b;
      }
      const std::uint32_t l = lab;
      ++by_label[l];
      auto it = box.find(l);
      if (it == box.end())
        box.emplace(l, std::make_pair(p, p));
      else
        it->second = {it->second.first.cwiseMin(p), it->second.second.cwiseMax(p)};
    }
    const double n = static_cast<double>(pts_true.size());
    std::printf(
        "      %s %zu: near static GT %.0f %%; earlier obs with a sample there: 0 %.0f %%, 1-2 "
        "%.0f %%, >= 3 %.0f %%",
        name, pts_true.size(), 100 * near / n, 100 * s0 / n, 100 * s12 / n, 100 * s3 / n);
    if (!removal) std::printf("; where removed before %.0f %%", 100 * back / n);
    std::printf("; within 3 cm of the meta-room before %.0f %% (on its shell %.0f %%)",
                100 * within3 / n, 100 * band / n);
    std::printf("\n");
    std::vector<std::pair<std::size_t, std::uint32_t>> top;
    for (const auto& [l, c] : by_label) top.emplace_back(c, l);
    std::sort(top.rbegin(), top.rend());
    for (std::size_t t = 0; t < top.size() && t < 6; ++t) {
      const std::uint32_t l = top[t].second;
      const GtObject* g = obs[k].gt.find(l);
      const auto& b = box.at(l);
      // Per earlier observation (oldest first), the tenths of these points it had a sample at.
      std::string by_obs;
      for (std::size_t c : seen_by.at(l))
        by_obs += static_cast<char>('0' + std::min<std::size_t>(9, 10 * c / top[t].first));
      std::printf(
          "        %s/%u (%s%s) %zu pts, box (%.2f %.2f %.2f)-(%.2f %.2f %.2f), seen by %s\n",
          g ? g->kind.c_str() : "?", l, g ? to_string(g->cls) : "-",
          g && !g->present ? ", absent" : "", top[t].first, b.first.x(), b.first.y(), b.first.z(),
          b.second.x(), b.second.y(), b.second.z(), by_obs.c_str());
    }
  }

  /// Call after each chronological update k (the meta-room is in obs[0]'s estimated frame).
  void update(std::size_t k, const std::vector<RoomObs>& obs, const UpdateResult& r,
              const MetaRoom& room) {
    if (seen.size() <= k) {
      const PointCloud c = to_true(obs[k].obs.cloud, obs[k].C);
      std::unordered_set<std::uint64_t> s;
      for (const Eigen::Vector3f& p : c.xyz) s.insert(key(p));
      seen.push_back(std::move(s));
    }
    if (!r.initialised && k >= 6) {
      std::vector<const GtObject*> statics;
      for (const GtObject& g : obs[k].gt.objects)
        if (g.present && is_static(&g)) statics.push_back(&g);
      const GtGeometry geom(statics, 0.02f);
      // Removed: the old cloud minus the kept prefix (select() keeps the order).
      const std::size_t kept = r.metaroom_points_before - r.points_removed_occlusion;
      PointCloud removed;
      for (std::size_t i = 0, j = 0; i < before.size(); ++i) {
        if (j < kept && before.xyz[i] == room.cloud.xyz[j])
          ++j;
        else
          removed.push_from(before, i);
      }
      const PointCloud removed_true = to_true(removed, obs[0].C);
      // The appended slices, in update_metaroom's order.
      const std::size_t counts[6] = {r.points_added_occlusion, r.points_added_structure,
                                     r.points_added_window,    r.points_added_densify,
                                     r.points_added_fill,      r.points_added_furniture_hole};
      const char* names[6] = {"added occlusion", "added shell holes", "added window",
                              "added densify",   "added fill",        "added furniture holes"};
      std::printf("    change detail obs %d:\n", obs[k].gt.observation);
      std::size_t at = kept;
      for (int s = 0; s < 6; ++s) {
        std::vector<std::size_t> idx(counts[s]);
        std::iota(idx.begin(), idx.end(), at);
        at += counts[s];
        slice(names[s], select(room.cloud, idx), obs, k, geom, false, room.bounds, before);
      }
      if (r.points_added_layer) {
        const std::size_t nl = room.shell_layer.points.size();
        std::vector<std::size_t> idx(r.points_added_layer);
        std::iota(idx.begin(), idx.end(), nl - r.points_added_layer);
        slice("added layer", select(room.shell_layer.points, idx), obs, k, geom, false, room.bounds,
              before);
      }
      slice("removed", removed, obs, k, geom, true, room.bounds, room.cloud);
      for (const Eigen::Vector3f& p : removed_true.xyz) removed_at[key(p)] = k;
    }
    before = room.cloud;
  }
};

/// --consistency-detail: what the points of A (-) B (1 cm) are, summed over all ordered pairs.
/// By ground-truth label (kind/id), by range from the room centre (mean true sensor origin), by
/// whether the point is one of A's first observation's own samples (within 1 mm of it), and by
/// how far B is: within 2 cm (sampling noise), 2-3 cm, beyond 3 cm (content B lacks).
/// `slipped[a]`: order a had an update registered more than 5 mm off; the pairs are also split
/// by that, and every row gives its points of the consistency mean (its share of |A (-) B| / |A|
/// averaged over the pairs, in percentage points).
void consistency_detail(const std::vector<PointCloud>& rooms, const std::vector<PointCloud>& firsts,
                        const GroundTruth& last, const Eigen::Vector3f& centre,
                        const std::vector<char>& slipped) {
  struct Row {
    std::size_t n = 0, b2 = 0, b3 = 0, far = 0, first = 0;
    double of_mean = 0;  // points of the consistency mean [percentage points]
  };
  std::map<std::string, Row> by_label, by_range, by_class, by_slip;
  Row all;
  const double pairs = static_cast<double>(rooms.size() * (rooms.size() - 1));
  auto kind_of = [&](std::uint32_t l) {
    const GtObject* g = last.find(l);
    return g ? g->kind + "/" + std::to_string(l) : "none/" + std::to_string(l);
  };
  auto class_of = [&](std::uint32_t l) -> std::string {
    const GtObject* g = last.find(l);
    return g ? to_string(g->cls) : "none";
  };
  DifferenceParams d1, d2, d3, d0;
  d1.distance = 0.01;
  d2.distance = 0.02;
  d3.distance = 0.03;
  d0.distance = 0.001;
  for (std::size_t a = 0; a < rooms.size(); ++a)
    for (std::size_t b = 0; b < rooms.size(); ++b) {
      if (a == b) continue;
      const PointCloud s = select(rooms[a], difference(rooms[a], rooms[b], d1).indices);
      std::vector<char> beyond2(s.size(), 0), beyond3(s.size(), 0), own(s.size(), 1);
      for (std::size_t i : difference(s, rooms[b], d2).indices) beyond2[i] = 1;
      for (std::size_t i : difference(s, rooms[b], d3).indices) beyond3[i] = 1;
      for (std::size_t i : difference(s, firsts[a], d0).indices) own[i] = 0;
      std::map<std::string, std::size_t> far_by;
      std::map<std::string, Eigen::Vector3f> far_at;  // their centroid
      for (std::size_t i = 0; i < s.size(); ++i)
        if (beyond3[i]) {
          const std::string k = kind_of(s.label[i]);
          ++far_by[k];
          far_at.emplace(k, Eigen::Vector3f::Zero()).first->second += s.xyz[i];
        }
      std::printf("      pair %zu-%zu: %zu (%.2f %%), beyond 3 cm %zu:", a, b, s.size(),
                  100.0 * s.size() / std::max<std::size_t>(1, rooms[a].size()),
                  static_cast<std::size_t>(std::count(beyond3.begin(), beyond3.end(), 1)));
      for (const auto& [k, n] : far_by)
        if (n >= 2000) {
          const Eigen::Vector3f c = far_at[k] / static_cast<float>(n);
          std::printf(" %s %zu @(%.2f %.2f %.2f)", k.c_str(), n, c.x(), c.y(), c.z());
        }
      std::printf("\n");
      for (std::size_t i = 0; i < s.size(); ++i) {
        const double r = (s.xyz[i] - centre).norm();
        char rb[32];
        std::snprintf(rb, sizeof rb, "%d-%d m", static_cast<int>(r), static_cast<int>(r) + 1);
        const char* slip = slipped[a] && slipped[b]   ? "both orders slipped"
                           : slipped[a] || slipped[b] ? "one order slipped"
                                                      : "no order slipped";
        for (Row* row : {&all, &by_label[kind_of(s.label[i])], &by_range[rb],
                         &by_class[class_of(s.label[i])], &by_slip[slip]}) {
          ++row->n;
          row->of_mean += 100.0 / static_cast<double>(rooms[a].size()) / pairs;
          row->first += own[i];
          if (!beyond2[i])
            ++row->b2;
          else if (!beyond3[i])
            ++row->b3;
          else
            ++row->far;
        }
      }
    }
  auto print = [&](const char* title, const std::map<std::string, Row>& m) {
    std::printf(
        "    A (-) B by %s (all ordered pairs; B within 2 cm / 2-3 cm / beyond 3 cm; "
        "own = a sample of A's first observation):\n",
        title);
    for (const auto& [k, row] : m) {
      if (row.n * 1000 < all.n) continue;  // under 0.1 %: not worth a line
      std::printf(
          "      %-22s %9zu (%5.1f %%)  2cm %5.1f  3cm %5.1f  far %5.1f  own %5.1f %%  mean %.3f "
          "(far %.3f)\n",
          k.c_str(), row.n, 100.0 * row.n / all.n, 100.0 * row.b2 / row.n, 100.0 * row.b3 / row.n,
          100.0 * row.far / row.n, 100.0 * row.first / row.n, row.of_mean,
          row.of_mean * row.far / row.n);
    }
  };
  std::printf(
      "    consistency detail: %zu A (-) B points over %zu pairs; B within 2 cm %.1f %%, "
      "2-3 cm %.1f %%, beyond %.1f %%; own %.1f %%\n",
      all.n, rooms.size() * (rooms.size() - 1), 100.0 * all.b2 / std::max<std::size_t>(1, all.n),
      100.0 * all.b3 / std::max<std::size_t>(1, all.n),
      100.0 * all.far / std::max<std::size_t>(1, all.n),
      100.0 * all.first / std::max<std::size_t>(1, all.n));
  print("class", by_class);
  print("label", by_label);
  print("range from the room centre", by_range);
  print("pair (an order with an update > 5 mm off)", by_slip);
}

/// --hole-detail (session 13, hole): where A's shell points that B lacks within 1 cm (but has
/// within 3 cm) came from in A (core or shell layer) and what B holds there, pre-projection:
/// a core or published layer sample within 1 cm (the published surface's projection moved it),
/// a layer candidate within 1 cm not published (seen by >= 2 observations: the share rule; by
/// 1: too few), or nothing (never sampled there, or removed).
struct OrderState {
  PointCloud core, published_layer, held2, held1;  // true frame, before the projection
  std::vector<std::uint32_t> a_layer_seen;         // per published layer point: its cube's count
};

void hole_detail(const std::vector<PointCloud>& rooms, const std::vector<OrderState>& st,
                 const GroundTruth& last) {
  const std::size_t n = rooms.size();
  const double pairs = static_cast<double>(n * (n - 1));
  DifferenceParams d1, d3;
  d1.distance = 0.01;
  d3.distance = 0.03;
  const char* names[] = {"B core within 1 cm (projection moved it)",
                         "B layer point within 1 cm (projection moved it)",
                         "B candidate held, seen >= 2 (share rule)", "B candidate held, seen 1",
                         "B nothing within 1 cm"};
  double pts[2][5] = {}, tot[2] = {};
  std::map<std::uint32_t, double> a_seen;  // A layer hole points by A's cube count
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      const std::vector<std::size_t> hole = difference(rooms[a], rooms[b], d1).indices;
      std::vector<std::size_t> idx;
      {
        const PointCloud s = select(rooms[a], hole);
        std::vector<char> far(s.size(), 0);
        for (std::size_t i : difference(s, rooms[b], d3).indices) far[i] = 1;
        for (std::size_t k = 0; k < hole.size(); ++k) {
          const GtObject* g = last.find(s.label[k]);
          if (!far[k] && g && g->cls == ObjectClass::Structure) idx.push_back(hole[k]);
        }
      }
      const PointCloud s = select(rooms[a], idx);
      const PointCloud* clouds[] = {&st[b].core, &st[b].published_layer, &st[b].held2,
                                    &st[b].held1};
      std::vector<int> cat(s.size(), 4);
      for (int c = 3; c >= 0; --c) {
        std::vector<char> no(s.size(), 0);
        if (!clouds[c]->empty())
          for (std::size_t i : difference(s, *clouds[c], d1).indices) no[i] = 1;
        else
          std::fill(no.begin(), no.end(), 1);
        for (std::size_t i = 0; i < s.size(); ++i)
          if (!no[i]) cat[i] = c;
      }
      const double w = 100.0 / static_cast<double>(rooms[a].size()) / pairs;
      for (std::size_t i = 0; i < s.size(); ++i) {
        const int src = idx[i] < st[a].core.size() ? 0 : 1;
        pts[src][cat[i]] += w;
        tot[src] += w;
        if (src == 1) a_seen[st[a].a_layer_seen[idx[i] - st[a].core.size()]] += w;
      }
    }
  std::printf("    hole detail (structure, B within 1-3 cm; points of the mean):\n");
  for (int src = 0; src < 2; ++src) {
    std::printf("      A's %s: %.3f\n", src ? "layer" : "core", tot[src]);
    for (int c = 0; c < 5; ++c) std::printf("        %-50s %.3f\n", names[c], pts[src][c]);
  }
  std::printf("      A's layer points by their cube's count:");
  for (const auto& [k, v] : a_seen) std::printf(" %u:%.3f", k, v);
  std::printf("\n");
}

/// --furniture-detail (session 15, furniture): where the never-moved furniture's points of
/// A (-) B come from. Each order's core is followed through its updates (kept points keep their
/// coordinates bit for bit, so the updated core is the kept old points in order, then the
/// additions in the order update_metaroom() appends them), so every point carries the rule and
/// the observation that added it, and every removed point the observation that removed it.
struct Provenance {
  PointCloud core;                  // the order's core as it is (estimated frame, raw)
  std::vector<std::uint8_t> rule;   // per core point: kProvRule index
  std::vector<std::int16_t> added;  // per core point: the observation that added it
  PointCloud removed;               // every point removed so far (estimated frame)
  std::vector<std::uint8_t> removed_rule;
  std::vector<std::int16_t> removed_added, removed_at;
};
const char* const kProvRule[] = {"first view",     "occlusion add",  "shell hole",
                                 "window",         "densify",        "fill",
                                 "furniture hole", "coplanar patch", "?"};

/// --trace in the random orders: after update k of order `order`, each traced label's points in
/// the meta-room, in the observation, and how the observation's range image (around its sensor
/// origin, the occlusion rule's bins and margin) judges the meta-room's points of it: free (seen
/// through), present, occluded (something nearer) or no return. Why a label stays or goes.
void order_trace(const std::set<std::uint32_t>& ids, int order, std::size_t k, const RoomObs& o,
                 const UpdateResult& r, const MetaRoom& room, const CoreParams& params) {
  const PointCloud view = transformed(
      o.obs.cloud, r.initialised ? Eigen::Isometry3d::Identity() : r.registration.T_target_source);
  SphericalRangeImage image(view.sensor_origin, params.occlusion.angular_bin);
  image.insert(view);
  const auto m = static_cast<float>(params.occlusion.range_margin);
  for (std::uint32_t id : ids) {
    std::size_t in_view = 0, in_room = 0, free = 0, present = 0, occluded = 0, none = 0;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    double range_sum = 0.0;
    for (std::uint32_t l : view.label) in_view += l == id;
    for (std::size_t i = 0; i < room.cloud.size(); ++i) {
      if (room.cloud.label[i] != id) continue;
      ++in_room;
      sum += room.cloud.xyz[i];
      std::uint32_t b = 0;
      float range = 0.f;
      if (!image.bin_of(room.cloud.xyz[i], b, range)) continue;
      range_sum += range;
      const float n = image.nearest(b);
      if (std::isinf(n))
        ++none;
      else if (n < range - m)
        ++occluded;
      else if (n > range + m)
        ++free;
      else
        ++present;
    }
    if (!in_room && !in_view) continue;
    const Eigen::Vector3f c =
        in_room ? Eigen::Vector3f(sum / static_cast<float>(in_room)) : Eigen::Vector3f::Zero();
    std::printf(
        "      otrace order %d upd %zu (obs %d) label %u: view %zu, meta-room %zu at (%.2f %.2f "
        "%.2f) range %.2f m: free %zu present %zu occluded %zu no return %zu; newer views %zu\n",
        order, k, o.gt.observation, id, in_view, in_room, c.x(), c.y(), c.z(),
        in_room ? range_sum / static_cast<double>(in_room) : 0.0, free, present, occluded, none,
        r.newer_views);
  }
}

void track_provenance(Provenance& p, const UpdateResult& r, const MetaRoom& room, int obs_id) {
  const PointCloud& now = room.cloud;
  std::vector<std::uint8_t> rule;
  std::vector<std::int16_t> added;
  rule.reserve(now.size());
  added.reserve(now.size());
  std::size_t j = 0;
  if (!r.initialised)
    for (std::size_t i = 0; i < p.core.size(); ++i) {
      if (j < now.size() && now.xyz[j] == p.core.xyz[i]) {
        rule.push_back(p.rule[i]);
        added.push_back(p.added[i]);
        ++j;
      } else {
        p.removed.push_from(p.core, i);
        p.removed_rule.push_back(p.rule[i]);
        p.removed_added.push_back(p.added[i]);
        p.removed_at.push_back(static_cast<std::int16_t>(obs_id));
      }
    }
  const std::size_t counts[] = {
      r.initialised ? now.size() : 0, r.initialised ? 0 : r.points_added_occlusion,
      r.points_added_structure,       r.points_added_window,
      r.points_added_densify,         r.points_added_fill,
      r.points_added_furniture_hole,  r.points_added_coplanar_patch};
  for (std::uint8_t k = 0; k < 8; ++k)
    for (std::size_t n = 0; n < counts[k] && j < now.size(); ++n, ++j) {
      rule.push_back(k);
      added.push_back(static_cast<std::int16_t>(obs_id));
    }
  for (; j < now.size(); ++j) {  // the counts did not cover the core: say so in the table
    rule.push_back(8);
    added.push_back(static_cast<std::int16_t>(obs_id));
  }
  p.core = now;
  p.rule = std::move(rule);
  p.added = std::move(added);
}

/// A 1 cm hash grid over a cloud: the nearest point within `reach` (<= the cell) of a query.
class NearIndex {
 public:
  NearIndex(const PointCloud& c, float cell) : c_(c), cell_(cell) {
    for (std::size_t i = 0; i < c.size(); ++i) grid_[key(c.xyz[i], 0, 0, 0)].push_back(i);
  }
  long nearest(const Eigen::Vector3f& x, float reach) const {
    long best = -1;
    float bd = reach * reach;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid_.find(key(x, dx, dy, dz));
          if (it == grid_.end()) continue;
          for (std::size_t i : it->second) {
            const float d = (c_.xyz[i] - x).squaredNorm();
            if (d <= bd) {
              bd = d;
              best = static_cast<long>(i);
            }
          }
        }
    return best;
  }

 private:
  std::uint64_t key(const Eigen::Vector3f& x, int dx, int dy, int dz) const {
    auto q = [&](float v, int d) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell_)) + d +
                                        (1 << 20)) &
             0x1fffffull;
    };
    return (q(x.x(), dx) << 42) | (q(x.y(), dy) << 21) | q(x.z(), dz);
  }
  const PointCloud& c_;
  float cell_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid_;
};

/// The face of `g` nearest `x`: "pK top/under/+x/-x/+y/-y" (the part's index and the face's
/// outward normal in the true map frame), and whether that normal meets the room's structure
/// within 25 cm (the part against a wall, or the underside over the floor).
std::string face_of(const GtObject& g, const Eigen::Vector3f& x, const GtGeometry& structure) {
  float best = 1e9f;
  std::size_t part = 0;
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
  for (std::size_t k = 0; k < g.parts.size(); ++k) {
    const Eigen::Isometry3f T = (g.T_map_object * g.parts[k].T_object_part).cast<float>();
    const Eigen::Vector3f q = T.inverse() * x;
    const Eigen::Vector3f half = (0.5 * g.parts[k].size).cast<float>();
    const Eigen::Vector3f d = q.cwiseAbs() - half;
    const float s = d.maxCoeff() > 0.f ? d.cwiseMax(0.f).norm() : -d.maxCoeff();
    if (s >= best) continue;
    best = s;
    part = k;
    int a = 0;
    d.maxCoeff(&a);
    normal = T.linear().col(a) * (q[a] < 0 ? -1.f : 1.f);
  }
  std::string f = "p" + std::to_string(part) + " ";
  if (normal.z() > 0.7f)
    f += "top";
  else if (normal.z() < -0.7f)
    f += "under";
  else if (std::abs(normal.x()) > std::abs(normal.y()))
    f += normal.x() > 0 ? "+x" : "-x";
  else
    f += normal.y() > 0 ? "+y" : "-y";
  for (float t = 0.03f; t <= 0.25f; t += 0.02f)
    if (structure.near(x + t * normal)) return f + " (faces structure)";
  return f;
}

/// --patch-trace (session 16, patches): per update of an order, the observation's points on
/// object `id`'s top (its label, within 2 cm of its 95th-percentile z): how many the core held
/// within 1 cm before, how many this update admitted, and the patches (2 cm components of 100
/// points or more) still beyond 1 cm of the core after it, each with what every window view had
/// in its bins (range image around that view's origin): S a return within 3 cm of the point's
/// range (sampled), o nearer (occluded), t farther (seen through), d no return (dropout).
struct PatchTraceState {
  PointCloud before;
};
void patch_trace(PatchTraceState& st, const std::set<std::uint32_t>& ids, int order, std::size_t k,
                 int obs_id, const UpdateResult& r, const MetaRoom& room,
                 const CoreParams& params) {
  if (r.initialised || room.history.empty() || !room.history.back().has_label()) {
    st.before = room.cloud;
    return;
  }
  const PointCloud& obs = room.history.back();
  for (std::uint32_t id : ids) {
    std::vector<float> z;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (obs.label[i] == id) z.push_back(obs.xyz[i].z());
    if (z.size() < 100) continue;
    std::nth_element(z.begin(), z.begin() + z.size() * 95 / 100, z.end());
    const float top = z[z.size() * 95 / 100];
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (obs.label[i] == id && std::abs(obs.xyz[i].z() - top) <= 0.02f) idx.push_back(i);
    const PointCloud tops = select(obs, idx);
    DifferenceParams d1;
    d1.distance = 0.01;
    const DifferenceResult nb = difference(tops, st.before, d1);
    const DifferenceResult na = difference(tops, room.cloud, d1);
    if (!nb.ok || !na.ok) continue;
    const PointCloud missing = select(tops, na.indices);
    std::printf(
        "      patch order %d upd %zu obs %d id %u top z %.3f: %zu points, held before %zu, "
        "admitted %zu, missing %zu (occl +%zu window +%zu in %zu clusters, furn +%zu)\n",
        order, k, obs_id, id, top, tops.size(), tops.size() - nb.indices.size(),
        nb.indices.size() - na.indices.size(), missing.size(), r.points_added_occlusion,
        r.points_added_window, r.sliding_window.added_clusters, r.points_added_furniture_hole);
    if (missing.size() < 100) continue;
    const ClusteringResult c = cluster_euclidean(missing, 0.02, 100, 2000000);
    if (!c.ok || c.clusters.empty()) continue;
    std::vector<SphericalRangeImage> views;
    for (const PointCloud& v : room.history) {
      views.emplace_back(v.sensor_origin, params.occlusion.angular_bin);
      views.back().insert(v);
    }
    DifferenceParams d3;
    d3.distance = 0.03;
    for (const auto& cl : c.clusters) {
      const PointCloud pts = select(missing, cl);
      Eigen::Vector3f m = Eigen::Vector3f::Zero();
      for (const auto& x : pts.xyz) m += x;
      m /= static_cast<float>(pts.size());
      const DifferenceResult beyond3 = difference(pts, room.cloud, d3);
      std::printf("        patch %zu pts at (%.2f %.2f %.2f), beyond 3 cm %zu; views:", pts.size(),
                  m.x(), m.y(), m.z(), beyond3.ok ? beyond3.indices.size() : 0);
      for (const SphericalRangeImage& img : views) {
        std::size_t S = 0, o = 0, t = 0, dr = 0;
        for (const auto& x : pts.xyz) {
          std::uint32_t bin;
          float range;
          if (!img.bin_of(x, bin, range)) {
            ++dr;
            continue;
          }
          const float near = img.nearest(bin);
          if (!std::isfinite(near))
            ++dr;
          else if (near < range - 0.03f)
            ++o;
          else if (near > range + 0.03f)
            ++t;
          else
            ++S;
        }
        const double n = static_cast<double>(pts.size()) / 100.0;
        std::printf(" [S%.0f o%.0f t%.0f d%.0f]", S / n, o / n, t / n, dr / n);
      }
      std::printf("\n");
    }
  }
  st.before = room.cloud;
}

void furniture_detail(const std::vector<PointCloud>& rooms, const std::vector<Provenance>& prov,
                      const std::vector<Eigen::Isometry3d>& C, const GroundTruth& first,
                      const std::vector<RoomObs>& obs) {
  // The furniture: static (not structure) objects at the same pose in every observation.
  std::map<std::uint32_t, const GtObject*> fixed;
  std::vector<const GtObject*> shell;
  for (const GtObject& g : first.objects) {
    if (g.cls == ObjectClass::Structure) shell.push_back(&g);
    if (!g.present || g.cls != ObjectClass::Static) continue;
    bool same = true;
    for (const RoomObs& o : obs) {
      const GtObject* h = o.gt.find(g.id);
      same = same && h && h->present && same_pose(h->T_map_object, g.T_map_object);
    }
    if (same) fixed[g.id] = &g;
  }
  const GtGeometry structure(shell, 0.01f);
  const std::size_t n = rooms.size();
  const double pairs = static_cast<double>(n * (n - 1));
  std::vector<PointCloud> raw_true(n), removed_true(n);
  for (std::size_t b = 0; b < n; ++b) {
    raw_true[b] = to_true(prov[b].core, C[b]);
    removed_true[b] = to_true(prov[b].removed, C[b]);
  }
  std::map<std::string, double> by_label, by_status, by_rule, by_rule_obs, by_face, rows, removal;
  std::map<std::uint32_t, std::vector<std::size_t>> per_order;  // label -> points per order
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t i = 0; i < rooms[a].size(); ++i)
      if (fixed.count(rooms[a].label[i])) {
        auto& v = per_order[rooms[a].label[i]];
        v.resize(n, 0);
        ++v[a];
      }
  DifferenceParams d1, d3;
  d1.distance = 0.01;
  d3.distance = 0.03;
  for (std::size_t b = 0; b < n; ++b) {
    const NearIndex braw(raw_true[b], 0.01f), brem(removed_true[b], 0.03f);
    for (std::size_t a = 0; a < n; ++a) {
      if (a == b) continue;
      std::vector<std::size_t> idx;
      for (std::size_t i : difference(rooms[a], rooms[b], d1).indices)
        if (fixed.count(rooms[a].label[i])) idx.push_back(i);
      const PointCloud s = select(rooms[a], idx);
      std::vector<char> far(s.size(), 0);
      for (std::size_t i : difference(s, rooms[b], d3).indices) far[i] = 1;
      const double w = 100.0 / static_cast<double>(rooms[a].size()) / pairs;
      const std::size_t core_n = prov[a].core.size();
      for (std::size_t k = 0; k < s.size(); ++k) {
        const std::size_t i = idx[k];
        const GtObject& g = *fixed.at(s.label[k]);
        const std::string label = g.kind + "/" + std::to_string(g.id);
        const std::string rule = i < core_n ? kProvRule[prov[a].rule[i]] : "layer";
        std::string status;
        const long r1 = braw.nearest(s.xyz[k], 0.01f);
        const long rm = brem.nearest(s.xyz[k], far[k] ? 0.03f : 0.01f);
        if (r1 >= 0)
          status = "B raw within 1 cm (publishing moved)";
        else if (rm >= 0) {
          status = far[k] ? "B removed it (> 3 cm now)" : "B removed it (1-3 cm now)";
          char buf[96];
          std::snprintf(buf, sizeof buf, "%s: B added obs %d by %s, removed obs %d", label.c_str(),
                        prov[b].removed_added[rm], kProvRule[prov[b].removed_rule[rm]],
                        prov[b].removed_at[rm]);
          removal[buf] += w;
        } else
          status = far[k] ? "B nothing within 3 cm" : "B within 1-3 cm";
        const std::string face = face_of(g, s.xyz[k], structure);
        by_label[label] += w;
        by_status[label + " | " + status] += w;
        by_rule[label + " | A " + rule] += w;
        if (i < core_n)
          by_rule_obs[label + " | A " + rule + " at obs " + std::to_string(prov[a].added[i])] += w;
        by_face[label + " | " + face] += w;
        rows[label + " | " + face + " | A " + rule + " | " + status] += w;
      }
    }
  }
  auto print = [](const char* title, const std::map<std::string, double>& m, std::size_t top,
                  double min) {
    std::vector<std::pair<double, std::string>> v;
    for (const auto& [k, x] : m) v.emplace_back(-x, k);
    std::sort(v.begin(), v.end());
    std::printf("    furniture detail by %s (points of the consistency mean):\n", title);
    for (std::size_t i = 0; i < v.size() && i < top; ++i)
      if (-v[i].first >= min) std::printf("      %-90s %.4f\n", v[i].second.c_str(), -v[i].first);
  };
  std::printf("    furniture detail: never-moved static objects' points of A (-) B at 1 cm\n");
  std::printf("      points per order:");
  for (const auto& [l, v] : per_order) {
    std::printf(" %u [", l);
    for (std::size_t c : v) std::printf(" %zu", c);
    std::printf(" ]");
  }
  std::printf("\n");
  print("object", by_label, 40, 0.005);
  print("object and B's state", by_status, 60, 0.003);
  print("object and A's rule", by_rule, 60, 0.003);
  print("object, A's rule and the observation that added it", by_rule_obs, 40, 0.003);
  print("object and face", by_face, 80, 0.003);
  print("object, face, A's rule, B's state", rows, 80, 0.003);
  print("B's removal", removal, 60, 0.002);
}

void run_room(const std::string& name, const std::vector<RoomObs>& obs, const CoreParams& params,
              const Options& opt, std::uint64_t seed, Totals& t) {
  if (obs.size() < 2) return;
  const auto t_room = Clock::now();
  std::vector<std::size_t> chrono(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) chrono[i] = i;

  // The cupboard that arrives during the week (a static object that appears, never present at
  // the first observation).
  std::uint32_t cupboard = 0;
  std::size_t cupboard_arrival = 0;
  for (std::size_t k = 1; k < obs.size() && !cupboard; ++k)
    for (const GtObject& g : obs[k].gt.objects)
      if (g.kind == "cupboard" && g.appeared) {
        cupboard = g.id;
        cupboard_arrival = k;
      }
  int cupboard_in = -1;
  std::map<std::uint32_t, std::size_t> trace_before;  // --trace: label count in the meta-room
  std::vector<LayerRule> rules;
  for (const auto& [K, F] : opt.layer_ks) rules.push_back(LayerRule{K, F, {}, 0});
  std::vector<std::size_t> layer_over(opt.layer_ks.size(), 0);
  std::vector<Stats> layer_quiet(opt.layer_ks.size());
  const int min_pts = params.dynamic_clusters.min_points;

  std::printf("  %s: %zu observations\n", name.c_str(), obs.size());
  // --check-incremental: every version published in full and incrementally, compared bit for
  // bit, with the 1 mm keys each version changes (what the store's delta holds) and the time.
  Publication last_publication;
  std::set<std::uint64_t> last_keys, last_raw_keys;
  Stats inc_full_s, inc_s;
  std::size_t inc_versions = 0, inc_identical = 0, inc_paths = 0;
  auto mm_keys = [](const PointCloud& c) {
    std::set<std::uint64_t> keys;
    for (const Eigen::Vector3f& p : c.xyz) {
      auto q = [](float v) {
        return static_cast<std::uint64_t>(std::llround(v / 0.001) + (1 << 20)) & 0x1fffffull;
      };
      keys.insert((q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z()));
    }
    return keys;
  };
  auto changed_keys = [](const std::set<std::uint64_t>& a, const std::set<std::uint64_t>& b) {
    std::size_t n = 0;  // symmetric difference
    for (std::uint64_t k : a) n += !b.count(k);
    for (std::uint64_t k : b) n += !a.count(k);
    return n;
  };
  auto check_incremental = [&](const MetaRoom& room) {
    // CPU seconds of this process (single-threaded here): a shared machine's load aside.
    auto cpu = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
    double t0 = cpu();
    const PointCloud full = published_cloud(room, params.publish);
    const double full_s = cpu() - t0;
    t0 = cpu();
    SurfaceProjectionResult ir;
    const PointCloud inc = published_cloud_incremental(room, params.publish, last_publication, &ir);
    const double inc_s_now = cpu() - t0;
    double max_d = 0.0;
    bool same = full.size() == inc.size();
    for (std::size_t i = 0; same && i < full.size(); ++i) {
      max_d = std::max(max_d, static_cast<double>((full.xyz[i] - inc.xyz[i]).norm()));
      same = same && std::memcmp(full.xyz[i].data(), inc.xyz[i].data(), 12) == 0;
    }
    PointCloud raw = room.cloud;
    append(raw, room.shell_layer.points);
    std::set<std::uint64_t> keys = mm_keys(full), raw_keys = mm_keys(raw);
    std::printf(
        "    publish v%llu: %zu points, full %.2f s, incremental %.2f s CPU (%s: %zu fitted, %zu "
        "changed%s%s), %s (max %.3g m); 1 mm keys changed: published %zu, raw %zu\n",
        static_cast<unsigned long long>(room.version), full.size(), full_s, inc_s_now,
        ir.incremental ? "incremental" : "full", ir.reprojected, ir.changed,
        ir.note.empty() ? "" : "; ", ir.note.c_str(), same ? "identical" : "DIFFERENT", max_d,
        changed_keys(keys, last_keys), changed_keys(raw_keys, last_raw_keys));
    ++inc_versions;
    inc_identical += same;
    inc_paths += ir.incremental;
    if (ir.incremental) {
      inc_full_s.add(full_s);
      inc_s.add(inc_s_now);
    }
    last_keys = std::move(keys);
    last_raw_keys = std::move(raw_keys);
  };
  ChangeDetail change_detail;  // --change-detail
  const MetaRoom mr = build(
      obs, chrono, params, t, [&](std::size_t k, const UpdateResult& r, const MetaRoom& room) {
        if (opt.check_incremental) check_incremental(room);
        if (opt.change_detail) change_detail.update(k, obs, r, room);
        // --trace: where each traced object's points went in this update. The updated cloud is
        // [kept][occlusion adds][shell adds][window adds] (update_metaroom's append order), so
        // the stages' additions are slices from the end.
        if (!opt.trace.empty()) {
          const std::size_t n = room.cloud.size(), nw = r.points_added_window,
                            ns = r.points_added_structure, no = r.points_added_occlusion;
          const PointCloud obs_mr =
              transformed(obs[k].obs.cloud, r.initialised ? Eigen::Isometry3d::Identity()
                                                          : r.registration.T_target_source);
          const DifferenceResult dd = difference_range_scaled(
              obs_mr, room.cloud, params.difference, params.dynamic_clusters.range_coefficient,
              obs_mr.sensor_origin);
          const PointCloud dpts = select(obs_mr, dd.indices);
          const ClusteringResult cl =
              cluster_euclidean(dpts, params.dynamic_clusters.tolerance, 1, 100000000);
          for (std::uint32_t id : opt.trace) {
            std::size_t in_obs = 0, now = 0, by_w = 0, by_s = 0, by_o = 0;
            for (std::uint32_t l : obs_mr.label) in_obs += l == id;
            for (std::size_t i = 0; i < n; ++i)
              if (room.cloud.label[i] == id) {
                ++now;
                if (i >= n - nw)
                  ++by_w;
                else if (i >= n - nw - ns)
                  ++by_s;
                else if (i >= n - nw - ns - no)
                  ++by_o;
              }
            const std::size_t before = trace_before[id], kept = now - by_w - by_s - by_o;
            std::size_t in_diff = 0, best = 0, best_k = 0;
            for (std::size_t c = 0; c < cl.clusters.size(); ++c) {
              std::size_t m = 0;
              for (std::size_t i : cl.clusters[c]) m += dpts.label[i] == id;
              in_diff += m;
              if (m > best) best = m, best_k = c;
            }
            std::string comp;
            if (best) {
              const PointCloud cp = select(dpts, cl.clusters[best_k]);
              const OrientedBox b = oriented_box(cp);
              char buf[300];
              std::snprintf(buf, sizeof buf,
                            "; its largest component %zu of %zu pts at (%.2f %.2f %.2f), range "
                            "%.2f m, planar %.2f, box %.2f x %.2f x %.2f",
                            best, cp.size(), centroid(cp).x(), centroid(cp).y(), centroid(cp).z(),
                            (centroid(cp) - obs_mr.sensor_origin).norm(),
                            planar_fraction(cp, params.dynamic_clusters.plane_distance), b.sides[0],
                            b.sides[1], b.sides[2]);
              comp = buf;
            }
            std::size_t in_dyn = 0;
            for (const DynamicCluster& c : r.dynamic.clusters)
              for (std::uint32_t l : c.points.label) in_dyn += l == id;
            std::printf(
                "    trace %u obs %d: %zu in obs | meta-room %zu -> %zu (removed %zu, occlusion "
                "+%zu, "
                "shell +%zu, window +%zu) | in dynamic difference %zu%s | in dynamic clusters "
                "%zu\n",
                id, obs[k].gt.observation, in_obs, before, now, before - kept, by_o, by_s, by_w,
                in_diff, comp.c_str(), in_dyn);
            trace_before[id] = now;
          }
        }
        if (opt.verbose && !opt.trace.empty()) {  // what the window added, and the movers
          for (const Mover& a : r.sliding_window.added)
            std::printf("    window added: %zu pts at (%.2f %.2f), top %.2f, extent %.2f\n",
                        a.points, a.centroid.x(), a.centroid.y(), a.z_max, a.extent);
          if (r.sliding_window.added_clusters)
            for (const Mover& m : room.movers)
              std::printf("      mover v%llu: %zu pts at (%.2f %.2f), top %.2f, extent %.2f%s\n",
                          static_cast<unsigned long long>(m.version), m.points, m.centroid.x(),
                          m.centroid.y(), m.z_max, m.extent, m.moved ? "" : " (arrival only)");
        }
        if (r.initialised) return;
        const RoomObs& o = obs[k];
        // Registration error against the true correction.
        const Eigen::Isometry3d ideal = obs[0].C.inverse() * o.C;
        const Eigen::Isometry3d err = ideal.inverse() * r.registration.T_target_source;
        const double et = err.translation().norm(), er = Eigen::AngleAxisd(err.linear()).angle();
        t.reg_err_t.add(et);
        t.reg_err_r.add(er);

        // Convergence.
        bool changed = false;
        for (std::size_t j = k >= 2 ? k - 2 : 0; j <= k; ++j)
          changed = changed || !obs[j].static_changed.empty();
        const double change = static_cast<double>(r.points_added + r.points_removed) /
                              static_cast<double>(std::max<std::size_t>(
                                  1, r.metaroom_points_before + r.layer_points_before));
        if (k >= 10) {
          (changed ? t.change_changed : t.change_quiet).add(change);
          if (!changed && change >= 0.01) ++t.quiet_over;
        }
        // --layer-ks: the same change with the layer publishing at K (block of engineer cons).
        for (std::size_t j = 0; j < rules.size(); ++j) {
          const std::size_t before_k = rules[j].count;
          rules[j].update(room.shell_layer, room.version);
          const std::size_t now_k = rules[j].count;
          const double ck =
              static_cast<double>(r.points_added - r.points_added_layer + (now_k - before_k) +
                                  r.points_removed) /
              static_cast<double>(std::max<std::size_t>(1, r.metaroom_points_before + before_k));
          if (k >= 10 && !changed) layer_quiet[j].add(ck);
          if (k >= 10 && !changed && ck >= 0.01) ++layer_over[j];
          if (opt.verbose)
            std::printf("      layer %s: %zu -> %zu points, change %.2f %%\n",
                        rules[j].name().c_str(), before_k, now_k, 100 * ck);
        }

        // Objects: labels of the observation and of each dynamic cluster.
        std::map<std::uint32_t, std::size_t> visible;
        for (std::uint32_t l : o.obs.cloud.label) ++visible[l];
        std::set<std::uint32_t> found;
        std::size_t static_in = 0, dyn_in = 0;
        for (const DynamicCluster& c : r.dynamic.clusters) {
          std::map<std::uint32_t, std::size_t> votes;
          for (std::uint32_t l : c.points.label) ++votes[l];
          for (const auto& [l, n] : votes) {
            const GtObject* g = o.gt.find(l);
            if (is_static(g)) static_in += n;
            if (o.dynamic_ids.count(l)) dyn_in += n;
          }
          ++t.clusters;
          std::uint32_t best = 0;
          std::size_t bn = 0;
          for (const auto& [l, n] : votes)
            if (n > bn) bn = n, best = l;
          const GtObject* g = 2 * bn >= c.points.size() ? o.gt.find(best) : nullptr;
          if (g && (g->cls == ObjectClass::Dynamic || g->cls == ObjectClass::SemiDynamic)) {
            ++t.clusters_dynamic;
            found.insert(best);
            if (opt.verbose)
              std::printf(
                  "    obs %d: object cluster %zu pts, %s %u (%s); range %.2f m, planar %.2f, box "
                  "%.2f x %.2f x %.2f; before: free %.2f present %.2f mover %d\n",
                  o.gt.observation, c.points.size(), g->kind.c_str(), best,
                  o.dynamic_ids.count(best) ? "dynamic" : "unmoved", c.range, c.planar_fraction,
                  c.box.sides[0], c.box.sides[1], c.box.sides[2], c.free_before, c.present_before,
                  static_cast<int>(c.mover_here));
            if (!o.dynamic_ids.count(best)) ++t.semi_unmoved_clusters;
          } else if (g && is_static(g) &&
                     (o.static_changed.count(best) ||
                      (k >= 1 && obs[k - 1].static_changed.count(best)) ||
                      (k >= 2 && obs[k - 2].static_changed.count(best)))) {
            ++t.clusters_static_change;
          } else if (opt.verbose) {
            std::printf(
                "    obs %d: false cluster %zu pts, majority %u (%s) %zu pts; at (%.2f %.2f "
                "%.2f), range %.2f m, planar %.2f, box %.2f x %.2f x %.2f; before: free %.2f "
                "present %.2f mover %d\n",
                o.gt.observation, c.points.size(), best, g ? g->kind.c_str() : "none", bn,
                c.centroid.x(), c.centroid.y(), c.centroid.z(), c.range, c.planar_fraction,
                c.box.sides[0], c.box.sides[1], c.box.sides[2], c.free_before, c.present_before,
                static_cast<int>(c.mover_here));
          }
        }
        std::size_t static_pts = 0, dyn_pts = 0;
        for (const auto& [l, n] : visible) {
          if (is_static(o.gt.find(l))) static_pts += n;
          if (o.dynamic_ids.count(l)) dyn_pts += n;
        }
        for (std::uint32_t id : o.dynamic_ids) {
          const GtObject* g = o.gt.find(id);
          if (!g || !visible.count(id) || visible[id] < static_cast<std::size_t>(min_pts)) continue;
          const bool hit = found.count(id) > 0;
          const bool cup = g->kind == "cup";
          if (cup) {
            ++t.cups;
            t.cups_found += hit;
          } else if (g->box_size.maxCoeff() >= 0.10) {
            ++t.obj;
            t.obj_found += hit;
          }
          if (cup || g->box_size.maxCoeff() >= 0.10) {  // a missed view, cups too: why
            if (!hit && opt.verbose) {
              // Why: its points in dynamic clusters (and whose clusters), in the meta-room.
              std::size_t in_clusters = 0, in_mr = 0;
              std::string owners;
              for (const DynamicCluster& c : r.dynamic.clusters) {
                const auto n = static_cast<std::size_t>(
                    std::count(c.points.label.begin(), c.points.label.end(), id));
                if (n) {
                  owners += " " + std::to_string(n) + "/" + std::to_string(c.points.size());
                  // Whose cluster it is (the majority label): what the view merged with.
                  std::map<std::uint32_t, std::size_t> votes;
                  for (std::uint32_t l : c.points.label) ++votes[l];
                  const auto top = std::max_element(
                      votes.begin(), votes.end(),
                      [](const auto& a, const auto& b) { return a.second < b.second; });
                  const GtObject* w = o.gt.find(top->first);
                  owners += " (" + (w ? w->kind : std::string("none")) + " " +
                            std::to_string(top->first) + ")";
                }
                in_clusters += n;
              }
              in_mr = static_cast<std::size_t>(
                  std::count(room.cloud.label.begin(), room.cloud.label.end(), id));
              PointCloud pts;
              for (std::size_t i = 0; i < o.obs.cloud.size(); ++i)
                if (o.obs.cloud.label[i] == id) pts.push_from(o.obs.cloud, i);
              const double range = (centroid(pts) - o.obs.cloud.sensor_origin).norm();
              const double near_mr =
                  share_within(transformed(pts, r.registration.T_target_source), room.cloud, 0.02);
              owners += " | range " + std::to_string(range).substr(0, 4) + " m, within 2 cm of " +
                        "the meta-room " + std::to_string(100 * near_mr).substr(0, 4) + " %";
              std::printf(
                  "    obs %d: missed %s %u (%zu pts; %zu in clusters%s; meta-room holds %zu "
                  "of its label; rejected: small %zu far %zu planar %zu unchanged %zu top %zu)\n",
                  o.gt.observation, g->kind.c_str(), id, visible[id], in_clusters, owners.c_str(),
                  in_mr, r.dynamic.too_small, r.dynamic.too_far, r.dynamic.planar,
                  r.dynamic.unchanged, r.dynamic.planar_top_unconfirmed);
            }
          }
        }
        if (k >= 10) {
          t.static_pts_all += static_pts;
          t.static_ok_all += static_pts - static_in;
          t.dyn_pts_all += dyn_pts;
          t.dyn_ok_all += dyn_in;
        }
        if (k + 1 == obs.size()) {
          t.static_pts += static_pts;
          t.static_ok += static_pts - static_in;
          t.dyn_pts += dyn_pts;
          t.dyn_ok += dyn_in;
          std::printf("    last observation: static %zu/%zu, dynamic %zu/%zu points\n",
                      static_pts - static_in, static_pts, dyn_in, dyn_pts);
          if (opt.edge_trace) edge_trace(o, r, room, params);
          if (opt.piece_trace) piece_trace(o, r, room, params);
          if (opt.verbose)  // where the last observation's dynamic points are, per object
            for (std::uint32_t id : o.dynamic_ids) {
              if (!visible.count(id)) continue;
              std::size_t in = 0;
              for (const DynamicCluster& c : r.dynamic.clusters)
                in += static_cast<std::size_t>(
                    std::count(c.points.label.begin(), c.points.label.end(), id));
              const GtObject* g = o.gt.find(id);
              std::printf("      last obs dynamic %s %u: %zu of %zu in clusters\n",
                          g ? g->kind.c_str() : "?", id, in, visible[id]);
            }
        }

        // The new cupboard: its observed points within 2 cm of the meta-room.
        double cup_share = -1;
        if (cupboard && k >= cupboard_arrival && k <= cupboard_arrival + 5) {
          PointCloud pts;
          for (std::size_t i = 0; i < o.obs.cloud.size(); ++i)
            if (o.obs.cloud.label[i] == cupboard) pts.push_from(o.obs.cloud, i);
          cup_share =
              share_within(transformed(pts, r.registration.T_target_source), room.cloud, 0.02);
          if (cup_share >= 0.9 && cupboard_in < 0)
            cupboard_in = static_cast<int>(k - cupboard_arrival);
        }
        std::printf(
            "    obs %2d: reg err %.1f mm %.2f mrad | %7zu -> %7zu (+%zu -%zu, window +%zu) "
            "%.2f %%%s | clusters %zu%s",
            o.gt.observation, 1000 * et, 1000 * er, r.metaroom_points_before,
            r.metaroom_points_after, r.points_added, r.points_removed, r.points_added_window,
            100 * change, changed ? " (room changed)" : "", r.dynamic.clusters.size(),
            cup_share >= 0 ? "" : "\n");
        if (cup_share >= 0) std::printf(" | cupboard in meta-room %.1f %%\n", 100 * cup_share);
        if (opt.verbose)
          std::printf(
              "      movers: +%zu (from dynamic %zu, of them arrivals only %zu); window rejected "
              "%zu as movers, %zu never seen empty; occlusion additions rejected %zu\n",
              r.movers_remembered, r.movers_from_dynamic, r.sightings_arrived,
              r.sliding_window.mover_rejected, r.sliding_window.never_seen_empty,
              r.occlusion_mover_rejected);
        if (r.window_band_clusters || r.points_shell_kept || r.occlusion_band_clusters)
          std::printf(
              "      quiet rules: window band clusters refused %zu (%zu points), occlusion "
              "%zu (%zu); removals kept %zu shell points; added occlusion %zu, shell "
              "holes %zu, layer %zu\n",
              r.window_band_clusters, r.points_window_band, r.occlusion_band_clusters,
              r.points_occlusion_band, r.points_shell_kept, r.points_added_occlusion,
              r.points_added_structure, r.points_added_layer);
        if (opt.verbose && r.sliding_window.mover_arrival_rejected)  // mover_arrived_here
          std::printf("      window rejected %zu as movers arrived here\n",
                      r.sliding_window.mover_arrival_rejected);
        // --verbose, occlusion.window_layer_band: every window cluster the rule judged (a share
        // above 1 traces without refusing).
        if (opt.verbose)
          for (const UpdateResult::WindowBandCluster& wb : r.window_band_trace) {
            const GtObject* g = o.gt.find(wb.label);
            std::printf(
                "      window cluster %zu pts, %s %u, range %.2f m: shell %.0f %%, band %.0f %%, "
                "layer %.0f %%, band+layer %.0f %%, beyond the plane %.0f %%%s\n",
                wb.points, g ? g->kind.c_str() : "?", wb.label, wb.range, 100 * wb.on_shell,
                100 * wb.band, 100 * wb.in_layer, 100 * wb.band_layer, 100 * wb.beyond,
                wb.refused ? " REFUSED" : "");
          }
        if (r.window_layer_band_clusters)
          std::printf("      window layer band: refused %zu clusters (%zu points)\n",
                      r.window_layer_band_clusters, r.points_window_layer_band);
        if (r.points_added_furniture_hole) {  // occlusion.furniture_hole: by GT label
          std::map<std::uint32_t, std::size_t> by;
          const std::size_t n = room.cloud.size();
          for (std::size_t i = n - std::min(n, r.points_added_furniture_hole);
               i < n && room.cloud.has_label(); ++i)
            ++by[room.cloud.label[i]];
          std::printf("      furniture holes +%zu:", r.points_added_furniture_hole);
          for (const auto& [l, c] : by)
            if (c >= 100) {
              const GtObject* g = o.gt.find(l);
              std::printf(" %s/%u %zu", g ? g->kind.c_str() : "?", l, c);
            }
          std::printf("\n");
        }
        if (opt.verbose && r.sliding_window.mover_part_rejected)  // sliding_window.mover_part_here
          std::printf("      window rejected %zu as parts of a mover standing there\n",
                      r.sliding_window.mover_part_rejected);
        // --verbose: what the shell-hole rule added (the slice before the window's additions),
        // by GT label, with its extent in the true frame, and what each earlier observation saw
        // along the ray from its sensor to each added point (0.5 deg bins, 5 cm margin): the
        // point itself (seen), something nearer (occluded, by which label), or no return.
        if (opt.verbose && k >= 10 && r.points_added_structure > 0) {
          const std::size_t n = room.cloud.size(), nw = r.points_added_window,
                            ns = r.points_added_structure;
          std::vector<std::size_t> idx(ns);
          std::iota(idx.begin(), idx.end(), n - nw - ns);
          const PointCloud holes = to_true(select(room.cloud, idx), obs[0].C);
          if (!opt.dump_holes.empty()) {
            std::ofstream f(opt.dump_holes, std::ios::app);
            for (std::size_t i = 0; i < holes.size(); ++i)
              f << o.gt.observation << ' ' << holes.xyz[i].x() << ' ' << holes.xyz[i].y() << ' '
                << holes.xyz[i].z() << ' ' << holes.label[i] << '\n';
          }
          struct Image {
            SphericalRangeImage near;
            std::vector<std::uint32_t> label;
          };
          std::vector<Image> earlier;
          for (std::size_t j = 0; j < k; ++j) {
            const PointCloud e = to_true(obs[j].obs.cloud, obs[j].C);
            Image im{SphericalRangeImage(e.sensor_origin, 0.00873), {}};
            im.label.assign(static_cast<std::size_t>(im.near.azimuth_bins()) *
                                static_cast<std::size_t>(im.near.polar_bins()),
                            0);
            std::vector<float> best(im.label.size(), 1e9f);
            for (std::size_t i = 0; i < e.size(); ++i) {
              std::uint32_t b = 0;
              float rr = 0;
              if (im.near.bin_of(e.xyz[i], b, rr) && rr < best[b])
                best[b] = rr, im.label[b] = e.label[i];
            }
            im.near.insert(e);
            earlier.push_back(std::move(im));
          }
          std::map<std::uint32_t, std::vector<std::size_t>> by_label;
          for (std::size_t i = 0; i < holes.size(); ++i) by_label[holes.label[i]].push_back(i);
          for (const auto& [l, ii] : by_label) {
            if (ii.size() < 200) continue;
            Eigen::Vector3f lo = holes.xyz[ii[0]], hi = lo;
            std::size_t seen = 0, occl = 0, none = 0, beyond = 0;
            std::map<std::string, std::size_t> occluders;
            for (std::size_t i : ii) {
              const Eigen::Vector3f& p = holes.xyz[i];
              lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
              for (const Image& im : earlier) {
                std::uint32_t b = 0;
                float rr = 0;
                if (!im.near.bin_of(p, b, rr)) continue;
                const float m = im.near.nearest(b);
                if (std::isinf(m)) {
                  ++none;
                } else if (m < rr - 0.05f) {
                  ++occl;
                  const GtObject* g = o.gt.find(im.label[b]);
                  ++occluders[g ? g->kind + "/" + std::to_string(im.label[b]) : "?"];
                } else if (m > rr + 0.05f) {
                  ++beyond;
                } else {
                  ++seen;
                }
              }
            }
            const double tot =
                static_cast<double>(std::max<std::size_t>(1, seen + occl + none + beyond));
            const GtObject* g = o.gt.find(l);
            std::printf(
                "      shell holes: %zu pts of %s %u, true box (%.2f %.2f %.2f)-(%.2f %.2f %.2f); "
                "over the %zu earlier observations: seen %.1f %%, occluded %.1f %%, no return "
                "%.1f %%, beyond %.1f %%; occluders:",
                ii.size(), g ? g->kind.c_str() : "?", l, lo.x(), lo.y(), lo.z(), hi.x(), hi.y(),
                hi.z(), k, 100 * seen / tot, 100 * occl / tot, 100 * none / tot,
                100 * beyond / tot);
            std::vector<std::pair<std::size_t, std::string>> top;
            for (const auto& [kind, c] : occluders) top.emplace_back(c, kind);
            std::sort(top.rbegin(), top.rend());
            for (std::size_t q = 0; q < top.size() && q < 5; ++q)
              std::printf(" %s %.1f %%", top[q].second.c_str(), 100 * top[q].first / tot);
            std::printf("\n");
          }
        }
        if (opt.verbose) {
          const SlidingWindowResult& w = r.sliding_window;
          std::printf(
              "      S1 %zu S2 %zu C1 %zu (removed %zu) C2 %zu (added %zu); window: candidates "
              "%zu centroid matches %zu vfh rejected %zu overlap %zu added %zu mover rejected %zu "
              "(movers %zu, "
              "+%zu; occlusion adds unknown %zu, undone as movers %zu; shell +%zu); reg %s fitness "
              "%.6f %d it\n",
              r.s1_points, r.s2_points, r.c1_clusters, r.occlusion.c1_removed, r.c2_clusters,
              r.occlusion.c2_added, w.candidates, w.centroid_matches, w.vfh_rejected,
              w.overlap_matches, w.added_clusters, w.mover_rejected, room.movers.size(),
              r.movers_remembered, r.occlusion.c2_added_unknown, r.occlusion_mover_rejected,
              r.points_added_structure, r.registration.method.c_str(), r.registration.fitness,
              r.registration.iterations);
          if (w.never_seen_empty > 0)
            std::printf("      window: %zu mover-like candidates added, place never seen empty\n",
                        w.never_seen_empty);
          // Each window addition and each came-and-went refusal by GT label: how many of its
          // points belong to this observation's dynamic objects (issue 4's dynamic accuracy).
          const auto by_label = [&](const char* what, const Mover& m, const PointCloud& c,
                                    std::size_t from, const std::string& pattern) {
            std::map<std::uint32_t, std::size_t> count;
            std::size_t dyn = 0;
            for (std::size_t i = from; i < from + m.points && i < c.size(); ++i) {
              ++count[c.label[i]];
              dyn += o.dynamic_ids.count(c.label[i]);
            }
            std::uint32_t top = 0;
            std::size_t top_n = 0;
            for (const auto& [l, cnt] : count)
              if (cnt > top_n) top = l, top_n = cnt;
            std::printf(
                "      window %s: %zu pts at (%.2f %.2f), top %.2f, extent %.2f | dynamic %zu | "
                "label %u: %zu | %s\n",
                what, m.points, m.centroid.x(), m.centroid.y(), m.z_max, m.extent, dyn, top, top_n,
                pattern.c_str());
          };
          std::size_t from = room.cloud.size() - r.points_added_coplanar_patch -
                             r.points_added_furniture_hole - r.points_added_fill -
                             r.points_added_window;
          for (std::size_t i = 0; i < w.added.size(); ++i) {
            by_label("added", w.added[i], room.cloud, from,
                     i < w.added_pattern.size() ? w.added_pattern[i] : std::string());
            if (i < w.added_support.size())  // which views supported it, and how much of it
              std::printf("        support: %s\n", w.added_support[i].c_str());
            {  // movers helper: which moved movers share its shape, which arrivals hold it
              const Mover& a = w.added[i];
              const double tol = params.sliding_window.mover_tolerance;
              std::size_t shape = 0, shape_here = 0, arr = 0;
              for (const Mover& m : room.movers)
                if (m.moved && matches_mover(a, m, tol)) {
                  ++shape;
                  shape_here += within_footprint(a, m, tol);
                }
              std::string near;
              for (const Mover& m : room.arrivals)
                if (within_footprint(a, m, tol)) {
                  ++arr;
                  char b[120];
                  std::snprintf(b, sizeof b, " v%llu (%.2f %.2f) top %.2f bottom %.2f ext %.2f;",
                                static_cast<unsigned long long>(m.version), m.centroid.x(),
                                m.centroid.y(), m.z_max, m.z_min, m.extent);
                  near += b;
                }
              std::printf("        movers of its shape %zu (%zu here); arrivals here %zu:%s\n",
                          shape, shape_here, arr, near.c_str());
            }
            from += w.added[i].points;
          }
          for (const std::string& s : w.refused_support)
            std::printf("      window refused, support: %s\n", s.c_str());
          for (const Mover& m : w.shrunk_clusters)  // min_share_after_whole's refusals
            std::printf("      window shrunk: %zu pts at (%.2f %.2f %.2f), top %.2f, extent %.2f\n",
                        m.points, m.centroid.x(), m.centroid.y(), m.centroid.z(), m.z_max,
                        m.extent);
          from = 0;
          for (std::size_t i = 0; i < w.went.size(); ++i) {
            by_label("went", w.went[i], w.went_points, from, w.went_pattern[i]);
            from += w.went[i].points;
          }
        }
        if (opt.verbose && (r.surface.ok || r.points_added_fill)) {  // occlusion.surface_radius
          std::printf(
              "      surface: added %zu projected (edge %zu sparse %zu far %zu, mean shift %.2f "
              "mm), "
              "gaps filled +%zu (held %zu), %.2f s",
              r.surface.projected, r.surface.edge, r.surface.sparse, r.surface.far,
              1000 * r.surface.mean_shift, r.points_added_fill, r.fill_gaps_held,
              r.seconds.surface);
          // Where the fill went, by GT label (the fill is the core's last points).
          std::map<std::uint32_t, std::size_t> by;
          const std::size_t n = room.cloud.size();
          for (std::size_t i = n - std::min(n, r.points_added_fill);
               i < n && room.cloud.has_label(); ++i)
            ++by[room.cloud.label[i]];
          std::vector<std::pair<std::size_t, std::uint32_t>> top;
          for (const auto& [l, c] : by) top.emplace_back(c, l);
          std::sort(top.rbegin(), top.rend());
          for (std::size_t q = 0; q < top.size() && q < 4; ++q) {
            const GtObject* g = o.gt.find(top[q].second);
            std::printf(" | %s %u %zu", g ? g->kind.c_str() : "?", top[q].second, top[q].first);
          }
          std::printf("\n");
        }
      });
  if (cupboard) t.cupboard_delay.push_back(cupboard_in);
  for (std::size_t j = 0; j < rules.size(); ++j) {
    const PointCloud pk = to_true(rules[j].published(mr), obs[0].C);
    std::printf(
        "    layer %s: final %zu points (layer %zu); quiet updates after 10 obs: mean %.2f %% "
        "max %.2f %% (%zu of %zu >= 1 %%)\n",
        rules[j].name().c_str(), pk.size(), pk.size() - mr.cloud.size(),
        100 * layer_quiet[j].mean(), 100 * layer_quiet[j].max, layer_over[j], layer_quiet[j].n);
  }

  // Completeness against the final static ground truth.
  const GroundTruth& last = obs.back().gt;
  std::vector<const GtObject*> statics;
  for (const GtObject& g : last.objects)
    if (g.present && is_static(&g)) statics.push_back(&g);
  const GtGeometry geom(statics, 0.02f);
  if (opt.check_incremental)
    std::printf(
        "  incremental publishing: %zu of %zu versions identical to the full projection bit for "
        "bit, %zu incremental; publish mean %.2f s full vs %.2f s incremental CPU (max %.2f vs "
        "%.2f)\n",
        inc_identical, inc_versions, inc_paths, inc_full_s.mean(), inc_s.mean(), inc_full_s.max,
        inc_s.max);
  const auto t_publish = Clock::now();
  SurfaceProjectionResult projected;
  const PointCloud published = published_cloud(mr, params.publish, &projected);
  std::printf("  published: %zu points (%zu projected, mean shift %.2f mm), %.2f s\n",
              published.size(), projected.projected, 1000 * projected.mean_shift,
              std::chrono::duration<double>(Clock::now() - t_publish).count());
  {  // its checksum (FNV-1a of the positions' bits, in order): two builds publish the same cloud
    std::uint64_t h = 1469598103934665603ull;
    for (const Eigen::Vector3f& p : published.xyz)
      for (int a = 0; a < 3; ++a) {
        std::uint32_t bits = 0;
        std::memcpy(&bits, &p[a], sizeof bits);
        for (int b = 0; b < 4; ++b) h = (h ^ ((bits >> (8 * b)) & 0xffu)) * 1099511628211ull;
      }
    std::printf("  published checksum: %zu points, fnv1a %016llx\n", published.size(),
                static_cast<unsigned long long>(h));
  }
  const PointCloud mr_true = to_true(published, obs[0].C);  // as stored
  std::size_t near = 0, outside = 0;
  for (std::size_t i = 0; i < mr_true.size(); ++i) {
    near += geom.near(mr_true.xyz[i]);
    const GtObject* g = last.find(mr_true.label[i]);
    outside += g && g->cls == ObjectClass::Outside;
  }
  PointCloud seen;
  for (const RoomObs& o : obs) {
    const PointCloud c = to_true(o.obs.cloud, o.C);
    for (std::size_t i = 0; i < c.size(); ++i)
      if (is_static(last.find(c.label[i])) && geom.near(c.xyz[i])) seen.push_from(c, i);
    seen = voxel_downsample(seen, 0.01);
  }
  const double covered = share_within(seen, mr_true, 0.02);
  if (opt.verbose) {  // what of the seen static surface is missing, by kind, and cropped?
    DifferenceParams d2;
    d2.distance = 0.02;
    const PointCloud miss = select(seen, difference(seen, mr_true, d2).indices);
    std::map<std::string, std::size_t> by_kind;
    for (std::uint32_t l : miss.label) {
      const GtObject* g = last.find(l);
      by_kind[g ? g->kind + "/" + std::to_string(l) : "?" + std::to_string(l)]++;
    }
    const CropResult crop =
        crop_to_room(to_true(miss, obs[0].C.inverse()), mr.bounds, params.room_bounds);
    std::printf("    uncovered seen static: %zu voxels, %zu outside the room bounds;", miss.size(),
                crop.outside);
    for (const auto& [k, n] : by_kind) std::printf(" %s %zu", k.c_str(), n);
    std::printf("\n");
  }
  const double n_mr = static_cast<double>(std::max<std::size_t>(1, mr_true.size()));
  t.seen_covered.add(covered);
  t.mr_near_static.add(static_cast<double>(near) / n_mr);
  t.mr_outside.add(static_cast<double>(outside) / n_mr);
  {  // How far the meta-room's samples lie from the true surfaces (OcclusionParams::surface_radius
     // must bring them closer, not only make two orders agree): over points within 2 cm.
    Stats d;
    for (const Eigen::Vector3f& x : mr_true.xyz) {
      const float e = geom.surface_distance(x);
      if (e <= 0.02f) d.add(e);
    }
    std::printf("    meta-room distance to static GT surface (points within 2 cm): mean %.2f mm\n",
                1000 * d.mean());
  }
  std::printf(
      "    final meta-room %zu points: seen static surface covered %.2f %% (of %zu voxels), "
      "near static GT %.2f %%, outside %.3f %%; cupboard in after %d\n",
      mr_true.size(), 100 * covered, seen.size(), 100.0 * static_cast<double>(near) / n_mr,
      100.0 * static_cast<double>(outside) / n_mr, cupboard ? cupboard_in : -2);

  // Consistency: random orders, meta-rooms compared in the true frame at 1 cm.
  if (opt.orderings >= 2) {
    std::vector<PointCloud> rooms, firsts;
    std::vector<OrderState> states;  // --hole-detail
    std::vector<Provenance> provs;   // --furniture-detail
    std::vector<Eigen::Isometry3d> order_C;
    std::vector<char> slipped;  // per built order: an update off by more than 5 mm
    std::vector<std::vector<PointCloud>> rooms_k(opt.layer_ks.size());  // --layer-ks
    std::uint64_t state = seed * 0x9e3779b97f4a7c15ull + std::hash<std::string>{}(name);
    auto next = [&state]() {  // splitmix64: the same orders on every platform
      std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
      return z ^ (z >> 31);
    };
    for (int s = 0; s < opt.orderings; ++s) {
      std::vector<std::size_t> order = chrono;
      for (std::size_t i = order.size() - 1; i > 0; --i)
        std::swap(order[i], order[next() % (i + 1)]);
      if (!opt.only_orders.empty() && !opt.only_orders.count(s)) continue;  // same orders, fewer
      Totals scratch;
      // Each order's registration error against the truth, in the summary; with
      // --consistency-detail also per order, and the updates off by more than 5 mm (a
      // misregistered update leaves a ghost surface).
      Stats order_err;
      std::vector<LayerRule> order_rules;
      for (const auto& [K, F] : opt.layer_ks) order_rules.push_back(LayerRule{K, F, {}, 0});
      std::function<void(std::size_t, const UpdateResult&, const MetaRoom&)> each;
      Provenance prov;
      PatchTraceState patch_state;  // --patch-trace
      each = [&](std::size_t k, const UpdateResult& r, const MetaRoom& room) {
        if (!opt.patch_trace.empty())
          patch_trace(patch_state, opt.patch_trace, s, k, obs[order[k]].gt.observation, r, room,
                      params);
        for (LayerRule& rule : order_rules) rule.update(room.shell_layer, room.version);
        if (opt.furniture_detail) track_provenance(prov, r, room, obs[order[k]].gt.observation);
        if (!opt.trace.empty()) order_trace(opt.trace, s, k, obs[order[k]], r, room, params);
        if (r.initialised) return;
        const Eigen::Isometry3d ideal = obs[order.front()].C.inverse() * obs[order[k]].C;
        const Eigen::Isometry3d err = ideal.inverse() * r.registration.T_target_source;
        order_err.add(err.translation().norm());
        t.order_reg_err.add(err.translation().norm());
        t.order_reg_off += err.translation().norm() > 0.005;
        if (!opt.consistency_detail) return;
        if (err.translation().norm() > 0.005)
          std::printf(
              "      order %d update %zu (obs %d): registration off by %.1f mm %.2f mrad, "
              "+%zu -%zu (window +%zu in %zu clusters of %zu candidates, support by centroid "
              "%zu - VFH rejected %zu, by overlap %zu, overlap guarded %zu; shell +%zu, densify "
              "+%zu, "
              "fill +%zu)\n",
              s, k, obs[order[k]].gt.observation, 1000 * err.translation().norm(),
              1000 * Eigen::AngleAxisd(err.linear()).angle(), r.points_added, r.points_removed,
              r.points_added_window, r.sliding_window.added_clusters, r.sliding_window.candidates,
              r.sliding_window.centroid_matches, r.sliding_window.vfh_rejected,
              r.sliding_window.overlap_matches, r.sliding_window.overlap_guarded,
              r.points_added_structure, r.points_added_densify, r.points_added_fill);
        if (opt.consistency_detail)  // what the registration saw, for every update
          std::printf(
              "        reg upd %zu (obs %d): err %.1f mm, corr %.1f mm, it %d, inl %.3f -> "
              "%.3f, fit %.2f -> %.2f cm^2, S1 %zu S2 %zu of %zu/%zu; +%zu -%zu, window +%zu "
              "(overlap %zu, guarded %zu); polish %.1f mm%s; newer views %zu: kept %zu, "
              "refused %zu (%zu pts)\n",
              k, obs[order[k]].gt.observation, 1000 * err.translation().norm(),
              1000 * r.registration.correction_translation, r.registration.iterations,
              r.registration.initial_inlier_fraction, r.registration.inlier_fraction,
              1e4 * r.registration.initial_fitness, 1e4 * r.registration.fitness, r.s1_points,
              r.s2_points, r.metaroom_points_before, r.observation_points, r.points_added,
              r.points_removed, r.points_added_window, r.sliding_window.overlap_matches,
              r.sliding_window.overlap_guarded, 1000 * r.registration.refine_translation,
              r.registration.refined ? " kept" : "", r.newer_views, r.out_of_order_kept,
              r.out_of_order_refused, r.points_out_of_order_refused);
      };
      const MetaRoom m = build(obs, order, params, scratch, each);
      if (opt.consistency_detail)
        std::printf("      order %d registration error mean %.1f max %.1f mm\n", s,
                    1000 * order_err.mean(), 1000 * order_err.max);
      t.reg_failed += scratch.reg_failed;
      t.update_seconds += scratch.update_seconds;
      t.registration_seconds += scratch.registration_seconds;
      t.updates += scratch.updates;
      rooms.push_back(
          to_true(published_as_measured(m, params.publish), obs[order.front()].C));  // as stored
      for (std::size_t j = 0; j < order_rules.size(); ++j)
        rooms_k[j].push_back(to_true(order_rules[j].published(m), obs[order.front()].C));
      firsts.push_back(to_true(obs[order.front()].obs.cloud, obs[order.front()].C));
      if (opt.furniture_detail) {
        provs.push_back(std::move(prov));
        order_C.push_back(obs[order.front()].C);
      }
      if (opt.hole_detail) {
        const Eigen::Isometry3d& C = obs[order.front()].C;
        OrderState o;
        o.core = to_true(m.cloud, C);
        std::vector<std::size_t> held2, held1;
        std::map<std::tuple<float, float, float>, std::uint32_t> seen_at;  // layer.points is
        for (std::size_t i = 0; i < m.shell_layer.candidates.size(); ++i)  // in entry order
          if (m.shell_layer.entered[i]) {
            const Eigen::Vector3f& q = m.shell_layer.candidates.xyz[i];
            seen_at[{q.x(), q.y(), q.z()}] = m.shell_layer.seen[i];
          } else
            (m.shell_layer.seen[i] >= 2 ? held2 : held1).push_back(i);
        for (const Eigen::Vector3f& q : m.shell_layer.points.xyz)
          o.a_layer_seen.push_back(seen_at[{q.x(), q.y(), q.z()}]);
        o.published_layer = to_true(m.shell_layer.points, C);
        o.held2 = to_true(select(m.shell_layer.candidates, held2), C);
        o.held1 = to_true(select(m.shell_layer.candidates, held1), C);
        states.push_back(std::move(o));
      }
      if (opt.consistency_detail) {  // how well each bound fits the meta-room's own shell points
        std::printf("      bounds: floor %.3f ceiling %.3f, %zu walls (estimated frame):",
                    m.bounds.floor_z, m.bounds.ceiling_z, m.bounds.walls.size());
        for (const Eigen::Vector4d& w : m.bounds.walls) {
          std::vector<double> d;
          for (const Eigen::Vector3f& p : m.cloud.xyz) {
            const double e = w.head<3>().dot(p.cast<double>()) + w.w();
            if (std::abs(e) < 0.10) d.push_back(e);
          }
          std::sort(d.begin(), d.end());
          auto q = [&](double f) {
            return d.empty() ? 0.0 : d[static_cast<std::size_t>(f * (d.size() - 1))];
          };
          std::printf(
              " [n %.3f %.3f d %.3f: %zu pts within 10 cm, 5/50/95 %% at %.1f/%.1f/%.1f mm]", w.x(),
              w.y(), w.w(), d.size(), 1000 * q(0.05), 1000 * q(0.5), 1000 * q(0.95));
        }
        std::printf("\n");
      }
      slipped.push_back(order_err.max > 0.005);
      std::printf("    order %d: first obs %d, %zu points\n", s, obs[order.front()].gt.observation,
                  rooms.back().size());
    }
    std::printf("    consistency table (row A, column B: |A (-) B| / |A| at 1 cm, %%):\n");
    DifferenceParams d1;
    d1.distance = 0.01;
    for (std::size_t a = 0; a < rooms.size(); ++a) {
      std::printf("     ");
      Stats row;
      for (std::size_t b = 0; b < rooms.size(); ++b) {
        const double v =
            a == b
                ? 0.0
                : 100.0 * static_cast<double>(difference(rooms[a], rooms[b], d1).indices.size()) /
                      static_cast<double>(std::max<std::size_t>(1, rooms[a].size()));
        if (a != b) {
          row.add(v);
          t.consistency.add(v);
        }
        std::printf(" %6.2f", v);
      }
      std::printf("  | avg %.2f\n", row.mean());
    }
    for (std::size_t j = 0; j < opt.layer_ks.size(); ++j) {  // --layer-ks
      Stats all;
      for (std::size_t a = 0; a < rooms_k[j].size(); ++a)
        for (std::size_t b = 0; b < rooms_k[j].size(); ++b)
          if (a != b)
            all.add(
                100.0 *
                static_cast<double>(difference(rooms_k[j][a], rooms_k[j][b], d1).indices.size()) /
                static_cast<double>(std::max<std::size_t>(1, rooms_k[j][a].size())));
      std::printf(
          "    layer K=%d F=%.2f consistency: mean %.2f %% worst pair %.2f %% (%zu pairs; points",
          opt.layer_ks[j].first, opt.layer_ks[j].second, all.mean(), all.max, all.n);
      for (const PointCloud& c : rooms_k[j]) std::printf(" %zu", c.size());
      std::printf(")\n");
    }
    if (opt.consistency_detail) {
      // The same measure restricted to what never changed: A's points within 2 cm of a
      // structure/static object present at the same pose in every observation, over A's such
      // points (the room's permanent changes, cupboard and desk, legitimately differ by order).
      std::vector<const GtObject*> fixed;
      for (const GtObject& g : obs.front().gt.objects) {
        if (!g.present || !is_static(&g)) continue;
        bool same = true;
        for (const RoomObs& o : obs) {
          const GtObject* h = o.gt.find(g.id);
          same = same && h && h->present && same_pose(h->T_map_object, g.T_map_object);
        }
        if (same) fixed.push_back(&g);
      }
      const GtGeometry never(fixed, 0.02f);
      Stats restricted;
      double worst = 0;
      for (std::size_t a = 0; a < rooms.size(); ++a) {
        std::vector<std::size_t> keep;
        for (std::size_t i = 0; i < rooms[a].size(); ++i)
          if (never.near(rooms[a].xyz[i])) keep.push_back(i);
        const PointCloud ra = select(rooms[a], keep);
        for (std::size_t b = 0; b < rooms.size(); ++b) {
          if (a == b) continue;
          const double v = 100.0 *
                           static_cast<double>(difference(ra, rooms[b], d1).indices.size()) /
                           static_cast<double>(std::max<std::size_t>(1, ra.size()));
          restricted.add(v);
          worst = std::max(worst, v);
        }
      }
      std::printf(
          "    consistency on never-changed static GT (%zu objects): mean %.2f %% max %.2f %%\n",
          fixed.size(), restricted.mean(), worst);
      Eigen::Vector3f centre = Eigen::Vector3f::Zero();
      for (const RoomObs& o : obs)
        centre += (o.C.cast<float>() * o.obs.cloud.sensor_origin) / static_cast<float>(obs.size());
      consistency_detail(rooms, firsts, obs.back().gt, centre, slipped);
    }
    if (opt.hole_detail) hole_detail(rooms, states, obs.back().gt);
    if (opt.furniture_detail) furniture_detail(rooms, provs, order_C, obs.front().gt, obs);
  }
  std::printf("    room seconds %.0f\n", since(t_room));
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--data") {
      opt.data.emplace_back(value());
    } else if (a == "--rooms") {
      std::string s = value();
      for (std::size_t p = 0; p <= s.size();) {
        const std::size_t q = std::min(s.find(',', p), s.size());
        if (q > p) opt.rooms.insert(s.substr(p, q - p));
        p = q + 1;
      }
    } else if (a == "--orderings") {
      opt.orderings = std::atoi(value().c_str());
    } else if (a == "--cache") {
      opt.cache = value();
    } else if (a == "--frame-icp-iterations") {
      opt.frame_icp_iterations = std::atoi(value().c_str());
    } else if (a == "--set") {
      opt.sets.push_back(value());
    } else if (a == "--trace") {
      std::string s = value();
      for (std::size_t p = 0; p <= s.size();) {
        const std::size_t q = std::min(s.find(',', p), s.size());
        if (q > p)
          opt.trace.insert(static_cast<std::uint32_t>(std::atoi(s.substr(p, q - p).c_str())));
        p = q + 1;
      }
    } else if (a == "--verbose") {
      opt.verbose = true;
    } else if (a == "--layer-ks") {
      const std::string v = value();
      for (std::size_t p = 0; p < v.size();) {
        const std::size_t q = v.find(',', p);
        const std::string item = v.substr(p, q == std::string::npos ? std::string::npos : q - p);
        const std::size_t c = item.find(':');
        opt.layer_ks.emplace_back(
            std::atoi(item.substr(0, c).c_str()),
            c == std::string::npos ? 0.0 : std::atof(item.substr(c + 1).c_str()));
        p = q == std::string::npos ? v.size() : q + 1;
      }
    } else if (a == "--hole-detail") {
      opt.hole_detail = true;
    } else if (a == "--only-orders") {
      std::string s = value();
      for (std::size_t p = 0; p <= s.size();) {
        const std::size_t q = std::min(s.find(',', p), s.size());
        if (q > p) opt.only_orders.insert(std::atoi(s.substr(p, q - p).c_str()));
        p = q + 1;
      }
    } else if (a == "--consistency-detail") {
      opt.consistency_detail = true;
    } else if (a == "--patch-trace") {
      std::string s = value();
      for (std::size_t p = 0; p <= s.size();) {
        const std::size_t q = std::min(s.find(',', p), s.size());
        if (q > p)
          opt.patch_trace.insert(static_cast<std::uint32_t>(std::atoi(s.substr(p, q - p).c_str())));
        p = q + 1;
      }
    } else if (a == "--furniture-detail") {
      opt.furniture_detail = true;
    } else if (a == "--check-incremental") {
      opt.check_incremental = true;
    } else if (a == "--publish-surface") {
      g_publish_surface = std::atof(value().c_str());
    } else if (a == "--range-scaled-outliers") {
      g_range_scaled_outliers = true;
    } else if (a == "--dump-holes") {
      opt.dump_holes = value();
    } else if (a == "--edge-trace") {
      opt.edge_trace = true;
    } else if (a == "--piece-trace") {
      opt.piece_trace = true;
    } else if (a == "--change-detail") {
      opt.change_detail = true;
    } else {
      std::fprintf(stderr,
                   "usage: metaroom_accuracy --data DIR [--data DIR ...] [--rooms a,b] "
                   "[--orderings 6] [--cache DIR] [--frame-icp-iterations N] [--set "
                   "section.key=value] [--verbose] [--trace ID,ID] [--consistency-detail] "
                   "[--only-orders 1,3] [--dump-holes FILE] [--range-scaled-outliers] "
                   "[--publish-surface R] [--check-incremental] [--change-detail] [--edge-trace] "
                   "[--piece-trace] [--furniture-detail] [--patch-trace ID,ID]\n");
      return 2;
    }
  }
  if (opt.data.empty()) {
    std::fprintf(stderr, "metaroom_accuracy: no --data DIR (an office-week dataset)\n");
    return 2;
  }
  CoreParams params;
  if (g_publish_surface > 0.0) params.publish.surface_radius = g_publish_surface;
  if (opt.frame_icp_iterations >= 0)
    params.observation.icp_max_iterations = opt.frame_icp_iterations;
  if (!opt.sets.empty()) {
    // The daemon's own key list and ranges (daemon/config.cpp), so every config key can be set
    // here and a typo or an out-of-range value is refused as metaroomd would refuse it.
    try {
      daemon::DaemonConfig config;
      config.core = params;
      params = daemon::apply_overrides(std::move(config), opt.sets, "--set").core;
    } catch (const daemon::ConfigError& e) {
      std::fprintf(stderr, "metaroom_accuracy: %s\n", e.what());
      return 2;
    }
    for (const std::string& kv : opt.sets) std::printf("set %s\n", kv.c_str());
  }

  const auto t0 = Clock::now();
  Totals t;
  double obs_seconds = 0;
  for (const fs::path& root : opt.data) {
    std::map<std::string, std::vector<fs::path>> by_room;
    for (const fs::path& d : list_sweep_dirs(root))
      by_room[d.parent_path().filename().string()].push_back(d);
    std::uint64_t seed = 0;
    for (const auto& [room, dirs] : by_room) {
      if (!opt.rooms.empty() && !opt.rooms.count(room)) continue;
      const fs::path cache = opt.cache.empty() ? fs::path() : opt.cache / root.filename();
      const std::vector<RoomObs> obs = load_room(room, dirs, cache, params, obs_seconds);
      if (obs.empty()) continue;
      seed = obs.front().gt.seed;
      std::printf("%s seed %llu\n", root.c_str(), static_cast<unsigned long long>(seed));
      run_room(room, obs, params, opt, seed, t);
      std::fflush(stdout);
    }
  }
  auto pct = [](std::size_t a, std::size_t b) {
    return b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 100.0;
  };
  std::printf("\n== summary ==\n");
  std::printf(
      "consistency: mean %.2f %% max %.2f %% over %zu ordered pairs (target mean <= 0.5, max <= "
      "2)\n",
      t.consistency.mean(), t.consistency.max, t.consistency.n);
  std::printf(
      "last observation per point: static %.2f %% (%zu/%zu, target >= 99), dynamic %.2f %% "
      "(%zu/%zu, target >= 95)\n",
      pct(t.static_ok, t.static_pts), t.static_ok, t.static_pts, pct(t.dyn_ok, t.dyn_pts), t.dyn_ok,
      t.dyn_pts);
  std::printf("every update from observation 10: static %.2f %%, dynamic %.2f %%\n",
              pct(t.static_ok_all, t.static_pts_all), pct(t.dyn_ok_all, t.dyn_pts_all));
  std::printf(
      "completeness: seen static covered mean %.2f %% min-room see above; meta-room near static GT "
      "mean %.2f %%; outside mean %.3f %% max %.3f %% (targets >= 97, >= 99, < 0.5)\n",
      100 * t.seen_covered.mean(), 100 * t.mr_near_static.mean(), 100 * t.mr_outside.mean(),
      100 * t.mr_outside.max);
  std::printf(
      "convergence after 10 observations: unchanged room mean %.2f %% max %.2f %% (%zu of %zu >= 1 "
      "%%); room changed mean %.2f %% max %.2f %% (%zu updates)\n",
      100 * t.change_quiet.mean(), 100 * t.change_quiet.max, t.quiet_over, t.change_quiet.n,
      100 * t.change_changed.mean(), 100 * t.change_changed.max, t.change_changed.n);
  std::printf("cupboard in the meta-room after (0 = its arrival observation):");
  for (int d : t.cupboard_delay) std::printf(" %d", d);
  std::printf(" (target <= 2; -1 never)\n");
  std::printf(
      "objects >= 10 cm: recall %.1f %% (%zu/%zu); precision %.1f %% (%zu of %zu clusters; %zu "
      "more are static objects that just arrived or moved, %zu unmoved semi-dynamic)\n",
      pct(t.obj_found, t.obj), t.obj_found, t.obj,
      pct(t.clusters_dynamic, t.clusters - t.clusters_static_change), t.clusters_dynamic,
      t.clusters - t.clusters_static_change, t.clusters_static_change, t.semi_unmoved_clusters);
  std::printf("cups: recall %.1f %% (%zu/%zu, target >= 80)\n", pct(t.cups_found, t.cups),
              t.cups_found, t.cups);
  std::printf(
      "registration error: mean %.1f mm max %.1f mm, mean %.2f mrad max %.2f mrad; %zu failed of "
      "%zu updates\n",
      1000 * t.reg_err_t.mean(), 1000 * t.reg_err_t.max, 1000 * t.reg_err_r.mean(),
      1000 * t.reg_err_r.max, t.reg_failed, t.updates);
  if (t.order_reg_err.n)
    std::printf(
        "random orders' registration error: mean %.1f mm max %.1f mm; %zu of %zu updates off by "
        "more than 5 mm\n",
        1000 * t.order_reg_err.mean(), 1000 * t.order_reg_err.max, t.order_reg_off,
        t.order_reg_err.n);
  std::printf(
      "seconds: observations built %.0f, updates %.0f (%.2f per update; registration %.2f), total "
      "%.0f\n",
      obs_seconds, t.update_seconds,
      t.updates ? t.update_seconds / static_cast<double>(t.updates) : 0.0,
      t.updates ? t.registration_seconds / static_cast<double>(t.updates) : 0.0, since(t0));
  return 0;
}
