// Whole update for a 28-frame sweep (issue 4, "Speed"): ours (build_observation + update_metaroom)
// against a reference-style PCL pipeline (strands_3d_mapping as /work/shared/DESIGN.md describes
// it: NDT as the reference configures it, SegmentDifferences both ways, Euclidean clustering, a
// 720 x 720 point-wise occlusion grid, then the dynamic clusters) on the same input.
//
// The parent simulates two sweeps of sim::example_room from the same waypoint (A: everything
// present; B: the dynamic objects gone and the semi-dynamic ones moved 0.4 m, with the robot's
// localisation error), builds their observations, cuts both to the azimuth sector around the
// waypoint that holds the requested number of points of B (same density at every size) and writes
// them to a temporary directory. Every configuration then runs in its own child process
// (an exec of this binary), so that its VmHWM (/proc/self/status) is that configuration's peak
// memory; the parent prints the table and the ratios.
//
// Usage:
//   pipeline_bench [--width 640] [--height 480] [--seed 1] [--sizes 250000,500000,1000000,2000000]
//                  [--repeats 1] [--leaf 0.01]
//   pipeline_bench --refinement [--width 640] [--height 480] [--seeds 3] [--frames]
//       frame ICP refinement against the simulator's true camera poses (does it reduce error?);
//       --frames prints every frame's error and the notes of the first seed
//   pipeline_bench --observation [--width 640] [--height 480] [--seeds 3]
//       build_observation alone: CPU seconds per sweep and the stage breakdown
//
// Times are process CPU seconds (the machine is shared: wall clock mostly measures neighbours);
// wall seconds are printed too.
#include "core/metaroom.hpp"
#include "core/observation.hpp"
#include "core/params.hpp"
#include "core/pcl_adapters.hpp"
#include "daemon/config.hpp"
#include "sim/ground_truth.hpp"
#include "sim/scenarios.hpp"
#include "sim/sensor.hpp"

#include <pcl/common/transforms.h>
#include <pcl/filters/approximate_voxel_grid.h>
#include <pcl/registration/ndt.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/segment_differences.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace metaroom;
namespace fs = std::filesystem;

namespace {

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Peak resident memory of this process [MB] (VmHWM: fresh after exec, unlike ru_maxrss).
double peak_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return -1.0;
}

// ---- Inputs on disk (raw, this binary only).
template <class T>
void put(std::ofstream& o, const T& v) {
  o.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
T get(std::ifstream& i) {
  T v{};
  i.read(reinterpret_cast<char*>(&v), sizeof(T));
  return v;
}
template <class T>
void put_vec(std::ofstream& o, const std::vector<T>& v) {
  put<std::uint64_t>(o, v.size());
  o.write(reinterpret_cast<const char*>(v.data()),
          static_cast<std::streamsize>(v.size() * sizeof(T)));
}
template <class T>
std::vector<T> get_vec(std::ifstream& i) {
  std::vector<T> v(get<std::uint64_t>(i));
  i.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
  return v;
}
void put_cloud(std::ofstream& o, const PointCloud& c) {
  put_vec(o, c.xyz);
  put_vec(o, c.rgb);
  put_vec(o, c.label);
  put(o, c.sensor_origin);
}
PointCloud get_cloud(std::ifstream& i) {
  PointCloud c;
  c.xyz = get_vec<Eigen::Vector3f>(i);
  c.rgb = get_vec<std::uint32_t>(i);
  c.label = get_vec<std::uint32_t>(i);
  c.sensor_origin = get<Eigen::Vector3f>(i);
  return c;
}
void save_cloud(const fs::path& p, const PointCloud& c) {
  std::ofstream o(p, std::ios::binary);
  put_cloud(o, c);
}
PointCloud load_cloud(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  return get_cloud(i);
}
void save_sweep(const fs::path& p, const Sweep& s) {
  std::ofstream o(p, std::ios::binary);
  put<std::int64_t>(o, s.start_ns);
  put<std::uint64_t>(o, s.frames.size());
  for (const Frame& f : s.frames) {
    put(o, f.width);
    put(o, f.height);
    put(o, f.stamp_ns);
    put(o, f.T_map_camera.matrix());
    put(o, f.intrinsics);
    put_cloud(o, f.cloud_camera);
  }
}
Sweep load_sweep(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  Sweep s;
  s.room = "bench";
  s.start_ns = get<std::int64_t>(i);
  s.frames.resize(get<std::uint64_t>(i));
  for (Frame& f : s.frames) {
    f.width = get<int>(i);
    f.height = get<int>(i);
    f.stamp_ns = get<std::int64_t>(i);
    f.T_map_camera.matrix() = get<Eigen::Matrix4d>(i);
    f.intrinsics = get<Intrinsics>(i);
    f.cloud_camera = get_cloud(i);
  }
  return s;
}

/// Azimuth of p around `origin` in [-pi, pi).
float azimuth(const Eigen::Vector3f& p, const Eigen::Vector3f& origin) {
  return std::atan2(p.y() - origin.y(), p.x() - origin.x());
}

/// The points of `c` whose azimuth around `origin` is below `limit` (a sector of the room:
/// smaller inputs at the same density, so the 1 cm operators see what they see on a full sweep).
PointCloud sector(const PointCloud& c, const Eigen::Vector3f& origin, float limit) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (azimuth(c.xyz[i], origin) < limit) idx.push_back(i);
  }
  PointCloud out = select(c, idx);
  out.sensor_origin = c.sensor_origin;
  return out;
}

