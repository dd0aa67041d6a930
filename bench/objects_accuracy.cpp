// Accuracy of the objects stage (issue 7) on the simulator's scenarios. A plain harness:
//   objects_accuracy --office-week DIR [--reid k=v,k=v]... [--anomaly k=v,...] [--vfh W]
//                    [--colour W] [--voxel M]
//   objects_accuracy --before-after DIR [--min-points N[,N...]] [--voxel M]
// office-week: re-identification pairwise precision/recall vs ground-truth ids, class accuracy
//   of tracks seen >= 5 times, anomalies found / false per 20 observations. The observations are
//   loaded once; every --reid option is one more configuration evaluated on them (ReidParams,
//   AnomalyParams (b) and ObjectClassParams fields by name on top of the defaults), so
//   configurations are compared side by side in one run.
// before-after: change-report recall of introduced objects, collision-free goals, pick-up LOOCV,
//   for each min_points given.
//
// Segmentation is the ORACLE here: an observation's "dynamic clusters" are its points grouped by
// the simulator's ground-truth label (semi-dynamic and dynamic objects; static ones during a
// room's first 3 observations, afterwards they count as absorbed into the meta-room), and the
// meta-room for anomaly (a) is the previous observation's structure + static points, and clouds
// are assembled with the true camera poses (perfect registration). This
// measures the objects stage alone; the meta-room pipeline's own cluster quality is issue 4's.
// OBJECTS_VERBOSE=1 prints every re-identification error with the costs of the right track.

#include "core/anomaly.hpp"
#include "core/change_report.hpp"
#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/object_class.hpp"
#include "core/pickup.hpp"
#include "core/reidentification.hpp"
#include "core/voxel_grid.hpp"
#include "sim/sweep_dir.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace metaroom;

namespace {

// The sweep's frames in the map frame by the TRUE camera poses (gt.json), voxelized: a
// perfectly registered observation, so that this bench measures the objects stage and not
// registration (issue 4 measures that).
PointCloud observation_cloud(const Sweep& sweep, const GroundTruth& gt, double leaf) {
  PointCloud all;
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    const auto& f = sweep.frames[i];
    const Eigen::Isometry3d T = i < gt.frames.size() ? gt.frames[i].T_map_camera : f.T_map_camera;
    append(all, transformed(finite_only(f.cloud_camera), T));
    origin += T.translation().cast<float>();
  }
  PointCloud out = voxel_downsample(all, leaf);
  if (!sweep.frames.empty()) out.sensor_origin = origin / static_cast<float>(sweep.frames.size());
  return out;
}

struct View {
  std::int64_t track = 0;
  std::uint32_t truth = 0;
  std::string cls;
  bool moved = false;
  std::string kind;  // ground-truth kind ("chair")
};

const char* cls_name(metaroom::ObjectClass c) { return metaroom::to_string(c); }

// One office-week observation, loaded once and evaluated under every configuration.
struct LoadedObservation {
  std::string dir, room;
  std::int64_t start_ns = 0;
  int index = 0;  // among the room's observations
  PointCloud cloud;
  GroundTruth gt;
  std::vector<ObjectView> views;
  std::vector<std::uint32_t> truth;  // ground-truth id per view
  std::vector<Anomaly> structural;   // anomaly (a): independent of re-identification
  std::vector<Anomaly> weak;         // (a) parts judged and not reported
  std::map<std::uint32_t, Eigen::Vector3d> planted_before;  // planted object -> previous place
  std::size_t structural_parts = 0;                         // missing parts considered [count]
  std::shared_ptr<const PointCloud> metaroom;  // (a) the meta-room before it (null: first)
};

// Anomaly (a) of one observation with `anomaly`: independent of re-identification.
// `tracks` (may be null): the tracks before this observation, whose absorbed objects are the
// meta-room's object segmentation (the pipeline's rule).
void judge_structural(LoadedObservation& o, const AnomalyParams& anomaly,
                      const TrackSet* tracks = nullptr) {
  o.structural.clear();
  o.weak.clear();
  o.structural_parts = 0;
  if (!o.metaroom) return;
  RemovedStructureInput rin{o.metaroom.get(), o.index, &o.cloud, o.room, {}};
  if (tracks) rin.object_boxes = metaroom_object_boxes(*tracks, o.room);
  const auto rr = detect_removed_structure(rin, anomaly);
  if (rr.ok) {
    o.structural = rr.anomalies;
    o.weak = rr.weak;
    o.structural_parts = rr.parts;
  }
}

