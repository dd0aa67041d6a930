#include "core/anomaly.hpp"

#include "core/assignment.hpp"
#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/range_image.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

namespace metaroom {

namespace {

struct Part {
  PointCloud cloud;
  std::vector<std::size_t> indices;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  ObjectBox box;
};

// Clusters of `cloud` (removed_tolerance), then clusters whose x-y extents lie within
// part_merge_distance of each other joined into one part: one piece of furniture falls apart
// into several clusters when it is missing (a shelf's boards, a desk's top and legs are more
// than 3 cm apart), and it is one anomaly, not one per board. Parts smaller than
// removed_min_points after joining are dropped.
// `objects` (may be null): footprints of the meta-room's known objects; the pieces whose
// centroids lie within part_merge_distance of one footprint are one part however far apart they
// are (a moved desk leaves its two end panels 0.7 m apart when its top was never in the
// meta-room): the meta-room's object segmentation says they were one thing.
std::vector<Part> parts_of(const PointCloud& cloud, const AnomalyParams& params,
                           const std::vector<ObjectBox>* objects, std::string* failure) {
  std::vector<Part> out;
  // Small pieces are kept for joining (removed_min_piece_points).
  const int piece_min = std::max(1, params.removed_min_piece_points);
  const ClusteringResult cr =
      cluster_euclidean(cloud, params.removed_tolerance, piece_min, 100000000);
  if (!cr.ok) {
    *failure = "clustering: " + cr.failure;
    return out;
  }
  const std::size_t n = cr.clusters.size();
  std::vector<Eigen::Vector2f> lo(n, Eigen::Vector2f::Constant(1e30f));
  std::vector<Eigen::Vector2f> hi(n, Eigen::Vector2f::Constant(-1e30f));
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t i : cr.clusters[k]) {
      lo[k] = lo[k].cwiseMin(cloud.xyz[i].head<2>());
      hi[k] = hi[k].cwiseMax(cloud.xyz[i].head<2>());
    }
  std::vector<std::size_t> root(n);
  for (std::size_t k = 0; k < n; ++k) root[k] = k;
  auto find = [&root](std::size_t k) {
    while (root[k] != k) k = root[k] = root[root[k]];
    return k;
  };
  const auto gap = static_cast<float>(params.part_merge_distance);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      const Eigen::Vector2f d =
          (lo[b] - hi[a]).cwiseMax(lo[a] - hi[b]).cwiseMax(Eigen::Vector2f::Zero());
      if (d.norm() <= gap) root[find(a)] = find(b);
    }
  if (objects) {
    for (const ObjectBox& box : *objects) {
      std::size_t first = n;
      for (std::size_t k = 0; k < n; ++k) {
        Eigen::Vector3f c = Eigen::Vector3f::Zero();
        for (std::size_t i : cr.clusters[k]) c += cloud.xyz[i];
        c /= static_cast<float>(cr.clusters[k].size());
        if (!box_footprint_contains(box, c.x(), c.y(), params.part_merge_distance)) continue;
        if (first == n) {
          first = k;
        } else {
          root[find(k)] = find(first);
        }
      }
    }
  }
  std::map<std::size_t, std::vector<std::size_t>> groups;
  for (std::size_t k = 0; k < n; ++k) {
    auto& g = groups[find(k)];
    g.insert(g.end(), cr.clusters[k].begin(), cr.clusters[k].end());
  }
  for (auto& [r, idx] : groups) {
    if (static_cast<int>(idx.size()) < params.removed_min_points) continue;
    std::sort(idx.begin(), idx.end());
    Part p;
    p.indices = idx;
    p.cloud = select(cloud, idx);
    p.centroid = centroid(p.cloud).cast<double>();
    p.box = fit_object_box(p.cloud);
    out.push_back(std::move(p));
  }
  return out;
}

double sorted_side_dissimilarity(const ObjectBox& a, const ObjectBox& b) {
  std::array<double, 3> sa = {a.sides.x(), a.sides.y(), a.sides.z()};
  std::array<double, 3> sb = {b.sides.x(), b.sides.y(), b.sides.z()};
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  double worst = 0.0;
  for (std::size_t i = 0; i < 3; ++i)
    worst = std::max(worst, std::abs(sa[i] - sb[i]) / std::max({sa[i], sb[i], 0.05}));
  return worst;
}

std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

}  // namespace

