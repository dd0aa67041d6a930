#include "core/semi_dynamic.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

namespace metaroom {

const char* to_string(SelectionMode mode) {
  switch (mode) {
    case SelectionMode::all:
      return "all";
    case SelectionMode::remove_dynamic:
      return "remove_dynamic";
    case SelectionMode::semi_dynamic:
      break;
  }
  return "semi_dynamic";
}

bool parse_selection_mode(const std::string& text, SelectionMode* mode) {
  for (SelectionMode m :
       {SelectionMode::all, SelectionMode::remove_dynamic, SelectionMode::semi_dynamic}) {
    if (text == to_string(m)) {
      *mode = m;
      return true;
    }
  }
  return false;
}

std::vector<bool> lambda_rule(const std::vector<Eigen::Vector3f>& semi_dynamic_centroids,
                              const std::vector<Eigen::Vector3f>& dynamic_centroids, double lambda,
                              std::vector<double>* nearest) {
  std::vector<bool> carried(semi_dynamic_centroids.size(), false);
  if (nearest)
    nearest->assign(semi_dynamic_centroids.size(), std::numeric_limits<double>::infinity());
  for (std::size_t s = 0; s < semi_dynamic_centroids.size(); ++s) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& d : dynamic_centroids) {
      // In double: the rule is tested at its boundary.
      best = std::min(best, (semi_dynamic_centroids[s].cast<double>() - d.cast<double>()).norm());
    }
    carried[s] = best <= lambda;
    if (nearest) (*nearest)[s] = best;
  }
  return carried;
}

namespace {

/// The index in f.cloud_camera of the pixel that q (a point in f's camera frame) projects to,
/// rounded; nullopt when q is not in front of the camera (z <= 0.1 m) or outside the image.
std::optional<std::size_t> pixel_index(const Frame& f, const Eigen::Vector3d& q) {
  if (!(q.z() > 0.1)) return std::nullopt;
  const long u = std::lround(f.intrinsics.fx * q.x() / q.z() + f.intrinsics.cx);
  const long v = std::lround(f.intrinsics.fy * q.y() / q.z() + f.intrinsics.cy);
  if (u < 0 || v < 0 || u >= f.width || v >= f.height) return std::nullopt;
  const std::size_t n =
      static_cast<std::size_t>(v) * static_cast<std::size_t>(f.width) + static_cast<std::size_t>(u);
  if (n >= f.cloud_camera.size()) return std::nullopt;
  return n;
}

// Pixel roles from the objects' categories and treated_dynamic, then the counts and the two index
// lists of the selection's mode (recomputed whole: apply_motion_evidence() changes objects).
void assign_roles(const Frame& frame, FrameSelection* sel) {
  const std::size_t n = frame.cloud_camera.size();
  const SelectionMode mode = sel->mode;
  sel->roles.assign(n, PointRole::background);
  sel->registration_indices.clear();
  sel->map_indices.clear();
  sel->finite_points = sel->dynamic_points = sel->carried_points = sel->semi_dynamic_points = 0;
  // Pixel roles, most restrictive wins.
  for (const FrameObject& object : sel->objects) {
    if (!object.points.found) continue;
    PointRole role = PointRole::background;
    switch (object.category) {
      case SemanticCategory::dynamic:
        role = PointRole::dynamic;
        break;
      case SemanticCategory::semi_dynamic:
        role = object.treated_dynamic ? PointRole::carried : PointRole::semi_dynamic;
        break;
      case SemanticCategory::static_object:
        role = PointRole::static_object;
        break;
      case SemanticCategory::unknown:
        continue;
    }
    for (std::size_t i : object.points.indices) sel->roles[i] = std::max(sel->roles[i], role);
  }

  const auto& xyz = frame.cloud_camera.xyz;
  for (std::size_t i = 0; i < n; ++i) {
    if (!xyz[i].allFinite()) continue;
    ++sel->finite_points;
    const PointRole role = sel->roles[i];
    if (role == PointRole::dynamic) ++sel->dynamic_points;
    if (role == PointRole::carried) ++sel->carried_points;
    if (role == PointRole::semi_dynamic) ++sel->semi_dynamic_points;
    bool for_registration = true;
    bool for_map = true;
    switch (mode) {
      case SelectionMode::all:
        break;
      case SelectionMode::remove_dynamic:
        for_registration = for_map = role != PointRole::dynamic;
        break;
      case SelectionMode::semi_dynamic:
        for_registration = role <= PointRole::semi_dynamic;
        for_map = role <= PointRole::static_object;
        break;
    }
    if (for_registration) sel->registration_indices.push_back(i);
    if (for_map) sel->map_indices.push_back(i);
  }
}

}  // namespace