// Anomaly (b) judges tracks its history classes dynamic by their kind (the pipeline's rule);
// "dynamic_by_kind=0" in a configuration measures the earlier rule (every track by itself).
bool g_dynamic_by_kind = true;
// Anomaly (a) joins missing pieces by the meta-room's known objects (tracks absorbed into the
// structure); "object_boxes=0" measures the earlier rule (footprint gaps only).
bool g_object_boxes = true;

// Sets a ReidParams / AnomalyParams field by its name ("k=v"); false when unknown.
bool set_param(ReidParams& r, AnomalyParams& a, ObjectClassParams& oc, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const double v = std::stod(kv.substr(eq + 1));
  if (k == "dynamic_by_kind") return g_dynamic_by_kind = v != 0.0, true;
  if (k == "object_boxes") return g_object_boxes = v != 0.0, true;
  const std::map<std::string, double*> reid_d = {
      {"proximity_radius", &r.proximity_radius},
      {"max_distance", &r.max_distance},
      {"height_tolerance", &r.height_tolerance},
      {"width_tolerance", &r.width_tolerance},
      {"count_tolerance", &r.count_tolerance},
      {"weight_proximity", &r.weight_proximity},
      {"weight_height", &r.weight_height},
      {"weight_width", &r.weight_width},
      {"weight_count", &r.weight_count},
      {"weight_colour", &r.weight_colour},
      {"weight_vfh", &r.weight_vfh},
      {"new_track_cost", &r.new_track_cost},
      {"other_room_cost", &r.other_room_cost},
      {"presence_distance", &r.presence_distance},
      {"presence_fraction", &r.presence_fraction},
      {"stay_radius", &r.stay_radius},
      {"move_radius", &r.move_radius},
      {"weight_move", &r.weight_move},
      {"left_place_fraction", &r.left_place_fraction},
      {"stay_shape_cap", &r.stay_shape_cap},
      {"kind_mismatch_cost", &r.kind_mismatch_cost},
  };
  const std::map<std::string, int*> reid_i = {{"model_views", &r.model_views},
                                              {"close_after_misses", &r.close_after_misses}};
  const std::map<std::string, double*> an_d = {
      {"removed_tolerance", &a.removed_tolerance},
      {"removed_min_seen_through", &a.removed_min_seen_through},
      {"removed_min_observed", &a.removed_min_observed},
      {"place_radius", &a.place_radius},
      {"min_room_probability", &a.min_room_probability},
      {"min_place_probability", &a.min_place_probability},
      {"min_kind_probability", &a.min_kind_probability},
  };
  const std::map<std::string, int*> an_i = {
      {"min_history", &a.min_history},
      {"removed_min_points", &a.removed_min_points},
      {"removed_min_piece_points", &a.removed_min_piece_points}};
  const std::map<std::string, double*> oc_d = {
      {"move_distance", &oc.move_distance},
      {"dynamic_presence", &oc.dynamic_presence},
      {"static_presence", &oc.static_presence},
      {"dynamic_move_rate", &oc.dynamic_move_rate},
  };
  const std::map<std::string, int*> oc_i = {{"min_visits", &oc.min_visits}};
  if (auto it = reid_d.find(k); it != reid_d.end()) return *it->second = v, true;
  if (auto it = reid_i.find(k); it != reid_i.end()) return *it->second = static_cast<int>(v), true;
  if (auto it = an_d.find(k); it != an_d.end()) return *it->second = v, true;
  if (auto it = an_i.find(k); it != an_i.end()) return *it->second = static_cast<int>(v), true;
  if (auto it = oc_d.find(k); it != oc_d.end()) return *it->second = v, true;
  if (auto it = oc_i.find(k); it != oc_i.end()) return *it->second = static_cast<int>(v), true;
  return false;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

// Anomaly (a) does not depend on re-identification: judged once here, with `anomaly` (--anomaly).
std::vector<LoadedObservation> load_office_week(const fs::path& root, double leaf,
                                                const AnomalyParams& anomaly) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<fs::path> dirs = list_sweep_dirs(root);
  struct Item {
    fs::path dir;
    std::int64_t start = 0;
  };
  std::vector<Item> items;
  for (const auto& d : dirs) items.push_back({d, read_sweep_dir(d).start_ns});
  std::sort(items.begin(), items.end(),
            [](const Item& a, const Item& b) { return a.start < b.start; });
  CoreParams core;
  std::vector<LoadedObservation> out;
  std::map<std::string, PointCloud> last_static;  // room -> previous structure + static points
  std::map<std::string, int> room_obs;
  std::map<std::string, GroundTruth> last_gt;
  for (const Item& item : items) {
    LoadedObservation o;
    const Sweep sweep = read_sweep_dir(item.dir);
    o.gt = read_ground_truth(item.dir);
    o.cloud = observation_cloud(sweep, o.gt, leaf);
    o.dir = item.dir.string();
    o.room = sweep.room;
    o.start_ns = sweep.start_ns;
    o.index = room_obs[sweep.room]++;
    std::map<std::uint32_t, std::vector<std::size_t>> by_label;
    PointCloud statics;
    statics.sensor_origin = o.cloud.sensor_origin;
    for (std::size_t i = 0; i < o.cloud.size(); ++i) {
      const GtObject* g = o.gt.find(o.cloud.label[i]);
      if (!g) continue;
      if (g->cls == metaroom::ObjectClass::Structure || g->cls == metaroom::ObjectClass::Static)
        statics.push_from(o.cloud, i);
      if (g->cls == metaroom::ObjectClass::SemiDynamic ||
          g->cls == metaroom::ObjectClass::Dynamic ||
          (g->cls == metaroom::ObjectClass::Static && o.index < 3))
        by_label[o.cloud.label[i]].push_back(i);
    }
    for (const auto& [label, idx] : by_label) {
      if (idx.size() < 50) continue;  // DynamicClusterParams::min_points
      const GtObject* g = o.gt.find(label);
      o.views.push_back({select(o.cloud, idx), g->detector_class});
      o.truth.push_back(label);
    }
    if (last_static.count(sweep.room) && std::getenv("OBJECTS_VERBOSE")) {
      // Where the planted structural anomalies' points went: in the meta-room, and missing now.
      for (const GtAnomaly& a : o.gt.anomalies) {
        const PointCloud& m = last_static[sweep.room];
        std::vector<std::size_t> idx;
        for (std::size_t i = 0; i < m.size(); ++i)
          if (m.label[i] == a.object_id) idx.push_back(i);
        DifferenceParams dp;
        dp.distance = core.anomaly.missing_distance;
        const PointCloud gone = difference_cloud(select(m, idx), o.cloud, dp);
        std::printf("  planted %s %s obs %d object %u: %zu meta-room points, %zu missing\n",
                    a.type.c_str(), sweep.room.c_str(), o.index, a.object_id, idx.size(),
                    gone.size());
        // How its missing points cluster at removed_tolerance (pieces below a tenth of
        // removed_min_points are dropped before parts are joined).
        const ClusteringResult pieces =
            cluster_euclidean(gone, anomaly.removed_tolerance, 1, 100000000);
        std::vector<std::size_t> sizes;
        for (const auto& c : pieces.clusters) sizes.push_back(c.size());
        std::sort(sizes.rbegin(), sizes.rend());
        std::string list;
        for (std::size_t k = 0; k < sizes.size() && k < 12; ++k)
          list += " " + std::to_string(sizes[k]);
        std::printf("    its missing points in %zu pieces at %.2f m, largest:%s\n", sizes.size(),
                    anomaly.removed_tolerance, list.c_str());
        for (const auto& c : pieces.clusters) {
          if (c.size() < 20) continue;
          const ObjectBox b = fit_object_box(select(gone, c));
          std::printf("      piece %zu at (%.2f, %.2f, %.2f) sides %.2f %.2f %.2f\n", c.size(),
                      b.centre.x(), b.centre.y(), b.centre.z(), b.sides.x(), b.sides.y(),
                      b.sides.z());
        }
      }
    }
    if (last_static.count(sweep.room)) {
      o.metaroom = std::make_shared<const PointCloud>(last_static[sweep.room]);
      judge_structural(o, anomaly);
    }
    last_static[sweep.room] = voxel_downsample(statics, leaf);
    if (last_gt.count(sweep.room))
      for (const GtAnomaly& a : o.gt.anomalies)
        if (const GtObject* g = last_gt[sweep.room].find(a.object_id))
          o.planted_before[a.object_id] = g->T_map_object.translation();
    last_gt[sweep.room] = o.gt;
    out.push_back(std::move(o));
  }
  std::printf("office-week: %zu observations loaded in %.1f s\n", out.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return out;
}

// The track holding most of `truth`'s views so far (0: none).
std::int64_t majority_track(const std::vector<View>& views, std::uint32_t truth) {
  std::map<std::int64_t, int> n;
  for (const View& v : views)
    if (v.truth == truth) ++n[v.track];
  std::int64_t best = 0;
  int k = 0;
  for (auto [t, c] : n)
    if (c > k) k = c, best = t;
  return best;
}

void evaluate_office_week(std::vector<LoadedObservation>& data, const std::string& label,
                          const ReidParams& reid_params, const AnomalyParams& anomaly_params,
                          const ObjectClassParams& class_params) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool verbose = std::getenv("OBJECTS_VERBOSE") != nullptr;
  TrackSet tracks;
  std::vector<View> views;
  int planted = 0, planted_found = 0, false_anomalies = 0, observations = 0;
  std::map<std::string, int> found_by_type, planted_by_type;
  std::printf("== configuration %s\n", label.c_str());
  for (LoadedObservation& o : data) {
    // (a) with this configuration's parameters and the tracks before this observation.
    judge_structural(o, anomaly_params, g_object_boxes ? &tracks : nullptr);
    ++observations;
    ReidInput in;
    in.room = o.room;
    in.stamp_ns = o.start_ns;
    in.floor_z = 0.0;
    in.observation = &o.cloud;
    in.views = o.views;
    TrackSet before;
    if (verbose) before = tracks;
    const ReidResult r = reidentify(tracks, in, reid_params);
    if (!r.ok) {
      std::fprintf(stderr, "%s: %s\n", o.dir.c_str(), r.failure.c_str());
      continue;
    }
    const std::size_t first_view = views.size();
    for (std::size_t i = 0; i < o.truth.size(); ++i) {
      const GtObject* g = o.gt.find(o.truth[i]);
      if (verbose && g->cls == metaroom::ObjectClass::SemiDynamic) {
        // Compare with the track that held this object so far (views before this observation).
        std::vector<View> earlier(views.begin(), views.begin() + static_cast<long>(first_view));
        const std::int64_t right = majority_track(earlier, o.truth[i]);
        const Track* rt = before.find(right);
        if (right != 0 && right != r.matches[i].track_id) {
          ViewDescriptor d = describe_view(o.views[i].cloud, 0.0, reid_params.weight_vfh > 0.0);
          d.kind = o.views[i].kind;
          const CueCosts c = rt ? match_cost(d, *rt, rt->room == o.room, reid_params) : CueCosts{};
          const double dist =
              rt ? (d.centroid - rt->trajectory.back().centroid).head<2>().norm() : -1.0;
          std::printf(
              "  reid error: %s obs %d %s %u -> %s %lld (right %lld, %s, %.2f m, open %d): "
              "right costs prox %.2f h %.2f w %.2f n %.2f col %.2f vfh %.2f total %.2f; chosen "
              "prox %.2f h %.2f w %.2f n %.2f col %.2f total %.2f\n",
              o.room.c_str(), o.index, g->kind.c_str(), o.truth[i],
              r.matches[i].new_track ? "new" : "track",
              static_cast<long long>(r.matches[i].track_id), static_cast<long long>(right),
              rt ? rt->room.c_str() : "?", dist, rt ? rt->open : -1, c.proximity, c.height, c.width,
              c.count, c.colour, c.vfh, c.total, r.matches[i].costs.proximity,
              r.matches[i].costs.height, r.matches[i].costs.width, r.matches[i].costs.count,
              r.matches[i].costs.colour, r.matches[i].costs.total);
        }
      }
      if (const char* tr = std::getenv("OBJECTS_TRACE")) {
        // Every view of the listed ground-truth ids: its track, place and cost.
        for (const auto& id : split(tr, ','))
          if (std::stoul(id) == o.truth[i]) {
            const Eigen::Vector3d c = centroid(finite_only(o.views[i].cloud)).cast<double>();
            std::printf(
                "  trace %s obs %d %u -> track %lld%s at (%.2f, %.2f) cost %.2f\n", o.room.c_str(),
                o.index, o.truth[i], static_cast<long long>(r.matches[i].track_id),
                r.matches[i].new_track ? " (new)" : "", c.x(), c.y(), r.matches[i].costs.total);
          }
      }
      views.push_back({r.matches[i].track_id, o.truth[i], cls_name(g->cls), g->moved, g->kind});
    }

    // Anomalies found at this observation.
    std::vector<Anomaly> found =
        g_dynamic_by_kind ? location_anomalies(tracks, r, o.room, anomaly_params, class_params)
                          : location_anomalies(tracks, r, o.room, anomaly_params);
    found.insert(found.end(), o.structural.begin(), o.structural.end());
    std::vector<char> used(found.size(), 0);
    for (const GtAnomaly& p : o.gt.anomalies) {
      ++planted;
      ++planted_by_type[p.type];
      const bool structural = p.type != "out_of_place";
      bool hit = false;
      for (std::size_t k = 0; k < found.size(); ++k) {
        const bool f_structural = found[k].type.rfind("static_", 0) == 0;
        if (used[k] || f_structural != structural) continue;
        if (!structural) {
          // The anomalous track must hold the planted object (majority of its views).
          std::map<std::uint32_t, int> votes;
          for (const View& v : views)
            if (v.track == found[k].track_id) ++votes[v.truth];
          std::uint32_t best = 0;
          int n = 0;
          for (auto [id, c] : votes)
            if (c > n) n = c, best = id;
          if (best != p.object_id) continue;
        }
        used[k] = 1;
        ++planted_found;
        ++found_by_type[p.type];
        hit = true;
        break;
      }
      if (!hit) {
        const auto b = o.planted_before.find(p.object_id);
        const Eigen::Vector3d was =
            b == o.planted_before.end() ? Eigen::Vector3d::Zero() : b->second;
        std::printf(
            "  missed anomaly: %s obs %d %s of %s %u, was at (%.2f, %.2f) (%zu missing parts "
            "judged)\n",
            o.room.c_str(), o.index, p.type.c_str(), p.note.c_str(), p.object_id, was.x(), was.y(),
            o.structural_parts);
        for (const Anomaly& w : o.weak)
          std::printf("    weak part at (%.2f, %.2f, %.2f) sides %.2f %.2f %.2f: %s\n",
                      w.position.x(), w.position.y(), w.position.z(), w.box.sides.x(),
                      w.box.sides.y(), w.box.sides.z(), w.evidence.c_str());
      }
    }
    for (std::size_t k = 0; k < found.size(); ++k) {
      if (used[k]) continue;
      ++false_anomalies;
      std::printf("  false anomaly: %s obs %d %s at (%.2f, %.2f): %s\n", o.room.c_str(), o.index,
                  found[k].type.c_str(), found[k].position.x(), found[k].position.y(),
                  found[k].evidence.c_str());
      if (verbose && found[k].track_id != 0) {
        // Which object the view was, which the track held, and where the track stood before.
        std::uint32_t view_truth = 0;
        for (std::size_t i = 0; i < r.matches.size(); ++i)
          if (r.matches[i].track_id == found[k].track_id) view_truth = o.truth[i];
        std::vector<View> earlier(views.begin(), views.begin() + static_cast<long>(first_view));
        std::map<std::uint32_t, int> held;
        for (const View& v : earlier)
          if (v.track == found[k].track_id) ++held[v.truth];
        std::string holds;
        for (const auto& [id, c] : held)
          holds += " " + std::to_string(id) + "x" + std::to_string(c);
        const Track* bt = before.find(found[k].track_id);
        const std::int64_t own = majority_track(earlier, view_truth);
        const Track* ot = before.find(own);
        std::printf(
            "    view is object %u; track %lld held%s; before: room %s misses %d visits %d; the "
            "object's own track %lld (room %s, misses %d, open %d)\n",
            view_truth, static_cast<long long>(found[k].track_id), holds.c_str(),
            bt ? bt->room.c_str() : "(new)", bt ? bt->misses : -1, bt ? bt->visits : -1,
            static_cast<long long>(own), ot ? ot->room.c_str() : "?", ot ? ot->misses : -1,
            ot ? ot->open : -1);
      }
    }
  }

  // Pairwise same-object precision / recall over views (semi-dynamic objects, and all).
  // OBJECTS_EXCLUDE=id,id (diagnosis only) adds the semi-dynamic figure without those objects'
  // views: how much of the error a given pair of look-alikes makes.
  std::set<std::uint32_t> excluded;
  if (const char* ex = std::getenv("OBJECTS_EXCLUDE"))
    for (const auto& id : split(ex, ','))
      excluded.insert(static_cast<std::uint32_t>(std::stoul(id)));
  for (const char* scope : {"semi_dynamic", "all", "semi_dynamic, excluded ids"}) {
    const bool without = std::strcmp(scope, "semi_dynamic, excluded ids") == 0;
    if (without && excluded.empty()) continue;
    const char* cls = without ? "semi_dynamic" : scope;
    std::size_t tp = 0, fp = 0, fn = 0;
    for (std::size_t i = 0; i < views.size(); ++i) {
      if (std::strcmp(cls, "all") && views[i].cls != cls) continue;
      if (without && excluded.count(views[i].truth)) continue;
      for (std::size_t j = i + 1; j < views.size(); ++j) {
        if (std::strcmp(cls, "all") && views[j].cls != cls) continue;
        if (without && excluded.count(views[j].truth)) continue;
        const bool same_truth = views[i].truth == views[j].truth;
        const bool same_track = views[i].track == views[j].track;
        tp += same_truth && same_track;
        fp += !same_truth && same_track;
        fn += same_truth && !same_track;
      }
    }
    std::printf("reid pairwise (%s views): precision %.4f recall %.4f (tp %zu fp %zu fn %zu)\n",
                scope, tp + fp ? static_cast<double>(tp) / (tp + fp) : 1.0,
                tp + fn ? static_cast<double>(tp) / (tp + fn) : 1.0, tp, fp, fn);
  }
  // Classes of tracks seen >= 5 times against the majority ground-truth class of their views.
  std::map<std::int64_t, std::map<std::string, int>> cls_votes;
  for (const View& v : views) ++cls_votes[v.track][v.cls];
  int judged = 0, right = 0;
  std::map<std::string, std::pair<int, int>> per_class;
  for (const Track& t : tracks.tracks) {
    if (t.sightings() < 5) continue;
    std::string truth;
    int n = 0;
    for (const auto& [c, k] : cls_votes[t.id])
      if (k > n) n = k, truth = c;
    const ClassDecision d = classify_track(t, class_params);
    ++judged;
    const bool ok = truth == track_class_name(d.track_class);
    right += ok;
    per_class[truth].first += ok;
    per_class[truth].second += 1;
    if (!ok || verbose) {
      // What the track holds: ground-truth kinds and ids of its views, and its structure
      // sightings (seen in place, not as a view).
      std::map<std::string, int> kinds;
      for (const View& v : views)
        if (v.track == t.id) ++kinds[v.kind + ":" + std::to_string(v.truth)];
      int structure = 0;
      for (const TrajectoryPoint& tp : t.trajectory) structure += tp.as_structure;
      std::string holds;
      for (const auto& [k, c] : kinds) holds += " " + k + "x" + std::to_string(c);
      if (std::getenv("OBJECTS_STEPS")) {
        holds += "; steps";
        char buf[32];
        for (std::size_t i = 1; i < t.trajectory.size(); ++i) {
          std::snprintf(buf, sizeof buf, " %.2f",
                        (t.trajectory[i].centroid - t.trajectory[i - 1].centroid).head<2>().norm());
          holds += buf;
        }
      }
      std::printf(
          "  class %s: track %lld truth %s got %s rule %d (kind '%s', visits %d sightings %d "
          "structure %d moves %d presence %.2f move rate %.2f) holds%s\n",
          ok ? "ok" : "miss", static_cast<long long>(t.id), truth.c_str(),
          track_class_name(d.track_class), d.rule, t.kind.c_str(), d.visits, d.sightings, structure,
          d.moves, d.presence_rate, d.move_rate, holds.c_str());
    }
  }
  std::set<std::uint32_t> objects;
  for (const View& v : views) objects.insert(v.truth);
  std::printf("classes: %d of %d tracks seen >= 5 times right (%.1f %%)", right, judged,
              judged ? 100.0 * right / judged : 0.0);
  for (const auto& [c, rk] : per_class) std::printf("; %s %d/%d", c.c_str(), rk.first, rk.second);
  std::printf("\ntracks: %zu for %zu views of %zu objects\n", tracks.tracks.size(), views.size(),
              objects.size());
  std::printf("anomalies: planted %d found %d", planted, planted_found);
  for (const auto& [t, n] : planted_by_type)
    std::printf("; %s %d/%d", t.c_str(), found_by_type[t], n);
  std::printf("; false %d in %d observations = %.2f per 20\n", false_anomalies, observations,
              observations ? 20.0 * false_anomalies / observations : 0.0);
  std::printf("configuration %s seconds %.1f\n", label.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

void before_after(const fs::path& root, double leaf, const std::vector<int>& min_points_list) {
  std::vector<fs::path> dirs = list_sweep_dirs(root);
  std::map<std::string, std::vector<fs::path>> scenes;
  for (const auto& d : dirs) scenes[d.parent_path().filename().string()].push_back(d);
  struct Pair {
    std::string name;
    PointCloud before, after;
    GroundTruth gb, ga;
  };
  std::vector<Pair> pairs;
  for (auto& [name, pair] : scenes) {
    if (pair.size() != 2) continue;
    std::sort(pair.begin(), pair.end());
    Pair p;
    p.name = name;
    const Sweep sb = read_sweep_dir(pair[0]), sa = read_sweep_dir(pair[1]);
    p.gb = read_ground_truth(pair[0]);
    p.ga = read_ground_truth(pair[1]);
    p.before = observation_cloud(sb, p.gb, leaf);
    p.after = observation_cloud(sa, p.ga, leaf);
    pairs.push_back(std::move(p));
  }
  for (const int min_points : min_points_list) {
    CoreParams core;
    if (min_points > 0) core.change_report.min_points = min_points;
    int introduced = 0, found = 0, goals = 0, goals_clear = 0, reported = 0, spurious = 0;
    int introduced50 = 0, found50 = 0;  // introduced objects with >= 50 visible points
    std::vector<PickupSample> samples;
    for (const Pair& pr : pairs) {
      const PointCloud& before = pr.before;
      const PointCloud& after = pr.after;
      ChangeReportInput in;
      in.before = &before;
      in.after = &after;
      in.robot_xy = after.sensor_origin.head<2>().cast<double>();
      const ChangeReport r = change_report(in, core.change_report);
      if (!r.ok) {
        std::fprintf(stderr, "%s: %s\n", pr.name.c_str(), r.failure.c_str());
        continue;
      }
      // Introduced: present after, absent before (or moved), with enough points to be seen.
      std::map<std::uint32_t, int> visible;
      for (std::uint32_t l : after.label) ++visible[l];
      std::set<std::uint32_t> hit;
      for (const ChangedObject& o : r.objects) {
        ++reported;
        std::map<std::uint32_t, int> votes;
        for (std::size_t i : o.indices) ++votes[after.label[i]];
        std::uint32_t best = 0;
        int n = 0;
        for (auto [id, c] : votes)
          if (c > n) n = c, best = id;
        const GtObject* g = pr.ga.find(best);
        if (std::getenv("OBJECTS_VERBOSE"))
          std::printf("  reported %s %u (%s) %zu points at (%.2f, %.2f)%s\n",
                      g ? g->kind.c_str() : "?", best, g ? metaroom::to_string(g->cls) : "?",
                      o.points, o.centroid.x(), o.centroid.y(), o.goal.found ? "" : " no goal");
        if (g && g->cls != metaroom::ObjectClass::Structure) {
          hit.insert(best);
          samples.push_back({o.features, g->pickable});
        } else {
          ++spurious;
        }
        if (o.goal.found) {
          ++goals;
          bool clear = true;
          for (const PointCloud* c : {&before, &after}) {
            for (const auto& p : c->xyz) {
              if (p.z() <= core.change_report.obstacle_min_height ||
                  p.z() >= core.change_report.obstacle_max_height)
                continue;
              if ((p.head<2>().cast<double>() - o.goal.position).norm() <=
                  core.change_report.robot_radius) {
                clear = false;
                break;
              }
            }
          }
          goals_clear += clear;
        }
      }
      for (const GtObject& g : pr.ga.objects) {
        if (!g.present || g.cls == metaroom::ObjectClass::Structure ||
            g.cls == metaroom::ObjectClass::Outside)
          continue;
        const GtObject* b = pr.gb.find(g.id);
        const bool is_new =
            !b || !b->present ||
            (b->T_map_object.translation() - g.T_map_object.translation()).norm() > 0.05;
        if (!is_new) continue;
        if (visible[g.id] >= 50) {
          ++introduced50;
          found50 += hit.count(g.id) > 0;
        }
        if (visible[g.id] < core.change_report.min_points) continue;
        ++introduced;
        found += hit.count(g.id) > 0;
        if (!hit.count(g.id))
          std::printf("  missed %s %s %u (%d points)\n", pr.name.c_str(), g.kind.c_str(), g.id,
                      visible[g.id]);
      }
    }
    std::printf("== min_points %d\n", core.change_report.min_points);
    std::printf(
        "change report: %d of %d introduced objects (with >= %d visible points) found "
        "(%.1f %%), %d reported, %d of them not an object\n",
        found, introduced, core.change_report.min_points,
        introduced ? 100.0 * found / introduced : 0.0, reported, spurious);
    std::printf(
        "change report: %d of %d introduced objects with >= 50 visible points found (%.1f %%)\n",
        found50, introduced50, introduced50 ? 100.0 * found50 / introduced50 : 0.0);
    std::printf(
        "navigation goals: %d found for %d objects, %d collision-free vs the before and after "
        "clouds\n",
        goals, reported, goals_clear);
    const PickupTrainResult t = train_pickup(samples, core.pickup, true, 1);
    if (t.ok) {
      std::printf(
          "pick-up: %zu samples (%zu pick up), training accuracy %.3f, LOOCV accuracy %.3f\n",
          samples.size(), t.model.positives, t.training_accuracy, t.model.loocv_accuracy);
    } else {
      std::printf("pick-up: %s\n", t.failure.c_str());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  fs::path office, ba;
  ReidParams reid;
  AnomalyParams anomaly;
  ObjectClassParams object_class;
  std::vector<std::string> configs;
  double leaf = 0.02;
  std::vector<int> min_points;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--office-week") {
      office = argv[i + 1];
    } else if (a == "--before-after") {
      ba = argv[i + 1];
    } else if (a == "--vfh") {
      reid.weight_vfh = std::stod(argv[i + 1]);
    } else if (a == "--colour") {
      reid.weight_colour = std::stod(argv[i + 1]);
    } else if (a == "--reid") {
      configs.push_back(argv[i + 1]);
    } else if (a == "--anomaly") {
      for (const auto& kv : split(argv[i + 1], ','))
        if (!set_param(reid, anomaly, object_class, kv)) {
          std::fprintf(stderr, "unknown parameter %s\n", kv.c_str());
          return 2;
        }
    } else if (a == "--min-points") {
      for (const auto& s : split(argv[i + 1], ',')) min_points.push_back(std::stoi(s));
    } else if (a == "--voxel") {
      leaf = std::stod(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (office.empty() && ba.empty()) {
    std::fprintf(
        stderr,
        "usage: objects_accuracy [--office-week DIR] [--before-after DIR] [--reid k=v,...] "
        "[--anomaly k=v,...] [--vfh W] [--colour W] [--voxel M] [--min-points N,...]\n");
    return 2;
  }
  if (configs.empty()) configs.push_back("");
  if (min_points.empty()) min_points.push_back(0);
  try {
    if (!office.empty()) {
      auto data = load_office_week(office, leaf, anomaly);
      for (const std::string& c : configs) {
        ReidParams p = reid;
        AnomalyParams ap = anomaly;
        ObjectClassParams op = object_class;
        g_dynamic_by_kind = true;
        g_object_boxes = true;
        for (const auto& kv : split(c, ','))
          if (!set_param(p, ap, op, kv)) {
            std::fprintf(stderr, "unknown parameter %s\n", kv.c_str());
            return 2;
          }
        evaluate_office_week(data, c.empty() ? "defaults" : c, p, ap, op);
      }
    }
    if (!ba.empty()) before_after(ba, leaf, min_points);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
