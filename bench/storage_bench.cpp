// Storage benchmarks (issue 5), a plain harness so that the comparisons run side by side in one
// process:
//   1. codec vs PCL binary_compressed PCD on the same 1 cm clouds (real scans voxelized at 1 cm,
//      and a synthetic coloured room): bytes per point, size ratio, decode Mpoints/s (one core);
//   2. scale: one room with 20 observations, then grown to 2,000 observations, 2,000 meta-room
//      versions and 100,000 objects: open, insert one more observation (synchronous=FULL),
//      read the latest meta-room, list the room's history, and object/trajectory queries;
//      the ratio 2000/20 per operation, and the database size per observation.
//   storage_bench [--quick] [--dir DIR]
#include "core/pcl_adapters.hpp"
#include "storage/cloud_codec.hpp"
#include "storage/frame_codec.hpp"
#include "storage/store.hpp"

#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace metaroom::storage;
using metaroom::PointCloud;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Median wall time of `reps` runs of f [s].
double median_time(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = Clock::now();
    f();
    t.push_back(seconds_since(t0));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Median CPU time of this thread over `reps` runs of f [s]: the machine is shared (other builds
// run beside us), so "points per second on one core" is measured in CPU time, not wall time.
double median_cpu_time(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    timespec a{}, b{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    f();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    t.push_back(static_cast<double>(b.tv_sec - a.tv_sec) +
                1e-9 * static_cast<double>(b.tv_nsec - a.tv_nsec));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

template <typename P>
typename pcl::PointCloud<P>::Ptr voxel(const typename pcl::PointCloud<P>::Ptr& in, float leaf) {
  typename pcl::PointCloud<P>::Ptr out(new pcl::PointCloud<P>);
  pcl::VoxelGrid<P> vg;
  vg.setInputCloud(in);
  vg.setLeafSize(leaf, leaf, leaf);
  vg.filter(*out);
  return out;
}

// A synthetic 6 x 5 x 2.8 m room at 1 cm: floor, ceiling, walls, a table and boxes, with a
// little sensor noise and colour per surface plus texture.
pcl::PointCloud<pcl::PointXYZRGB>::Ptr synthetic_room() {
  pcl::PointCloud<pcl::PointXYZRGB>::Ptr c(new pcl::PointCloud<pcl::PointXYZRGB>);
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.002f);
  std::uniform_int_distribution<int> tex(-12, 12);
  auto add = [&](float x, float y, float z, int r, int g, int b) {
    pcl::PointXYZRGB p;
    p.x = x + noise(rng);
    p.y = y + noise(rng);
    p.z = z + noise(rng);
    const int t = tex(rng);
    p.r = static_cast<std::uint8_t>(std::clamp(r + t, 0, 255));
    p.g = static_cast<std::uint8_t>(std::clamp(g + t, 0, 255));
    p.b = static_cast<std::uint8_t>(std::clamp(b + t, 0, 255));
    c->push_back(p);
  };
  const float s = 0.01f;
  for (float x = 0; x < 6.0f; x += s) {
    for (float y = 0; y < 5.0f; y += s) {
      add(x, y, 0.0f, 150, 120, 90);   // floor
      add(x, y, 2.8f, 230, 230, 225);  // ceiling
    }
  }
  for (float z = 0; z < 2.8f; z += s) {
    for (float x = 0; x < 6.0f; x += s) {
      add(x, 0.0f, z, 200, 200, 180);
      add(x, 5.0f, z, 200, 190, 170);
    }
    for (float y = 0; y < 5.0f; y += s) {
      add(0.0f, y, z, 190, 200, 180);
      add(6.0f, y, z, 180, 180, 200);
    }
  }
  for (float x = 2.0f; x < 3.6f; x += s) {  // table top
    for (float y = 1.5f; y < 2.4f; y += s) add(x, y, 0.75f, 110, 70, 40);
  }
  for (int b = 0; b < 6; ++b) {  // boxes on the floor
    const float bx = 0.5f + 0.8f * static_cast<float>(b);
    for (float x = bx; x < bx + 0.4f; x += s) {
      for (float z = 0; z < 0.4f; z += s) {
        add(x, 4.0f, z, 60 + 30 * b, 80, 160);
        add(x, 4.4f, z, 60 + 30 * b, 80, 160);
      }
      for (float y = 4.0f; y < 4.4f; y += s) add(x, y, 0.4f, 60 + 30 * b, 80, 160);
    }
  }
  return voxel<pcl::PointXYZRGB>(c, 0.01f);
}

template <typename P>
void codec_row(const char* name, const typename pcl::PointCloud<P>::Ptr& pc, const fs::path& dir,
               bool quick) {
  const std::string pcd = (dir / "bench.pcd").string();
  pcl::io::savePCDFileBinaryCompressed(pcd, *pc);
  const auto pcd_bytes = static_cast<double>(fs::file_size(pcd));
  const PointCloud cloud = metaroom::from_pcl(*pc);
  std::vector<std::uint8_t> blob;
  const double enc = median_cpu_time(quick ? 1 : 3, [&] { blob = encode_cloud(cloud); });
  const int reps = quick ? 3 : 15;
  std::size_t sink = 0;
  const double dec = median_cpu_time(reps, [&] { sink += decode_cloud(blob).size(); });
  const double pcl_read = median_cpu_time(quick ? 1 : 5, [&] {
    pcl::PointCloud<P> back;
    pcl::io::loadPCDFile(pcd, back);
    sink += back.size();
  });
  const double n = static_cast<double>(cloud.size());
  std::printf(
      "%-28s %9zu pts | PCD bc %6.2f B/pt | codec %5.2f B/pt | %5.2fx smaller | decode %6.1f "
      "Mpt/s CPU (PCL read %5.1f) | encode %5.1f Mpt/s%s\n",
      name, cloud.size(), pcd_bytes / n, static_cast<double>(blob.size()) / n,
      pcd_bytes / static_cast<double>(blob.size()), n / dec / 1e6, n / pcl_read / 1e6,
      n / enc / 1e6, sink == 0 ? "!" : "");
  fs::remove(pcd);
}

void codec_bench(const fs::path& dir, bool quick) {
  std::printf("== codec vs PCL binary_compressed PCD (1 cm clouds, 1 mm quantum, zstd 9)\n");
  const std::string real = METAROOM_REAL_DATA_DIR;
  {
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    if (pcl::io::loadPCDFile(real + "/room_scan1.pcd", *pc) == 0) {
      codec_row<pcl::PointXYZ>("room_scan1 @1cm (xyz)", voxel<pcl::PointXYZ>(pc, 0.01f), dir,
                               quick);
    }
  }
  {
    pcl::PointCloud<pcl::PointXYZRGB>::Ptr pc(new pcl::PointCloud<pcl::PointXYZRGB>);
    if (pcl::io::loadPCDFile(real + "/five_people.pcd", *pc) == 0) {
      pcl::PointCloud<pcl::PointXYZRGB>::Ptr finite(new pcl::PointCloud<pcl::PointXYZRGB>);
      for (const auto& p : *pc) {
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
      }
      codec_row<pcl::PointXYZRGB>("five_people @1cm (xyzrgb)",
                                  voxel<pcl::PointXYZRGB>(finite, 0.01f), dir, quick);
    }
  }
  {
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    if (pcl::io::loadPCDFile(real + "/kinect_desk/capture0001.pcd", *pc) == 0) {
      pcl::PointCloud<pcl::PointXYZ>::Ptr finite(new pcl::PointCloud<pcl::PointXYZ>);
      for (const auto& p : *pc) {
        if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite->push_back(p);
      }
      codec_row<pcl::PointXYZ>("kinect_desk @1cm (xyz)", voxel<pcl::PointXYZ>(finite, 0.01f), dir,
                               quick);
    }
  }
  codec_row<pcl::PointXYZRGB>("synthetic room @1cm (xyzrgb)", synthetic_room(), dir, quick);

  // A raw organized frame as a sweep stores it (frame codec, 0.1 mm, NaNs kept).
  for (const char* name : {"five_people.pcd", "kinect_desk/capture0001.pcd"}) {
    pcl::PointCloud<pcl::PointXYZRGB>::Ptr pc(new pcl::PointCloud<pcl::PointXYZRGB>);
    if (pcl::io::loadPCDFile(real + "/" + name, *pc) != 0 || pc->height <= 1) continue;
    const std::string pcd = (dir / "frame.pcd").string();
    pcl::io::savePCDFileBinaryCompressed(pcd, *pc);
    const auto pcd_bytes = static_cast<double>(fs::file_size(pcd));
    fs::remove(pcd);
    PointCloud organized;
    for (const auto& p : *pc) {
      organized.xyz.emplace_back(p.x, p.y, p.z);
      organized.rgb.push_back(p.rgba & 0xffffffu);
    }
    std::vector<std::uint8_t> blob;
    const double enc = median_cpu_time(quick ? 1 : 3, [&] {
      blob = encode_frame(organized, static_cast<int>(pc->width), static_cast<int>(pc->height));
    });
    std::size_t sink = 0;
    const double dec =
        median_cpu_time(quick ? 3 : 9, [&] { sink += decode_frame(blob).cloud.size(); });
    std::printf(
        "frame %-28s %ux%u | PCD bc %.0f kB | frame codec %.0f kB (%.2fx smaller) | "
        "encode %.1f ms, decode %.1f ms CPU%s\n",
        name, pc->width, pc->height, pcd_bytes / 1e3, static_cast<double>(blob.size()) / 1e3,
        pcd_bytes / static_cast<double>(blob.size()), enc * 1e3, dec * 1e3, sink ? "" : "!");
  }
}

// ------------------------------------------------------------------ scale

constexpr std::int64_t kT0 = 1780000000LL * 1000000000LL;
constexpr std::int64_t kMin = 60LL * 1000000000LL;

PointCloud random_box(std::size_t n, std::mt19937& rng, float sx, float sy, float sz) {
  std::uniform_real_distribution<float> ux(0, sx), uy(0, sy), uz(0, sz);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(ux(rng), uy(rng), uz(rng));
    c.rgb.push_back(rng() & 0xffffffu);
  }
  return c;
}

struct Scenario {
  PointCloud metaroom;  // evolves: ~0.5 % removed and added per version (a converged room)
  std::mt19937 rng{42};
  std::size_t obs_points = 20000;
  int objects_per_obs = 50;
};

ObservationCommit next_commit(Scenario& sc, Id room, std::int64_t i, std::vector<Id>& tracks) {
  PointCloud next;
  next.reserve(sc.metaroom.size());
  for (std::size_t k = 0; k < sc.metaroom.size(); ++k) {
    if (sc.rng() % 200 != 0) next.push_from(sc.metaroom, k);
  }
  metaroom::append(next, random_box(sc.metaroom.size() / 200, sc.rng, 6, 5, 2.8f));
  sc.metaroom = std::move(next);
  ObservationCommit c;
  c.observation.room_id = room;
  c.observation.stamp_ns = kT0 + i * kMin;
  c.observation.cloud = random_box(sc.obs_points, sc.rng, 6, 5, 2.8f);
  c.observation.timings = R"({"total":1.0})";
  c.metaroom = MetaroomUpdate{sc.metaroom, true};
  for (int k = 0; k < sc.objects_per_obs; ++k) {
    ObjectRecord o;
    o.cloud = random_box(200, sc.rng, 0.4f, 0.4f, 0.8f);
    o.centroid = Eigen::Vector3d(k % 6, k % 5, 0.4);
    o.features.assign(10, 0.5);
    o.kind = k % 3 == 0 ? "chair" : "box";
    o.object_class = ObjectClass::semi_dynamic;
    c.objects.push_back(o);
  }
  // Ten tracks re-observed each time (trajectory grows), the rest are one-off objects.
  for (int t = 0; t < 10; ++t) {
    TrackUpdate u;
    if (static_cast<std::size_t>(t) < tracks.size())
      u.track.id = tracks[static_cast<std::size_t>(t)];
    u.track.first_seen_ns = kT0;
    u.track.last_seen_ns = c.observation.stamp_ns;
    u.track.times_seen = static_cast<int>(i) + 1;
    u.object_indices = {static_cast<std::size_t>(t)};
    c.tracks.push_back(u);
  }
  c.events.push_back({0, "ObservationProcessed", std::vector<std::uint8_t>(64, 1), 0, 0});
  return c;
}

struct Figures {
  double open_writer, open_reader, insert, read_latest, history_all, history_page, objects_page,
      trajectory;
  std::int64_t bytes;
  std::int64_t observations, versions, objects;
};

Figures measure(const std::string& path, Scenario& sc, Id room, std::vector<Id>& tracks,
                std::int64_t& next_index, bool quick) {
  Figures f{};
  const int reps = quick ? 3 : 9;
  f.open_writer = median_time(reps, [&] { Store s = Store::open(path); });
  f.open_reader = median_time(reps, [&] { Store s = Store::open_read_only(path); });
  {
    Store w = Store::open(path);  // synchronous=FULL, as the daemon runs
    w.latest_version(room);
    // Warm the writer's version cache once (a running daemon has it); then time inserts.
    auto c0 = next_commit(sc, room, next_index++, tracks);
    w.commit_observation(c0);
    f.insert = median_time(
        reps, [&] { w.commit_observation(next_commit(sc, room, next_index++, tracks)); });
  }
  Store r = Store::open_read_only(path);
  const int latest = r.latest_version(room)->version;
  std::size_t sink = 0;
  f.read_latest = median_time(reps, [&] { sink += r.read_version(room, latest).size(); });
  f.history_all = median_time(reps, [&] { sink += r.history(room).size(); });
  f.history_page =
      median_time(reps, [&] { sink += r.history(room, std::max(0, latest - 20), 20).size(); });
  ObjectQuery q;
  q.room_id = room;
  q.from_ns = kT0 + (next_index - 5) * kMin;
  q.limit = 100;
  f.objects_page = median_time(reps, [&] { sink += r.objects(q).size(); });
  f.trajectory = median_time(reps, [&] { sink += r.trajectory(tracks.at(3)).size(); });
  const auto st = r.stats();
  f.bytes = st.file_bytes;
  f.observations = st.observations;
  f.versions = st.versions;
  f.objects = st.objects;
  if (sink == 0) std::printf("!");
  return f;
}

void grow(const std::string& path, Scenario& sc, Id room, std::vector<Id>& tracks,
          std::int64_t& next_index, std::int64_t target_observations) {
  StoreOptions bulk;
  bulk.bulk_load = true;  // synthetic rows: no fsync while building (measurements use FULL)
  bulk.zstd_level = 3;
  Store s = Store::open(path, bulk);
  auto have = s.stats().observations;
  const auto t0 = Clock::now();
  while (have < target_observations) {
    const auto r = s.commit_observation(next_commit(sc, room, next_index++, tracks));
    if (tracks.empty()) tracks = r.track_ids;
    ++have;
    if (have % 250 == 0) {
      std::printf("  ... %lld observations (%.0f s)\n", static_cast<long long>(have),
                  seconds_since(t0));
      std::fflush(stdout);
    }
  }
  s.checkpoint(true);
}

void print_figures(const char* label, const Figures& f) {
  std::printf(
      "%-6s obs %5lld ver %5lld objects %6lld | open w %6.2f ms r %6.2f ms | insert %7.2f ms | "
      "read latest %7.2f ms | history all %6.2f ms, last 20 %5.2f ms | objects page %5.2f ms | "
      "trajectory %5.2f ms | %.1f MB, %.1f kB/obs\n",
      label, static_cast<long long>(f.observations), static_cast<long long>(f.versions),
      static_cast<long long>(f.objects), f.open_writer * 1e3, f.open_reader * 1e3, f.insert * 1e3,
      f.read_latest * 1e3, f.history_all * 1e3, f.history_page * 1e3, f.objects_page * 1e3,
      f.trajectory * 1e3, static_cast<double>(f.bytes) / 1e6,
      static_cast<double>(f.bytes) / static_cast<double>(f.observations) / 1e3);
}

void scale_bench(const fs::path& dir, bool quick) {
  const std::int64_t big = quick ? 200 : 2000;
  std::printf(
      "== scale: one room, 1 mm quantum, meta-room ~100k points changing 0.5 %%/version, "
      "observation clouds 20k points, 50 objects (200 points) per observation\n");
  const std::string path = (dir / "scale.db").string();
  fs::remove(path);
  fs::remove(path + "-wal");
  fs::remove(path + "-shm");
  Scenario sc;
  std::mt19937 seed_rng(1);
  sc.metaroom = random_box(100000, seed_rng, 6, 5, 2.8f);
  Id room = 0;
  {
    Store s = Store::open(path);
    room = s.ensure_room("wp-bench", "bench room", kT0);
  }
  std::vector<Id> tracks;
  std::int64_t next = 0;
  grow(path, sc, room, tracks, next, 20);
  const Figures small = measure(path, sc, room, tracks, next, quick);
  print_figures("small", small);
  grow(path, sc, room, tracks, next, big);
  const Figures large = measure(path, sc, room, tracks, next, quick);
  print_figures("large", large);
  std::printf(
      "ratio large/small: open w %.2f r %.2f | insert %.2f | read latest %.2f | history all %.2f, "
      "last 20 %.2f | objects page %.2f | trajectory %.2f\n",
      large.open_writer / small.open_writer, large.open_reader / small.open_reader,
      large.insert / small.insert, large.read_latest / small.read_latest,
      large.history_all / small.history_all, large.history_page / small.history_page,
      large.objects_page / small.objects_page, large.trajectory / small.trajectory);
  {
    Store r = Store::open_read_only(path);
    std::int64_t snap = 0, snaps = 0, delta = 0, deltas = 0;
    for (const auto& v : r.history(room)) {
      if (v.snapshot) {
        snap += v.stored_bytes;
        ++snaps;
      } else {
        delta += v.stored_bytes;
        ++deltas;
      }
    }
    if (snaps && deltas) {
      std::printf(
          "versions: %lld snapshots (mean %.1f kB), %lld deltas (mean %.1f kB) = %.1f %% of "
          "a snapshot\n",
          static_cast<long long>(snaps),
          static_cast<double>(snap) / static_cast<double>(snaps) / 1e3,
          static_cast<long long>(deltas),
          static_cast<double>(delta) / static_cast<double>(deltas) / 1e3,
          100.0 * (static_cast<double>(delta) / static_cast<double>(deltas)) /
              (static_cast<double>(snap) / static_cast<double>(snaps)));
    }
  }
  fs::remove(path);
  fs::remove(path + "-wal");
  fs::remove(path + "-shm");
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  fs::path dir = fs::temp_directory_path();
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--dir") == 0 && i + 1 < argc) {
      dir = argv[++i];
    } else if (std::strcmp(argv[i], "--codec-only") == 0) {
      codec_bench(dir, quick);
      return 0;
    } else {
      std::fprintf(stderr, "usage: storage_bench [--quick] [--codec-only] [--dir DIR]\n");
      return 2;
    }
  }
  codec_bench(dir, quick);
  scale_bench(dir, quick);
  return 0;
}