RemovedStructureResult detect_removed_structure(const RemovedStructureInput& input,
                                                const AnomalyParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  RemovedStructureResult result;
  if (!input.metaroom || !input.observation) {
    result.failure = "the meta-room and the observation are needed";
    return result;
  }
  if (!input.metaroom->consistent() || !input.observation->consistent()) {
    result.failure = "a cloud has channels of the wrong length";
    return result;
  }
  if (!input.observation->sensor_origin.allFinite()) {
    result.failure = "the observation's sensor origin is not finite";
    return result;
  }
  if (!(params.angular_bin > 0.0)) {
    result.failure = "angular_bin must be positive";
    return result;
  }
  result.ok = true;
  result.converged = input.metaroom_observations >= params.min_metaroom_observations;
  if (!result.converged) return result;

  DifferenceParams dp;
  dp.distance = params.missing_distance;
  DifferenceResult missing_result;
  const PointCloud missing =
      difference_cloud(*input.metaroom, *input.observation, dp, &missing_result);
  if (!missing_result.ok) {
    result.ok = false;
    result.failure = "difference: " + missing_result.failure;
    return result;
  }
  result.missing_points = missing.size();
  if (missing.empty()) return result;

  // Which missing points did the sensor see through? Their direction's nearest return lies
  // behind them by more than range_margin.
  const RangeImage image(*input.observation, input.observation->sensor_origin, params.angular_bin);
  for (std::size_t i = 0; i < missing.size(); ++i) {
    float r = 0.0f;
    const float nearest = image.nearest(missing.xyz[i], &r);
    if (nearest < 0.0f) {
      ++result.unobserved;
    } else if (nearest > r + static_cast<float>(params.range_margin)) {
      ++result.seen_through;
    } else {
      ++result.hidden;
    }
  }
  // Parts are clusters of the missing points; the share seen through is judged per part.
  std::string failure;
  std::vector<Part> parts = parts_of(missing, params, &input.object_boxes, &failure);
  if (!failure.empty()) {
    result.ok = false;
    result.failure = failure;
    return result;
  }
  result.parts = parts.size();
  // Where did it go? Clusters of observation (-) meta-room with a similar box.
  DifferenceResult added_result;
  const PointCloud added = difference_cloud(*input.observation, *input.metaroom, dp, &added_result);
  std::vector<Part> news;
  if (added_result.ok && !added.empty()) news = parts_of(added, params, nullptr, &failure);

  std::vector<Anomaly> found;
  for (const Part& part : parts) {
    // Each point's direction: seen through (the nearest return lies behind it), still there
    // (a return about at its range), hidden (a return in front of it) or unobserved. Hidden
    // and unobserved points are no evidence either way, so the share is taken over the points
    // the sweep did observe: a desk half hidden by the chair in front of it, whose other half
    // the sweep saw through, is gone. A minimum count of seen-through points keeps a part that
    // is nearly all hidden from being judged by its few visible edges.
    // Seen through needs every return in the neighbouring bins behind the point too, so that a
    // ray slipping through a gap in an occluder's sampling (or past its edge) is not evidence.
    std::size_t seen = 0, there = 0;
    const auto margin = static_cast<float>(params.range_margin);
    for (const auto& p : part.cloud.xyz) {
      float r = 0.0f;
      const float nearest = image.nearest(p, &r);
      if (nearest < 0.0f) continue;
      if (image.nearest_around(p, 1, &r) > r + margin) {
        ++seen;
      } else if (nearest >= r - margin && nearest <= r + margin) {
        ++there;
      }
    }
    const double share = static_cast<double>(seen) / static_cast<double>(part.cloud.size());
    const double observed_share =
        seen + there > 0 ? static_cast<double>(seen) / static_cast<double>(seen + there) : 0.0;
    // A floor-to-ceiling part the sweep looked at through a few percent of its points (the rest
    // out of view or hidden) is not "removed with strong evidence", whatever that few percent
    // shows (end-to-end demo: 1-7 % seen through, false every time).
    const double looked_at =
        static_cast<double>(seen + there) / static_cast<double>(part.cloud.size());
    if (observed_share < params.removed_min_seen_through ||
        static_cast<int>(seen) < params.removed_min_seen_points ||
        looked_at < params.removed_min_observed) {
      Anomaly w;
      w.room = input.room;
      w.position = part.centroid;
      w.box = part.box;
      w.points = part.cloud.size();
      w.seen_through = share;
      w.score = observed_share;
      w.evidence =
          fmt("%.0f points missing, %.0f seen through, %.0f still there",
              static_cast<double>(w.points), static_cast<double>(seen), static_cast<double>(there));
      result.weak.push_back(std::move(w));
      continue;
    }
    Anomaly a;
    a.type = "static_vanished";
    a.room = input.room;
    a.position = part.centroid;
    a.box = part.box;
    a.points = part.cloud.size();
    a.seen_through = share;
    a.score = observed_share;
    found.push_back(std::move(a));
  }
  // One assignment of vanished parts to new clusters of similar box within 3 m: moved.
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(found.size()),
                                                   static_cast<Eigen::Index>(news.size()),
                                                   std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < found.size(); ++i)
    for (std::size_t j = 0; j < news.size(); ++j) {
      const double d = (found[i].position - news[j].centroid).head<2>().norm();
      const double s = sorted_side_dissimilarity(found[i].box, news[j].box);
      if (d <= 3.0 && s <= 0.3)
        cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = d / 3.0 + s;
    }
  const AssignmentResult moved = solve_assignment(cost);
  for (std::size_t i = 0; i < found.size(); ++i) {
    Anomaly& a = found[i];
    const int j = moved.ok ? moved.col_of_row[i] : -1;
    if (j >= 0) {
      a.type = "static_moved";
      a.moved_to = news[static_cast<std::size_t>(j)].centroid;
    }
    a.evidence = fmt(
        "%.0f points of the converged meta-room missing, %.0f %% of them seen through (%.0f "
        "%% of those the sweep observed); box %.2f m tall",
        static_cast<double>(a.points), 100.0 * a.seen_through, 100.0 * a.score, a.box.sides.z());
    if (j >= 0)
      a.evidence += fmt("; a similar object appeared %.2f m away",
                        (a.moved_to - a.position).head<2>().norm());
  }
  result.anomalies = std::move(found);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::vector<ObjectBox> metaroom_object_boxes(const TrackSet& tracks, const std::string& room) {
  std::vector<ObjectBox> out;
  for (const Track& t : tracks.tracks)
    if (t.open && t.room == room && !t.trajectory.empty() && t.trajectory.back().as_structure)
      out.push_back(t.trajectory.back().box);
  return out;
}

