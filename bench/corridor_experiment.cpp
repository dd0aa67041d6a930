// The semi-dynamic paper's Table I (seeds/001, section III) on the simulator's `corridor`
// scenario: robot pose error per frame for (a) ICP only, (b) person removal only, (c) the
// semi-dynamic method, over many seeds; and what each does to the map (points of people and
// carried boxes left in it, static points wrongly dropped). Plain harness: prints a table.
//
//   corridor_experiment [--scenario corridor|corridor-rich] [--seeds N] [--first-seed S]
//                       [--resolution WxH] [--method icp_planar|icp_plane|icp]
//                       [--local-map N] [--max-fitness F] [--max-correction M] [--coarse D]
//                       [--fine D]
//                       [--min-constraint C] [--gating 0|1] [--free-space 0|1]
//                       [--carried-rule lambda|lambda_motion] [--fs-margin M]
//                       [--fs-quadratic Q] [--fs-window W] [--fs-no-return R] [--predict 0|1]
//                       [--predict-margin M] [--predict-carrier 0|1] [--predict-whole 0|1]
//                       [--object-weight W]
//                       [--confirm off|returned|viewable|all] [--confirm-window W] [--verbose]
//                       [--odo-sigma M] [--odo-sigma-rot R] [--skip-edges N] [--explain]
//                       [--semi-only] [--work DIR]
//
// --semi-only runs (c) and the odometry only (the other rows print 0): quicker map iterations.
//
// A fifth row, "oracle", registers with every pixel of a person or carried box removed by the
// ground-truth labels (selection "all" on the masked frames): the error no selection rule can
// beat with this ICP, i.e. what of (a)'s and (b)'s error is drift rather than moving objects.
//
// Each seed's sequence is generated with sim::generate (deterministic), read back through the
// sweep directory reader (as the daemon's batch mode would), and registered in all three modes
// with the same parameters; the frames' odometry and the camera extrinsic give the prior.

#include "core/semi_dynamic.hpp"
#include "core/sequential_registration.hpp"
#include "sim/scenarios.hpp"
#include "sim/sweep_dir.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace {

using namespace metaroom;
namespace fs = std::filesystem;