FrameSelection select_frame_points(const Frame& frame, const SemanticClasses& classes,
                                   const DetectionPointsParams& points_params,
                                   const SemiDynamicParams& params, SelectionMode mode) {
  FrameSelection sel;
  sel.mode = mode;
  const std::size_t n = frame.cloud_camera.size();
  if (frame.width <= 0 || frame.height <= 0 ||
      n != static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height)) {
    sel.failure = "frame cloud does not match width x height";
    return sel;
  }
  if (!frame.cloud_camera.consistent()) {
    sel.failure = "frame cloud channels do not match its points";
    return sel;
  }
  sel.roles.assign(n, PointRole::background);

  // Object points of every detection of a known class ("all" needs none: it uses every point).
  if (mode != SelectionMode::all && !frame.detections.empty()) {
    sel.floor = estimate_floor_plane(frame);
  }
  // Every detection of a known class is resolved jointly with the others, in every mode but
  // "all" (which needs none): the modes differ in what they do with the objects, not in how the
  // objects are found, so Table I compares the selection rule alone.
  sel.objects.resize(frame.detections.size());
  std::vector<DetectionRequest> requests;
  std::vector<std::size_t> requested;
  for (std::size_t d = 0; d < frame.detections.size(); ++d) {
    FrameObject& object = sel.objects[d];
    object.detection = d;
    object.class_name = frame.detections[d].class_name;
    object.category = classes.category(object.class_name);
    if (mode == SelectionMode::all || object.category == SemanticCategory::unknown) continue;
    DetectionRequest request;
    request.detection = &frame.detections[d];
    request.dynamic = object.category == SemanticCategory::dynamic;
    requests.push_back(request);
    requested.push_back(d);
  }
  std::vector<DetectionPointsResult> found =
      resolve_detections(frame, requests, points_params, &sel.floor);
  for (std::size_t k = 0; k < requested.size(); ++k) {
    sel.objects[requested[k]].points = std::move(found[k]);
  }
  std::vector<std::size_t> semi, dynamic;
  for (std::size_t d = 0; d < sel.objects.size(); ++d) {
    const FrameObject& object = sel.objects[d];
    if (!object.points.found) {
      ++sel.ignored_detections;
    } else if (object.category == SemanticCategory::dynamic) {
      sel.objects[d].treated_dynamic = true;
      dynamic.push_back(d);
    } else if (object.category == SemanticCategory::semi_dynamic) {
      semi.push_back(d);
    }
  }

  // The lambda rule (paper II-E) between the centroids found in this frame; only the paper's
  // method has it (person removal keeps every semi-dynamic object, carried or not).
  if (mode != SelectionMode::semi_dynamic) semi.clear();
  std::vector<Eigen::Vector3f> semi_c, dyn_c;
  for (std::size_t d : semi) semi_c.push_back(sel.objects[d].points.centroid_camera);
  for (std::size_t d : dynamic) dyn_c.push_back(sel.objects[d].points.centroid_camera);
  std::vector<double> nearest;
  const std::vector<bool> carried = lambda_rule(semi_c, dyn_c, params.lambda, &nearest);
  for (std::size_t k = 0; k < semi.size(); ++k) {
    FrameObject& object = sel.objects[semi[k]];
    object.nearest_dynamic_distance = nearest[k];
    object.treated_dynamic = carried[k];
    if (carried[k]) ++sel.carried_objects;
  }

  assign_roles(frame, &sel);
  sel.ok = true;
  return sel;
}

