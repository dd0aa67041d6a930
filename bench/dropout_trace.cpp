// Why did the earlier observations return nothing where a later one added a shell hole? (issue 4,
// convergence; BENCHMARKS.md "Session 7 (conv)"). A plain harness, run by hand:
//
//   metaroom_accuracy --data DIR --rooms office_a --orderings 0 --cache CACHE --verbose
//                     --dump-holes HOLES          (the shell-hole points, true frame)
//   dropout_trace --data DIR --room office_a --holes HOLES --cache CACHE/<data dir name>
//                 [--obs 10,16] [--examples N]
//
// For every earlier observation it re-renders each frame exactly as the simulator did (same
// scene from gt.json, same true pose, same random streams: the reproduced cloud is checked
// bit for bit against the stored frame) and records, per pixel, why a return is missing: no
// surface, depth limit (z > max_range), grazing incidence, dark surface, a random hole, an
// elliptic missing region. Each hole point is projected into every frame of every earlier
// observation (true poses); the pixel it falls on tells what the sensor did. Where the sensor
// returned the surface, the built observation (the cache of metaroom_accuracy, mapped to the
// true frame) is searched for a point near that return: what the pipeline (range filter, voxel
// grids, ICP, outlier removal) did with it.

#include "core/cloud.hpp"
#include "core/observation.hpp"
#include "sim/raycast.hpp"
#include "sim/rng.hpp"
#include "sim/sensor.hpp"
#include "sim/sweep_dir.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

namespace fs = std::filesystem;
using namespace metaroom;
using namespace metaroom::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Per-pixel fate: the simulator's PixelFate (sim/sensor.hpp), with kNoSurface split here into
// "no surface at all" and "surface beyond the cast depth" (kTooDeep).
constexpr int kFates = static_cast<int>(PixelFate::kRegion) + 1;
constexpr int kReturned = static_cast<int>(PixelFate::kReturned);
const char* fate_name(int f) {
  static const char* n[] = {"returned", "no surface", "depth limit", "too near",
                            "grazing",  "dark",       "random hole", "missing region"};
  return n[f];
}

struct FrameTrace {
  Eigen::Isometry3d T_map_camera_true;
  std::vector<std::uint8_t> fate;
  std::vector<std::uint32_t> label;  // the surface the ray hits (any depth), 0: none
  std::vector<float> range;          // Euclidean range of that surface [m]
  std::vector<float> cos_i;          // |cos| of its incidence
  std::vector<Eigen::Vector3f> xyz;  // the return (camera frame), NaN when none
};

// render_frame() itself (same draws, so the same returns: checked against the stored frame by
// the caller) plus, per pixel, the surface the ray meets at any depth.
FrameTrace trace_frame(const RayCaster& caster, const Intrinsics& k,
                       const Eigen::Isometry3d& T_map_camera, const SensorParams& s,
                       std::uint64_t seed) {
  const RenderedFrame frame = render_frame(caster, k, T_map_camera, s, seed);
  const std::size_t n = frame.fate.size();
  std::vector<Hit> hits;
  caster.cast_image(k, T_map_camera, static_cast<float>(s.max_range + 0.1), hits, true);
  const Eigen::Matrix3f R = T_map_camera.linear().cast<float>();
  const Eigen::Vector3f o = T_map_camera.translation().cast<float>();
  FrameTrace t;
  t.T_map_camera_true = T_map_camera;
  t.fate.resize(n);
  t.label.assign(n, 0);
  t.range.assign(n, 0.0f);
  t.cos_i.assign(n, 0.0f);
  t.xyz = frame.cloud_camera.xyz;
  for (std::size_t i = 0; i < n; ++i) {
    t.fate[i] = static_cast<std::uint8_t>(frame.fate[i]);
    const int u = static_cast<int>(i % static_cast<std::size_t>(k.width));
    const int v = static_cast<int>(i / static_cast<std::size_t>(k.width));
    const Eigen::Vector3f dc(static_cast<float>((u - k.cx) / k.fx),
                             static_cast<float>((v - k.cy) / k.fy), 1.0f);
    Hit h = hits[i];
    if (!h.hit()) {
      h = caster.cast(o, R * dc, 1000.0f);  // beyond the cast depth, or nothing at all?
      if (h.hit()) t.fate[i] = static_cast<std::uint8_t>(PixelFate::kTooDeep);
    }
    if (!h.hit()) continue;
    t.label[i] = h.label;
    t.range[i] = h.t * dc.norm();
    t.cos_i[i] = h.cos_incidence;
  }
  return t;
}