struct Args {
  std::string scenario =
      "corridor";  // the paper's low-feature corridor; corridor-rich: sessions 1-5
  int seeds = 20;
  std::uint64_t first_seed = 1;
  int width = 640;
  int height = 480;
  std::string method = metaroom::SequentialRegistrationParams{}.method;  // the pipeline's default
  int local_map = 1;
  double max_fitness = -1.0;       // < 0: the default of SequentialRegistrationParams
  double max_correction = -1.0;    // < 0: the default (max_correction_translation)
  double fine = -1.0;              // < 0: the default (fine_correspondence)
  double coarse = -1.0;            // < 0: the default (max_correspondence)
  double min_constraint = -1.0;    // < 0: the default (min_constraint)
  int gating = -1;                 // < 0: the default (overlap_gating); 0 off, 1 on
  int free_space = -1;             // < 0: the default (free_space_filter); 0 off, 1 on
  std::string carried_rule;        // empty: the default (SemiDynamicParams::carried_rule)
  double fs_margin = -1.0;         // < 0: the default (free_space_margin)
  double fs_quadratic = -1.0;      // < 0: the default (free_space_margin_quadratic)
  int fs_window = -1;              // < 0: the default (free_space_window)
  double fs_no_return = -1.0;      // < 0: the default (free_space_no_return_range)
  int predict = -1;                // < 0: the default (predict_missed)
  double predict_margin = -1.0;    // < 0: the default (predict_margin)
  int predict_carrier = -1;        // < 0: the default (predict_from_carrier)
  int predict_whole = -1;          // < 0: the default (predict_whole_clusters)
  double object_weight = -1.0;     // < 0: the default (object_weight)
  std::string confirmation;        // empty: the default (map_confirmation)
  int confirm_window = -1;         // < 0: the default (confirmation_window)
  double odo_sigma = -1.0;         // < 0: the default (odometry_sigma_translation)
  double odo_sigma_rot = -1.0;     // < 0: the default (odometry_sigma_rotation)
  int skip_edges = -1;             // < 0: the default (skip_edges)
  double mm_sigma = -1.0;          // < 0: the default (motion_model_sigma_translation)
  double mm_sigma_rot = -1.0;      // < 0: the default (motion_model_sigma_rotation)
  double mm_odo_sigma = -1.0;      // < 0: the default (motion_model_odometry_sigma_translation)
  double mm_odo_sigma_rot = -1.0;  // < 0: the default (motion_model_odometry_sigma_rotation)
  double step_sigma = -1.0;        // < 0: the simulator's default (corridor_step_sigma)
  bool verbose = false;            // every frame's result on stderr
  bool explain = false;            // why (c)'s moving map points stay, by category, on stdout
  bool semi_only = false;          // only (c) (and odometry): quicker map iterations
  fs::path work = fs::temp_directory_path() / "metaroom_corridor_experiment";
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "corridor_experiment: " << why
            << "\nusage: corridor_experiment [--scenario corridor|corridor-rich] [--seeds N] "
               "[--first-seed S] [--resolution WxH] "
               "[--method icp_planar|icp_plane|icp] [--local-map N] [--max-fitness F] "
               "[--max-correction M] "
               "[--coarse D] [--fine D] [--min-constraint C] [--gating 0|1] [--free-space 0|1] "
               "[--carried-rule lambda|lambda_motion] [--fs-margin M] [--fs-quadratic Q] "
               "[--fs-window W] [--fs-no-return R] [--predict 0|1] [--predict-margin M] "
               "[--predict-carrier 0|1] [--predict-whole 0|1] "
               "[--object-weight W] [--confirm off|returned|viewable|all] [--confirm-window W] "
               "[--verbose] [--explain] [--semi-only] [--odo-sigma M] [--odo-sigma-rot R] "
               "[--skip-edges N] [--motion-sigma M] [--motion-sigma-rot R] [--motion-odo-sigma M] "
               "[--motion-odo-sigma-rot R] [--step-sigma M] [--work DIR]\n";
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string key = argv[i];
    if (key == "--verbose") {
      a.verbose = true;
      continue;
    }
    if (key == "--explain") {
      a.explain = true;
      continue;
    }
    if (key == "--semi-only") {
      a.semi_only = true;
      continue;
    }
    if (i + 1 >= argc) usage("missing value for " + key);
    const std::string value = argv[++i];
    try {
      if (key == "--scenario") {
        a.scenario = value;
      } else if (key == "--seeds") {
        a.seeds = std::stoi(value);
      } else if (key == "--first-seed") {
        a.first_seed = std::stoull(value);
      } else if (key == "--resolution") {
        const auto x = value.find('x');
        if (x == std::string::npos) usage("resolution is WxH");
        a.width = std::stoi(value.substr(0, x));
        a.height = std::stoi(value.substr(x + 1));
      } else if (key == "--method") {
        a.method = value;
      } else if (key == "--local-map") {
        a.local_map = std::stoi(value);
      } else if (key == "--max-fitness") {
        a.max_fitness = std::stod(value);
      } else if (key == "--max-correction") {
        a.max_correction = std::stod(value);
      } else if (key == "--coarse") {
        a.coarse = std::stod(value);
      } else if (key == "--fine") {
        a.fine = std::stod(value);
      } else if (key == "--min-constraint") {
        a.min_constraint = std::stod(value);
      } else if (key == "--gating") {
        a.gating = std::stoi(value);
      } else if (key == "--free-space") {
        a.free_space = std::stoi(value);
      } else if (key == "--fs-margin") {
        a.fs_margin = std::stod(value);
      } else if (key == "--fs-quadratic") {
        a.fs_quadratic = std::stod(value);
      } else if (key == "--fs-no-return") {
        a.fs_no_return = std::stod(value);
      } else if (key == "--fs-window") {
        a.fs_window = std::stoi(value);
      } else if (key == "--predict") {
        a.predict = std::stoi(value);
      } else if (key == "--predict-margin") {
        a.predict_margin = std::stod(value);
      } else if (key == "--predict-carrier") {
        a.predict_carrier = std::stoi(value);
      } else if (key == "--predict-whole") {
        a.predict_whole = std::stoi(value);
      } else if (key == "--confirm-window") {
        a.confirm_window = std::stoi(value);
      } else if (key == "--confirm") {
        a.confirmation = value;
      } else if (key == "--object-weight") {
        a.object_weight = std::stod(value);
      } else if (key == "--odo-sigma") {
        a.odo_sigma = std::stod(value);
      } else if (key == "--motion-sigma") {
        a.mm_sigma = std::stod(value);
      } else if (key == "--motion-sigma-rot") {
        a.mm_sigma_rot = std::stod(value);
      } else if (key == "--motion-odo-sigma") {
        a.mm_odo_sigma = std::stod(value);
      } else if (key == "--motion-odo-sigma-rot") {
        a.mm_odo_sigma_rot = std::stod(value);
      } else if (key == "--step-sigma") {
        a.step_sigma = std::stod(value);
      } else if (key == "--skip-edges") {
        a.skip_edges = std::stoi(value);
      } else if (key == "--odo-sigma-rot") {
        a.odo_sigma_rot = std::stod(value);
      } else if (key == "--carried-rule") {
        a.carried_rule = value;
      } else if (key == "--work") {
        a.work = value;
      } else {
        usage("unknown option " + key);
      }
    } catch (const std::logic_error&) {
      usage("bad value for " + key + ": " + value);
    }
  }
  if (a.seeds < 1 || a.width < 16 || a.height < 16 || a.local_map < 1) usage("bad values");
  if (a.scenario != "corridor" && a.scenario != "corridor-rich")
    usage("unknown scenario " + a.scenario);
  return a;
}