LocationCheck check_location(const std::vector<Sighting>& history, const Sighting& now,
                             const AnomalyParams& params) {
  LocationCheck c;
  c.history = static_cast<int>(history.size());
  for (const auto& s : history) {
    if (s.room != now.room) continue;
    ++c.in_room;
    if ((s.position - now.position).head<2>().norm() <= params.place_radius) ++c.near;
  }
  // Laplace-smoothed: "in this room or not", "near this place or not".
  c.room_probability = (c.in_room + 1.0) / (c.history + 2.0);
  c.place_probability = (c.near + 1.0) / (c.in_room + 2.0);
  if (c.history < params.min_history) return c;
  if (c.room_probability < params.min_room_probability) {
    c.anomalous = true;
    c.type = "unusual_room";
  } else if (c.in_room >= params.min_history &&
             c.place_probability < params.min_place_probability) {
    c.anomalous = true;
    c.type = "unusual_place";
  }
  return c;
}

namespace {

std::vector<Sighting> sightings_of(const Track& t, std::size_t drop_last) {
  std::vector<Sighting> out;
  const std::size_t n = t.trajectory.size() >= drop_last ? t.trajectory.size() - drop_last : 0;
  for (std::size_t i = 0; i < n; ++i)
    out.push_back({t.trajectory[i].room, t.trajectory[i].centroid});
  return out;
}

}  // namespace

