#include "daemon/room_state.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace metaroom::daemon {

namespace {
constexpr int kMoversFormat = 1;
}  // namespace

std::string room_bounds_to_json(const RoomBounds& b, const std::vector<Mover>& movers) {
  nlohmann::json walls = nlohmann::json::array();
  for (const Eigen::Vector4d& w : b.walls) walls.push_back({w.x(), w.y(), w.z(), w.w()});
  nlohmann::json polygon = nlohmann::json::array();
  for (const Eigen::Vector2d& p : b.polygon) polygon.push_back({p.x(), p.y()});
  nlohmann::json ms = nlohmann::json::array();
  for (const Mover& m : movers)
    ms.push_back({{"centroid", {m.centroid.x(), m.centroid.y(), m.centroid.z()}},
                  {"z_max", m.z_max},
                  {"extent", m.extent},
                  {"points", m.points},
                  {"version", m.version},
                  {"seen_standing", m.seen_standing},
                  {"moved", m.moved}});
  const nlohmann::json j = {{"floor_z", b.floor_z},
                            {"ceiling_z", b.ceiling_z},
                            {"walls", walls},
                            {"polygon", polygon},
                            {"from_walls", b.from_walls},
                            {"centre", {b.centre.x(), b.centre.y()}},
                            {"fallback_range", b.fallback_range},
                            {"movers_format", kMoversFormat},
                            {"movers", ms}};
  return j.dump();
}

std::optional<std::vector<Mover>> movers_from_json(const std::string& text, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<std::vector<Mover>> {
    if (error) *error = "movers: " + why;
    return std::nullopt;
  };
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  std::vector<Mover> out;
  if (!j.contains("movers")) return out;  // written before movers existed
  try {
    const int format = j.at("movers_format").get<int>();
    if (format != kMoversFormat) return fail("format " + std::to_string(format) + " unknown");
    for (const auto& e : j.at("movers")) {
      Mover m;
      const auto& c = e.at("centroid");
      if (c.size() != 3) return fail("a centroid is not [x, y, z]");
      m.centroid = Eigen::Vector3f(c[0].get<float>(), c[1].get<float>(), c[2].get<float>());
      m.z_max = e.at("z_max").get<float>();
      m.extent = e.at("extent").get<float>();
      m.points = e.at("points").get<std::size_t>();
      m.version = e.at("version").get<std::uint64_t>();
      if (e.contains("seen_standing"))  // absent before session 5
        m.seen_standing = e.at("seen_standing").get<bool>();
      if (e.contains("moved"))  // absent before session 8: every entry was a mover
        m.moved = e.at("moved").get<bool>();
      if (!m.centroid.allFinite() || !std::isfinite(m.z_max) || !std::isfinite(m.extent) ||
          m.extent < 0.f)
        return fail("a value is not finite (or a negative extent)");
      out.push_back(m);
    }
    return out;
  } catch (const nlohmann::json::exception& e) {
    return fail(e.what());
  }
}

std::optional<RoomBounds> room_bounds_from_json(const std::string& text, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<RoomBounds> {
    if (error) *error = "room bounds: " + why;
    return std::nullopt;
  };
  if (text.empty()) return fail("none stored");
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  try {
    RoomBounds b;
    b.floor_z = j.at("floor_z").get<double>();
    b.ceiling_z = j.at("ceiling_z").get<double>();
    for (const auto& w : j.at("walls")) {
      if (w.size() != 4) return fail("a wall is not [nx, ny, nz, d]");
      b.walls.emplace_back(w[0].get<double>(), w[1].get<double>(), w[2].get<double>(),
                           w[3].get<double>());
    }
    for (const auto& p : j.at("polygon")) {
      if (p.size() != 2) return fail("a polygon vertex is not [x, y]");
      b.polygon.emplace_back(p[0].get<double>(), p[1].get<double>());
    }
    b.from_walls = j.at("from_walls").get<bool>();
    const auto& c = j.at("centre");
    if (c.size() != 2) return fail("centre is not [x, y]");
    b.centre = Eigen::Vector2d(c[0].get<double>(), c[1].get<double>());
    b.fallback_range = j.at("fallback_range").get<double>();
    bool finite = std::isfinite(b.floor_z) && std::isfinite(b.ceiling_z) &&
                  std::isfinite(b.fallback_range) && b.centre.allFinite();
    for (const auto& w : b.walls) finite = finite && w.allFinite();
    for (const auto& p : b.polygon) finite = finite && p.allFinite();
    if (!finite) return fail("a value is not finite");
    return b;
  } catch (const nlohmann::json::exception& e) {
    return fail(e.what());
  }
}

storage::ShellLayerRecord shell_layer_record(const ShellLayer& layer, double voxel) {
  storage::ShellLayerRecord r;
  r.voxel = voxel;
  r.candidates = layer.candidates;
  r.seen = layer.seen;
  r.entered.assign(layer.entered.begin(), layer.entered.end());
  return r;
}

