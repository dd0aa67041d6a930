#include "daemon/config.hpp"

#include "core/semantic_classes.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>

namespace metaroom::daemon {

ConfigError::ConfigError(std::string key, int line, const std::string& message)
    : std::runtime_error(message), key_(std::move(key)), line_(line) {}

namespace {

int line_of(const toml::source_region& region) { return static_cast<int>(region.begin.line); }

std::string format_real(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

// Binder walks the config's fields once per use: when it has a parsed table it reads each key
// into its field (checking type and range), and it always records the resolved value. So one
// field list (bind() below) defines parsing, validation, unknown-key detection and the start-up
// log.
class Binder {
 public:
  /// `integer_booleans`: 0 and 1 are accepted for booleans (command-line overrides only).
  Binder(const toml::table* root, std::string source, bool integer_booleans = false)
      : root_(root), source_(std::move(source)), integer_booleans_(integer_booleans) {}

  template <class Body>
  void section(const char* name, Body&& body) {
    prefix_ = name;
    table_ = nullptr;
    consumed_.clear();
    sections_.insert(name);
    if (root_) {
      if (const toml::node* node = root_->get(name)) {
        if (!node->is_table())
          fail(name, line_of(node->source()), "must be a table ([" + std::string(name) + "])");
        table_ = node->as_table();
      }
    }
    body();
    if (table_) {
      for (auto&& [key, value] : *table_) {
        if (!consumed_.count(std::string(key.str()))) {
          fail(prefix_ + "." + std::string(key.str()), line_of(key.source()), "unknown key");
        }
      }
    }
  }

  void real(const char* key, double& field, double lo, double hi) {
    if (const toml::node* node = lookup(key)) {
      double v = 0.0;
      if (auto i = node->as_integer()) {
        v = static_cast<double>(i->get());
      } else if (auto f = node->as_floating_point()) {
        v = f->get();
      } else {
        fail(dotted(key), line_of(node->source()), "must be a number");
      }
      if (!std::isfinite(v) || v < lo || v > hi) {
        fail(dotted(key), line_of(node->source()),
             "is " + format_real(v) + ", must be in [" + format_real(lo) + ", " + format_real(hi) +
                 "]");
      }
      field = v;
    }
    record(key, format_real(field));
  }

  void integer(const char* key, int& field, int lo, int hi) {
    if (const toml::node* node = lookup(key)) {
      auto i = node->as_integer();
      if (!i) fail(dotted(key), line_of(node->source()), "must be an integer");
      const std::int64_t v = i->get();
      if (v < lo || v > hi) {
        fail(dotted(key), line_of(node->source()),
             "is " + std::to_string(v) + ", must be in [" + std::to_string(lo) + ", " +
                 std::to_string(hi) + "]");
      }
      field = static_cast<int>(v);
    }
    record(key, std::to_string(field));
  }

  void boolean(const char* key, bool& field) {
    if (const toml::node* node = lookup(key)) {
      if (auto b = node->as_boolean()) {
        field = b->get();
      } else if (auto i = node->as_integer();
                 i && integer_booleans_ && (i->get() == 0 || i->get() == 1)) {
        field = i->get() == 1;
      } else {
        fail(dotted(key), line_of(node->source()), "must be true or false");
      }
    }
    record(key, field ? "true" : "false");
  }

  void text(const char* key, std::string& field) {
    if (const toml::node* node = lookup(key)) {
      auto s = node->as_string();
      if (!s) fail(dotted(key), line_of(node->source()), "must be a string");
      field = s->get();
    }
    record(key, "\"" + field + "\"");
  }

  void choice(const char* key, std::string& field, std::initializer_list<const char*> options) {
    const toml::node* node = lookup(key);
    text(key, field);
    for (const char* option : options) {
      if (field == option) return;
    }
    std::string list;
    for (const char* option : options) list += (list.empty() ? "" : ", ") + std::string(option);
    fail(dotted(key), node ? line_of(node->source()) : 0,
         "is \"" + field + "\", must be one of: " + list);
  }

  void finish() {
    if (!root_) return;
    for (auto&& [key, value] : *root_) {
      if (!sections_.count(std::string(key.str()))) {
        fail(std::string(key.str()), line_of(key.source()), "unknown section or key");
      }
    }
  }

  std::vector<std::pair<std::string, std::string>> values() && { return std::move(values_); }

 private:
  const toml::node* lookup(const char* key) {
    consumed_.insert(key);
    return table_ ? table_->get(key) : nullptr;
  }
  std::string dotted(const char* key) const { return prefix_ + "." + key; }
  void record(const char* key, std::string value) {
    values_.emplace_back(dotted(key), std::move(value));
  }
  [[noreturn]] void fail(const std::string& key, int line, const std::string& what) const {
    throw ConfigError(key, line, source_ + ":" + std::to_string(line) + ": " + key + " " + what);
  }

  const toml::table* root_;
  std::string source_;
  bool integer_booleans_ = false;
  const toml::table* table_ = nullptr;
  std::string prefix_;
  std::set<std::string> consumed_;
  std::set<std::string> sections_;
  std::vector<std::pair<std::string, std::string>> values_;
};

constexpr double kHuge = 1e9;

// The one list of every key: its section, name, type and valid range.
void bind(Binder& b, DaemonConfig& c) {
  b.section("log", [&] {
    b.choice("level", c.log.level, {"trace", "debug", "info", "warn", "error", "critical", "off"});
  });
  b.section("store", [&] {
    b.text("path", c.store.path);
    b.choice("synchronous", c.store.synchronous, {"full", "normal"});
    b.integer("busy_timeout_ms", c.store.busy_timeout_ms, 0, 600000);
  });
  b.section("dds", [&] {
    b.integer("domain_id", c.dds.domain_id, 0, 232);
    b.text("config_file", c.dds.config_file);
  });
  b.section("ingest", [&] {
    b.real("sweep_timeout", c.ingest.sweep_timeout, 0.1, 86400.0);
    b.integer("max_frames", c.ingest.max_frames, 1, 1024);
    b.integer("max_width", c.ingest.max_width, 1, 8192);
    b.integer("max_height", c.ingest.max_height, 1, 8192);
    b.integer("max_pending_sweeps", c.ingest.max_pending_sweeps, 1, 1024);
    b.real("max_stamp_lead", c.ingest.max_stamp_lead, 0.0, 1e9);
  });
  b.section("processing", [&] {
    b.integer("queue_capacity", c.processing.queue_capacity, 1, 100000);
    b.integer("workers", c.processing.workers, 1, 64);
    b.integer("worker_nice", c.processing.worker_nice, 0, 19);
    b.choice("worker_policy", c.processing.worker_policy, {"other", "batch", "idle"});
  });
  b.section("query", [&] { b.integer("realtime_priority", c.query.realtime_priority, 0, 99); });

  auto& core = c.core;
  b.section("reid", [&] {
    auto& p = core.reid;
    b.real("proximity_radius", p.proximity_radius, 0.01, 100.0);
    b.real("max_distance", p.max_distance, 0.0, 1000.0);
    b.real("height_tolerance", p.height_tolerance, 0.001, 10.0);
    b.real("width_tolerance", p.width_tolerance, 0.001, 10.0);
    b.real("count_tolerance", p.count_tolerance, 0.001, 100.0);
    b.real("weight_proximity", p.weight_proximity, 0.0, 100.0);
    b.real("weight_height", p.weight_height, 0.0, 100.0);
    b.real("weight_width", p.weight_width, 0.0, 100.0);
    b.real("weight_count", p.weight_count, 0.0, 100.0);
    b.real("weight_colour", p.weight_colour, 0.0, 100.0);
    b.real("weight_vfh", p.weight_vfh, 0.0, 100.0);
    b.real("new_track_cost", p.new_track_cost, 0.0, 1000.0);
    b.real("other_room_cost", p.other_room_cost, 0.0, kHuge);
    b.integer("close_after_misses", p.close_after_misses, 1, 1000000);
    b.real("close_after_seconds", p.close_after_seconds, 0.0, kHuge);
    b.integer("model_views", p.model_views, 1, 1000);
    b.real("presence_distance", p.presence_distance, 0.001, 1.0);
    b.real("presence_fraction", p.presence_fraction, 0.0, 1.0);
    b.real("stay_radius", p.stay_radius, 0.0, 100.0);
    b.real("move_radius", p.move_radius, 0.0, 100.0);
    b.real("weight_move", p.weight_move, 0.0, 100.0);
    b.real("left_place_fraction", p.left_place_fraction, 0.0, 1.0);
    b.real("stay_shape_cap", p.stay_shape_cap, 0.0, 1000.0);
    b.real("presence_angular_bin", p.presence_angular_bin, 1e-5, 1.0);
    b.real("presence_range_margin", p.presence_range_margin, 0.0, 10.0);
    b.real("presence_min_observed", p.presence_min_observed, 0.0, 1.0);
    b.real("kind_mismatch_cost", p.kind_mismatch_cost, 0.0, 1000.0);
  });
  b.section("object_class", [&] {
    auto& p = core.object_class;
    b.integer("min_visits", p.min_visits, 1, 1000000);
    b.real("move_distance", p.move_distance, 0.0, 100.0);
    b.real("dynamic_presence", p.dynamic_presence, 0.0, 1.0);
    b.real("static_presence", p.static_presence, 0.0, 1.0);
    b.real("dynamic_move_rate", p.dynamic_move_rate, 0.0, 1.0);
    b.text("dynamic_kinds", p.dynamic_kinds);
    b.text("semi_dynamic_kinds", p.semi_dynamic_kinds);
    b.text("static_kinds", p.static_kinds);
  });
  b.section("pickup", [&] {
    auto& p = core.pickup;
    b.real("learning_rate", p.learning_rate, 1e-6, 100.0);
    b.integer("iterations", p.iterations, 1, 10000000);
    b.real("l2", p.l2, 0.0, 1000.0);
    b.real("threshold", p.threshold, 0.0, 1.0);
  });
  b.section("change_report", [&] {
    auto& p = core.change_report;
    b.real("difference_distance", p.difference_distance, 1e-4, 1.0);
    b.real("cluster_tolerance", p.cluster_tolerance, 1e-4, 1.0);
    b.integer("min_points", p.min_points, 1, 100000000);
    b.integer("max_points", p.max_points, 1, 1000000000);
    b.real("moved_distance", p.moved_distance, 0.0, 1000.0);
    b.real("moved_box_tolerance", p.moved_box_tolerance, 0.0, 10.0);
    b.real("standoff", p.standoff, 0.0, 10.0);
    b.real("robot_radius", p.robot_radius, 0.0, 10.0);
    b.real("grid_resolution", p.grid_resolution, 0.005, 1.0);
    b.real("obstacle_min_height", p.obstacle_min_height, 0.0, 10.0);
    b.real("obstacle_max_height", p.obstacle_max_height, 0.0, 100.0);
    b.integer("goal_headings", p.goal_headings, 1, 3600);
    b.real("angular_bin", p.angular_bin, 0.0, 0.5);
    b.real("range_margin", p.range_margin, 0.0, 5.0);
    b.real("min_seen_free", p.min_seen_free, 0.0, 1.0);
  });
  b.section("anomaly", [&] {
    auto& p = core.anomaly;
    b.integer("min_metaroom_observations", p.min_metaroom_observations, 0, 1000000);
    b.real("removed_tolerance", p.removed_tolerance, 1e-4, 1.0);
    b.integer("removed_min_points", p.removed_min_points, 1, 100000000);
    b.real("removed_min_seen_through", p.removed_min_seen_through, 0.0, 1.0);
    b.integer("removed_min_seen_points", p.removed_min_seen_points, 0, 100000000);
    b.real("removed_min_observed", p.removed_min_observed, 0.0, 1.0);
    b.real("angular_bin", p.angular_bin, 1e-4, 0.5);
    b.real("range_margin", p.range_margin, 0.0, 5.0);
    b.real("missing_distance", p.missing_distance, 1e-4, 1.0);
    b.integer("min_history", p.min_history, 1, 1000000);
    b.real("place_radius", p.place_radius, 0.01, 100.0);
    b.real("min_room_probability", p.min_room_probability, 0.0, 1.0);
    b.real("min_place_probability", p.min_place_probability, 0.0, 1.0);
    b.real("min_kind_probability", p.min_kind_probability, 0.0, 1.0);
    b.real("part_merge_distance", p.part_merge_distance, 0.0, 10.0);
    b.integer("removed_min_piece_points", p.removed_min_piece_points, 1, 100000000);
  });
  b.section("observation", [&] {
    auto& p = core.observation;
    b.real("voxel_leaf", p.voxel_leaf, 0.001, 1.0);
    b.real("min_range", p.min_range, 0.0, 100.0);
    b.real("max_range", p.max_range, 0.1, 100.0);
    b.real("icp_max_correspondence", p.icp_max_correspondence, 0.001, 5.0);
    b.integer("icp_max_iterations", p.icp_max_iterations, 0, 10000);
    b.real("icp_max_translation", p.icp_max_translation, 0.0, 10.0);
    b.real("icp_max_rotation", p.icp_max_rotation, 0.0, 3.1416);
    b.real("icp_max_fitness", p.icp_max_fitness, 0.0, 1.0);
    b.real("icp_voxel", p.icp_voxel, 0.001, 1.0);
    b.real("icp_min_overlap", p.icp_min_overlap, 0.0, 1.0);
    b.integer("outlier_mean_k", p.outlier_mean_k, 0, 1000);
    b.real("outlier_stddev", p.outlier_stddev, 0.0, 100.0);
    b.boolean("outlier_range_scaled", p.outlier_range_scaled);
  });
  b.section("room_bounds", [&] {
    auto& p = core.room_bounds;
    b.real("height_bin", p.height_bin, 0.001, 1.0);
    b.real("plane_distance", p.plane_distance, 0.001, 1.0);
    b.integer("max_walls", p.max_walls, 0, 100);
    b.integer("min_wall_points", p.min_wall_points, 1, 100000000);
    b.real("max_wall_tilt", p.max_wall_tilt, 0.0, 1.5708);
    b.real("crop_margin", p.crop_margin, 0.0, 10.0);
    b.real("fallback_range", p.fallback_range, 0.1, 1000.0);
    b.real("refine_distance", p.refine_distance, 0.0, 1.0);
  });
  b.section("registration", [&] {
    auto& p = core.registration;
    b.choice("method", p.method, {"ndt", "gicp", "icp_plane"});
    b.real("source_voxel", p.source_voxel, 0.0, 5.0);
    b.real("target_voxel", p.target_voxel, 0.001, 5.0);
    b.real("ndt_resolution", p.ndt_resolution, 0.01, 10.0);
    b.real("ndt_step", p.ndt_step, 0.001, 10.0);
    b.real("epsilon", p.epsilon, 0.0, 1.0);
    b.real("icp_epsilon", p.icp_epsilon, 0.0, 1.0);
    b.integer("max_iterations", p.max_iterations, 1, 10000);
    b.real("max_correspondence", p.max_correspondence, 0.001, 10.0);
    b.real("max_fitness", p.max_fitness, 0.0, kHuge);
    b.real("max_translation", p.max_translation, 0.0, 100.0);
    b.real("max_rotation", p.max_rotation, 0.0, 3.1416);
    b.real("min_inlier_fraction", p.min_inlier_fraction, 0.0, 1.0);
    b.real("retry_fitness", p.retry_fitness, 0.0, kHuge);
    b.real("retry_offset", p.retry_offset, 0.0, 10.0);
    b.real("ndt_coarse_resolution", p.ndt_coarse_resolution, 0.0, 100.0);
    b.real("refine_correspondence", p.refine_correspondence, 0.0, 10.0);
    b.real("refine_min_correction", p.refine_min_correction, 0.0, 10.0);
    b.real("shell_refine_distance", p.shell_refine_distance, 0.0, 1.0);
    b.integer("shell_refine_min_points", p.shell_refine_min_points, 1, 100000000);
    b.real("shell_refine_voxel", p.shell_refine_voxel, 0.001, 1.0);
    b.boolean("shell_refine_plane_normals", p.shell_refine_plane_normals);
  });
  b.section("difference", [&] { b.real("distance", core.difference.distance, 1e-4, 1.0); });
  b.section("clustering", [&] {
    auto& p = core.clustering;
    b.real("tolerance", p.tolerance, 1e-4, 1.0);
    b.integer("min_points", p.min_points, 1, 100000000);
    b.integer("max_points", p.max_points, 1, 1000000000);
  });
  b.section("occlusion", [&] {
    auto& p = core.occlusion;
    b.real("angular_bin", p.angular_bin, 1e-4, 0.5);
    b.real("range_margin", p.range_margin, 0.0, 5.0);
    b.real("min_free_fraction", p.min_free_fraction, 0.0, 1.0);
    b.real("unknown_fraction", p.unknown_fraction, 0.0, 1.0);
    b.real("structure_distance", p.structure_distance, 0.0, 1.0);
    b.real("structure_hole", p.structure_hole, 0.0, 1.0);
    b.real("structure_band", p.structure_band, 0.0, 1.0);
    b.real("structure_densify", p.structure_densify, 0.0, 1.0);
    b.real("shell_layer_voxel", p.shell_layer_voxel, 0.0, 1.0);
    b.real("shell_layer_distance", p.shell_layer_distance, 0.0, 1.0);
    b.integer("shell_layer_min_observations", p.shell_layer_min_observations, 1, 1000);
    b.real("shell_layer_min_fraction", p.shell_layer_min_fraction, 0.0, 1.0);
    b.real("shell_layer_view_cell", p.shell_layer_view_cell, 0.0, 1.0);
    b.real("surface_radius", p.surface_radius, 0.0, 1.0);
    b.real("surface_max_curvature", p.surface_max_curvature, 0.0, 1.0);
    b.integer("surface_min_neighbours", p.surface_min_neighbours, 1, 100000);
    b.real("surface_max_shift", p.surface_max_shift, 0.0, 1.0);
    b.real("surface_fill", p.surface_fill, 0.0, 1.0);
    b.integer("surface_fill_min_observations", p.surface_fill_min_observations, 1, 1000);
    b.real("surface_fill_min_fraction", p.surface_fill_min_fraction, 0.0, 1.0);
    b.boolean("surface_fill_beyond_shell", p.surface_fill_beyond_shell);
    b.real("surface_fill_bridge", p.surface_fill_bridge, 0.0, 1.0);
    b.real("window_band_share", p.window_band_share, 0.0, 1.0);
    b.real("occlusion_band_share", p.occlusion_band_share, 0.0, 1.0);
    b.real("band_cluster_distance", p.band_cluster_distance, 0.0, 1.0);
    b.boolean("removal_keeps_shell", p.removal_keeps_shell);
    b.boolean("no_return_seen_through", p.no_return_seen_through);
    b.real("shell_layer_hole", p.shell_layer_hole, 0.0, 1.0);
    b.real("window_layer_band", p.window_layer_band, 0.0, 1.0);
    b.real("window_layer_band_share", p.window_layer_band_share, 0.0, 2.0);
    b.real("furniture_hole", p.furniture_hole, 0.0, 1.0);
    b.real("furniture_hole_reach", p.furniture_hole_reach, 0.0, 1.0);
    b.real("furniture_hole_min_size", p.furniture_hole_min_size, 0.0, 10.0);
    b.real("furniture_hole_join", p.furniture_hole_join, 0.001, 1.0);
    b.real("coplanar_patch", p.coplanar_patch, 0.0, 1.0);
    b.real("coplanar_patch_reach", p.coplanar_patch_reach, 0.0, 1.0);
    b.real("coplanar_patch_share", p.coplanar_patch_share, 0.0, 1.0);
    b.integer("coplanar_patch_min_points", p.coplanar_patch_min_points, 3, 10000000);
    b.real("coplanar_patch_face_share", p.coplanar_patch_face_share, 0.0, 1.0);
  });
  b.section("sliding_window", [&] {
    auto& p = core.sliding_window;
    b.integer("window", p.window, 1, 1000);
    b.boolean("stamp_order", p.stamp_order);
    b.real("stamp_order_hold_distance", p.stamp_order_hold_distance, 0.0, 1.0);
    b.real("min_fraction", p.min_fraction, 0.0, 1.0);
    b.real("centroid_distance", p.centroid_distance, 0.0, 10.0);
    b.real("max_vfh_distance", p.max_vfh_distance, 0.0, 2.0);
    b.integer("min_points", p.min_points, 1, 100000000);
    b.integer("mover_memory", p.mover_memory, 0, 100000);
    b.real("mover_max_extent", p.mover_max_extent, 0.0, 100.0);
    b.real("mover_tolerance", p.mover_tolerance, 0.0, 10.0);
    b.real("mover_max_planar_fraction", p.mover_max_planar_fraction, 0.0, 1.0);
    b.real("mover_plane_distance", p.mover_plane_distance, 1e-4, 1.0);
    b.real("min_overlap", p.min_overlap, 0.0, 1.0);
    b.real("min_candidate_overlap", p.min_candidate_overlap, 0.0, 1.0);
    b.boolean("mover_from_dynamic", p.mover_from_dynamic);
    b.real("mover_planar_extent", p.mover_planar_extent, 0.0, 100.0);
    b.boolean("mover_needs_free_space", p.mover_needs_free_space);
    b.boolean("mover_needs_seen_empty", p.mover_needs_seen_empty);
    b.boolean("mover_per_place", p.mover_per_place);
    b.boolean("mover_needs_seen_elsewhere", p.mover_needs_seen_elsewhere);
    b.boolean("refuse_came_and_went", p.refuse_came_and_went);
    b.boolean("mover_from_small_planes", p.mover_from_small_planes);
    b.boolean("mover_part_here", p.mover_part_here);
    b.boolean("mover_refresh_standing", p.mover_refresh_standing);
    b.boolean("went_no_return", p.went_no_return);
    b.real("min_share_after_whole", p.min_share_after_whole, 0.0, 1.0);
    b.boolean("mover_arrived_here", p.mover_arrived_here);
    b.boolean("mover_arrival_span", p.mover_arrival_span);
    b.boolean("mover_arrival_planes_standing", p.mover_arrival_planes_standing);
    b.boolean("mover_arrival_seen_before", p.mover_arrival_seen_before);
    b.boolean("mover_arrival_object_sized", p.mover_arrival_object_sized);
  });
  b.section("dynamic_clusters", [&] {
    auto& p = core.dynamic_clusters;
    b.real("tolerance", p.tolerance, 1e-4, 1.0);
    b.integer("min_points", p.min_points, 1, 100000000);
    b.integer("max_points", p.max_points, 1, 1000000000);
    b.real("max_range", p.max_range, 0.1, 1000.0);
    b.real("max_planar_fraction", p.max_planar_fraction, 0.0, 1.0);
    b.real("plane_distance", p.plane_distance, 1e-4, 1.0);
    b.real("range_coefficient", p.range_coefficient, 0.0, 1.0);
    b.real("planar_keep_extent", p.planar_keep_extent, 0.0, 100.0);
    b.real("planar_bound_distance", p.planar_bound_distance, 0.0, 10.0);
    b.real("planar_min_width", p.planar_min_width, 0.0, 10.0);
    b.real("planar_max_normal_z", p.planar_max_normal_z, 0.0, 1.0);
    b.boolean("planar_mover_keep", p.planar_mover_keep);
    b.boolean("planar_floor_keep", p.planar_floor_keep);
    b.boolean("need_change_evidence", p.need_change_evidence);
    b.boolean("arrival_where_unseen", p.arrival_where_unseen);
    b.boolean("change_from_removal", p.change_from_removal);
    b.boolean("range_scaled_min_points", p.range_scaled_min_points);
    b.boolean("planar_top_needs_free", p.planar_top_needs_free);
    b.boolean("planar_top_in_arrival", p.planar_top_in_arrival);
    b.real("planar_top_held_face_reach", p.planar_top_held_face_reach, 0.0, 1.0);
    b.real("present_margin", p.present_margin, -1.0, 10.0);
    b.real("colour_split_distance", p.colour_split_distance, 0.0, 2.0);
    b.real("colour_split_history_share", p.colour_split_history_share, 0.0, 1.0);
    b.real("gate_near_distance", p.gate_near_distance, 0.0, 1.0);
    b.real("protruding_gate_fraction", p.protruding_gate_fraction, 0.0, 1.0);
    b.boolean("objects_on_slivers", p.objects_on_slivers);
    b.real("edge_grow_distance", p.edge_grow_distance, 0.0, 1.0);
    b.real("piece_join_distance", p.piece_join_distance, 0.0, 1.0);
    b.real("piece_surface_reach", p.piece_surface_reach, 0.0, 1.0);
  });
  // Semi-dynamic paper (seeds/001): classes, object points, the lambda rule, sequential ICP.
  b.section("semantic_classes", [&] {
    auto& p = core.semantic_classes;
    b.text("static_classes", p.static_classes);
    b.text("semi_dynamic_classes", p.semi_dynamic_classes);
    b.text("dynamic_classes", p.dynamic_classes);
  });
  b.section("detection_points", [&] {
    auto& p = core.detection_points;
    b.real("min_score", p.min_score, 0.0, 1.0);
    b.real("voxel_leaf", p.voxel_leaf, 0.001, 1.0);
    b.real("cluster_tolerance", p.cluster_tolerance, 0.001, 2.0);
    b.integer("min_cluster_points", p.min_cluster_points, 1, 10000000);
    b.real("central_fraction", p.central_fraction, 0.01, 1.0);
    b.real("floor_margin", p.floor_margin, 0.0, 1.0);
  });
  b.section("semi_dynamic", [&] {
    b.real("lambda", core.semi_dynamic.lambda, 0.0, 100.0);
    b.choice("carried_rule", core.semi_dynamic.carried_rule, {"lambda", "lambda_motion"});
    b.real("carried_min_motion", core.semi_dynamic.carried_min_motion, 0.0, 100.0);
    b.boolean("predict_missed", core.semi_dynamic.predict_missed);
    b.real("predict_margin", core.semi_dynamic.predict_margin, 0.0, 10.0);
    b.real("predict_max_step", core.semi_dynamic.predict_max_step, 0.0, 100.0);
    b.real("predict_match_distance", core.semi_dynamic.predict_match_distance, 0.0, 100.0);
    b.boolean("predict_from_carrier", core.semi_dynamic.predict_from_carrier);
    b.boolean("predict_whole_clusters", core.semi_dynamic.predict_whole_clusters);
    b.real("occupied_floor_band", core.semi_dynamic.occupied_floor_band, 0.0, 1.0);
  });
  b.section("sweep_semantics", [&] {
    auto& p = core.sweep_semantics;
    b.boolean("enabled", p.enabled);
    b.real("merge_distance", p.merge_distance, 0.0, 10.0);
    b.real("voxel", p.voxel, 0.001, 1.0);
    b.integer("min_points", p.min_points, 1, 10000000);
  });
  b.section("sequential_registration", [&] {
    auto& p = core.sequential_registration;
    b.choice("selection", p.selection, {"all", "remove_dynamic", "semi_dynamic"});
    b.choice("method", p.method, {"icp", "icp_plane", "icp_planar"});
    b.integer("local_map_frames", p.local_map_frames, 1, 1000);
    b.real("voxel_leaf", p.voxel_leaf, 0.001, 1.0);
    b.real("max_range", p.max_range, 0.1, 1000.0);
    b.real("max_correspondence", p.max_correspondence, 0.001, 10.0);
    b.real("fine_correspondence", p.fine_correspondence, 0.001, 10.0);
    b.integer("max_iterations", p.max_iterations, 1, 10000);
    b.real("epsilon", p.epsilon, 0.0, 1.0);
    b.real("max_fitness", p.max_fitness, 0.0, kHuge);
    b.real("max_correction_translation", p.max_correction_translation, 0.0, 100.0);
    b.real("max_correction_rotation", p.max_correction_rotation, 0.0, 3.1416);
    b.real("map_voxel", p.map_voxel, 0.001, 1.0);
    b.real("min_constraint", p.min_constraint, 0.0, kHuge);
    b.boolean("overlap_gating", p.overlap_gating);
    b.boolean("free_space_filter", p.free_space_filter);
    b.real("free_space_margin", p.free_space_margin, 0.0, 10.0);
    b.real("free_space_margin_quadratic", p.free_space_margin_quadratic, 0.0, 10.0);
    b.integer("free_space_window", p.free_space_window, 0, 20);
    b.real("free_space_no_return_range", p.free_space_no_return_range, 0.0, 1000.0);
    b.real("object_weight", p.object_weight, 0.0, kHuge);
    b.choice("map_confirmation", p.map_confirmation, {"off", "returned", "viewable", "all"});
    b.integer("confirmation_window", p.confirmation_window, 0, 20);
    b.real("odometry_sigma_translation", p.odometry_sigma_translation, 0.0, 10.0);
    b.real("odometry_sigma_rotation", p.odometry_sigma_rotation, 0.0, 3.1416);
    b.integer("skip_edges", p.skip_edges, 0, 1000);
    b.real("motion_model_sigma_translation", p.motion_model_sigma_translation, 0.0, 10.0);
    b.real("motion_model_sigma_rotation", p.motion_model_sigma_rotation, 0.0, 3.1416);
    b.real("motion_model_odometry_sigma_translation", p.motion_model_odometry_sigma_translation,
           0.0, 10.0);
    b.real("motion_model_odometry_sigma_rotation", p.motion_model_odometry_sigma_rotation, 0.0,
           3.1416);
  });
  b.section("moving_sequence", [&] {
    auto& p = core.moving_sequence;
    b.boolean("enabled", p.enabled);
    b.real("min_travel", p.min_travel, 0.0, 1000.0);
  });
  b.section("update_guard", [&] {
    b.real("max_removed_fraction", core.update_guard.max_removed_fraction, 0.0, 1.0);
  });
  b.section("publish", [&] {
    auto& p = core.publish;
    b.real("surface_radius", p.surface_radius, 0.0, 1.0);
    b.real("surface_max_curvature", p.surface_max_curvature, 0.0, 1.0);
    b.integer("surface_min_neighbours", p.surface_min_neighbours, 1, 100000);
    b.real("surface_max_shift", p.surface_max_shift, 0.0, 1.0);
    b.boolean("incremental", p.incremental);
    b.real("shell_lattice", p.shell_lattice, 0.0, 0.5);
    b.real("shell_lattice_distance", p.shell_lattice_distance, 0.0, 0.5);
    b.real("shell_lattice_gap", p.shell_lattice_gap, 0.0, 0.5);
  });
  b.finish();
}

void check_relations(const DaemonConfig& c, std::string_view source) {
  const auto& o = c.core.observation;
  if (o.min_range >= o.max_range) {
    throw ConfigError(
        "observation.min_range", 0,
        std::string(source) + ": observation.min_range must be below observation.max_range");
  }
  const auto& d = c.core.dynamic_clusters;
  if (d.min_points > d.max_points) {
    throw ConfigError(
        "dynamic_clusters.min_points", 0,
        std::string(source) + ": dynamic_clusters.min_points must not exceed max_points");
  }
  const auto& k = c.core.clustering;
  if (k.min_points > k.max_points) {
    throw ConfigError("clustering.min_points", 0,
                      std::string(source) + ": clustering.min_points must not exceed max_points");
  }
  const auto classes = SemanticClasses::from_params(c.core.semantic_classes);
  if (!classes.ok()) {
    throw ConfigError("semantic_classes", 0,
                      std::string(source) + ": semantic_classes: " + classes.error);
  }
}

// TOML syntax errors as ConfigError with their line.
toml::table parse_toml(std::string_view text, std::string_view source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const int line = line_of(e.source());
    throw ConfigError(
        "", line,
        std::string(source) + ":" + std::to_string(line) + ": " + std::string(e.description()));
  }
}

}  // namespace

DaemonConfig parse_config(std::string_view toml_text, std::string_view source) {
  const toml::table root = parse_toml(toml_text, source);
  DaemonConfig config;
  Binder binder(&root, std::string(source));
  bind(binder, config);
  check_relations(config, source);
  return config;
}

DaemonConfig apply_overrides(DaemonConfig config, const std::vector<std::string>& assignments,
                             std::string_view source) {
  // One dotted key per line ("occlusion.furniture_hole = 0.01"), so a TOML error or a binder error
  // carries the assignment's position as its line. A key given twice keeps its last value (TOML
  // itself refuses a redefinition).
  std::vector<std::string> lines;
  std::map<std::string, std::size_t> line_of_key;
  for (std::size_t i = 0; i < assignments.size(); ++i) {
    const std::string& a = assignments[i];
    const std::size_t eq = a.find('=');
    const std::string where = std::string(source) + ":" + std::to_string(i + 1) + ": ";
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("", static_cast<int>(i + 1),
                        where + "\"" + a + "\" is not section.key=value");
    const std::string key = a.substr(0, eq), value = a.substr(eq + 1);
    if (a.find_first_of("\r\n") != std::string::npos)
      throw ConfigError(key, static_cast<int>(i + 1), where + key + " has a line break");
    if (key.find('.') == std::string::npos)
      throw ConfigError(key, static_cast<int>(i + 1), where + key + " is not section.key");
    std::string toml_value = value;
    try {
      (void)toml::parse("v = " + value);
    } catch (const toml::parse_error&) {
      toml_value = "\"";
      for (const char ch : value)
        toml_value += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
      toml_value += "\"";
    }
    if (const auto it = line_of_key.find(key); it != line_of_key.end()) lines[it->second].clear();
    line_of_key[key] = lines.size();
    lines.push_back(key + " = " + toml_value);
  }
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  const toml::table root = parse_toml(text, source);
  Binder binder(&root, std::string(source), /*integer_booleans=*/true);
  bind(binder, config);
  check_relations(config, source);
  return config;
}

DaemonConfig load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("", 0, path + ": cannot open config file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError("", 0, path + ": cannot read config file");
  return parse_config(text.str(), path);
}

std::vector<std::pair<std::string, std::string>> describe(const DaemonConfig& config) {
  DaemonConfig copy = config;
  Binder binder(nullptr, "");
  bind(binder, copy);
  return std::move(binder).values();
}

}  // namespace metaroom::daemon