/// The azimuth limit below which `n` points of `c` lie (everything when n >= size).
float sector_limit(const PointCloud& c, const Eigen::Vector3f& origin, std::size_t n) {
  if (n >= c.size()) return 4.0f;
  std::vector<float> a(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) a[i] = azimuth(c.xyz[i], origin);
  std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(n), a.end());
  return a[n];
}

// ---- The reference-style pipeline (PCL calls, the reference's configuration). Points carry
// their index in the label, so that the removed S1 points can be taken out of the meta-room by
// index (as the reference, which kept the difference clouds' indices).
using PclCloud = pcl::PointCloud<pcl::PointXYZ>;
using PclCloudL = pcl::PointCloud<pcl::PointXYZL>;

PclCloudL::Ptr labelled(const PointCloud& c) {
  auto out = std::make_shared<PclCloudL>();
  out->resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    (*out)[i].getVector3fMap() = c.xyz[i];
    (*out)[i].label = static_cast<std::uint32_t>(i);
  }
  return out;
}

PclCloudL::Ptr segment_differences(const PclCloudL::Ptr& p, const PclCloudL::Ptr& q, double d2) {
  pcl::SegmentDifferences<pcl::PointXYZL> sd;
  sd.setInputCloud(p);
  sd.setTargetCloud(q);
  sd.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZL>>());
  sd.setDistanceThreshold(d2);
  auto out = std::make_shared<PclCloudL>();
  sd.segment(*out);
  return out;
}

std::vector<pcl::PointIndices> euclidean_clusters(const PclCloudL::Ptr& c, double tol, int min_pts,
                                                  int max_pts) {
  std::vector<pcl::PointIndices> clusters;
  if (c->empty()) return clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZL> ec;
  ec.setClusterTolerance(tol);
  ec.setMinClusterSize(min_pts);
  ec.setMaxClusterSize(max_pts);
  ec.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZL>>());
  ec.setInputCloud(c);
  ec.extract(clusters);
  return clusters;
}

struct RefCounts {
  bool ndt_converged = false;
  int ndt_iterations = 0;
  std::size_t s1 = 0, s2 = 0, c1 = 0, c2 = 0, removed = 0, added = 0, dynamic = 0;
  double t_ndt = 0, t_diff = 0, t_cluster = 0, t_occlusion = 0, t_dynamic = 0;
};

/// The reference's occlusion check: both difference clouds in spherical coordinates around the
/// sensor, 720 x 720 bins of 0.5 degree. A meta-room difference point is seen through when a
/// room difference point lies in its bin at a larger range; a room difference point was occluded
/// when a meta-room difference point lies in its bin at a smaller range. A cluster is removed /
/// added when most of its points are.
void occlusion_grid(const PclCloudL& s1, const std::vector<pcl::PointIndices>& c1,
                    const PclCloudL& s2, const std::vector<pcl::PointIndices>& c2,
                    const Eigen::Vector3f& origin, std::vector<char>& remove,
                    std::vector<char>& add) {
  constexpr int kBins = 720;
  const double step = M_PI / 360.0;  // 0.5 degree
  auto bin = [&](const pcl::PointXYZL& p, float* range) {
    const Eigen::Vector3f d = p.getVector3fMap() - origin;
    *range = d.norm();
    const double theta = std::acos(std::clamp(static_cast<double>(d.z() / *range), -1.0, 1.0));
    const double phi = std::atan2(d.y(), d.x()) + M_PI;
    const int i = std::min(kBins - 1, static_cast<int>(theta / step));
    const int j = std::min(kBins - 1, static_cast<int>(phi / step));
    return i * kBins + j;
  };
  std::vector<float> s2_far(kBins * kBins, -1.0f), s1_near(kBins * kBins, 1e30f);
  for (const auto& p : s2) {
    float r = 0;
    const int b = bin(p, &r);
    s2_far[b] = std::max(s2_far[b], r);
  }
  for (const auto& p : s1) {
    float r = 0;
    const int b = bin(p, &r);
    s1_near[b] = std::min(s1_near[b], r);
  }
  remove.assign(c1.size(), 0);
  add.assign(c2.size(), 0);
  for (std::size_t k = 0; k < c1.size(); ++k) {
    std::size_t through = 0;
    for (int i : c1[k].indices) {
      float r = 0;
      const int b = bin(s1[i], &r);
      through += s2_far[b] > r;
    }
    remove[k] = 2 * through > c1[k].indices.size();
  }
  for (std::size_t k = 0; k < c2.size(); ++k) {
    std::size_t behind = 0;
    for (int i : c2[k].indices) {
      float r = 0;
      const int b = bin(s2[i], &r);
      behind += s1_near[b] < r;
    }
    add[k] = 2 * behind > c2[k].indices.size();
  }
}