constexpr std::uint32_t kMagic = 0x4d524f31;  // metaroom_accuracy's cache ("MRO1")
bool load_cached_cloud(const fs::path& file, PointCloud& c) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::uint32_t magic = 0;
  std::uint64_t n = 0;
  std::uint8_t has_rgb = 0, has_label = 0;
  std::int64_t stamp = 0;
  in.read(reinterpret_cast<char*>(&magic), sizeof magic);
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  in.read(reinterpret_cast<char*>(&has_rgb), 1);
  in.read(reinterpret_cast<char*>(&has_label), 1);
  if (!in || magic != kMagic || n > 100000000ull) return false;
  in.read(reinterpret_cast<char*>(c.sensor_origin.data()), 3 * sizeof(float));
  in.read(reinterpret_cast<char*>(&stamp), sizeof stamp);
  c.xyz.resize(n);
  in.read(reinterpret_cast<char*>(c.xyz.data()),
          static_cast<std::streamsize>(n * sizeof(Eigen::Vector3f)));
  return static_cast<bool>(in);
}

// Points hashed in 2 cm cells; nearest distance within 2 cells.
struct Grid {
  float cell = 0.02f;
  std::unordered_map<std::uint64_t, std::vector<Eigen::Vector3f>> cells;
  static std::uint64_t key(int x, int y, int z) {
    return (static_cast<std::uint64_t>(x + (1 << 20)) << 42) |
           (static_cast<std::uint64_t>(y + (1 << 20)) << 21) |
           static_cast<std::uint64_t>(z + (1 << 20));
  }
  void insert(const Eigen::Vector3f& p) {
    cells[key(static_cast<int>(std::floor(p.x() / cell)),
              static_cast<int>(std::floor(p.y() / cell)),
              static_cast<int>(std::floor(p.z() / cell)))]
        .push_back(p);
  }
  float nearest(const Eigen::Vector3f& p) const {
    const int x = static_cast<int>(std::floor(p.x() / cell)),
              y = static_cast<int>(std::floor(p.y() / cell)),
              z = static_cast<int>(std::floor(p.z() / cell));
    float best = 1e9f;
    for (int a = -2; a <= 2; ++a)
      for (int b = -2; b <= 2; ++b)
        for (int c = -2; c <= 2; ++c) {
          auto it = cells.find(key(x + a, y + b, z + c));
          if (it == cells.end()) continue;
          for (const Eigen::Vector3f& q : it->second) best = std::min(best, (q - p).norm());
        }
    return best;
  }
};

struct Hole {
  int obs;
  Eigen::Vector3f p;
  std::uint32_t label;
};