bool apply_motion_evidence(const std::vector<Frame>& frames,
                           const std::vector<Eigen::Isometry3d>& T_map_camera,
                           const SemiDynamicParams& params,
                           std::vector<FrameSelection>* selections) {
  if (!selections || selections->size() != frames.size() || T_map_camera.size() != frames.size()) {
    return false;
  }
  if (params.carried_rule != "lambda_motion") return true;
  // Every frame's found semi-dynamic centroids in the map frame, before any change.
  struct Seen {
    std::string class_name;
    Eigen::Vector3d centroid_map;
  };
  std::vector<std::vector<Seen>> seen(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    for (const FrameObject& o : (*selections)[k].objects) {
      if (!o.points.found || o.category != SemanticCategory::semi_dynamic) continue;
      seen[k].push_back({o.class_name, T_map_camera[k] * o.points.centroid_camera.cast<double>()});
    }
  }
  for (std::size_t k = 0; k < frames.size(); ++k) {
    FrameSelection& sel = (*selections)[k];
    if (!sel.ok || sel.mode != SelectionMode::semi_dynamic) continue;
    bool changed = false;
    for (FrameObject& o : sel.objects) {
      if (!o.points.found || o.category != SemanticCategory::semi_dynamic || !o.treated_dynamic)
        continue;
      const Eigen::Vector3d c = T_map_camera[k] * o.points.centroid_camera.cast<double>();
      bool resting = false;
      for (std::size_t j : {k - 1, k + 1}) {  // k - 1 wraps for k = 0: out of range, skipped
        if (j >= frames.size()) continue;
        for (const Seen& other : seen[j]) {
          resting = resting || (other.class_name == o.class_name &&
                                (other.centroid_map - c).norm() <= params.carried_min_motion);
        }
      }
      // The same question asked of the adjacent frames' depth images, which need no detection
      // there (seed 15 of the corridor: a resting box detected in one frame only): projected
      // at the prior, do the object's points meet a return at their own depth (still there)
      // or see past it (gone)? Resting when most points with an answer were still there.
      for (std::size_t j : {k - 1, k + 1}) {
        if (resting || j >= frames.size()) continue;
        const Frame& fj = frames[j];
        const Eigen::Isometry3d T_j_k = T_map_camera[j].inverse() * T_map_camera[k];
        std::size_t still = 0, gone = 0;
        for (std::size_t i : o.points.indices) {
          const Eigen::Vector3d q = T_j_k * frames[k].cloud_camera.xyz[i].cast<double>();
          const std::optional<std::size_t> pixel = pixel_index(fj, q);
          if (!pixel) continue;
          const std::size_t n = *pixel;
          const double z = fj.cloud_camera.xyz[n].z();
          if (!std::isfinite(z)) continue;  // no return: no answer
          if (std::abs(z - q.z()) <= params.carried_min_motion) {
            ++still;
          } else if (z > q.z()) {
            ++gone;  // (a nearer return hides the place: no answer)
          }
        }
        constexpr std::size_t kMinAnswers = 10;
        resting = still + gone >= kMinAnswers && still > gone;
      }
      if (!resting) continue;
      o.treated_dynamic = false;
      o.resting_by_motion = true;
      --sel.carried_objects;
      ++sel.resting_by_motion;
      changed = true;
    }
    if (changed) assign_roles(frames[k], &sel);
  }
  return true;
}

namespace {

// A person, or a semi-dynamic object taken for carried: what predict_missed_detections() follows.
bool moving_object(const FrameObject& o) {
  return o.points.found && !o.predicted &&
         (o.category == SemanticCategory::dynamic ||
          (o.category == SemanticCategory::semi_dynamic && o.treated_dynamic));
}

}  // namespace