struct Stats {
  std::vector<std::vector<double>> error;  // [frame][seed]
  std::size_t fallbacks = 0;
  std::size_t frames = 0;
  std::size_t moving_in_map = 0;  // full-resolution map points of people / carried boxes
  std::size_t moving_in_map_voxels = 0;
  std::size_t moving_seen = 0;     // full-resolution points of people / carried boxes
  std::size_t static_seen = 0;     // full-resolution structure / static points
  std::size_t static_dropped = 0;  // of those, not given to the map
  std::size_t semi_in_map = 0;     // resting semi-dynamic boxes in the map
  std::size_t seen_through = 0;    // map points the free-space evidence dropped
  std::vector<std::size_t> moving_in_map_at = std::vector<std::size_t>(6, 0);      // by frame
  std::vector<std::size_t> static_dropped_at = std::vector<std::size_t>(6, 0);     // by frame
  std::vector<std::size_t> predicted_objects_at = std::vector<std::size_t>(6, 0);  // by frame
  std::vector<std::size_t> predicted_points_at = std::vector<std::size_t>(6, 0);
  // Moving points left in the map by object, and of those, in frames whose detector missed it.
  std::size_t person_in_map = 0, person_in_map_undetected = 0;
  std::size_t carried_in_map = 0, carried_in_map_undetected = 0;
  std::size_t person_seen = 0, carried_seen = 0;
  std::vector<std::size_t> fallbacks_at = std::vector<std::size_t>(6, 0);
  double seconds = 0.0;
};

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}
double stddev(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0.0 : std::sqrt(s / static_cast<double>(v.size() - 1));
}
double max_of(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, x);
  return m;
}

