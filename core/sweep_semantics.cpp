#include "core/sweep_semantics.hpp"

#include "core/semi_dynamic.hpp"
#include "core/voxel_grid.hpp"

#include <algorithm>

namespace metaroom {
namespace {

Eigen::Vector3f centroid_of(const PointCloud& c) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (const auto& p : c.xyz)
    if (p.allFinite()) {
      s += p.cast<double>();
      ++n;
    }
  return n ? Eigen::Vector3f((s / static_cast<double>(n)).cast<float>()) : Eigen::Vector3f::Zero();
}

}  // namespace

SweepSemanticsResult select_sweep_points(const Sweep& sweep, const SemanticClasses& classes,
                                         const CoreParams& params) {
  SweepSemanticsResult r;
  r.map_sweep = sweep;
  const SweepSemanticsParams& sp = params.sweep_semantics;
  struct Gathered {
    DetectedObject object;
    Eigen::Vector3f centroid;
  };
  std::vector<Gathered> gathered;
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    const Frame& frame = sweep.frames[f];
    if (frame.detections.empty()) continue;
    ++r.frames_with_detections;
    // 1. The paper's split of this frame.
    const FrameSelection sel = select_frame_points(
        frame, classes, params.detection_points, params.semi_dynamic, SelectionMode::semi_dynamic);
    if (!sel.ok) {
      ++r.bad_frames;
      continue;
    }
    r.ignored_detections += sel.ignored_detections;
    r.carried_objects += sel.carried_objects;
    if (sel.map_indices.size() == sel.finite_points) continue;  // nothing taken out
    // 2. What the map receives.
    r.map_sweep.frames[f] = masked_frame(frame, sel.map_indices);
    r.removed_points += sel.finite_points - sel.map_indices.size();
    r.used = true;
    // 3. The objects taken out, in the map frame, merged with what other frames saw of them.
    for (const FrameObject& o : sel.objects) {
      if (!o.points.found || o.points.indices.empty()) continue;
      if (o.category != SemanticCategory::semi_dynamic && o.category != SemanticCategory::dynamic)
        continue;
      const PointCloud pts =
          transformed(select(frame.cloud_camera, o.points.indices), frame.T_map_camera);
      const Eigen::Vector3f c = centroid_of(pts);
      const double score = frame.detections[o.detection].score;
      Gathered* into = nullptr;
      for (Gathered& g : gathered)
        if (g.object.kind == o.class_name &&
            (g.centroid.head<2>() - c.head<2>()).norm() <= sp.merge_distance)
          into = &g;
      if (!into) {
        gathered.push_back({DetectedObject{}, c});
        into = &gathered.back();
        into->object.kind = o.class_name;
        into->object.category = o.category;
      }
      append(into->object.cloud, pts);
      into->centroid = centroid_of(into->object.cloud);
      into->object.carried = into->object.carried ||
                             (o.treated_dynamic && o.category == SemanticCategory::semi_dynamic);
      into->object.score = std::max(into->object.score, score);
      ++into->object.frames;
    }
  }
  for (Gathered& g : gathered) {
    g.object.cloud = voxel_downsample(g.object.cloud, sp.voxel);
    if (g.object.cloud.size() >= static_cast<std::size_t>(sp.min_points))
      r.objects.push_back(std::move(g.object));
  }
  std::sort(r.objects.begin(), r.objects.end(),
            [](const DetectedObject& a, const DetectedObject& b) {
              return a.cloud.size() > b.cloud.size();
            });
  return r;
}

}  // namespace metaroom
