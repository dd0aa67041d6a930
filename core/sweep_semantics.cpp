#include "core/sweep_semantics.hpp"

#include "core/detection_points.hpp"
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
  std::vector<Gathered> gathered, gathered_unknown;
  // Adds one frame's points of an object (map frame) to the object of its class within
  // merge_distance in x-y, or starts one.
  auto gather = [&sp](std::vector<Gathered>& into_list, const PointCloud& pts,
                      const std::string& kind, SemanticCategory category, double score) {
    const Eigen::Vector3f c = centroid_of(pts);
    Gathered* into = nullptr;
    for (Gathered& g : into_list)
      if (g.object.kind == kind && (g.centroid.head<2>() - c.head<2>()).norm() <= sp.merge_distance)
        into = &g;
    if (!into) {
      into_list.push_back({DetectedObject{}, c});
      into = &into_list.back();
      into->object.kind = kind;
      into->object.category = category;
    }
    append(into->object.cloud, pts);
    into->centroid = centroid_of(into->object.cloud);
    into->object.score = std::max(into->object.score, score);
    ++into->object.frames;
    return into;
  };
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
    // 4. Detections of unknown classes: their points, outside the known objects' pixels.
    std::vector<std::uint8_t> claimed;
    for (const FrameObject& o : sel.objects) {
      if (o.category != SemanticCategory::unknown) continue;
      const Detection& det = frame.detections[o.detection];
      if (det.score < params.detection_points.min_score) continue;
      if (claimed.empty()) {
        claimed.assign(sel.roles.size(), 0);
        for (std::size_t i = 0; i < sel.roles.size(); ++i)
          claimed[i] = sel.roles[i] != PointRole::background;
      }
      const DetectionPointsResult dp =
          detection_points(frame, det, params.detection_points, &sel.floor, &claimed);
      if (!dp.found || dp.indices.empty()) continue;
      gather(gathered_unknown,
             transformed(select(frame.cloud_camera, dp.indices), frame.T_map_camera), o.class_name,
             SemanticCategory::unknown, det.score);
    }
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
      Gathered* into = gather(
          gathered, transformed(select(frame.cloud_camera, o.points.indices), frame.T_map_camera),
          o.class_name, o.category, frame.detections[o.detection].score);
      into->object.carried = into->object.carried ||
                             (o.treated_dynamic && o.category == SemanticCategory::semi_dynamic);
    }
  }
  auto finish = [&sp](std::vector<Gathered>& from, std::vector<DetectedObject>& to) {
    for (Gathered& g : from) {
      g.object.cloud = voxel_downsample(g.object.cloud, sp.voxel);
      if (g.object.cloud.size() >= static_cast<std::size_t>(sp.min_points))
        to.push_back(std::move(g.object));
    }
    std::sort(to.begin(), to.end(), [](const DetectedObject& a, const DetectedObject& b) {
      return a.cloud.size() > b.cloud.size();
    });
  };
  finish(gathered, r.objects);
  finish(gathered_unknown, r.unknown_objects);
  return r;
}

}  // namespace metaroom
