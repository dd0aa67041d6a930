// Difference operator, 1M vs 1M points at 1 cm: ours vs pcl::SegmentDifferences (given d*d, so
// both mean the same distance), side by side in one run, with the outputs compared.
// Usage: difference_bench [points] [repeats]

#include "bench/bench_scene.hpp"
#include "core/difference.hpp"
#include "core/pcl_adapters.hpp"

#include <pcl/search/kdtree.h>
#include <pcl/segmentation/segment_differences.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

namespace {
// Thread CPU time: the machine is shared, so wall time mostly measures the neighbours.
double now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 1000000;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  const double d = 0.01;
  const auto p = metaroom::bench::room_scene(n, 1, 0.0f, 0.003f);
  const auto q = metaroom::bench::room_scene(n, 2, 0.15f, 0.003f);

  metaroom::DifferenceParams params;
  params.distance = d;
  std::vector<double> ours;
  metaroom::DifferenceResult r;
  for (int i = 0; i < repeats; ++i) {
    const double t0 = now();
    r = metaroom::difference(p, q, params);
    ours.push_back(now() - t0);
  }
  std::sort(ours.begin(), ours.end());

  // PCL: kd-tree build + SegmentDifferences, the reference pipeline's operator. Points carry
  // their index in the label so the outputs can be compared exactly.
  pcl::PointCloud<pcl::PointXYZL>::Ptr pl(new pcl::PointCloud<pcl::PointXYZL>);
  pcl::PointCloud<pcl::PointXYZL>::Ptr ql(new pcl::PointCloud<pcl::PointXYZL>);
  for (std::size_t i = 0; i < p.size(); ++i) {
    pcl::PointXYZL a;
    a.getVector3fMap() = p.xyz[i];
    a.label = static_cast<std::uint32_t>(i);
    pl->push_back(a);
  }
  for (const auto& b : q.xyz) {
    pcl::PointXYZL a;
    a.getVector3fMap() = b;
    ql->push_back(a);
  }
  const double t0 = now();
  pcl::SegmentDifferences<pcl::PointXYZL> sd;
  sd.setInputCloud(pl);
  sd.setTargetCloud(ql);
  sd.setSearchMethod(
      pcl::search::KdTree<pcl::PointXYZL>::Ptr(new pcl::search::KdTree<pcl::PointXYZL>));
  sd.setDistanceThreshold(d * d);
  pcl::PointCloud<pcl::PointXYZL> out;
  sd.segment(out);
  const double pcl_s = now() - t0;
  std::vector<std::size_t> pcl_idx;
  for (const auto& a : out) pcl_idx.push_back(a.label);
  const bool identical = pcl_idx == r.indices;

  std::printf("difference %zu vs %zu points, d = %.3f m: |S| = %zu (pcl %zu), identical: %s\n",
              p.size(), q.size(), d, r.indices.size(), pcl_idx.size(), identical ? "yes" : "NO");
  std::printf(
      "CPU seconds, ours (median of %d): %.3f s   pcl::SegmentDifferences: %.3f s   ratio: %.1fx\n",
      repeats, ours[ours.size() / 2], pcl_s, pcl_s / ours[ours.size() / 2]);
  return identical ? 0 : 1;
}