RefCounts reference_update(const PclCloud::Ptr& mr_xyz, const PclCloudL::Ptr& mr,
                           const PclCloud::Ptr& obs, const Eigen::Vector3f& origin,
                           const CoreParams& params) {
  RefCounts rc;
  double t = cpu_now();
  // NDT as the reference configures it: source approximate voxel grid 0.2 m, the whole meta-room
  // as target, resolution 0.5, step 0.1, epsilon 0.01 (1 cm: PCL 1.13 compares the epsilon with
  // the squared step, so it is given squared as our registration does), 100 iterations, no
  // convergence check.
  pcl::ApproximateVoxelGrid<pcl::PointXYZ> avg;
  avg.setLeafSize(0.2f, 0.2f, 0.2f);
  avg.setInputCloud(obs);
  auto src = std::make_shared<PclCloud>();
  avg.filter(*src);
  pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
  ndt.setTransformationEpsilon(0.01 * 0.01);
  ndt.setStepSize(0.1);
  ndt.setResolution(0.5f);
  ndt.setMaximumIterations(100);
  ndt.setInputSource(src);
  ndt.setInputTarget(mr_xyz);
  PclCloud aligned;
  ndt.align(aligned, Eigen::Matrix4f::Identity());
  rc.ndt_converged = ndt.hasConverged();
  rc.ndt_iterations = ndt.getFinalNumIteration();
  auto room = std::make_shared<PclCloudL>();
  pcl::transformPointCloud(*labelled(from_pcl(*obs)), *room, ndt.getFinalTransformation());
  rc.t_ndt = cpu_now() - t;

  // Difference both ways; the threshold given squared so that it means our 1 cm (the reference's
  // 0.001 meant 3.2 cm: fewer difference points, less work for it).
  t = cpu_now();
  const double d2 = params.difference.distance * params.difference.distance;
  auto s1 = segment_differences(mr, room, d2);
  auto s2 = segment_differences(room, mr, d2);
  rc.s1 = s1->size();
  rc.s2 = s2->size();
  rc.t_diff = cpu_now() - t;

  t = cpu_now();
  const auto& cp = params.clustering;
  const auto c1 = euclidean_clusters(s1, cp.tolerance, cp.min_points, cp.max_points);
  const auto c2 = euclidean_clusters(s2, cp.tolerance, cp.min_points, cp.max_points);
  rc.c1 = c1.size();
  rc.c2 = c2.size();
  rc.t_cluster = cpu_now() - t;

  // Occlusion check, then mr -= toRemove (by index), mr += toAdd.
  t = cpu_now();
  std::vector<char> remove, add;
  occlusion_grid(*s1, c1, *s2, c2, origin, remove, add);
  std::vector<char> gone(mr->size(), 0);
  for (std::size_t k = 0; k < c1.size(); ++k) {
    if (!remove[k]) continue;
    for (int i : c1[k].indices) gone[(*s1)[i].label] = 1;
    rc.removed += c1[k].indices.size();
  }
  auto updated = std::make_shared<PclCloudL>();
  updated->reserve(mr->size());
  for (std::size_t i = 0; i < mr->size(); ++i) {
    if (!gone[i]) updated->push_back((*mr)[i]);
  }
  for (std::size_t k = 0; k < c2.size(); ++k) {
    if (!add[k]) continue;
    for (int i : c2[k].indices) updated->push_back((*s2)[i]);
    rc.added += c2[k].indices.size();
  }
  rc.t_occlusion = cpu_now() - t;

  // Dynamic clusters (the reference's filter): room (-) updated meta-room, clusters at 3 cm of
  // 500..100,000 points, centroid within 4 m of the sensor, not more than 90 % one plane (2 cm).
  t = cpu_now();
  auto s3 = segment_differences(room, updated, d2);
  const auto c3 = euclidean_clusters(s3, 0.03, 500, 100000);
  for (const auto& c : c3) {
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    auto pts = std::make_shared<PclCloud>();
    for (int i : c.indices) {
      pts->push_back(pcl::PointXYZ((*s3)[i].x, (*s3)[i].y, (*s3)[i].z));
      centroid += (*s3)[i].getVector3fMap();
    }
    centroid /= static_cast<float>(c.indices.size());
    if ((centroid - origin).norm() > 4.0f) continue;
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(0.02);
    seg.setInputCloud(pts);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeff;
    seg.segment(inliers, coeff);
    if (inliers.indices.size() > 0.9 * pts->size()) continue;
    ++rc.dynamic;
  }
  rc.t_dynamic = cpu_now() - t;
  return rc;
}