LoadedRoom load_room_state(storage::Store& store, storage::Id room_id, int generation,
                           const CoreParams& params) {
  LoadedRoom out{};
  const std::optional<storage::MetaroomVersionInfo> latest = store.latest_version(room_id);
  if (!latest) return out;
  MetaRoom& room = out.room;
  room.version = static_cast<std::uint64_t>(latest->version);
  room.initialised = true;
  auto note = [&](const std::string& why) { out.note += (out.note.empty() ? "" : "; ") + why; };
  // The raw core: the version holds what is published, which with PublishParams on is a
  // denoised sheet that must never become the registration's target; the core the update made
  // is then stored apart (schema 5). A row of another version means the store lost one.
  const std::string where = "room " + std::to_string(room_id) + ": ";
  std::optional<storage::MetaroomCoreRecord> core = store.read_core(room_id);
  if (core && core->version != latest->version)
    throw storage::StoreError(where + "the meta-room core stored apart belongs to version " +
                              std::to_string(core->version) + ", the latest version is " +
                              std::to_string(latest->version) +
                              " (damaged store: the core of the latest version is missing)");
  const bool core_apart = core && core->apart;
  if (core_apart) {
    room.cloud = std::move(core->cloud);
  } else {
    room.cloud = store.read_version(room_id, latest->version);
    if (!core && params.publish.surface_radius > 0.0)
      note("no meta-room core stored apart (written before schema 5): version " +
           std::to_string(latest->version) + " is taken as the core");
  }
  // The shell layer: its counts from its own row; its published points are in the version,
  // which the core must not hold (registration's target is the core alone).
  const double voxel = params.occlusion.shell_layer_voxel;
  if (voxel > 0.0) {
    std::optional<storage::ShellLayerRecord> layer = store.read_layer(room_id);
    if (layer && layer->version == latest->version && layer->voxel == voxel &&
        restore_shell_layer(room.shell_layer, std::move(layer->candidates), std::move(layer->seen),
                            layer->entered, voxel)) {
      if (!core_apart) {  // the version is core + layer: take the layer's points out
        const double q = store.options().quantum;
        const storage::PointSet published = storage::to_point_set(room.shell_layer.points, q);
        storage::PointSet version = store.read_version_set(room_id, latest->version);
        std::vector<storage::SetPoint> kept;
        kept.reserve(version.points.size());
        std::size_t j = 0;  // both sorted by key: one merge
        for (const storage::SetPoint& p : version.points) {
          while (j < published.points.size() && published.points[j].key < p.key) ++j;
          if (j < published.points.size() && published.points[j].key == p.key) continue;
          kept.push_back(p);
        }
        version.points = std::move(kept);
        room.cloud = storage::to_cloud(version, q);
      }
    } else if (layer) {
      note("shell layer of version " + std::to_string(layer->version) + " at voxel " +
           std::to_string(layer->voxel) + " not used (latest version " +
           std::to_string(latest->version) + "): the layer starts empty");
    }
  }

  std::string error;
  const std::optional<storage::RoomRecord> rec = store.room(room_id);
  std::optional<RoomBounds> bounds =
      rec ? room_bounds_from_json(rec->bounds, &error) : std::nullopt;
  if (!rec) error = "room record missing";
  if (rec) {
    std::string why;
    if (auto movers = movers_from_json(rec->bounds, &why)) {
      room.movers = std::move(*movers);
    } else if (bounds) {  // bounds readable, movers not: start without (noted)
      note(why);
    }
  }
  if (bounds) {
    room.bounds = *bounds;
  } else {
    // Written by older builds (or damaged): find them again from the meta-room itself, which is
    // already cropped to them, so they come out (nearly) the same.
    room.bounds = compute_room_bounds(room.cloud, params.room_bounds).bounds;
    out.bounds_recomputed = true;
    note(error);
  }

  // The sliding window: the last `window` registered observations of this generation merged, or
  // with sliding_window.stamp_order the last one merged after the newest others by stamp, in stamp
  // order (as update_metaroom leaves it).
  const std::size_t window = static_cast<std::size_t>(std::max(1, params.sliding_window.window));
  std::vector<std::pair<std::int64_t, storage::Id>> merged;  // (stamp, id), in merge order
  for (const storage::ObservationRecord& o : store.observations(room_id, 0, 0, 1000000, false)) {
    if (o.generation != generation || o.status != storage::ObservationStatus::processed) continue;
    if (!o.registration.converged) continue;
    merged.emplace_back(o.stamp_ns, o.id);
  }
  // The store lists them by stamp; ids follow the order they were merged in.
  std::sort(merged.begin(), merged.end(),
            [](const auto& a, const auto& b) { return a.second < b.second; });
  std::vector<std::pair<std::int64_t, storage::Id>> chosen;
  if (params.sliding_window.stamp_order && !merged.empty()) {
    const auto last = merged.back();
    merged.pop_back();
    std::stable_sort(merged.begin(), merged.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    const std::size_t first = merged.size() > window - 1 ? merged.size() - (window - 1) : 0;
    chosen.assign(merged.begin() + static_cast<std::ptrdiff_t>(first), merged.end());
    chosen.push_back(last);
  } else {
    const std::size_t first = merged.size() > window ? merged.size() - window : 0;
    chosen.assign(merged.begin() + static_cast<std::ptrdiff_t>(first), merged.end());
  }
  for (const auto& [stamp_ns, id] : chosen)
    if (auto o = store.observation(id, true)) {
      o->cloud.sensor_origin = o->sensor_origin;
      room.history.push_back(std::move(o->cloud));
      room.history_stamp_ns.push_back(stamp_ns);
    }
  return out;
}

}  // namespace metaroom::daemon