// --explain: every moving pixel of frame k left in (c)'s map, by why: whether this frame
// detected its object and the pixel lies in that box, the pixel's role in the selection, its
// height in the map (truth), where it lies in the image, and what the other frames say of it
// (as the multi-view confirmation judges: frames that could view it, and whether one confirmed
// it, with the label of the confirming return).
void explain_left(const std::vector<Frame>& frames, const std::vector<Eigen::Isometry3d>& est,
                  const GroundTruth& gt, std::size_t k, const FrameSelection& sel,
                  const std::vector<bool>& in_map, const std::set<std::uint32_t>& moving,
                  const SequentialRegistrationParams& p, std::size_t predicted_objects,
                  std::map<std::string, std::size_t>* why) {
  const Frame& f = frames[k];
  const auto& ids = gt.frames[k].detection_ids;
  std::vector<float> reach(frames.size(), 0.0f);
  for (std::size_t j = 0; j < frames.size(); ++j) {
    for (const Eigen::Vector3f& q : frames[j].cloud_camera.xyz) {
      if (std::isfinite(q.z())) reach[j] = std::max(reach[j], q.z());
    }
  }
  const int r = std::max(0, p.confirmation_window);
  for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
    if (!in_map[i] || !moving.count(f.cloud_camera.label[i])) continue;
    const std::uint32_t label = f.cloud_camera.label[i];
    const int u0 = static_cast<int>(i % static_cast<std::size_t>(f.width));
    const int v0 = static_cast<int>(i / static_cast<std::size_t>(f.width));
    // Which frames' detectors found the object, and whether this frame predicted any.
    std::string detected_in;
    for (std::size_t j = 0; j < gt.frames.size(); ++j) {
      const auto& idj = gt.frames[j].detection_ids;
      if (std::find(idj.begin(), idj.end(), label) != idj.end()) detected_in += std::to_string(j);
    }
    std::string in_box = "undetected (detected in frames " +
                         (detected_in.empty() ? std::string("none") : detected_in) + "; " +
                         std::to_string(predicted_objects) + " predicted here)";
    for (std::size_t d = 0; d < ids.size() && d < f.detections.size(); ++d) {
      if (ids[d] != label) continue;
      const Detection& b = f.detections[d];
      in_box = (u0 >= b.x_min && u0 <= b.x_max && v0 >= b.y_min && v0 <= b.y_max)
                   ? "in its box"
                   : "outside its box";
      in_box += " [" + std::to_string(b.x_min) + "," + std::to_string(b.y_min) + "-" +
                std::to_string(b.x_max) + "," + std::to_string(b.y_max) + "] px u/20 " +
                std::to_string(u0 / 20) + " v/20 " + std::to_string(v0 / 20);
      for (const FrameObject& o : sel.objects) {
        if (o.detection != d) continue;
        in_box += o.points.found ? " (found " + std::to_string(o.points.indices.size()) + " px" +
                                       (o.treated_dynamic ? ", dynamic" : "") + ")"
                                 : " (not found: " + o.points.note + ")";
      }
    }
    const char* roles[] = {"background", "static_object", "semi_dynamic", "carried", "dynamic"};
    const std::string role = i < sel.roles.size() ? roles[static_cast<int>(sel.roles[i])] : "?";
    const Eigen::Vector3d pm = gt.frames[k].T_map_camera * f.cloud_camera.xyz[i].cast<double>();
    const double z = pm.z();
    const char* height = z < 0.03  ? "z<0.03"
                         : z < 0.1 ? "z 0.03-0.1"
                         : z < 0.5 ? "z 0.1-0.5"
                         : z < 1.0 ? "z 0.5-1.0"
                         : z < 1.5 ? "z 1.0-1.5"
                                   : "z>=1.5";
    const char* where = v0 >= f.height - 5              ? "bottom rows"
                        : v0 < 5                        ? "top rows"
                        : (u0 < 5 || u0 >= f.width - 5) ? "side cols"
                                                        : "inside";
    // The confirmation's judges.
    std::string judges;
    std::string confirmer;
    const Eigen::Vector3d pc = f.cloud_camera.xyz[i].cast<double>();
    for (std::size_t j = 0; j < frames.size(); ++j) {
      if (j == k) continue;
      const Frame& fj = frames[j];
      const Eigen::Vector3d q = est[j].inverse() * est[k] * pc;
      if (!(q.z() > 0.1)) continue;
      if (q.z() > reach[j]) continue;
      const int u =
          static_cast<int>(std::lround(fj.intrinsics.fx * q.x() / q.z() + fj.intrinsics.cx));
      const int v =
          static_cast<int>(std::lround(fj.intrinsics.fy * q.y() / q.z() + fj.intrinsics.cy));
      if (u < 0 || v < 0 || u >= fj.width || v >= fj.height) continue;
      judges += std::to_string(j);
      const double margin = p.free_space_margin + p.free_space_margin_quadratic * q.z() * q.z();
      for (int dv = -r; dv <= r && confirmer.empty(); ++dv) {
        for (int du = -r; du <= r && confirmer.empty(); ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= fj.width || vv >= fj.height) continue;
          const std::size_t n = static_cast<std::size_t>(vv) * static_cast<std::size_t>(fj.width) +
                                static_cast<std::size_t>(uu);
          const float zz = fj.cloud_camera.xyz[n].z();
          if (std::isfinite(zz) && std::abs(static_cast<double>(zz) - q.z()) <= margin) {
            const std::uint32_t l = fj.cloud_camera.label[n];
            confirmer = "confirmed by frame " + std::to_string(j) +
                        (l == label        ? " (same object)"
                         : moving.count(l) ? " (other mover)"
                                           : " (static)");
          }
        }
      }
    }
    const std::string key = "seed " + std::to_string(gt.seed) + " frame " + std::to_string(k) +
                            " | " +
                            (gt.find(label) && gt.find(label)->carried ? "carried" : "person") +
                            " | " + in_box + " | " + role + " | " + height + " | " + where + " | " +
                            (judges.empty() ? "no judge" : "judges " + judges) +
                            (confirmer.empty() ? "" : " | " + confirmer);
    ++(*why)[key];
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  const char* names[] = {"ICP only", "person removal", "semi-dynamic", "odometry only", "oracle"};
  const char* selections[] = {"all", "remove_dynamic", "semi_dynamic", "", "all"};
  std::vector<Stats> stats(5);
  std::map<std::string, std::size_t> why;  // --explain tallies
  constexpr std::size_t kFrames = 6;
  for (auto& s : stats) s.error.assign(kFrames, {});

  const SemanticClasses classes = SemanticClasses::defaults();
  const DetectionPointsParams points_params;
  SemiDynamicParams semi_params;
  if (!args.carried_rule.empty()) semi_params.carried_rule = args.carried_rule;
  if (args.predict >= 0) semi_params.predict_missed = args.predict != 0;
  if (args.predict_margin >= 0.0) semi_params.predict_margin = args.predict_margin;
  if (args.predict_carrier >= 0) semi_params.predict_from_carrier = args.predict_carrier != 0;
  if (args.predict_whole >= 0) semi_params.predict_whole_clusters = args.predict_whole != 0;

  for (int run = 0; run < args.seeds; ++run) {
    const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(run);
    sim::GenerateOptions opt;
    opt.scenario = args.scenario;
    opt.seed = seed;
    opt.out = args.work / ("seed_" + std::to_string(seed));
    opt.sensor.width = args.width;
    opt.sensor.height = args.height;
    if (args.step_sigma >= 0.0) opt.corridor_step_sigma = args.step_sigma;
    fs::remove_all(opt.out);
    sim::generate(opt);
    const std::vector<fs::path> dirs = list_sweep_dirs(opt.out);
    if (dirs.size() != 1) {
      std::cerr << "expected one corridor sequence in " << opt.out << "\n";
      return 1;
    }
    const Sweep sweep = read_sweep_dir(dirs[0]);
    const GroundTruth gt = read_ground_truth(dirs[0]);
    if (sweep.frames.size() != kFrames || gt.frames.size() != kFrames) {
      std::cerr << "expected " << kFrames << " frames in " << dirs[0] << "\n";
      return 1;
    }
    std::set<std::uint32_t> moving, fixed, resting_semi;
    std::uint32_t carried_id = 0;
    for (const GtObject& o : gt.objects) {
      if (o.cls == ObjectClass::Dynamic || o.carried) {
        moving.insert(o.id);
        if (o.carried) carried_id = o.id;
      } else if (o.cls == ObjectClass::Structure || o.cls == ObjectClass::Static) {
        fixed.insert(o.id);
      } else if (o.cls == ObjectClass::SemiDynamic) {
        resting_semi.insert(o.id);
      }
    }
    SequenceInput input;
    input.frames = sweep.frames;
    input.T_base_camera = gt.frames[0].T_map_base.inverse() * gt.frames[0].T_map_camera;
    const Eigen::Isometry3d T_camera_base = input.T_base_camera->inverse();
    // The oracle's input: every pixel of a person or the carried box removed by its label.
    SequenceInput oracle = input;
    for (Frame& f : oracle.frames) {
      std::vector<std::size_t> keep;
      for (std::size_t i = 0; i < f.cloud_camera.size(); ++i) {
        if (!moving.count(f.cloud_camera.label[i])) keep.push_back(i);
      }
      f = masked_frame(f, keep);
    }

    for (int m = 0; m < 5; ++m) {
      Stats& st = stats[static_cast<std::size_t>(m)];
      std::vector<Eigen::Isometry3d> poses;
      if (args.semi_only && m != 2 && m != 3) {
        for (std::size_t k = 0; k < kFrames; ++k) st.error[k].push_back(0.0);
        continue;
      }
      if (m == 3) {
        poses = odometry_chain(input);
      } else {
        SequentialRegistrationParams p;
        p.selection = selections[m];
        p.method = args.method;
        p.local_map_frames = args.local_map;
        if (args.max_fitness >= 0.0) p.max_fitness = args.max_fitness;
        if (args.max_correction >= 0.0) p.max_correction_translation = args.max_correction;
        if (args.fine >= 0.0) p.fine_correspondence = args.fine;
        if (args.coarse >= 0.0) p.max_correspondence = args.coarse;
        if (args.min_constraint >= 0.0) p.min_constraint = args.min_constraint;
        if (args.gating >= 0) p.overlap_gating = args.gating != 0;
        if (args.free_space >= 0) p.free_space_filter = args.free_space != 0;
        if (args.fs_margin >= 0.0) p.free_space_margin = args.fs_margin;
        if (args.fs_quadratic >= 0.0) p.free_space_margin_quadratic = args.fs_quadratic;
        if (args.fs_window >= 0) p.free_space_window = args.fs_window;
        if (args.fs_no_return >= 0.0) p.free_space_no_return_range = args.fs_no_return;
        if (args.object_weight >= 0.0) p.object_weight = args.object_weight;
        if (!args.confirmation.empty()) p.map_confirmation = args.confirmation;
        if (args.confirm_window >= 0) p.confirmation_window = args.confirm_window;
        if (args.odo_sigma >= 0.0) p.odometry_sigma_translation = args.odo_sigma;
        if (args.odo_sigma_rot >= 0.0) p.odometry_sigma_rotation = args.odo_sigma_rot;
        if (args.skip_edges >= 0) p.skip_edges = args.skip_edges;
        if (args.mm_sigma >= 0.0) p.motion_model_sigma_translation = args.mm_sigma;
        if (args.mm_sigma_rot >= 0.0) p.motion_model_sigma_rotation = args.mm_sigma_rot;
        if (args.mm_odo_sigma >= 0.0) p.motion_model_odometry_sigma_translation = args.mm_odo_sigma;
        if (args.mm_odo_sigma_rot >= 0.0)
          p.motion_model_odometry_sigma_rotation = args.mm_odo_sigma_rot;
        const SequenceResult r =
            register_sequence(m == 4 ? oracle : input, classes, points_params, semi_params, p);
        if (!r.ok) {
          std::cerr << "seed " << seed << " " << names[m] << ": " << r.failure << "\n";
          return 1;
        }
        st.seconds += r.seconds;
        st.fallbacks += r.fallbacks;
        st.frames += kFrames - 1;
        for (std::size_t k = 0; k < r.frames.size(); ++k) {
          const auto& f = r.frames[k];
          poses.push_back(f.T_map_camera);
          st.fallbacks_at[k] += f.fallback;
          if (args.verbose && k > 0) {
            const Eigen::Vector3d e = (f.T_map_camera * T_camera_base).translation() -
                                      gt.frames[k].T_map_base.translation();
            // This step's error along x (the corridor) against the previous frame's, of the
            // estimate and of the odometry prior it started from.
            const auto& fp = r.frames[k - 1];
            const Eigen::Vector3d e_prev = (fp.T_map_camera * T_camera_base).translation() -
                                           gt.frames[k - 1].T_map_base.translation();
            const Eigen::Vector3d e_prior = (f.T_map_camera_prior * T_camera_base).translation() -
                                            gt.frames[k].T_map_base.translation();
            std::fprintf(
                stderr,
                "  seed %llu %-14s frame %zu: error (%+.3f %+.3f %+.3f) %s%s fitness "
                "%.5f correction %.3f m %.2f deg, src %zu (objects %zu) tgt %zu carried %zu "
                "resting %zu info %.1f %.1f %.1f weakest (%+.2f %+.2f %+.2f) kept %d step x "
                "%+.3f prior step x %+.3f\n",
                static_cast<unsigned long long>(seed), names[m], k, e.x(), e.y(), e.z(),
                f.fallback ? "FALLBACK " : "", f.note.c_str(), f.fitness, f.correction_translation,
                f.correction_rotation * 180.0 / M_PI, f.source_points, f.object_points,
                f.target_points, f.carried_objects, f.resting_by_motion, f.information[0],
                f.information[1], f.information[2], f.weakest_direction[0], f.weakest_direction[1],
                f.weakest_direction[2], f.kept_directions, e.x() - e_prev.x(),
                e_prior.x() - e_prev.x());
            // Skip edges: what each holds along this frame's weakest direction, and what the
            // pose graph moved the frame by (its x error before: the frame-to-frame estimate's).
            for (const auto& se : f.skip_edges) {
              std::fprintf(stderr,
                           "    seed %llu %-14s frame %zu skip from %zu: %s%s fitness %.5f "
                           "correction %.3f m info %.1f %.1f %.1f along weakest %.2f\n",
                           static_cast<unsigned long long>(seed), names[m], k, se.from,
                           se.fallback ? "FALLBACK " : "", se.note.c_str(), se.fitness,
                           se.correction_translation, se.information[0], se.information[1],
                           se.information[2], se.information_along_weakest);
            }
            if (!f.skip_edges.empty()) {
              const Eigen::Vector3d e_seq =
                  (f.T_map_camera_sequential * T_camera_base).translation() -
                  gt.frames[k].T_map_base.translation();
              std::fprintf(stderr,
                           "    seed %llu %-14s frame %zu graph moved %.4f m, x error %+.4f -> "
                           "%+.4f\n",
                           static_cast<unsigned long long>(seed), names[m], k,
                           f.graph_correction_translation, e_seq.x(), e.x());
            }
          }
          if (f.fallback && f.registered) {
            std::fprintf(stderr, "  seed %llu %s: fallback (%s, fitness %.5f, correction %.3f m)\n",
                         static_cast<unsigned long long>(seed), names[m], f.note.c_str(), f.fitness,
                         f.correction_translation);
          }
        }
        for (std::uint32_t label : r.map.label) st.moving_in_map_voxels += moving.count(label);
        // Full-resolution map points of every frame (the selection less what other frames saw
        // through), against the labels. The oracle's map is not evaluated (it knows the labels).
        // The motion evidence changes what registers, not the map (carried and resting boxes
        // both stay out of it), so the frame's own selection gives the map points.
        SelectionMode mode = SelectionMode::all;
        parse_selection_mode(p.selection, &mode);
        for (std::size_t k = 0; k < input.frames.size() && m != 4; ++k) {
          const Frame& frame = input.frames[k];
          const auto& ids = gt.frames[k].detection_ids;
          const FrameSelection sel =
              select_frame_points(frame, classes, points_params, semi_params, mode);
          std::vector<bool> in_map(frame.cloud_camera.size(), false);
          for (std::size_t i : sel.map_indices) in_map[i] = true;
          for (std::size_t i : r.frames[k].seen_through) in_map[i] = false;
          for (std::size_t i : r.frames[k].unconfirmed) in_map[i] = false;
          for (std::size_t i : r.frames[k].predicted) in_map[i] = false;
          st.predicted_objects_at[k] += r.frames[k].predicted_objects;
          st.predicted_points_at[k] += r.frames[k].predicted_points;
          st.seen_through += r.frames[k].seen_through_points;
          for (std::size_t i = 0; i < frame.cloud_camera.size(); ++i) {
            if (!frame.cloud_camera.xyz[i].allFinite()) continue;
            const std::uint32_t label = frame.cloud_camera.label[i];
            if (moving.count(label)) {
              ++st.moving_seen;
              st.moving_in_map += in_map[i];
              st.moving_in_map_at[k] += in_map[i];
              const bool undetected = std::find(ids.begin(), ids.end(), label) == ids.end();
              if (label == carried_id) {
                ++st.carried_seen;
                st.carried_in_map += in_map[i];
                st.carried_in_map_undetected += in_map[i] && undetected;
              } else {
                ++st.person_seen;
                st.person_in_map += in_map[i];
                st.person_in_map_undetected += in_map[i] && undetected;
              }
            } else if (fixed.count(label)) {
              ++st.static_seen;
              st.static_dropped += !in_map[i];
              st.static_dropped_at[k] += !in_map[i];
            } else if (resting_semi.count(label)) {
              st.semi_in_map += in_map[i];
            }
          }
          if (args.explain && m == 2) {
            std::vector<Eigen::Isometry3d> est;
            for (const auto& f : r.frames) est.push_back(f.T_map_camera);
            explain_left(input.frames, est, gt, k, sel, in_map, moving, p,
                         r.frames[k].predicted_objects, &why);
          }
        }
      }
      for (std::size_t k = 0; k < kFrames; ++k) {
        const Eigen::Isometry3d base = poses[k] * T_camera_base;
        st.error[k].push_back((base.translation() - gt.frames[k].T_map_base.translation()).norm());
      }
    }
    std::fprintf(stderr,
                 "seed %llu: frame 5 error  icp %.3f  people %.3f  semi %.3f  odo %.3f  oracle "
                 "%.3f\n",
                 static_cast<unsigned long long>(seed), stats[0].error[5].back(),
                 stats[1].error[5].back(), stats[2].error[5].back(), stats[3].error[5].back(),
                 stats[4].error[5].back());
  }

  std::printf(
      "corridor experiment (%s): %d seeds from %llu, %dx%d, method %s, local map %d frame(s), "
      "skip edges %d\n",
      args.scenario.c_str(), args.seeds, static_cast<unsigned long long>(args.first_seed),
      args.width, args.height, args.method.c_str(), args.local_map, std::max(args.skip_edges, 0));
  {
    const SequentialRegistrationParams d;
    std::printf(
        "motion model: sigma %.3f m, %.4f rad; odometry sigma %.3f m, %.4f rad; simulated step "
        "sigma %.3f m\n",
        args.mm_sigma >= 0.0 ? args.mm_sigma : d.motion_model_sigma_translation,
        args.mm_sigma_rot >= 0.0 ? args.mm_sigma_rot : d.motion_model_sigma_rotation,
        args.mm_odo_sigma >= 0.0 ? args.mm_odo_sigma : d.motion_model_odometry_sigma_translation,
        args.mm_odo_sigma_rot >= 0.0 ? args.mm_odo_sigma_rot
                                     : d.motion_model_odometry_sigma_rotation,
        args.step_sigma >= 0.0 ? args.step_sigma : sim::GenerateOptions{}.corridor_step_sigma);
  }
  std::printf("\nrobot pose error [m], mean over seeds (std; max)\n");
  std::printf("%-16s", "method");
  for (std::size_t k = 0; k < kFrames; ++k) std::printf("  frame %zu             ", k);
  std::printf("\n");
  for (int m = 0; m < 5; ++m) {
    const Stats& st = stats[static_cast<std::size_t>(m)];
    std::printf("%-16s", names[m]);
    for (std::size_t k = 0; k < kFrames; ++k) {
      std::printf("  %.4f (%.3f; %.3f)", mean(st.error[k]), stddev(st.error[k]),
                  max_of(st.error[k]));
    }
    std::printf("\n");
  }
  bool met = true;
  for (std::size_t k = 1; k < kFrames; ++k) {
    const double semi = mean(stats[2].error[k]);
    met = met && semi <= 0.05 && semi < mean(stats[0].error[k]) && semi < mean(stats[1].error[k]);
  }
  std::printf("\ntarget (semi-dynamic mean <= 0.05 m and below both baselines at frames 1-5): %s\n",
              met ? "met" : "NOT met");
  std::printf("\nmaps (full-resolution points over all frames and seeds)\n");
  std::printf("%-16s %10s %14s %16s %14s %12s %10s\n", "method", "fallbacks", "moving in map",
              "moving map voxels", "static dropped", "static seen", "seconds");
  for (int m = 0; m < 3; ++m) {
    const Stats& st = stats[static_cast<std::size_t>(m)];
    std::printf(
        "%-16s %4zu/%-5zu %7zu/%-7zu %16zu %7zu (%.2f%%) %12zu %10.2f\n", names[m], st.fallbacks,
        st.frames, st.moving_in_map, st.moving_seen, st.moving_in_map_voxels, st.static_dropped,
        st.static_seen
            ? 100.0 * static_cast<double>(st.static_dropped) / static_cast<double>(st.static_seen)
            : 0.0,
        st.static_seen, st.seconds);
  }
  std::printf(
      "(resting semi-dynamic box points in the map: ICP only %zu, person removal %zu, "
      "semi-dynamic %zu)\n",
      stats[0].semi_in_map, stats[1].semi_in_map, stats[2].semi_in_map);
  std::printf("(map points dropped as seen through by another frame: %zu, %zu, %zu)\n",
              stats[0].seen_through, stats[1].seen_through, stats[2].seen_through);
  std::printf(
      "\nmoving points left in the map, by object (of those: in frames whose detector "
      "missed the object)\n");
  std::printf("%-16s %26s %26s   fallbacks at frames 1-5\n", "method", "person", "carried box");
  for (int m = 0; m < 3; ++m) {
    const Stats& st = stats[static_cast<std::size_t>(m)];
    std::printf("%-16s %8zu/%-8zu (%7zu) %8zu/%-8zu (%7zu)  ", names[m], st.person_in_map,
                st.person_seen, st.person_in_map_undetected, st.carried_in_map, st.carried_seen,
                st.carried_in_map_undetected);
    for (std::size_t k = 1; k < kFrames; ++k) std::printf(" %zu", st.fallbacks_at[k]);
    std::printf("\n");
  }
  std::printf("\nmoving points left in the map, by frame 0-5\n");
  for (int m = 0; m < 3; ++m) {
    std::printf("%-16s", names[m]);
    for (std::size_t k = 0; k < kFrames; ++k) {
      std::printf(" %9zu", stats[static_cast<std::size_t>(m)].moving_in_map_at[k]);
    }
    std::printf("\n");
  }
  std::printf("\nstatic points wrongly dropped, by frame 0-5\n");
  for (int m = 0; m < 3; ++m) {
    std::printf("%-16s", names[m]);
    for (std::size_t k = 0; k < kFrames; ++k) {
      std::printf(" %9zu", stats[static_cast<std::size_t>(m)].static_dropped_at[k]);
    }
    std::printf("\n");
  }
  std::printf(
      "\npredicted detections (missed people / carried boxes), by frame 0-5: objects, "
      "pixels taken\n");
  std::printf("%-16s", names[2]);
  for (std::size_t k = 0; k < kFrames; ++k) {
    std::printf(" %4zu %8zu", stats[2].predicted_objects_at[k], stats[2].predicted_points_at[k]);
  }
  std::printf("\n");
  if (args.explain) {
    std::printf("\nwhy (c)'s moving points stay in the map (frame | object | ...: points)\n");
    for (const auto& [key, n] : why) std::printf("  %-100s %8zu\n", key.c_str(), n);
  }
  return met ? 0 : 3;
}