/// The core parameters with `--set section.key=value` assignments applied through the daemon's
/// own key list (daemon/config.cpp), so a typo or an out-of-range value is refused as metaroomd
/// refuses it. Throws daemon::ConfigError.
CoreParams params_with(const std::vector<std::string>& sets) {
  if (sets.empty()) return CoreParams{};
  return metaroom::daemon::apply_overrides(metaroom::daemon::DaemonConfig{}, sets, "--set").core;
}

// ---- Child processes: one configuration each, one result line on stdout.
int run_child(const std::string& mode, const fs::path& dir, std::size_t size, int repeats,
              const std::vector<std::string>& sets) {
  const CoreParams params = params_with(sets);
  const std::string tag = std::to_string(size);
  if (mode == "ours" || mode == "ours+obs") {
    double obs_cpu = 0, obs_wall = 0;
    Observation obs;
    std::string breakdown;
    if (mode == "ours+obs") {
      const Sweep sweep = load_sweep(dir / "sweep_b.bin");
      const double c0 = cpu_now(), w0 = wall_now();
      ObservationResult r = build_observation(sweep, params.observation);
      obs_cpu = cpu_now() - c0;
      obs_wall = wall_now() - w0;
      if (!r.ok) {
        std::printf("FAILED observation: %s\n", r.failure.c_str());
        return 1;
      }
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "filter %.2f icp %.2f merge %.2f outliers %.2f refined %zu/%zu points %zu",
                    r.seconds_filter, r.seconds_icp, r.seconds_merge, r.seconds_outliers,
                    r.frames_refined, r.frames.size(), r.observation.cloud.size());
      breakdown = buf;
      obs = std::move(r.observation);
    } else {
      obs.cloud = load_cloud(dir / ("obs_b_" + tag + ".bin"));
    }
    double cpu = 1e30, wall = 1e30, publish_cpu = 1e30, publish_inc_cpu = 1e30;
    SurfaceProjectionResult inc;
    UpdateResult u;
    for (int rep = 0; rep < repeats; ++rep) {
      MetaRoom room;
      Observation first;
      first.cloud = load_cloud(dir / ("obs_a_" + tag + ".bin"));
      const UpdateResult init = update_metaroom(room, first, params);
      if (!init.ok) {
        std::printf("FAILED init: %s\n", init.failure.c_str());
        return 1;
      }
      // The version before the update, published (the daemon keeps it for the next one).
      Publication before;
      published_cloud_incremental(room, params.publish, before);
      const double c0 = cpu_now(), w0 = wall_now();
      u = update_metaroom(room, obs, params);
      cpu = std::min(cpu, cpu_now() - c0);
      wall = std::min(wall, wall_now() - w0);
      if (!u.ok) {
        std::printf("FAILED update: %s\n", u.failure.c_str());
        return 1;
      }
      // What the daemon stores and publishes after the update (PublishParams: the denoised
      // meta-room); the reference pipeline publishes its merged cloud as it is.
      const double p0 = cpu_now();
      const PointCloud published = published_cloud(room, params.publish);
      publish_cpu = std::min(publish_cpu, cpu_now() - p0);
      if (published.size() < room.cloud.size()) {
        std::printf("FAILED publish: %zu of %zu points\n", published.size(), room.cloud.size());
        return 1;
      }
      // The same, incrementally from the version before (PublishParams::incremental): the
      // same cloud, only the points near a change fitted again.
      const double i0 = cpu_now();
      const PointCloud incremental =
          published_cloud_incremental(room, params.publish, before, &inc);
      publish_inc_cpu = std::min(publish_inc_cpu, cpu_now() - i0);
      if (incremental.xyz != published.xyz) {
        std::printf("FAILED publish: the incremental cloud differs from the full one\n");
        return 1;
      }
    }
    const auto& s = u.seconds;
    std::printf(
        "RESULT mode=%s size=%s obs_points=%zu mr_points=%zu update_cpu=%.3f update_wall=%.3f "
        "obs_cpu=%.3f obs_wall=%.3f publish_cpu=%.3f publish_inc_cpu=%.3f publish_changed=%zu "
        "publish_refit=%zu publish_incremental=%d peak_mb=%.0f | s1 %zu s2 %zu c1 %zu c2 %zu "
        "removed %zu added "
        "%zu (window %zu) dynamic %zu | wall: crop %.2f reg %.2f diff %.2f clust %.2f occl %.2f "
        "apply %.2f window %.2f dyn %.2f report %.2f surface %.2f total %.2f | %s\n",
        mode.c_str(), tag.c_str(), u.observation_points, u.metaroom_points_before, cpu, wall,
        obs_cpu, obs_wall, publish_cpu, publish_inc_cpu, inc.changed, inc.reprojected,
        inc.incremental ? 1 : 0, peak_mb(), u.s1_points, u.s2_points, u.c1_clusters, u.c2_clusters,
        u.points_removed, u.points_added, u.points_added_window, u.dynamic.clusters.size(), s.crop,
        s.registration, s.difference, s.clustering, s.occlusion, s.apply, s.sliding_window,
        s.dynamic_clusters, s.report, s.surface, s.total, breakdown.c_str());
    return 0;
  }
  if (mode == "reference") {
    const PointCloud mr = load_cloud(dir / ("mr_" + tag + ".bin"));
    const PointCloud obs = load_cloud(dir / ("obs_b_" + tag + ".bin"));
    const auto mr_xyz = to_pcl_xyz(mr);
    const auto mr_l = labelled(mr);
    const auto obs_pcl = to_pcl_xyz(obs);
    double cpu = 1e30, wall = 1e30;
    RefCounts rc;
    for (int rep = 0; rep < repeats; ++rep) {
      const double c0 = cpu_now(), w0 = wall_now();
      rc = reference_update(mr_xyz, mr_l, obs_pcl, obs.sensor_origin, params);
      cpu = std::min(cpu, cpu_now() - c0);
      wall = std::min(wall, wall_now() - w0);
    }
    std::printf(
        "RESULT mode=reference size=%s obs_points=%zu mr_points=%zu update_cpu=%.3f "
        "update_wall=%.3f obs_cpu=0 obs_wall=0 peak_mb=%.0f | ndt converged %d (%d it) s1 %zu s2 "
        "%zu c1 "
        "%zu c2 %zu removed %zu added %zu dynamic %zu | cpu: ndt %.2f diff %.2f clust %.2f occl "
        "%.2f dyn %.2f\n",
        tag.c_str(), obs.size(), mr.size(), cpu, wall, peak_mb(), rc.ndt_converged,
        rc.ndt_iterations, rc.s1, rc.s2, rc.c1, rc.c2, rc.removed, rc.added, rc.dynamic, rc.t_ndt,
        rc.t_diff, rc.t_cluster, rc.t_occlusion, rc.t_dynamic);
    return 0;
  }
  std::fprintf(stderr, "unknown child mode %s\n", mode.c_str());
  return 2;
}

