// Euclidean clustering: ours vs pcl::EuclideanClusterExtraction (same tolerance / min / max),
// side by side in one run, with the partitions compared.
// Usage: clustering_bench [points] [tolerance] [repeats]

#include "bench/bench_scene.hpp"
#include "core/clustering.hpp"
#include "core/pcl_adapters.hpp"

#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>

namespace {
// Thread CPU time: the machine is shared, so wall time mostly measures the neighbours.
double now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
using Partition = std::vector<std::vector<std::size_t>>;
Partition canonical(Partition p) {
  for (auto& c : p) std::sort(c.begin(), c.end());
  std::sort(p.begin(), p.end());
  return p;
}
}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 1000000;
  const double tol = argc > 2 ? std::atof(argv[2]) : 0.02;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 3;
  const int min_pts = 20, max_pts = 2000000;
  // A difference-like cloud: the boxes of a room scene without walls, plus sparse clutter, so
  // there are many components (walls alone would be one).
  auto scene = metaroom::bench::room_scene(n, 3, 0.f, 0.003f, 60);
  metaroom::PointCloud cloud;
  for (const auto& p : scene.xyz) {
    const bool wall = p.z() < 0.01f || p.z() > 2.99f || p.x() < 0.01f || p.x() > 5.99f ||
                      p.y() < 0.01f || p.y() > 4.99f;
    if (!wall) cloud.xyz.push_back(p);
  }

  std::vector<double> ours;
  metaroom::ClusteringResult r;
  for (int i = 0; i < repeats; ++i) {
    const double t0 = now();
    r = metaroom::cluster_euclidean(cloud, tol, min_pts, max_pts);
    ours.push_back(now() - t0);
  }
  std::sort(ours.begin(), ours.end());

  auto pc = metaroom::to_pcl_xyz(cloud);
  const double t0 = now();
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(pc);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(tol);
  ec.setMinClusterSize(min_pts);
  ec.setMaxClusterSize(max_pts);
  ec.setSearchMethod(tree);
  ec.setInputCloud(pc);
  std::vector<pcl::PointIndices> out;
  ec.extract(out);
  const double pcl_s = now() - t0;
  Partition theirs;
  for (const auto& c : out) theirs.emplace_back(c.indices.begin(), c.indices.end());
  const bool identical = canonical(theirs) == canonical(r.clusters);
  std::printf("clustering %zu points, tolerance %.3f m: %zu clusters (pcl %zu), identical: %s\n",
              cloud.size(), tol, r.clusters.size(), out.size(), identical ? "yes" : "NO");
  std::printf(
      "CPU seconds, ours (median of %d): %.3f s   pcl::EuclideanClusterExtraction: %.3f s   ratio: "
      "%.1fx\n",
      repeats, ours[ours.size() / 2], pcl_s, pcl_s / ours[ours.size() / 2]);
  return identical ? 0 : 1;
}