// What one earlier observation did with the ray to one hole point.
enum Verdict : int {
  vOutOfView = 0,  // no frame of the sweep looks that way
  vKept,           // the sensor returned it and the observation holds a point within 2 cm
  vPipelineLost,   // the sensor returned it, the observation has nothing within 2 cm
  vOccluded,       // the pixel's ray hits something else nearer
  vOther,          // the pixel's ray hits another surface (not nearer; e.g. past an edge)
  vDropped,        // the sensor dropped the return (see the fate tallies)
  kVerdicts
};
const char* verdict_name(int v) {
  static const char* n[] = {"out of view", "returned, kept", "returned, pipeline lost it",
                            "occluded",    "other surface",  "sensor dropped"};
  return n[v];
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data, holes_file, cache;
  std::string room = "office_a";
  std::set<int> only_obs;
  int examples = 0;
  bool build = false;  // --build: build the observations here (with --set overrides), no cache
  ObservationParams op;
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
      data = value();
    } else if (a == "--room") {
      room = value();
    } else if (a == "--holes") {
      holes_file = value();
    } else if (a == "--cache") {
      cache = value();
    } else if (a == "--obs") {
      std::stringstream ss(value());
      std::string tok;
      while (std::getline(ss, tok, ',')) only_obs.insert(std::atoi(tok.c_str()));
    } else if (a == "--build") {
      build = true;
    } else if (a == "--set") {  // observation.outlier_mean_k=0, observation.max_range=5 ...
      const std::string kv = value();
      const std::size_t eq = kv.find('=');
      const std::string key = kv.substr(0, eq);
      const double x = std::atof(kv.substr(eq + 1).c_str());
      if (key == "observation.outlier_mean_k")
        op.outlier_mean_k = static_cast<int>(x);
      else if (key == "observation.outlier_stddev")
        op.outlier_stddev = x;
      else if (key == "observation.max_range")
        op.max_range = x;
      else if (key == "observation.voxel_leaf")
        op.voxel_leaf = x;
      else if (key == "observation.icp_max_iterations")
        op.icp_max_iterations = static_cast<int>(x);
      else {
        std::fprintf(stderr, "unknown --set key %s\n", key.c_str());
        return 2;
      }
      build = true;
    } else if (a == "--examples") {
      examples = std::atoi(value().c_str());
    } else {
      std::fprintf(stderr,
                   "usage: dropout_trace --data DIR --holes FILE --cache DIR [--room office_a] "
                   "[--obs 10,16] [--examples N]\n");
      return 2;
    }
  }
  if (data.empty() || holes_file.empty()) {
    std::fprintf(stderr, "--data and --holes are required\n");
    return 2;
  }

  std::vector<Hole> holes;
  {
    std::ifstream in(holes_file);
    Hole h;
    while (in >> h.obs >> h.p.x() >> h.p.y() >> h.p.z() >> h.label)
      if (only_obs.empty() || only_obs.count(h.obs)) holes.push_back(h);
  }
  if (holes.empty()) {
    std::fprintf(stderr, "no hole points in %s\n", holes_file.c_str());
    return 1;
  }
  int last = 0;
  for (const Hole& h : holes) last = std::max(last, h.obs);

  std::vector<fs::path> dirs;
  for (const fs::path& d : list_sweep_dirs(data))
    if (d.parent_path().filename() == room) dirs.push_back(d);

  // Per earlier observation: the traced frames and the built observation in the true frame.
  struct ObsTrace {
    GroundTruth gt;
    Intrinsics k;
    std::vector<FrameTrace> frames;
    Grid built;
    bool have_built = false;
  };
  std::vector<ObsTrace> traces;
  for (int j = 0; j < last && j < static_cast<int>(dirs.size()); ++j) {
    ObsTrace ot;
    ot.gt = read_ground_truth(dirs[static_cast<std::size_t>(j)]);
    const Sweep sweep = read_sweep_dir(dirs[static_cast<std::size_t>(j)]);
    SensorParams s;
    s.width = sweep.frames.at(0).width;
    s.height = sweep.frames.at(0).height;
    ot.k = make_intrinsics(s);
    std::vector<SceneObject> present;
    std::uint32_t min_id = ~0u;
    for (const GtObject& g : ot.gt.objects) {
      if (!g.present) continue;
      SceneObject o;
      o.id = g.id;
      o.kind = g.kind;
      o.cls = g.cls;
      o.parts = g.parts;
      o.T_map_object = g.T_map_object;
      present.push_back(o);
      min_id = std::min(min_id, g.id);
    }
    const std::uint64_t room_index = min_id / 1000 - 1;
    const RayCaster caster(present);
    const std::uint64_t sweep_seed =
        derive_seed(ot.gt.seed, "sweep", room_index, static_cast<std::uint64_t>(ot.gt.observation));
    std::size_t mismatched = 0, returns = 0;
    for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
      FrameTrace t = trace_frame(caster, ot.k, ot.gt.frames[f].T_map_camera, s,
                                 derive_seed(sweep_seed, "frame", f));
      const PointCloud& stored = sweep.frames[f].cloud_camera;
      for (std::size_t i = 0; i < t.xyz.size(); ++i) {
        const bool a = std::isfinite(t.xyz[i].x()), b = std::isfinite(stored.xyz[i].x());
        if (a) ++returns;
        if (a != b || (a && (t.xyz[i] - stored.xyz[i]).norm() > 0.0f)) ++mismatched;
      }
      ot.frames.push_back(std::move(t));
    }
    std::printf(
        "obs %2d: %zu frames re-rendered, %zu returns, %zu pixels differ from the stored "
        "frames\n",
        ot.gt.observation, ot.frames.size(), returns, mismatched);
    if (!cache.empty() || build) {
      PointCloud c;
      const fs::path file =
          cache / room / (dirs[static_cast<std::size_t>(j)].filename().string() + ".obs");
      bool have = false;
      if (build) {
        const ObservationResult r = build_observation(sweep, op);
        have = r.ok;
        c = r.observation.cloud;
        std::printf(
            "   built: %zu input, %zu range-dropped, %zu merged, %zu outliers removed, "
            "%zu points\n",
            r.input_points, r.range_dropped, r.merged_points, r.outliers_removed, c.size());
      } else {
        have = load_cached_cloud(file, c);
      }
      if (have) {
        // The observation lives in the estimated frame: C = T_map_base(true) T_map_base_est^-1.
        const Eigen::Isometry3f C =
            (ot.gt.T_map_base * ot.gt.T_map_base_estimate.inverse()).cast<float>();
        for (const Eigen::Vector3f& p : c.xyz) ot.built.insert(C * p);
        ot.have_built = true;
        // Sanity: the share of all the sweep's returns (every 20th) that the observation keeps,
        // by Euclidean range from the camera (0.5 m bins).
        std::array<std::size_t, 12> all{}, kept{};
        for (const FrameTrace& ft : ot.frames)
          for (std::size_t i = 0; i < ft.xyz.size(); i += 20) {
            if (ft.fate[i] != kReturned) continue;
            const std::size_t b =
                std::min<std::size_t>(11, static_cast<std::size_t>(ft.xyz[i].norm() / 0.5f));
            ++all[b];
            if (ot.built.nearest(ft.T_map_camera_true.cast<float>() * ft.xyz[i]) <= 0.02f)
              ++kept[b];
          }
        std::printf("   returns kept by the observation, by range (0.5 m bins):");
        for (std::size_t b = 0; b < all.size(); ++b)
          if (all[b])
            std::printf(" %.1f-%.1f %.1f %%", 0.5 * b, 0.5 * (b + 1), 100.0 * kept[b] / all[b]);
        std::printf("\n");
      }
    }
    traces.push_back(std::move(ot));
  }

  // Per (added-at observation, label): verdict tallies over (point, earlier observation), and the
  // sensor's fate tallies for the dropped ones (every frame that sees the point, nearest pixel).
  struct Tally {
    std::size_t points = 0;
    std::array<std::size_t, kVerdicts> verdict{};
    std::array<std::size_t, kFates> fate{};  // over (point, observation, frame) of dropped rays
    double range_sum = 0, cos_sum = 0;
    std::size_t range_n = 0;
    std::map<std::uint32_t, std::size_t> occluders;
    std::array<std::size_t, kFates> pixel_fate{};  // every covering frame's pixel
    std::size_t never_returned = 0;  // points no earlier observation returned (kept or lost)
  };
  std::map<std::pair<int, std::uint32_t>, Tally> tallies;
  std::map<std::pair<int, int>, std::array<std::size_t, kVerdicts>> by_earlier;
  int shown = 0;
  for (const Hole& h : holes) {
    Tally& T = tallies[{h.obs, h.label}];
    ++T.points;
    bool any_return = false;
    std::string detail;
    for (int j = 0; j < h.obs && j < static_cast<int>(traces.size()); ++j) {
      const ObsTrace& ot = traces[static_cast<std::size_t>(j)];
      int verdict = vOutOfView;
      std::vector<int> fates;
      for (const FrameTrace& ft : ot.frames) {
        const Eigen::Vector3d pc = ft.T_map_camera_true.inverse() * h.p.cast<double>();
        if (pc.z() <= 0) continue;
        const long u = std::lround(ot.k.fx * pc.x() / pc.z() + ot.k.cx);
        const long v = std::lround(ot.k.fy * pc.y() / pc.z() + ot.k.cy);
        if (u < 0 || v < 0 || u >= ot.k.width || v >= ot.k.height) continue;
        const std::size_t i =
            static_cast<std::size_t>(v) * ot.k.width + static_cast<std::size_t>(u);
        const int fate = ft.fate[i];
        ++T.pixel_fate[static_cast<std::size_t>(fate)];
        const float r = static_cast<float>(pc.norm());
        T.range_sum += r;
        T.cos_sum += ft.cos_i[i];
        ++T.range_n;
        int v_here;
        if (ft.label[i] != h.label) {
          v_here = (ft.label[i] != 0 && ft.range[i] < r - 0.05f) ? vOccluded : vOther;
          if (v_here == vOccluded) ++T.occluders[ft.label[i]];
        } else if (fate == kReturned) {
          const Eigen::Vector3f pm = (ft.T_map_camera_true.cast<float>() * ft.xyz[i]);
          v_here = (!ot.have_built || ot.built.nearest(pm) <= 0.02f) ? vKept : vPipelineLost;
        } else {
          v_here = vDropped;
          fates.push_back(fate);
        }
        // The best thing any frame of this observation did for the point.
        static const int rank[kVerdicts] = {0, 5, 4, 2, 1, 3};
        if (rank[v_here] > rank[verdict]) verdict = v_here;
      }
      if (verdict == vDropped)
        for (int f : fates) ++T.fate[static_cast<std::size_t>(f)];
      if (verdict == vKept || verdict == vPipelineLost) any_return = true;
      ++T.verdict[static_cast<std::size_t>(verdict)];
      ++by_earlier[{h.obs, j}][static_cast<std::size_t>(verdict)];
      if (shown < examples) {
        detail += " " + std::to_string(j) + ":" + verdict_name(verdict);
        if (verdict == vDropped) {
          detail += "(";
          for (int f : fates) detail += std::string(fate_name(f)) + ",";
          detail += ")";
        }
      }
    }
    if (!any_return) ++T.never_returned;
    if (shown < examples) {
      std::printf("  obs %d label %u point (%.3f %.3f %.3f):%s\n", h.obs, h.label, h.p.x(), h.p.y(),
                  h.p.z(), detail.c_str());
      ++shown;
    }
  }

  for (const auto& [key, T] : tallies) {
    std::size_t pairs = 0;
    for (std::size_t c : T.verdict) pairs += c;
    std::printf(
        "\nadded at obs %d, label %u: %zu points x earlier observations = %zu pairs; mean "
        "range %.2f m, mean incidence %.1f deg\n",
        key.first, key.second, T.points, pairs, T.range_sum / std::max<std::size_t>(1, T.range_n),
        std::acos(T.cos_sum / std::max<std::size_t>(1, T.range_n)) / kDeg);
    for (int v = 0; v < kVerdicts; ++v)
      std::printf("  %-28s %7zu (%.1f %%)\n", verdict_name(v),
                  T.verdict[static_cast<std::size_t>(v)],
                  100.0 * T.verdict[static_cast<std::size_t>(v)] / std::max<std::size_t>(1, pairs));
    std::size_t fd = 0;
    for (std::size_t c : T.fate) fd += c;
    std::printf("  sensor dropped, by cause (every frame that looks there):");
    for (int f = 1; f < kFates; ++f)
      if (T.fate[static_cast<std::size_t>(f)])
        std::printf(" %s %.1f %%", fate_name(f),
                    100.0 * T.fate[static_cast<std::size_t>(f)] / std::max<std::size_t>(1, fd));
    std::printf("\n  points no earlier observation returned at all: %zu (%.1f %%)\n",
                T.never_returned, 100.0 * T.never_returned / std::max<std::size_t>(1, T.points));
    if (!T.occluders.empty()) {
      std::printf("  occluders:");
      for (const auto& [l, c] : T.occluders) std::printf(" %u:%zu", l, c);
      std::printf("\n");
    }
  }
  std::printf("\nper earlier observation (all labels): verdict counts\n");
  for (const auto& [key, a] : by_earlier) {
    std::printf("  added at %d, earlier %2d:", key.first, key.second);
    for (int v = 0; v < kVerdicts; ++v)
      std::printf(" %s %zu;", verdict_name(v), a[static_cast<std::size_t>(v)]);
    std::printf("\n");
  }
  return 0;
}