std::map<std::string, std::string> parse_result(const std::string& line) {
  std::map<std::string, std::string> kv;
  std::istringstream in(line);
  std::string tok;
  while (in >> tok) {
    if (tok == "|") break;
    const auto eq = tok.find('=');
    if (eq != std::string::npos) kv[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  return kv;
}

std::string run_and_capture(const std::string& cmd) {
  std::string out;
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, f)) out += buf;
  pclose(f);
  return out;
}

sim::SensorParams sensor_of(int w, int h) {
  sim::SensorParams s;
  s.width = w;
  s.height = h;
  return s;
}

/// Scene B: the dynamic objects gone, the semi-dynamic ones moved 0.4 m along x.
std::vector<sim::SceneObject> changed(const std::vector<sim::SceneObject>& a) {
  std::vector<sim::SceneObject> b;
  for (auto o : a) {
    if (o.cls == ObjectClass::Dynamic) continue;
    if (o.cls == ObjectClass::SemiDynamic) o.T_map_object.translation().x() += 0.4;
    b.push_back(o);
  }
  return b;
}

// ---- Frame refinement against the true camera poses.
struct PoseError {
  double t = 0, r = 0;
};
PoseError pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return {d.translation().norm(), Eigen::AngleAxisd(d.linear()).angle()};
}