namespace {

std::vector<Anomaly> location_anomalies_impl(const TrackSet& tracks, const ReidResult& reid,
                                             const std::string& room, const AnomalyParams& params,
                                             const ObjectClassParams* classes) {
  std::vector<Anomaly> out;
  if (!reid.ok) return out;
  for (const ViewMatch& m : reid.matches) {
    if (m.track_id == 0) continue;
    const Track* t = tracks.find(m.track_id);
    if (!t || t->trajectory.empty()) continue;
    const Sighting now{room, t->trajectory.back().centroid};
    std::vector<Sighting> history;
    bool by_kind = false;
    std::set<std::int64_t> kind_stamps;  // this room's observations that had the kind
    // A track whose history says it comes and goes and moves nearly every time has no place it
    // never is, and its identity across rooms is the weakest (office-week seed 2: a laptop taken
    // for a laptop track of another room was an unusual_room): judged by its kind instead.
    const bool wanders =
        classes && !m.new_track && classify_track(*t, *classes).track_class == TrackClass::dynamic;
    if (!m.new_track && !wanders) {
      history = sightings_of(*t, 1);
    } else if (!t->kind.empty()) {
      by_kind = true;
      if (wanders) {
        history = sightings_of(*t, 1);
        for (std::size_t i = 0; i + 1 < t->trajectory.size(); ++i)
          if (t->trajectory[i].room == room) kind_stamps.insert(t->trajectory[i].stamp_ns);
      }
      for (const Track& other : tracks.tracks) {
        if (other.id == t->id || other.kind != t->kind) continue;
        const auto s = sightings_of(other, 0);
        history.insert(history.end(), s.begin(), s.end());
        for (const auto& tp : other.trajectory)
          if (tp.room == room) kind_stamps.insert(tp.stamp_ns);
      }
    }
    LocationCheck c = check_location(history, now, params);
    if (!c.anomalous && by_kind && c.history < params.min_history) {
      // A kind too rare to judge by its own sightings (the bicycle that never comes indoors):
      // judged by the room instead. Its observations so far are the most visits of any of its
      // tracks (a track counts every observation of its room from its first sighting on; the
      // current one included). p(kind | room) = (observations with the kind + 1) / (earlier
      // observations + 2), Laplace as above.
      int room_observations = 0;
      for (const Track& other : tracks.tracks)
        if (other.room == room) room_observations = std::max(room_observations, other.visits);
      const int earlier = room_observations - 1;
      const double p = (static_cast<double>(kind_stamps.size()) + 1.0) / (earlier + 2.0);
      if (earlier >= params.min_history && p < params.min_kind_probability) {
        Anomaly a;
        a.type = "unusual_kind";
        a.room = room;
        a.track_id = t->id;
        a.kind = t->kind;
        a.position = now.position;
        a.box = t->trajectory.back().box;
        a.room_probability = p;
        a.history = earlier;
        a.score = 1.0 - p;
        a.evidence = fmt("%.0f of %.0f earlier observations of room '",
                         static_cast<double>(kind_stamps.size()), static_cast<double>(earlier)) +
                     room + "' had an object of kind '" + t->kind + "'" + fmt(" (p = %.3f)", p);
        out.push_back(std::move(a));
      }
      continue;
    }
    // A wandering object has no place it never is (office-week seed 1: a backpack dropped 1 m
    // from where backpacks were seen before is no anomaly); only its room is judged.
    if (!c.anomalous || (wanders && c.type == "unusual_place")) continue;
    Anomaly a;
    a.type = c.type;
    a.room = room;
    a.track_id = t->id;
    a.kind = t->kind;
    a.position = now.position;
    a.box = t->trajectory.back().box;
    a.room_probability = c.room_probability;
    a.place_probability = c.place_probability;
    a.history = c.history;
    const double p = c.type == "unusual_room" ? c.room_probability : c.place_probability;
    a.score = 1.0 - p;
    const std::string who = by_kind ? "objects of kind '" + t->kind + "'" : "this object";
    if (c.type == "unusual_room") {
      a.evidence = fmt("%.0f of %.0f earlier sightings of ", c.in_room, c.history) + who +
                   " were in room '" + room + "'" + fmt(" (p = %.3f)", c.room_probability);
    } else {
      a.evidence =
          fmt("%.0f of %.0f earlier sightings in this room of ", c.near, c.in_room) + who +
          fmt(" were within %.2f m of here (p = %.3f)", params.place_radius, c.place_probability);
    }
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace

std::vector<Anomaly> location_anomalies(const TrackSet& tracks, const ReidResult& reid,
                                        const std::string& room, const AnomalyParams& params) {
  return location_anomalies_impl(tracks, reid, room, params, nullptr);
}

std::vector<Anomaly> location_anomalies(const TrackSet& tracks, const ReidResult& reid,
                                        const std::string& room, const AnomalyParams& params,
                                        const ObjectClassParams& classes) {
  return location_anomalies_impl(tracks, reid, room, params, &classes);
}

}  // namespace metaroom