bool predict_missed_detections(const std::vector<Frame>& frames,
                               const std::vector<Eigen::Isometry3d>& T_map_camera,
                               const DetectionPointsParams& points_params,
                               const SemiDynamicParams& params,
                               std::vector<FrameSelection>* selections) {
  if (!selections || selections->size() != frames.size() || T_map_camera.size() != frames.size()) {
    return false;
  }
  if (!params.predict_missed) return true;
  const std::size_t n_frames = frames.size();
  // Every frame's floor plane, also where select_frame_points() estimated none (a frame without
  // detections): a prediction's candidates set the floor band aside and take it under the
  // object as its bottom, and an adjacent frame's floor answers for the floor only. Without it
  // a missed person's feet were one cluster with the floor and stayed in the map
  // (corridor-rich seed 8 frame 1, session 9: the frame had no detection at all).
  for (std::size_t k = 0; k < n_frames; ++k) {
    FrameSelection& sel = (*selections)[k];
    if (sel.ok && sel.mode == SelectionMode::semi_dynamic && !sel.floor.valid &&
        sel.floor.note.empty())
      sel.floor = estimate_floor_plane(frames[k]);
  }
  // Every frame's found objects in the map frame, before any prediction.
  struct Seen {
    std::string class_name;
    SemanticCategory category = SemanticCategory::unknown;
    bool moving = false;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::Vector3d lo = Eigen::Vector3d::Zero();  // axis-aligned box of its points
    Eigen::Vector3d hi = Eigen::Vector3d::Zero();
    // A carried object's carrier: the nearest dynamic object of its frame within lambda (the
    // lambda rule's distance; camera- and map-frame distances are equal), index into its
    // frame's list; -1: none.
    int carrier = -1;
  };
  std::vector<std::vector<Seen>> seen(n_frames);
  for (std::size_t k = 0; k < n_frames; ++k) {
    for (const FrameObject& o : (*selections)[k].objects) {
      if (!o.points.found || o.predicted) continue;
      Seen s;
      s.class_name = o.class_name;
      s.category = o.category;
      s.moving = moving_object(o);
      s.centroid = T_map_camera[k] * o.points.centroid_camera.cast<double>();
      s.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
      s.hi = -s.lo;
      for (std::size_t i : o.points.indices) {
        const Eigen::Vector3d p = T_map_camera[k] * frames[k].cloud_camera.xyz[i].cast<double>();
        s.lo = s.lo.cwiseMin(p);
        s.hi = s.hi.cwiseMax(p);
      }
      seen[k].push_back(s);
    }
    for (Seen& s : seen[k]) {
      if (!s.moving || s.category != SemanticCategory::semi_dynamic) continue;
      double best = params.lambda;
      for (std::size_t q = 0; q < seen[k].size(); ++q) {
        const Seen& d = seen[k][q];
        if (d.category != SemanticCategory::dynamic) continue;
        const double dist = (d.centroid - s.centroid).norm();
        if (dist <= best) {
          best = dist;
          s.carrier = static_cast<int>(q);
        }
      }
    }
  }
  // The nearest moving object of `cls` in frame j within `reach` of c (null if none).
  auto linked = [&](std::size_t j, const std::string& cls, const Eigen::Vector3d& c,
                    double reach) -> const Seen* {
    const Seen* best = nullptr;
    double best_d = reach;
    if (j >= n_frames) return best;
    for (const Seen& s : seen[j]) {
      const double d = (s.centroid - c).norm();
      if (s.moving && s.class_name == cls && d <= best_d) {
        best = &s;
        best_d = d;
      }
    }
    return best;
  };
  for (std::size_t k = 0; k < n_frames; ++k) {
    FrameSelection& sel = (*selections)[k];
    if (!sel.ok || sel.mode != SelectionMode::semi_dynamic) continue;
    const Frame& fk = frames[k];
    const std::size_t n = fk.cloud_camera.size();
    std::vector<std::uint8_t> claimed(n, 0);
    for (std::size_t i = 0; i < n && i < sel.roles.size(); ++i) {
      claimed[i] = sel.roles[i] != PointRole::background || !fk.cloud_camera.xyz[i].allFinite();
    }
    std::vector<Eigen::Vector3d> predicted_at;  // this frame's predictions so far
    std::vector<std::string> predicted_class;
    const Eigen::Isometry3d T_k_map = T_map_camera[k].inverse();
    // Something static stands at a place of frame k when an adjacent frame meets its points at
    // their depth (returns of that frame's people and carried boxes are no answer: a person
    // standing still).
    auto place_occupied = [&](const std::vector<std::size_t>& indices) {
      bool occupied = false;
      for (std::size_t a : {k - 1, k + 1}) {
        if (occupied || a >= n_frames) continue;
        const Frame& fa = frames[a];
        const FrameSelection& sa = (*selections)[a];
        const Eigen::Isometry3d T_a_k = T_map_camera[a].inverse() * T_map_camera[k];
        const bool a_floor = sa.floor.valid && params.occupied_floor_band > 0.0;
        const Eigen::Vector4f a_plane = sa.floor.coefficients_camera;
        std::size_t still = 0, gone = 0;
        for (std::size_t i : indices) {
          const Eigen::Vector3d q = T_a_k * fk.cloud_camera.xyz[i].cast<double>();
          const std::optional<std::size_t> pixel = pixel_index(fa, q);
          if (!pixel) continue;
          const std::size_t m = *pixel;
          if (m < sa.roles.size() && sa.roles[m] >= PointRole::carried) continue;
          const double z = fa.cloud_camera.xyz[m].z();
          if (!std::isfinite(z)) continue;
          // The floor answers for the floor only: along frame a's grazing ray past a person's
          // feet or lower legs the floor lies within carried_min_motion behind them, and would
          // call the place occupied (corridor seeds 4 and 11, corridor-rich seed 7, session 8:
          // a missed person's prediction refused so, their feet left in the map).
          if (a_floor && a_plane.head<3>().dot(fa.cloud_camera.xyz[m]) + a_plane[3] <=
                             static_cast<float>(params.occupied_floor_band))
            continue;
          if (std::abs(z - q.z()) <= params.carried_min_motion) {
            ++still;
          } else if (z > q.z()) {
            ++gone;
          }
        }
        constexpr std::size_t kMinAnswers = 10;
        occupied = still + gone >= kMinAnswers && still > gone;
      }
      return occupied;
    };
    for (std::size_t j : {k - 1, k + 1}) {  // k - 1 wraps for k = 0: out of range, skipped
      if (j >= n_frames) continue;
      for (const Seen& t : seen[j]) {
        if (!t.moving) continue;
        // Constant velocity: midway between the two neighbours, else on from the far side.
        const std::size_t other = 2 * k - j;   // the neighbour on k's other side
        const std::size_t beyond = 2 * j - k;  // the next frame past j
        Eigen::Vector3d c = t.centroid;
        if (const Seen* o =
                linked(other, t.class_name, t.centroid, 2.0 * params.predict_max_step)) {
          c = 0.5 * (t.centroid + o->centroid);
        } else if (const Seen* b =
                       linked(beyond, t.class_name, t.centroid, params.predict_max_step)) {
          c = 2.0 * t.centroid - b->centroid;
        } else if (const Seen* b2 = linked(3 * j - 2 * k, t.class_name, t.centroid,
                                           2.0 * params.predict_max_step)) {
          // The next frame past j missed it too: on from the one after (two steps away), still
          // constant velocity (corridor seed 6: the person missed in frames 0 and 2; held at
          // frame 1's place, 1 m off, the prediction found nothing).
          c = t.centroid + 0.5 * (t.centroid - b2->centroid);
        }
        // A carried object moves with its carrier: where the carrier is found in frame k, the
        // object is there at its offset from the carrier in frame j. Both centroids are measured
        // in one frame each, so the odometry prior's step error between j and k, which the
        // constant velocity carries, does not enter (corridor seed 12 frame 0, session 9: the
        // box extrapolated from frames 1 and 3 lay 0.3 m beyond its place, the region missed its
        // near face and took a piece of wall instead).
        if (params.predict_from_carrier && t.carrier >= 0) {
          const Seen& carrier_j = seen[j][static_cast<std::size_t>(t.carrier)];
          if (const Seen* carrier_k =
                  linked(k, carrier_j.class_name, carrier_j.centroid + (c - t.centroid),
                         params.predict_max_step)) {
            c = carrier_k->centroid + (t.centroid - carrier_j.centroid);
          }
        }
        bool found_here = false;
        for (const Seen& s : seen[k]) {
          found_here = found_here || (s.class_name == t.class_name &&
                                      (s.centroid - c).norm() <= params.predict_match_distance);
        }
        for (std::size_t q = 0; q < predicted_at.size(); ++q) {
          found_here =
              found_here || (predicted_class[q] == t.class_name &&
                             (predicted_at[q] - c).norm() <= params.predict_match_distance);
        }
        if (found_here) continue;
        const Eigen::Vector3d shift = c - t.centroid;
        const Eigen::Vector3d lo = t.lo + shift - Eigen::Vector3d::Constant(params.predict_margin);
        const Eigen::Vector3d hi = t.hi + shift + Eigen::Vector3d::Constant(params.predict_margin);
        // The region as a detection of frame k: its corners' image box.
        double u0 = std::numeric_limits<double>::max(), v0 = u0, u1 = -u0, v1 = -u0;
        for (int corner = 0; corner < 8; ++corner) {
          const Eigen::Vector3d p_map((corner & 1) ? hi.x() : lo.x(),
                                      (corner & 2) ? hi.y() : lo.y(),
                                      (corner & 4) ? hi.z() : lo.z());
          const Eigen::Vector3d q = T_k_map * p_map;
          if (!(q.z() > 0.1)) continue;
          const double u = fk.intrinsics.fx * q.x() / q.z() + fk.intrinsics.cx;
          const double v = fk.intrinsics.fy * q.y() / q.z() + fk.intrinsics.cy;
          u0 = std::min(u0, u);
          u1 = std::max(u1, u);
          v0 = std::min(v0, v);
          v1 = std::max(v1, v);
        }
        if (!(u1 >= 0.0 && v1 >= 0.0 && u0 <= fk.width - 1 && v0 <= fk.height - 1)) continue;
        Detection det;
        det.class_name = t.class_name;
        det.score = 1.0;
        det.x_min = static_cast<int>(std::max(0.0, std::floor(u0)));
        det.y_min = static_cast<int>(std::max(0.0, std::floor(v0)));
        det.x_max = static_cast<int>(std::min<double>(fk.width - 1, std::ceil(u1)));
        det.y_max = static_cast<int>(std::min<double>(fk.height - 1, std::ceil(v1)));
        // Candidates: unclaimed pixels inside the region.
        std::vector<std::uint8_t> excluded(claimed);
        for (std::size_t i = 0; i < n; ++i) {
          if (excluded[i]) continue;
          const Eigen::Vector3d p = T_map_camera[k] * fk.cloud_camera.xyz[i].cast<double>();
          excluded[i] = (p.array() < lo.array()).any() || (p.array() > hi.array()).any();
        }
        DetectionPointsParams pp = points_params;
        pp.min_score = 0.0;
        // Clustered over the whole window first, a wall reaching into the region is one cluster
        // reaching far beyond it, larger than the object can be, and no candidate, nor is a
        // cluster mostly outside the region, while the object's cluster is whole, also where it
        // juts out of the region (corridor seed 12 frame 0, session 8: a cut piece of wall
        // inside the region was taken as a part of the object). Every candidate cluster is the
        // object (the region says where it is), so each is checked for a static object first.
        if (params.predict_whole_clusters) {
          const Eigen::Vector3d slack = Eigen::Vector3d::Constant(params.predict_margin);
          for (const std::vector<std::size_t>& cluster :
               box_clusters(fk, det, pp, &sel.floor, &claimed)) {
            bool within = true;
            std::size_t inside = 0;
            for (std::size_t i : cluster) {
              const Eigen::Vector3d p = T_map_camera[k] * fk.cloud_camera.xyz[i].cast<double>();
              within = within && (p.array() >= (lo - slack).array()).all() &&
                       (p.array() <= (hi + slack).array()).all();
              inside += excluded[i] ? 0 : 1;  // not claimed (box_clusters): inside the region
            }
            // A static object in the region (an undetected resting box beside the person) is
            // left out, not allowed to call the whole prediction's place occupied.
            const bool candidate =
                within && 2 * inside > cluster.size() && !place_occupied(cluster);
            for (std::size_t i : cluster) excluded[i] = candidate ? 0 : 1;
          }
        }
        DetectionPointsResult found =
            detection_points(fk, det, pp, &sel.floor, &excluded, params.predict_whole_clusters);
        if (!found.found) continue;
        // Something static stands there when an adjacent frame meets it at its depth (returns of
        // that frame's people and carried boxes are no answer: a person standing still).
        if (place_occupied(found.indices)) continue;
        // Only a prediction taken counts against the next neighbour's: one refused from k-1 must
        // not stop k+1's (corridor seed 12 frame 4, session 8: refused from frame 3, never tried
        // from frame 5).
        predicted_at.push_back(c);
        predicted_class.push_back(t.class_name);
        for (std::size_t i : found.indices) claimed[i] = 1;
        FrameObject object;
        object.detection = fk.detections.size();
        object.class_name = t.class_name;
        object.category = t.category;
        object.points = std::move(found);
        object.treated_dynamic = true;
        object.predicted = true;
        sel.objects.push_back(std::move(object));
        ++sel.predicted_objects;
      }
    }
    if (sel.predicted_objects == 0) continue;
    assign_roles(fk, &sel);
    sel.predicted_indices.clear();
    for (const FrameObject& o : sel.objects) {
      if (!o.predicted) continue;
      sel.predicted_indices.insert(sel.predicted_indices.end(), o.points.indices.begin(),
                                   o.points.indices.end());
    }
    std::sort(sel.predicted_indices.begin(), sel.predicted_indices.end());
    sel.predicted_indices.erase(
        std::unique(sel.predicted_indices.begin(), sel.predicted_indices.end()),
        sel.predicted_indices.end());
  }
  return true;
}

Frame masked_frame(const Frame& frame, const std::vector<std::size_t>& keep) {
  Frame out = frame;
  std::vector<std::uint8_t> kept(frame.cloud_camera.size(), 0);
  for (std::size_t i : keep) {
    if (i < kept.size()) kept[i] = 1;
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < kept.size(); ++i) {
    if (!kept[i]) out.cloud_camera.xyz[i] = Eigen::Vector3f(nan, nan, nan);
  }
  return out;
}

}  // namespace metaroom