int run_refinement(int w, int h, int seeds, bool per_frame) {
  const sim::SensorParams sensor = sensor_of(w, h);
  std::printf("frame refinement vs true camera poses, %dx%d, %d seeds\n", w, h, seeds);
  std::printf("%-34s %5s %9s %9s %9s %9s %8s\n", "case", "seed", "rel_t_pri", "rel_t_ref",
              "rel_r_pri", "rel_r_ref", "refined");
  std::map<std::string, std::vector<double>> sums;
  for (int s = 1; s <= seeds; ++s) {
    Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
    const auto room = sim::example_room(static_cast<std::uint64_t>(s), &T_map_base);
    const Eigen::Isometry3d T_est =
        T_map_base * sim::localisation_error(sensor, static_cast<std::uint64_t>(500 + s));
    for (const char* what : {"shared localisation error (sim)", "+ per-frame 2 cm / 0.01 rad",
                             "+ every 4th frame 2 cm / 0.01 rad"}) {
      auto sw = sim::simulate_sweep(room, T_map_base, T_est, sensor, 600 + s, false, 0);
      const bool perturb = std::string(what).rfind('+', 0) == 0;
      if (perturb) {
        std::mt19937 rng(700 + s);
        std::normal_distribution<double> n(0.0, 1.0);
        const std::size_t every = std::string(what).find("4th") != std::string::npos ? 4 : 1;
        for (std::size_t f = 1; f < sw.sweep.frames.size(); ++f) {
          if (f % every != 0) continue;
          Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
          P.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.02;
          const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
          P.linear() = Eigen::AngleAxisd(0.01 * n(rng), axis).toRotationMatrix();
          // Perturb about the camera (an encoder / timing error of the pan-tilt unit).
          sw.sweep.frames[f].T_map_camera = sw.sweep.frames[f].T_map_camera * P;
        }
      }
      ObservationParams op;
      const ObservationResult r = build_observation(sw.sweep, op);
      if (!r.ok) {
        std::printf("observation failed: %s\n", r.failure.c_str());
        continue;
      }
      // Relative to the anchor frame: the shared error cannot be seen from inside a sweep.
      double tp = 0, tr = 0, rp = 0, rr = 0;
      const std::size_t n = sw.frames.size();
      const Eigen::Isometry3d& G0 = sw.frames[0].T_map_camera;
      const Eigen::Isometry3d& P0 = sw.sweep.frames[0].T_map_camera;
      const Eigen::Isometry3d& R0 = r.frames[0].T_map_camera;
      for (std::size_t f = 1; f < n; ++f) {
        const Eigen::Isometry3d truth = G0.inverse() * sw.frames[f].T_map_camera;
        const PoseError prior = pose_error(truth, P0.inverse() * sw.sweep.frames[f].T_map_camera);
        const PoseError refined = pose_error(truth, R0.inverse() * r.frames[f].T_map_camera);
        if (per_frame) {
          std::printf("    f%2zu prior %.4f %.5f refined %.4f %.5f %s\n", f, prior.t, prior.r,
                      refined.t, refined.r, r.frames[f].used_prior ? "prior" : "REFINED");
        }
        tp += prior.t;
        rp += prior.r;
        tr += refined.t;
        rr += refined.r;
      }
      const double m = static_cast<double>(n - 1);
      std::printf("%-34s %5d %9.4f %9.4f %9.5f %9.5f %5zu/%zu  (%.1f s icp)\n", what, s, tp / m,
                  tr / m, rp / m, rr / m, r.frames_refined, n, r.seconds_icp);
      auto& v = sums[what];
      v.resize(4, 0.0);
      v[0] += tp / m;
      v[1] += tr / m;
      v[2] += rp / m;
      v[3] += rr / m;
      for (std::size_t f = 1; f < n && s == 1 && per_frame; ++f) {
        if (!r.frames[f].note.empty())
          std::printf("    frame %zu: %s\n", f, r.frames[f].note.c_str());
      }
    }
  }
  for (const auto& [what, v] : sums) {
    std::printf("mean %-29s t %.4f -> %.4f m, r %.5f -> %.5f rad\n", what.c_str(), v[0] / seeds,
                v[1] / seeds, v[2] / seeds, v[3] / seeds);
  }
  return 0;
}

