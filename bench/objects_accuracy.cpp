// Accuracy of the objects stage (issue 7) on the simulator's scenarios. A plain harness:
//   objects_accuracy --office-week DIR [--before-after DIR] [--vfh W] [--colour W]
// office-week: re-identification pairwise precision/recall vs ground-truth ids, class accuracy
//   of tracks seen >= 5 times, anomalies found / false per 20 observations.
// before-after: change-report recall of introduced objects, collision-free goals, pick-up LOOCV.
//
// Segmentation is the ORACLE here: an observation's "dynamic clusters" are its points grouped by
// the simulator's ground-truth label (semi-dynamic and dynamic objects; static ones during a
// room's first 3 observations, afterwards they count as absorbed into the meta-room), and the
// meta-room for anomaly (a) is the previous observation's structure + static points, and clouds
// are assembled with the true camera poses (perfect registration). This
// measures the objects stage alone; the meta-room pipeline's own cluster quality is issue 4's.

#include "core/anomaly.hpp"
#include "core/change_report.hpp"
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
#include <map>
#include <set>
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
};

const char* cls_name(metaroom::ObjectClass c) { return metaroom::to_string(c); }

void office_week(const fs::path& root, const ReidParams& reid_params, double leaf) {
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
  TrackSet tracks;
  std::vector<View> views;
  std::map<std::string, PointCloud> last_static;  // room -> previous structure + static points
  std::map<std::string, int> room_obs;
  int planted = 0, planted_found = 0, false_anomalies = 0, observations = 0;
  std::map<std::string, int> found_by_type, planted_by_type;
  for (const Item& item : items) {
    const Sweep sweep = read_sweep_dir(item.dir);
    const GroundTruth gt = read_ground_truth(item.dir);
    const PointCloud obs = observation_cloud(sweep, gt, leaf);
    const int index = room_obs[sweep.room]++;
    ++observations;
    std::map<std::uint32_t, std::vector<std::size_t>> by_label;
    PointCloud statics;
    statics.sensor_origin = obs.sensor_origin;
    for (std::size_t i = 0; i < obs.size(); ++i) {
      const GtObject* o = gt.find(obs.label[i]);
      if (!o) continue;
      if (o->cls == metaroom::ObjectClass::Structure || o->cls == metaroom::ObjectClass::Static)
        statics.push_from(obs, i);
      if (o->cls == metaroom::ObjectClass::SemiDynamic ||
          o->cls == metaroom::ObjectClass::Dynamic ||
          (o->cls == metaroom::ObjectClass::Static && index < 3))
        by_label[obs.label[i]].push_back(i);
    }
    ReidInput in;
    in.room = sweep.room;
    in.stamp_ns = sweep.start_ns;
    in.floor_z = 0.0;
    in.observation = &obs;
    std::vector<std::uint32_t> truth;
    for (const auto& [label, idx] : by_label) {
      if (idx.size() < 50) continue;  // DynamicClusterParams::min_points
      const GtObject* o = gt.find(label);
      in.views.push_back({select(obs, idx), o->detector_class});
      truth.push_back(label);
    }
    const ReidResult r = reidentify(tracks, in, reid_params);
    if (!r.ok) {
      std::fprintf(stderr, "%s: %s\n", item.dir.c_str(), r.failure.c_str());
      continue;
    }
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const GtObject* o = gt.find(truth[i]);
      views.push_back({r.matches[i].track_id, truth[i], cls_name(o->cls), o->moved});
    }

    // Anomalies found at this observation.
    std::vector<Anomaly> found = location_anomalies(tracks, r, sweep.room, core.anomaly);
    if (last_static.count(sweep.room)) {
      RemovedStructureInput rin{&last_static[sweep.room], index, &obs, sweep.room};
      const auto rr = detect_removed_structure(rin, core.anomaly);
      if (rr.ok) found.insert(found.end(), rr.anomalies.begin(), rr.anomalies.end());
    }
    last_static[sweep.room] = voxel_downsample(statics, leaf);
    std::vector<char> used(found.size(), 0);
    for (const GtAnomaly& p : gt.anomalies) {
      ++planted;
      ++planted_by_type[p.type];
      const bool structural = p.type != "out_of_place";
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
        break;
      }
    }
    for (std::size_t k = 0; k < found.size(); ++k) {
      if (used[k]) continue;
      ++false_anomalies;
      std::printf("  false anomaly: %s obs %d %s at (%.2f, %.2f): %s\n", sweep.room.c_str(), index,
                  found[k].type.c_str(), found[k].position.x(), found[k].position.y(),
                  found[k].evidence.c_str());
    }
  }

  // Pairwise same-object precision / recall over views (semi-dynamic objects, and all).
  for (const char* scope : {"semi_dynamic", "all"}) {
    std::size_t tp = 0, fp = 0, fn = 0;
    for (std::size_t i = 0; i < views.size(); ++i) {
      if (std::strcmp(scope, "all") && views[i].cls != scope) continue;
      for (std::size_t j = i + 1; j < views.size(); ++j) {
        if (std::strcmp(scope, "all") && views[j].cls != scope) continue;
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
    const ClassDecision d = classify_track(t, core.object_class);
    ++judged;
    const bool ok = truth == track_class_name(d.track_class);
    right += ok;
    per_class[truth].first += ok;
    per_class[truth].second += 1;
    if (!ok)
      std::printf("  class miss: track %lld truth %s got %s (visits %d sightings %d moves %d)\n",
                  static_cast<long long>(t.id), truth.c_str(), track_class_name(d.track_class),
                  d.visits, d.sightings, d.moves);
  }
  std::printf("classes: %d of %d tracks seen >= 5 times right (%.1f %%)", right, judged,
              judged ? 100.0 * right / judged : 0.0);
  for (const auto& [c, rk] : per_class) std::printf("; %s %d/%d", c.c_str(), rk.first, rk.second);
  std::printf("\ntracks: %zu for %zu views\n", tracks.tracks.size(), views.size());
  std::printf("anomalies: planted %d found %d", planted, planted_found);
  for (const auto& [t, n] : planted_by_type)
    std::printf("; %s %d/%d", t.c_str(), found_by_type[t], n);
  std::printf("; false %d in %d observations = %.2f per 20\n", false_anomalies, observations,
              observations ? 20.0 * false_anomalies / observations : 0.0);
  std::printf("office-week seconds %.1f\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

void before_after(const fs::path& root, double leaf, int min_points) {
  CoreParams core;
  if (min_points > 0) core.change_report.min_points = min_points;
  std::vector<fs::path> dirs = list_sweep_dirs(root);
  std::map<std::string, std::vector<fs::path>> scenes;
  for (const auto& d : dirs) scenes[d.parent_path().filename().string()].push_back(d);
  int introduced = 0, found = 0, goals = 0, goals_clear = 0, reported = 0;
  std::vector<PickupSample> samples;
  for (auto& [name, pair] : scenes) {
    if (pair.size() != 2) continue;
    std::sort(pair.begin(), pair.end());
    const Sweep sb = read_sweep_dir(pair[0]), sa = read_sweep_dir(pair[1]);
    const GroundTruth gb = read_ground_truth(pair[0]), ga = read_ground_truth(pair[1]);
    const PointCloud before = observation_cloud(sb, gb, leaf);
    const PointCloud after = observation_cloud(sa, ga, leaf);
    ChangeReportInput in;
    in.before = &before;
    in.after = &after;
    in.robot_xy = after.sensor_origin.head<2>().cast<double>();
    const ChangeReport r = change_report(in, core.change_report);
    if (!r.ok) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), r.failure.c_str());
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
      const GtObject* g = ga.find(best);
      if (std::getenv("OBJECTS_VERBOSE"))
        std::printf("  reported %s %u (%s) %zu points at (%.2f, %.2f)\n", g ? g->kind.c_str() : "?",
                    best, g ? metaroom::to_string(g->cls) : "?", o.points, o.centroid.x(),
                    o.centroid.y());
      if (g && g->cls != metaroom::ObjectClass::Structure) {
        hit.insert(best);
        samples.push_back({o.features, g->pickable});
      }
      if (o.goal.found) {
        ++goals;
        bool clear = true;
        for (const auto& p : before.xyz) {
          if (p.z() <= core.change_report.obstacle_min_height ||
              p.z() >= core.change_report.obstacle_max_height)
            continue;
          if ((p.head<2>().cast<double>() - o.goal.position).norm() <=
              core.change_report.robot_radius) {
            clear = false;
            break;
          }
        }
        goals_clear += clear;
      }
    }
    for (const GtObject& g : ga.objects) {
      if (!g.present || g.cls == metaroom::ObjectClass::Structure ||
          g.cls == metaroom::ObjectClass::Outside)
        continue;
      const GtObject* b = gb.find(g.id);
      const bool is_new =
          !b || !b->present ||
          (b->T_map_object.translation() - g.T_map_object.translation()).norm() > 0.05;
      if (!is_new || visible[g.id] < core.change_report.min_points) continue;
      ++introduced;
      found += hit.count(g.id) > 0;
      if (!hit.count(g.id))
        std::printf("  missed %s %u (%d points)\n", g.kind.c_str(), g.id, visible[g.id]);
    }
  }
  std::printf(
      "change report: %d of %d introduced objects (with >= %d visible points) found "
      "(%.1f %%), %d reported\n",
      found, introduced, core.change_report.min_points,
      introduced ? 100.0 * found / introduced : 0.0, reported);
  std::printf("navigation goals: %d found for %d objects, %d collision-free vs the before cloud\n",
              goals, reported, goals_clear);
  const PickupTrainResult t = train_pickup(samples, core.pickup, true, 1);
  if (t.ok) {
    std::printf("pick-up: %zu samples (%zu pick up), training accuracy %.3f, LOOCV accuracy %.3f\n",
                samples.size(), t.model.positives, t.training_accuracy, t.model.loocv_accuracy);
  } else {
    std::printf("pick-up: %s\n", t.failure.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  fs::path office, ba;
  ReidParams reid;
  double leaf = 0.02;
  int min_points = 0;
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
    } else if (a == "--min-points") {
      min_points = std::stoi(argv[i + 1]);
    } else if (a == "--voxel") {
      leaf = std::stod(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (office.empty() && ba.empty()) {
    std::fprintf(stderr,
                 "usage: objects_accuracy [--office-week DIR] [--before-after DIR] [--vfh W] "
                 "[--colour W] [--voxel M] [--min-points N]\n");
    return 2;
  }
  try {
    if (!office.empty()) office_week(office, reid, leaf);
    if (!ba.empty()) before_after(ba, leaf, min_points);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