/// build_observation alone on `sweeps` simulated sweeps (with the simulator's localisation error),
/// CPU seconds and the stage breakdown (wall) of each.
int run_observation(int w, int h, int sweeps) {
  const sim::SensorParams sensor = sensor_of(w, h);
  std::printf("build_observation, %dx%d, 28 frames\n", w, h);
  double total = 0;
  for (int s = 1; s <= sweeps; ++s) {
    Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
    const auto room = sim::example_room(static_cast<std::uint64_t>(s), &T_map_base);
    const Eigen::Isometry3d T_est =
        T_map_base * sim::localisation_error(sensor, static_cast<std::uint64_t>(300 + s));
    const auto sw = sim::simulate_sweep(room, T_map_base, T_est, sensor, 400 + s, false, 0);
    const double c0 = cpu_now();
    const ObservationResult r = build_observation(sw.sweep, ObservationParams{});
    const double cpu = cpu_now() - c0;
    total += cpu;
    std::printf(
        "seed %d: %s, %zu input points -> %zu merged -> %zu (%zu outliers), %zu/%zu frames "
        "refined: CPU %.2f s (wall %.2f s: filter %.2f icp %.2f merge %.2f outliers %.2f)\n",
        s, r.ok ? "ok" : r.failure.c_str(), r.input_points, r.merged_points,
        r.observation.cloud.size(), r.outliers_removed, r.frames_refined, r.frames.size(), cpu,
        r.seconds_total, r.seconds_filter, r.seconds_icp, r.seconds_merge, r.seconds_outliers);
  }
  std::printf("mean CPU per sweep: %.2f s\n", total / sweeps);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() >= 5 && args[0] == "--child") {
    return run_child(args[1], args[2], std::strtoull(args[3].c_str(), nullptr, 10),
                     std::atoi(args[4].c_str()), {args.begin() + 5, args.end()});
  }
  std::vector<std::string> sets;  // --set section.key=value, for every child too
  int w = 640, h = 480, seed = 1, repeats = 1, seeds = 3;
  double leaf = 0.01;
  bool refinement = false, observation = false, per_frame = false;
  std::vector<std::size_t> sizes = {250000, 500000, 1000000, 2000000};
  for (std::size_t i = 0; i < args.size(); ++i) {
    const auto next = [&]() { return i + 1 < args.size() ? args[++i] : std::string(); };
    if (args[i] == "--width")
      w = std::atoi(next().c_str());
    else if (args[i] == "--height")
      h = std::atoi(next().c_str());
    else if (args[i] == "--seed")
      seed = std::atoi(next().c_str());
    else if (args[i] == "--seeds")
      seeds = std::atoi(next().c_str());
    else if (args[i] == "--repeats")
      repeats = std::atoi(next().c_str());
    else if (args[i] == "--leaf")
      leaf = std::atof(next().c_str());
    else if (args[i] == "--refinement")
      refinement = true;
    else if (args[i] == "--observation")
      observation = true;
    else if (args[i] == "--set")
      sets.push_back(next());
    else if (args[i] == "--sizes") {
      sizes.clear();
      std::stringstream ss(next());
      std::string tok;
      while (std::getline(ss, tok, ',')) sizes.push_back(std::strtoull(tok.c_str(), nullptr, 10));
    } else {
      std::fprintf(stderr, "unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  try {
    params_with(sets);  // refused here, before any child runs
  } catch (const metaroom::daemon::ConfigError& e) {
    std::fprintf(stderr, "pipeline_bench: %s\n", e.what());
    return 2;
  }
  for (const auto& a : sets)
    if (a.find_first_of(" '\"\\$`;&|<>") != std::string::npos) {
      std::fprintf(stderr, "pipeline_bench: --set %s: no spaces or shell characters\n", a.c_str());
      return 2;
    }
  if (refinement) return run_refinement(w, h, seeds, per_frame);
  if (observation) return run_observation(w, h, seeds);

  const fs::path dir = fs::temp_directory_path() / ("pipeline_bench." + std::to_string(getpid()));
  fs::create_directories(dir);
  const sim::SensorParams sensor = sensor_of(w, h);
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  const auto scene_a = sim::example_room(static_cast<std::uint64_t>(seed), &T_map_base);
  const auto scene_b = changed(scene_a);
  const Eigen::Isometry3d T_est =
      T_map_base * sim::localisation_error(sensor, static_cast<std::uint64_t>(900 + seed));
  ObservationParams op;
  op.voxel_leaf = leaf;
  PointCloud obs_a, obs_b;
  {
    const auto a =
        sim::simulate_sweep(scene_a, T_map_base, T_map_base, sensor, 100 + seed, false, 0);
    const auto ra = build_observation(a.sweep, op);
    const auto b = sim::simulate_sweep(scene_b, T_map_base, T_est, sensor, 200 + seed, false, 0);
    const auto rb = build_observation(b.sweep, op);
    if (!ra.ok || !rb.ok) {
      std::fprintf(stderr, "observation failed: %s %s\n", ra.failure.c_str(), rb.failure.c_str());
      return 1;
    }
    obs_a = ra.observation.cloud;
    obs_b = rb.observation.cloud;
    save_sweep(dir / "sweep_b.bin", b.sweep);
  }
  std::printf(
      "pipeline_bench: %dx%d, %d frames, seed %d, leaf %.3f: observation A %zu points, B "
      "%zu points\n",
      w, h, sensor.pan_steps * static_cast<int>(sensor.tilts_deg.size()), seed, leaf, obs_a.size(),
      obs_b.size());
  const std::size_t full = obs_b.size();
  std::vector<std::size_t> cfg;
  for (std::size_t n : sizes) cfg.push_back(std::min(n, full));
  std::sort(cfg.begin(), cfg.end());
  cfg.erase(std::unique(cfg.begin(), cfg.end()), cfg.end());
  const CoreParams params = params_with(sets);
  for (std::size_t n : cfg) {
    const float limit = sector_limit(obs_b, obs_b.sensor_origin, n);
    const PointCloud a = sector(obs_a, obs_b.sensor_origin, limit);
    const PointCloud b = sector(obs_b, obs_b.sensor_origin, limit);
    save_cloud(dir / ("obs_a_" + std::to_string(n) + ".bin"), a);
    save_cloud(dir / ("obs_b_" + std::to_string(n) + ".bin"), b);
    // The reference-style pipeline starts from the same meta-room: our initialisation of A.
    MetaRoom room;
    Observation first;
    first.cloud = a;
    update_metaroom(room, first, params);
    save_cloud(dir / ("mr_" + std::to_string(n) + ".bin"), room.cloud);
  }
  char self[4096] = {0};
  if (readlink("/proc/self/exe", self, sizeof self - 1) <= 0) return 1;
  // publish: the daemon's published_cloud() after the update (PublishParams), and the ratio
  // with it counted on our side.
  // publish_inc: the same cloud published incrementally from the version before the update
  // (published_cloud_incremental), refit: the share of its points fitted again.
  std::printf("%-10s %10s %10s | %11s %9s | %11s %9s | %8s | %9s %9s | %11s %9s | %11s %6s %9s\n",
              "points", "mr_points", "ours_cpu", "ours+obs", "obs_cpu", "ref_cpu", "ratio",
              "ratio+o", "ours_MB", "ref_MB", "publish_cpu", "ratio+p", "publish_inc", "refit",
              "ratio+i");
  bool all_ok = true;
  for (std::size_t n : cfg) {
    std::map<std::string, std::map<std::string, std::string>> res;
    std::vector<std::string> modes = {"ours", "reference"};
    if (n == full) modes.push_back("ours+obs");
    for (const auto& mode : modes) {
      std::string cmd = std::string(self) + " --child " + mode + " " + dir.string() + " " +
                        std::to_string(n) + " " + std::to_string(repeats);
      for (const auto& a : sets) cmd += " " + a;
      const std::string out = run_and_capture(cmd);
      std::printf("  %s", out.c_str());
      const auto at = out.find("RESULT ");
      if (at == std::string::npos) {
        all_ok = false;
        continue;
      }
      res[mode] = parse_result(out.substr(at));
    }
    auto num = [&](const std::string& m, const std::string& k) {
      return res.count(m) && res[m].count(k) ? std::atof(res[m][k].c_str()) : -1.0;
    };
    const double ours = num("ours", "update_cpu"), ref = num("reference", "update_cpu");
    const double obs_cpu = n == full ? num("ours+obs", "obs_cpu") : -1.0;
    const double ours_obs = n == full ? num("ours+obs", "update_cpu") + obs_cpu : -1.0;
    const double publish = num("ours", "publish_cpu"), publish_inc = num("ours", "publish_inc_cpu");
    const double published_points = num("ours", "mr_points");  // before the update: about
    std::printf(
        "%-10zu %10.0f %10.3f | %11.3f %9.3f | %11.3f %8.1fx | %7.1fx | %9.0f %9.0f | %11.3f "
        "%8.1fx | %11.3f %5.1f%% %8.1fx\n",
        n, num("ours", "mr_points"), ours, ours_obs, obs_cpu, ref, ref / ours,
        n == full ? (ref + obs_cpu) / ours_obs : -1.0,
        std::max(num("ours", "peak_mb"), num("ours+obs", "peak_mb")), num("reference", "peak_mb"),
        publish, ref / (ours + publish), publish_inc,
        100.0 * num("ours", "publish_refit") / std::max(1.0, published_points),
        ref / (ours + publish_inc));
  }
  fs::remove_all(dir);
  return all_ok ? 0 : 1;
}
