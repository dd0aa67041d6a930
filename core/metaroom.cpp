#include "core/metaroom.hpp"

#include "core/cell_set.hpp"
#include "core/clustering.hpp"
#include "core/difference.hpp"
#include "core/dynamic_clusters.hpp"
#include "core/oriented_box.hpp"
#include "core/plane_fit.hpp"
#include "core/shell_lattice.hpp"
#include "core/voxel_grid.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace metaroom {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void remember(MetaRoom& room, PointCloud observation, std::int64_t stamp_ns, int window) {
  room.history.push_back(std::move(observation));
  room.history_stamp_ns.push_back(stamp_ns);
  while (room.history.size() > static_cast<std::size_t>(std::max(1, window))) {
    room.history.pop_front();
    room.history_stamp_ns.pop_front();
  }
}

/// The history's stamps, or all unknown (0: never newer) when they do not match it.
std::deque<std::int64_t> history_stamps(const MetaRoom& room) {
  if (room.history_stamp_ns.size() == room.history.size()) return room.history_stamp_ns;
  return std::deque<std::int64_t>(room.history.size(), 0);
}

/// The window after merging `obs` (SlidingWindowParams::window, stamp_order): the history and
/// `obs`, `obs` last; with stamp_order the others in stamp order (stable: ties keep the order they
/// were merged in) and the oldest by stamp dropped first, else the oldest merged.
void next_window(std::deque<PointCloud>& clouds, std::deque<std::int64_t>& stamps,
                 const PointCloud& obs, std::int64_t stamp_ns, const SlidingWindowParams& swp) {
  const std::size_t n = static_cast<std::size_t>(std::max(1, swp.window));
  if (swp.stamp_order && clouds.size() > 1) {
    std::vector<std::size_t> order(clouds.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return stamps[a] < stamps[b]; });
    std::deque<PointCloud> c;
    std::deque<std::int64_t> t;
    for (std::size_t i : order) {
      c.push_back(std::move(clouds[i]));
      t.push_back(stamps[i]);
    }
    clouds = std::move(c);
    stamps = std::move(t);
  }
  clouds.push_back(obs);
  stamps.push_back(stamp_ns);
  while (clouds.size() > n) {
    clouds.pop_front();
    stamps.pop_front();
  }
}

/// On the room's floor, ceiling or a bounding wall plane (within `d`).
bool on_room_shell(const Eigen::Vector3f& p, const RoomBounds& b, double d) {
  const Eigen::Vector3d x = p.cast<double>();
  if (std::abs(x.z() - b.floor_z) < d || std::abs(x.z() - b.ceiling_z) < d) return true;
  if (b.from_walls)
    for (const Eigen::Vector4d& w : b.walls)
      if (std::abs(w.head<3>().dot(x) + w.w()) < d) return true;
  return false;
}

/// Indices into `base` of the points of `clusters` (indices into the difference cloud whose
/// points are base[diff[i]]) that are flagged.
std::vector<std::size_t> flagged_points(const std::vector<std::vector<std::size_t>>& clusters,
                                        const std::vector<char>& flag,
                                        const std::vector<std::size_t>& diff) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < clusters.size(); ++k)
    if (flag[k])
      for (std::size_t i : clusters[k]) out.push_back(diff[i]);
  return out;
}

/// The points of `obs` at `candidates` that are not `excluded`, lie on the room's shell (within
/// `shell_distance`) and are farther than `far_distance` from every `metaroom` point: the shell
/// samples the meta-room lacks (empty when the difference fails).
PointCloud shell_points_missing(const PointCloud& obs, const std::vector<std::size_t>& candidates,
                                const std::vector<char>& excluded, const RoomBounds& bounds,
                                double shell_distance, const PointCloud& metaroom,
                                double far_distance) {
  std::vector<std::size_t> shell;
  for (std::size_t i : candidates)
    if (!excluded[i] && on_room_shell(obs.xyz[i], bounds, shell_distance)) shell.push_back(i);
  if (shell.empty()) return {};
  const PointCloud on_shell = select(obs, shell);
  DifferenceParams far;
  far.distance = far_distance;
  const DifferenceResult missing = difference(on_shell, metaroom, far);
  return missing.ok ? select(on_shell, missing.indices) : PointCloud{};
}

/// OcclusionParams::structure_band: of `candidates` (indices into `obs`), those to add: all but
/// the points on the room's shell (within `shell_distance`) with a meta-room point within
/// `band`. The shell is static (paper IV-A) and already in the meta-room there; a sample 1-3 cm
/// off it is its depth noise seen again, which the occlusion rule takes for surface "behind" the
/// meta-room and the window for a recurring cluster (a far corner joined at a quiet update).
std::vector<std::size_t> outside_shell_band(const PointCloud& obs,
                                            const std::vector<std::size_t>& candidates,
                                            const RoomBounds& bounds, double shell_distance,
                                            const PointCloud& metaroom, double band) {
  std::vector<std::size_t> shell, out;
  for (std::size_t i : candidates)
    (on_room_shell(obs.xyz[i], bounds, shell_distance) ? shell : out).push_back(i);
  if (shell.empty() || metaroom.empty()) return candidates;
  DifferenceParams near;
  near.distance = band;
  const DifferenceResult far = difference(select(obs, shell), metaroom, near);
  if (!far.ok) return candidates;
  for (std::size_t j : far.indices) out.push_back(shell[j]);
  std::sort(out.begin(), out.end());
  return out;
}

/// OcclusionParams::structure_band on a cloud of additions (the window's): the points to keep,
/// in order; `left_out` counts the others.
PointCloud without_shell_band(const PointCloud& added, const RoomBounds& bounds,
                              const OcclusionParams& op, const PointCloud& metaroom,
                              std::size_t& left_out) {
  std::vector<std::size_t> all(added.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  const std::vector<std::size_t> kept =
      outside_shell_band(added, all, bounds, op.structure_distance, metaroom, op.structure_band);
  left_out += added.size() - kept.size();
  return kept.size() < added.size() ? select(added, kept) : added;
}

/// `added` without the points `refuse` marks (the band rules refuse the window's clusters whole).
PointCloud without_refused(const PointCloud& added, const std::vector<char>& refuse) {
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < added.size(); ++i)
    if (!refuse[i]) kept.push_back(i);
  return kept.size() < added.size() ? select(added, kept) : added;
}

/// OcclusionParams::window_band_share: the window's additions without the clusters (its
/// connected components at the clustering tolerance: the window's own clusters, which are
/// components of one difference cloud) that lie (nearly) wholly in the shell's noise band: on
/// the shell with a `metaroom` point within band_cluster_distance. The shell is static (paper
/// IV-A) and held already; a far wall's band recurs at every view, so the window (IV-C) takes
/// it for a static cluster left out. Whole clusters only: a furniture face standing on a wall
/// is partly band-shaped and must still join. `clusters` / `points` count what was refused.
PointCloud without_window_band_clusters(const PointCloud& added, const RoomBounds& bounds,
                                        const OcclusionParams& op, double tolerance,
                                        const PointCloud& metaroom, std::size_t& clusters,
                                        std::size_t& points) {
  if (added.empty() || metaroom.empty()) return added;
  std::vector<std::size_t> all(added.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  const std::vector<std::size_t> off_band = outside_shell_band(
      added, all, bounds, op.structure_distance, metaroom, op.band_cluster_distance);
  std::vector<char> in_band(added.size(), 1);
  for (std::size_t i : off_band) in_band[i] = 0;
  const ClusteringResult parts =
      cluster_euclidean(added, tolerance, 1, std::numeric_limits<int>::max());
  if (!parts.ok) return added;
  std::vector<char> refuse(added.size(), 0);
  for (const auto& c : parts.clusters) {
    std::size_t band = 0;
    for (std::size_t i : c) band += in_band[i];
    if (static_cast<double>(band) < op.window_band_share * static_cast<double>(c.size())) continue;
    for (std::size_t i : c) refuse[i] = 1;
    ++clusters;
    points += c.size();
  }
  return without_refused(added, refuse);
}

std::uint64_t cube_key(const Eigen::Vector3f& p, double voxel);

/// Signed distance of `p` to the nearest of the room's floor, ceiling and bounding walls:
/// negative beyond it (below the floor, above the ceiling, behind a wall).
double signed_shell_distance(const Eigen::Vector3f& p, const RoomBounds& b) {
  const Eigen::Vector3d x = p.cast<double>();
  double best = x.z() - b.floor_z;
  const auto consider = [&](double d) {
    if (std::abs(d) < std::abs(best)) best = d;
  };
  consider(b.ceiling_z - x.z());
  if (b.from_walls)
    for (const Eigen::Vector4d& w : b.walls) consider(w.head<3>().dot(x) + w.w());
  return best;
}

/// OcclusionParams::window_layer_band: the window's additions without the clusters (connected
/// components at the clustering tolerance, as in without_window_band_clusters) of which at
/// least window_layer_band_share lie in the shell's band (on the shell, a `core` point within
/// band_cluster_distance) at a spot the published layer holds (a layer sample within
/// window_layer_band) and that at least as many views as the `window` holds had seen before
/// this one (the layer's view cells, shell_layer_view_cell). There the published meta-room holds
/// the shell already (IV-A: static), and the core had a whole window's views to take that spot's
/// band: a cluster recurring there now is the far wall's depth noise seen again, which the
/// window (IV-C) takes for a static cluster left out (office-week seed 3 obs 10: a far corner's
/// 6,713 points, supported by two views of five, one of them on 7 % of it). A spot seen by fewer
/// views still takes its band into the core, which keeps later views' noise within the
/// difference threshold (the lesson of window_band_share, which refused it everywhere).
/// `trace` gets every cluster judged; `clusters` / `points` count what was refused.
PointCloud without_window_band_in_layer(const PointCloud& added, const RoomBounds& bounds,
                                        const OcclusionParams& op, double tolerance,
                                        const PointCloud& core, const ShellLayer& layer,
                                        const Eigen::Vector3f& origin, int window,
                                        std::vector<UpdateResult::WindowBandCluster>& trace,
                                        std::size_t& clusters, std::size_t& points) {
  if (added.empty() || core.empty()) return added;
  // The views that saw each point's spot before this one (shell_layer_view_cell; without it
  // every observation merged counts): more than a window's worth and the core had its chance.
  std::vector<char> saturated(added.size(), 0);
  for (std::size_t i = 0; i < added.size(); ++i) {
    if (!(op.shell_layer_view_cell > 0.0)) {
      saturated[i] = 1;  // no view counts: the layer's own count and share alone
      continue;
    }
    const auto v = layer.views.find(cube_key(added.xyz[i], op.shell_layer_view_cell));
    saturated[i] = v != layer.views.end() &&
                   v->second.observations >= static_cast<std::uint32_t>(std::max(1, window));
  }
  std::vector<std::size_t> all(added.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  std::vector<char> on_shell(added.size(), 0), in_band(added.size(), 1), in_layer(added.size(), 0);
  for (std::size_t i = 0; i < added.size(); ++i)
    on_shell[i] = on_room_shell(added.xyz[i], bounds, op.structure_distance);
  for (std::size_t i : outside_shell_band(added, all, bounds, op.structure_distance, core,
                                          op.band_cluster_distance))
    in_band[i] = 0;
  if (!layer.points.empty()) {
    DifferenceParams near;
    near.distance = op.window_layer_band;
    const DifferenceResult far = difference(added, layer.points, near);
    if (!far.ok) return added;
    std::fill(in_layer.begin(), in_layer.end(), 1);
    for (std::size_t i : far.indices) in_layer[i] = 0;
  }
  const ClusteringResult parts =
      cluster_euclidean(added, tolerance, 1, std::numeric_limits<int>::max());
  if (!parts.ok) return added;
  std::vector<char> refuse(added.size(), 0);
  for (const auto& c : parts.clusters) {
    UpdateResult::WindowBandCluster t;
    t.points = c.size();
    std::unordered_map<std::uint32_t, std::size_t> labels;
    std::size_t shell = 0, band = 0, lay = 0, both = 0, beyond = 0;
    for (std::size_t i : c) {
      t.range += (added.xyz[i] - origin).norm();
      shell += on_shell[i];
      band += in_band[i];
      lay += in_layer[i];
      both += in_band[i] && in_layer[i] && saturated[i];
      beyond += on_shell[i] && signed_shell_distance(added.xyz[i], bounds) < 0.0;
      if (added.has_label()) ++labels[added.label[i]];
    }
    std::size_t most = 0;
    for (const auto& [l, n] : labels)
      if (n > most) most = n, t.label = l;
    const double n = static_cast<double>(c.size());
    t.range /= n;
    t.on_shell = shell / n;
    t.band = band / n;
    t.in_layer = lay / n;
    t.band_layer = both / n;
    t.beyond = beyond / n;
    t.refused = t.band_layer >= op.window_layer_band_share;
    trace.push_back(t);
    if (!t.refused) continue;
    for (std::size_t i : c) refuse[i] = 1;
    ++clusters;
    points += c.size();
  }
  return without_refused(added, refuse);
}

/// OcclusionParams::occlusion_band_share: the C2 clusters flagged for addition (`add`, per
/// cluster of `clusters`, indices into the difference cloud whose points are obs[diff[i]]) that
/// lie (nearly) wholly in the shell's band are unflagged: the shell seen again in its depth
/// noise behind content that left is "behind" the meta-room (Algorithm 1) but no new surface.
/// `clusters_out` / `points` count what was unflagged.
void unflag_band_additions(const std::vector<std::vector<std::size_t>>& clusters,
                           std::vector<char>& add, const std::vector<std::size_t>& diff,
                           const PointCloud& obs, const RoomBounds& bounds,
                           const OcclusionParams& op, const PointCloud& metaroom,
                           std::size_t& clusters_out, std::size_t& points) {
  const std::vector<std::size_t> flagged = flagged_points(clusters, add, diff);
  if (flagged.empty() || metaroom.empty()) return;
  const std::vector<std::size_t> off_band = outside_shell_band(
      obs, flagged, bounds, op.structure_distance, metaroom, op.band_cluster_distance);
  std::vector<char> in_band(obs.size(), 0);
  for (std::size_t i : flagged) in_band[i] = 1;
  for (std::size_t i : off_band) in_band[i] = 0;
  for (std::size_t k = 0; k < clusters.size(); ++k) {
    if (!add[k]) continue;
    std::size_t band = 0;
    for (std::size_t i : clusters[k]) band += in_band[diff[i]];
    if (static_cast<double>(band) < op.occlusion_band_share * clusters[k].size()) continue;
    add[k] = 0;
    ++clusters_out;
    points += clusters[k].size();
  }
}

/// OcclusionParams::removal_keeps_shell: of `to_remove` (indices into `metaroom`), those off the
/// room's shell (farther than `shell_distance` from the floor, the ceiling and every bounding
/// wall). The shell is static by definition (paper IV-A): a C1 cluster that left (a box) is
/// connected to the floor it stood on, and removing that floor with it only makes the next
/// views add it back. `kept` counts the shell points left in place.
std::vector<std::size_t> removals_off_shell(const std::vector<std::size_t>& to_remove,
                                            const PointCloud& metaroom, const RoomBounds& bounds,
                                            double shell_distance, std::size_t& kept) {
  std::vector<std::size_t> out;
  out.reserve(to_remove.size());
  for (std::size_t i : to_remove)
    if (!on_room_shell(metaroom.xyz[i], bounds, shell_distance)) out.push_back(i);
  kept += to_remove.size() - out.size();
  return out;
}

/// The shell samples of `obs` outside every dynamic cluster that are `far_distance` or more from
/// the meta-room's core: what densification and the shell layer take from an observation.
PointCloud shell_samples_outside_clusters(const PointCloud& obs,
                                          const DynamicClustersResult& dynamic,
                                          const MetaRoom& room, const OcclusionParams& op,
                                          double far_distance) {
  std::vector<char> in_cluster(obs.size(), 0);
  for (const DynamicCluster& c : dynamic.clusters)
    for (std::size_t i : c.indices) in_cluster[i] = 1;
  std::vector<std::size_t> all(obs.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  return shell_points_missing(obs, all, in_cluster, room.bounds, op.structure_distance, room.cloud,
                              far_distance);
}

/// The layer's cube of `p`: 21 bits per axis (+-10 km at 1 cm), a fixed map-frame grid, the same
/// for every order of the observations.
std::uint64_t cube_key(const Eigen::Vector3f& p, double voxel) {
  auto c = [&](float v) { return static_cast<std::int64_t>(std::floor(v / voxel)); };
  return cell_key(c(p.x()), c(p.y()), c(p.z()));
}

/// OcclusionParams::shell_layer_view_cell: the shell samples of `obs` outside every dynamic
/// cluster, at any distance from the core: the spots of the shell this view saw.
PointCloud shell_samples_seen(const PointCloud& obs, const DynamicClustersResult* dynamic,
                              const RoomBounds& bounds, double shell_distance) {
  std::vector<char> in_cluster(obs.size(), 0);
  if (dynamic)
    for (const DynamicCluster& c : dynamic->clusters)
      for (std::size_t i : c.indices) in_cluster[i] = 1;
  std::vector<std::size_t> shell;
  for (std::size_t i = 0; i < obs.size(); ++i)
    if (!in_cluster[i] && on_room_shell(obs.xyz[i], bounds, shell_distance)) shell.push_back(i);
  return select(obs, shell);
}

/// Counts `seen` (shell_samples_seen) into the layer's view cells of side `cell`, at most once
/// per cell and update (OcclusionParams::shell_layer_view_cell): every cell within one cell of a
/// sample's, since a far surface sampled every few cm leaves some cells of the spot a view saw
/// without a sample of that view.
void count_shell_views(ShellLayer& layer, const PointCloud& seen, double cell,
                       std::uint64_t version) {
  std::unordered_set<std::uint64_t> own;
  for (const Eigen::Vector3f& p : seen.xyz)
    if (p.allFinite()) own.insert(cube_key(p, cell));
  constexpr std::uint64_t kAxis = 0x1fffffull;  // cube_key's 21 bits per axis
  for (const std::uint64_t key : own) {
    const std::uint64_t x = key >> 42, y = (key >> 21) & kAxis, z = key & kAxis;
    for (std::uint64_t dx = 0; dx < 3; ++dx)
      for (std::uint64_t dy = 0; dy < 3; ++dy)
        for (std::uint64_t dz = 0; dz < 3; ++dz) {
          const std::uint64_t k = (((x + dx - 1) & kAxis) << 42) | (((y + dy - 1) & kAxis) << 21) |
                                  ((z + dz - 1) & kAxis);
          ShellLayer::Views& v = layer.views[k];
          if (v.last == version) continue;
          v.last = version;
          ++v.observations;
        }
  }
}

/// Counts this update's shell samples into the layer's cubes (at most once per cube and
/// update) and publishes a cube's first sample when the cube reaches `min_observations` and
/// `min_fraction` of the `version` observations merged so far, or with `view_cell` > 0 of the
/// observations that saw its spot (count_shell_views, counted before). The sample never changes
/// after. Returns the number of points published.
std::size_t add_to_shell_layer(ShellLayer& layer, const PointCloud& samples, double voxel,
                               int min_observations, double min_fraction, std::uint64_t version,
                               double view_cell = 0.0) {
  std::size_t published = 0;
  const std::uint32_t need = static_cast<std::uint32_t>(std::max(1, min_observations));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::uint64_t key = cube_key(samples.xyz[i], voxel);
    auto [it, fresh] = layer.cube.try_emplace(key, layer.candidates.size());
    const std::size_t k = it->second;
    if (fresh) {
      layer.candidates.push_from(samples, i);
      layer.seen.push_back(0);
      layer.last.push_back(0);
      layer.entered.push_back(0);
    }
    if (layer.last[k] == version) continue;  // this observation counted it already
    layer.last[k] = version;
    // The share only rises when the cube is hit, so checking here is checking at every update.
    std::uint64_t views = version;
    if (view_cell > 0.0) {
      const auto v = layer.views.find(cube_key(samples.xyz[i], view_cell));
      views = v == layer.views.end() ? 1 : std::max<std::uint64_t>(1, v->second.observations);
    }
    if (++layer.seen[k] >= need && !layer.entered[k] &&
        static_cast<double>(layer.seen[k]) >= min_fraction * static_cast<double>(views)) {
      layer.entered[k] = 1;
      layer.points.push_from(layer.candidates, k);
      ++published;
    }
  }
  return published;
}

/// Counts `key` once for meta-room version `version`.
void count_once(std::unordered_map<std::uint64_t, FillEvidence::Count>& counts, std::uint64_t key,
                std::uint64_t version) {
  FillEvidence::Count& c = counts[key];
  if (c.last == version) return;
  c.last = version;
  ++c.observations;
}

SurfaceProjectionParams surface_params(const OcclusionParams& op) {
  SurfaceProjectionParams s;
  s.radius = op.surface_radius;
  s.max_curvature = op.surface_max_curvature;
  s.min_neighbours = op.surface_min_neighbours;
  s.max_shift = op.surface_max_shift;
  return s;
}

/// The plane fit of the hole rules' lateral test: the publication's (PublishParams), at 4 cm when
/// the publication fits none.
SurfaceProjectionParams lateral_plane_params(const PublishParams& publish) {
  SurfaceProjectionParams sp;
  sp.radius = publish.surface_radius > 0.0 ? publish.surface_radius : 0.04;
  sp.max_curvature = publish.surface_max_curvature;
  sp.min_neighbours = publish.surface_min_neighbours;
  sp.max_shift = publish.surface_max_shift;
  return sp;
}

/// How far from a sample lateral_holes() reads its clouds: the plane radius, and `hole` beyond
/// the sample once moved onto its plane (a move of at most max_shift).
double lateral_reach(double hole, const PublishParams& publish) {
  const SurfaceProjectionParams sp = lateral_plane_params(publish);
  return std::max(sp.radius, hole + std::max(0.0, sp.max_shift));
}

/// The points of `cloud` within lateral_reach() of `samples` (and some farther: indices_near).
/// lateral_holes() reads nothing else, and its planes and differences are the same on them bit
/// for bit (a plane's moments are summed in an order of position, core/surface.hpp), so the hole
/// rules need not sort the whole meta-room around a few thousand samples.
PointCloud near_lateral(const PointCloud& cloud, const PointCloud& samples, double hole,
                        const PublishParams& publish) {
  return select(cloud, indices_near(cloud, samples, lateral_reach(hole, publish)));
}

/// The publication's plane test of the hole rules: `moved` (a view's samples in a hole of
/// `published`) moved onto the local planes of `reference` (the published cloud and the view's
/// own samples) as the publication would (PublishParams), and of those on a plane (a sample on
/// none is an edge or a sparse spot: left out) the indices into `moved` that still lie `hole` or
/// more from `published`: the lateral holes (across a sheet the band lands on the plane next to
/// the points already there). `reference` and `published` need hold only their points within
/// lateral_reach() of `moved` (near_lateral). Empty when a stage fails.
std::vector<std::size_t> lateral_holes(const PointCloud& reference, PointCloud& moved,
                                       const PointCloud& published, double hole,
                                       const PublishParams& publish) {
  const SurfaceProjectionParams sp = lateral_plane_params(publish);
  std::vector<std::size_t> all(moved.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  std::vector<char> projected;
  if (!project_onto_local_planes(reference, moved, all, sp, &projected).ok) return {};
  std::vector<std::size_t> planar;
  for (std::size_t i = 0; i < moved.size(); ++i)
    if (projected[i]) planar.push_back(i);
  DifferenceParams gap;
  gap.distance = hole;
  const DifferenceResult lateral = difference(select(moved, planar), published, gap);
  if (!lateral.ok) return {};
  std::vector<std::size_t> out;
  out.reserve(lateral.indices.size());
  for (const std::size_t j : lateral.indices) out.push_back(planar[j]);
  return out;
}

/// OcclusionParams::shell_layer_hole: this update's layer candidates (`samples`, counted by
/// add_to_shell_layer() before) whose cube has not entered, and that lie `hole` or more from
/// every core and layer point both as sampled and once moved onto the local plane of the
/// published cloud and this view's held samples, enter now. The count and share rules keep the
/// noise band's tail out (Table I, session 6), but they also hold back a view's samples of a sparse
/// spot that another order's core took unconditionally from the same view (BENCHMARKS.md issue 4,
/// "Session 13 (hole)"). Across the sheet the band lands on the plane next to the core, so only
/// lateral holes enter. Returns the number of points published.
std::size_t fill_shell_layer_holes(ShellLayer& layer, const PointCloud& samples,
                                   const PointCloud& core, double voxel, double hole,
                                   const PublishParams& publish) {
  std::vector<std::size_t> held;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto it = layer.cube.find(cube_key(samples.xyz[i], voxel));
    if (it != layer.cube.end() && !layer.entered[it->second]) held.push_back(i);
  }
  if (held.empty() || !(hole > 0.0)) return 0;
  // `hole` or more from the published cloud (core and layer): (candidates (-) core) (-) layer,
  // the same set as one difference with their union, without copying the meta-room.
  DifferenceParams gap;
  gap.distance = hole;
  const PointCloud candidates = select(samples, held);
  const DifferenceResult off_core = difference(candidates, core, gap);
  if (!off_core.ok || off_core.indices.empty()) return 0;
  const DifferenceResult off_layer =
      difference(select(candidates, off_core.indices), layer.points, gap);
  if (!off_layer.ok || off_layer.indices.empty()) return 0;
  std::vector<std::size_t> far;  // into candidates
  far.reserve(off_layer.indices.size());
  for (const std::size_t j : off_layer.indices) far.push_back(off_core.indices[j]);
  PointCloud moved = select(candidates, far);
  // What the publication fits its planes to, near these samples (near_lateral): the published
  // cloud and this view's held samples, so a spot the core lacks (a hole wider than the plane
  // radius) is fitted to the view's own sampling of it.
  PointCloud published = near_lateral(core, moved, hole, publish);
  append(published, near_lateral(layer.points, moved, hole, publish));
  PointCloud reference = published;
  append(reference, near_lateral(candidates, moved, hole, publish));
  std::size_t entered = 0;
  for (const std::size_t m : lateral_holes(reference, moved, published, hole, publish)) {
    const std::size_t i = far[m];
    const std::size_t k = layer.cube.at(cube_key(candidates.xyz[i], voxel));
    if (layer.entered[k]) continue;  // two held samples of one cube
    layer.entered[k] = 1;
    layer.points.push_from(layer.candidates, k);
    ++entered;
  }
  return entered;
}

/// OcclusionParams::furniture_hole_min_size: per sample of `samples`, 1 when every component of
/// the core next to it (core points off the room's shell, joined through touching cubes of side
/// `cube`; "next to": a cube of the sample's own 3x3x3) spans `min_size` or more, horizontally
/// (the diagonal of its bounding rectangle, the narrowest of four orientations 22.5 degrees
/// apart) or vertically: static furniture (desks, cupboards, shelves) rather than something that
/// moves (chairs, bins, boxes, a person: object-sized, paper IV-C's semi-dynamic objects). A
/// moving thing the first view absorbed into the core must not have its faces filled: they would
/// stay where it stood, or hide it when it comes back (BENCHMARKS.md issue 4, "Session 16
/// (furniture)"). From the core alone, so the same for any order that holds the same core.
std::vector<char> on_furniture_sized(const PointCloud& core, const RoomBounds& bounds,
                                     double shell_distance, const PointCloud& samples, double cube,
                                     double min_size) {
  using Cube = std::array<std::int64_t, 3>;
  auto cube_of = [&](const Eigen::Vector3f& p) {
    return Cube{static_cast<std::int64_t>(std::floor(p.x() / cube)),
                static_cast<std::int64_t>(std::floor(p.y() / cube)),
                static_cast<std::int64_t>(std::floor(p.z() / cube))};
  };
  auto key = [](const Cube& c) { return cell_key(c[0], c[1], c[2]); };
  std::unordered_map<std::uint64_t, std::size_t> index;  // occupied cube -> its slot
  std::vector<Cube> cubes;
  for (const Eigen::Vector3f& p : core.xyz) {
    if (on_room_shell(p, bounds, shell_distance)) continue;
    const Cube c = cube_of(p);
    if (index.emplace(key(c), cubes.size()).second) cubes.push_back(c);
  }
  constexpr int kTurns = 4;  // orientations of the bounding rectangle, 22.5 degrees apart
  std::array<double, kTurns> cs{}, sn{};
  for (int t = 0; t < kTurns; ++t) {
    cs[t] = std::cos(t * M_PI / 8.0);
    sn[t] = std::sin(t * M_PI / 8.0);
  }
  std::vector<int> component(cubes.size(), -1);
  std::vector<char> big;  // per component
  // Grows the component of cube `seed` until it spans min_size (then it is furniture-sized and
  // the rest of it need not be visited: a later seed that meets its cubes stops there too).
  auto grow = [&](std::size_t seed) {
    const int id = static_cast<int>(big.size());
    big.push_back(0);
    std::array<double, kTurns> ulo, uhi, vlo, vhi;
    ulo.fill(1e30);
    vlo.fill(1e30);
    uhi.fill(-1e30);
    vhi.fill(-1e30);
    double zlo = 1e30, zhi = -1e30;
    std::vector<std::size_t> queue{seed};
    component[seed] = id;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Cube& c = cubes[queue[q]];
      const double x = static_cast<double>(c[0]) * cube, y = static_cast<double>(c[1]) * cube,
                   z = static_cast<double>(c[2]) * cube;
      zlo = std::min(zlo, z);
      zhi = std::max(zhi, z);
      double diag = 1e30;
      for (int t = 0; t < kTurns; ++t) {
        const double u = x * cs[t] + y * sn[t], v = -x * sn[t] + y * cs[t];
        ulo[t] = std::min(ulo[t], u);
        uhi[t] = std::max(uhi[t], u);
        vlo[t] = std::min(vlo[t], v);
        vhi[t] = std::max(vhi[t], v);
        diag = std::min(diag, std::hypot(uhi[t] - ulo[t] + cube, vhi[t] - vlo[t] + cube));
      }
      if (diag >= min_size || zhi - zlo + cube >= min_size) {
        big[id] = 1;
        return;
      }
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz) {
            const auto it = index.find(key(Cube{c[0] + dx, c[1] + dy, c[2] + dz}));
            if (it == index.end()) continue;
            const int other = component[it->second];
            if (other == id) continue;
            if (other >= 0) {  // only a component cut short (furniture-sized) is left unvisited
              big[id] = big[other];
              return;
            }
            component[it->second] = id;
            queue.push_back(it->second);
          }
    }
  };
  std::vector<char> sized(samples.size(), 0);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Cube c = cube_of(samples.xyz[i]);
    bool any = false, all = true;
    for (std::int64_t dx = -1; dx <= 1 && all; ++dx)
      for (std::int64_t dy = -1; dy <= 1 && all; ++dy)
        for (std::int64_t dz = -1; dz <= 1 && all; ++dz) {
          const auto it = index.find(key(Cube{c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == index.end()) continue;
          if (component[it->second] < 0) grow(it->second);
          any = true;
          all = big[static_cast<std::size_t>(component[it->second])] != 0;
        }
    sized[i] = any && all;
  }
  return sized;
}

/// The furniture-hole and coplanar-patch rules' candidates: this view's samples off the room's
/// shell and in no dynamic cluster that lie `gap` or more from every core and layer point.
PointCloud unheld_samples(const PointCloud& obs, const DynamicClustersResult& dynamic,
                          const MetaRoom& room, double shell_distance, double gap) {
  std::vector<char> in_cluster(obs.size(), 0);
  for (const DynamicCluster& c : dynamic.clusters)
    for (std::size_t i : c.indices) in_cluster[i] = 1;
  std::vector<std::size_t> off_shell;
  for (std::size_t i = 0; i < obs.size(); ++i)
    if (!in_cluster[i] && !on_room_shell(obs.xyz[i], room.bounds, shell_distance))
      off_shell.push_back(i);
  if (off_shell.empty() || room.cloud.empty()) return {};
  // (samples (-) core) (-) layer: one difference with their union, without copying the core.
  DifferenceParams far_params;
  far_params.distance = gap;
  const PointCloud samples = select(obs, off_shell);
  const DifferenceResult off_core = difference(samples, room.cloud, far_params);
  if (!off_core.ok || off_core.indices.empty()) return {};
  const PointCloud beyond = select(samples, off_core.indices);
  const DifferenceResult far = difference(beyond, room.shell_layer.points, far_params);
  if (!far.ok || far.indices.empty()) return {};
  return select(beyond, far.indices);
}

/// The points of `candidates` still `gap` from the published cloud (the room's core and layer)
/// once moved onto its local plane (with the candidates among the plane's points): a lateral
/// hole, not the depth band across the sheet. Returns them as moved onto the plane.
PointCloud in_lateral_holes(const MetaRoom& room, PointCloud candidates, double gap,
                            const PublishParams& publish) {
  PointCloud near = near_lateral(room.cloud, candidates, gap, publish);  // the published cloud
  append(near, near_lateral(room.shell_layer.points, candidates, gap, publish));
  PointCloud reference = near;
  append(reference, candidates);
  const std::vector<std::size_t> lateral = lateral_holes(reference, candidates, near, gap, publish);
  return select(candidates, lateral);
}

/// OcclusionParams::furniture_hole: the samples of `obs` off the room's shell (farther than
/// `shell_distance` from its bounds) and in no dynamic cluster that lie `hole` or more from every
/// point of the published cloud (core and layer), within `reach` of a core point, and still
/// `hole` or more from it once moved onto its local plane (PublishParams; fitted to the
/// published cloud and these samples): the lateral holes of the furniture faces the core holds.
/// The core takes a face's samples from the first view that saw it and a later view's samples of
/// it only as a new cluster, so without this two orders keep two samplings of one face, 1-3 cm
/// apart at 2-4 m (paper Table I; BENCHMARKS.md issue 4, "Session 15 (furniture)"). Across the
/// face a sample lands on the plane next to the core (no hole), and beyond `reach` nothing
/// enters: no new object joins here. Returns the samples as moved onto the plane.
PointCloud furniture_hole_samples(const PointCloud& obs, const DynamicClustersResult& dynamic,
                                  const MetaRoom& room, double shell_distance, double hole,
                                  double reach, double min_size, double join,
                                  const PublishParams& publish) {
  const PointCloud holes = unheld_samples(obs, dynamic, room, shell_distance, hole);
  if (holes.empty()) return {};
  DifferenceParams near;
  near.distance = reach;
  std::vector<char> beyond(holes.size(), 0);  // no core point within reach: not a held face
  const DifferenceResult out = difference(holes, room.cloud, near);
  if (!out.ok) return {};
  for (std::size_t i : out.indices) beyond[i] = 1;
  std::vector<std::size_t> held;
  for (std::size_t i = 0; i < holes.size(); ++i)
    if (!beyond[i]) held.push_back(i);
  if (held.empty()) return {};
  PointCloud moved = select(holes, held);
  if (min_size > 0.0) {  // only the faces of static furniture: a chair absorbed stays as seen
    const std::vector<char> sized =
        on_furniture_sized(room.cloud, room.bounds, shell_distance, moved, join, min_size);
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < moved.size(); ++i)
      if (sized[i]) keep.push_back(i);
    if (keep.empty()) return {};
    moved = select(moved, keep);
  }
  return in_lateral_holes(room, moved, hole, publish);
}

/// OcclusionParams::coplanar_patch: the components (clustering tolerance, at least
/// coplanar_patch_min_points) of this view's samples off the room's shell and in no dynamic
/// cluster that lie `gap` or more from every core and layer point, and that continue a plane the
/// core holds beside them: the core points within coplanar_patch_reach of the component have a
/// RANSAC plane (coplanar_patch distance) holding coplanar_patch_face_share of them, and at least
/// coplanar_patch_share of the component lies within that distance of it. Those samples, kept
/// where they are still `gap` from the published cloud once moved onto its local plane (a
/// lateral hole, not the depth band across the sheet), join the core. A desk top seen from the
/// sweep's height at a grazing angle is sampled in patches that differ per view; the first
/// view's patch is the core's, and a later view's patch beside it is a new cluster behind
/// nothing (paper Algorithm 1 keeps it out) that the other views do not sample again, so the
/// sliding window (IV-C) never re-adds it either: two orders then hold two different tops
/// (Table I; BENCHMARKS.md issue 4, "Session 16 (patches)"). A thing standing on the top (a cup,
/// a laptop) stands off its plane; a component that touches no held face is left to IV-C.
/// Returns the samples as moved onto the plane.
PointCloud coplanar_patch_samples(const PointCloud& obs, const DynamicClustersResult& dynamic,
                                  const MetaRoom& room, const OcclusionParams& op,
                                  const ClusteringParams& clustering, double gap,
                                  const PublishParams& publish) {
  const PointCloud candidates = unheld_samples(obs, dynamic, room, op.structure_distance, gap);
  if (candidates.empty()) return {};
  const int min_points = std::max(3, op.coplanar_patch_min_points);
  const ClusteringResult comps =
      cluster_euclidean(candidates, clustering.tolerance, min_points, clustering.max_points);
  if (!comps.ok) return {};
  const float reach = static_cast<float>(op.coplanar_patch_reach);
  DifferenceParams reach_params;
  reach_params.distance = op.coplanar_patch_reach;
  PointCloud accepted;
  for (const std::vector<std::size_t>& comp : comps.clusters) {
    const PointCloud pts = select(candidates, comp);
    // The held face beside it: the core points within reach (a box first, then the distance).
    Eigen::Vector3f lo = pts.xyz.front(), hi = pts.xyz.front();
    for (const Eigen::Vector3f& x : pts.xyz) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    lo.array() -= reach;
    hi.array() += reach;
    std::vector<std::size_t> boxed;
    for (std::size_t i = 0; i < room.cloud.size(); ++i) {
      const Eigen::Vector3f& x = room.cloud.xyz[i];
      if ((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all()) boxed.push_back(i);
    }
    if (boxed.size() < static_cast<std::size_t>(min_points)) continue;
    const PointCloud box = select(room.cloud, boxed);
    const DifferenceResult away = difference(box, pts, reach_params);
    if (!away.ok) continue;
    std::vector<char> is_away(box.size(), 0);
    for (std::size_t i : away.indices) is_away[i] = 1;
    PointCloud face;
    for (std::size_t i = 0; i < box.size(); ++i)
      if (!is_away[i]) face.xyz.push_back(box.xyz[i]);
    if (face.size() < static_cast<std::size_t>(min_points)) continue;
    // One plane holds most of the held face there (not an edge, a corner or clutter).
    const std::vector<int> inliers = plane_inliers(face, op.coplanar_patch);
    if (inliers.size() <
        static_cast<std::size_t>(op.coplanar_patch_face_share * static_cast<double>(face.size())))
      continue;
    std::vector<Eigen::Vector3f> on;
    on.reserve(inliers.size());
    for (int i : inliers) on.push_back(face.xyz[static_cast<std::size_t>(i)]);
    const PlaneFit plane = fit_plane(on);
    if (!plane.ok) continue;
    std::vector<std::size_t> coplanar;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (std::abs(plane.normal.dot(pts.xyz[i].cast<double>() - plane.centre)) <= op.coplanar_patch)
        coplanar.push_back(i);
    if (coplanar.size() <
        static_cast<std::size_t>(op.coplanar_patch_share * static_cast<double>(pts.size())))
      continue;  // the component stands off the face: something on it, or another surface
    append(accepted, select(pts, coplanar));
  }
  if (accepted.empty()) return {};
  return in_lateral_holes(room, accepted, gap, publish);
}

/// Fill bridges (OcclusionParams::surface_fill_bridge): points between two of this view's
/// samples on the surface (`on_surface`), moved onto the meta-room's local planes and kept where
/// that moved them by at most surface_fill / 2 (the segment lay on the plane, not across an edge)
/// and where no sample of the view lies within surface_fill / 2 (it is there already).
PointCloud bridged_fill(const PointCloud& on_surface, const MetaRoom& room,
                        const OcclusionParams& op) {
  PointCloud bridged = bridge_samples(on_surface, op.surface_fill_bridge, op.surface_fill, 8);
  if (bridged.empty()) return bridged;
  DifferenceParams half;
  half.distance = 0.5 * op.surface_fill;
  const DifferenceResult fresh = difference(bridged, on_surface, half);
  if (!fresh.ok) return PointCloud{};
  bridged = select(bridged, fresh.indices);
  const PointCloud before = bridged;
  std::vector<std::size_t> all(bridged.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  std::vector<char> projected;
  const SurfaceProjectionResult sp =
      project_onto_local_planes(room.cloud, bridged, all, surface_params(op), &projected);
  if (!sp.ok) return PointCloud{};
  std::vector<std::size_t> keep;
  const float limit = static_cast<float>(0.5 * op.surface_fill);
  for (std::size_t i = 0; i < bridged.size(); ++i)
    if (projected[i] && (bridged.xyz[i] - before.xyz[i]).norm() <= limit &&
        (op.surface_fill_beyond_shell ||
         on_room_shell(bridged.xyz[i], room.bounds, op.structure_distance)))
      keep.push_back(i);
  return select(bridged, keep);
}

/// What one earlier view (a range image around its own sensor origin) saw of `cluster`'s bins:
/// free (its nearest return lies beyond the cluster + margin: it saw through it), present (the
/// nearest return is at the cluster, within the margin), occluded (something nearer), empty (no
/// return at all: beyond the sensor's depth or a dropout, no evidence).
struct ViewTally {
  std::size_t free = 0, present = 0, occluded = 0, empty = 0;
  /// Of the present bins, those whose return lies more than `present_margin` beyond the
  /// cluster (but within the margin): a surface behind it, not the cluster's own.
  std::size_t behind = 0;
};

ViewTally view_tally(const PointCloud& cluster, const SphericalRangeImage& image, double margin,
                     double present_margin = -1.0) {
  const auto m = static_cast<float>(margin);
  const auto pm = static_cast<float>(present_margin);
  std::vector<std::pair<std::uint32_t, float>> br;
  br.reserve(cluster.size());
  for (const auto& p : cluster.xyz) {
    std::uint32_t b = 0;
    float range = 0.f;
    if (image.bin_of(p, b, range)) br.emplace_back(b, range);
  }
  std::sort(br.begin(), br.end());
  ViewTally t;
  for (std::size_t i = 0; i < br.size();) {
    std::size_t j = i;
    while (j < br.size() && br[j].first == br[i].first) ++j;
    const float rmin = image.nearest(br[i].first);
    if (std::isinf(rmin))
      ++t.empty;
    else if (rmin > br[j - 1].second + m)
      ++t.free;
    else if (rmin >= br[i].second - m) {
      ++t.present;
      if (pm >= 0.f && rmin > br[j - 1].second + pm) ++t.behind;
    } else
      ++t.occluded;
    i = j;
  }
  return t;
}

/// Evidence that `cluster` moved to where it stands (SlidingWindowParams::mover_needs_free_space):
/// in one of `earlier`'s range images (each around its own sensor origin), the cluster's bins
/// show free space (the nearest return beyond the cluster + margin) in at least `fraction` of
/// the bins that image can judge (free or present; occluded and empty bins are no evidence),
/// the occlusion rule's C1 test (Algorithm 1) asked of an earlier view.
bool seen_free_in(const PointCloud& cluster, const SphericalRangeImage& image, double margin,
                  double fraction) {
  const ViewTally t = view_tally(cluster, image, margin);
  return t.free > 0 &&
         static_cast<double>(t.free) >= fraction * static_cast<double>(t.free + t.present);
}

bool seen_free_before(const PointCloud& cluster, const std::vector<SphericalRangeImage>& earlier,
                      double margin, double fraction) {
  return std::any_of(earlier.begin(), earlier.end(), [&](const SphericalRangeImage& image) {
    return seen_free_in(cluster, image, margin, fraction);
  });
}

/// The polar angles around `origin` between which `view` holds returns [rad]: where its sweep
/// looked (its tilts). lo > hi for an empty view.
std::pair<double, double> polar_span(const PointCloud& view, const Eigen::Vector3f& origin) {
  double lo = M_PI, hi = 0.0;
  for (const auto& p : view.xyz) {
    const Eigen::Vector3d v = (p - origin).cast<double>();
    const double r = v.norm();
    if (!(r > 1e-6)) continue;
    const double pol = std::acos(std::clamp(v.z() / r, -1.0, 1.0));
    lo = std::min(lo, pol);
    hi = std::max(hi, pol);
  }
  return {lo, hi};
}

/// Rule 5's test with missing returns (SlidingWindowParams::went_no_return): seen_free_in, and a
/// bin with no return at all counts as seen through when every point of `cluster` in it lies at
/// least `margin` inside `depth` (the range filter, observation.max_range) of `origin` and
/// within the view's polar span `span`, and no bin within kNoReturnReach of it holds a return
/// short of those points + margin: a surface there would have returned. A surface that is there
/// but drops out (a desk top or a cupboard's side at a grazing angle, a dark face: office-week
/// seed 1's desk 1009 and cupboard 1011 were refused without this) leaves returns at its range
/// in the bins around. Points on the room's shell (within `shell_distance` of `bounds`) never
/// count: the shell is static (IV-A). Nor does a point whose ray meets its local surface (the
/// PCA normal of its kNormalCell cell) beyond kGrazing of the normal: the camera's returns thin
/// out there anyway (office-week seed 2, desk 1011's top 3.3 m from every viewpoint, 75
/// degrees, dropped out whole in two views and was refused without this; seed 1, a cupboard's
/// sides).
constexpr int kNoReturnReach = 2;  // bins (0.5 degrees each by default) around an empty bin
constexpr double kGrazing = 70.0 * M_PI / 180.0;  // depth dropouts start (simulator and Kinect)
constexpr float kNormalCell = 0.1f;               // [m]
/// The dropout guard of no_return_bins_seen_through: at most this share of the empty bins around
/// a cluster may be due a return from the meta-room's surfaces there.
constexpr double kDropoutShare = 0.25;

/// Per point of `cloud`, the PCA normal of the points in its cell of a `leaf` grid (smallest
/// eigenvector of their covariance); zero where the cell holds fewer than 5 points.
std::vector<Eigen::Vector3f> cell_normals(const PointCloud& cloud, float leaf) {
  const auto key = [leaf](const Eigen::Vector3f& p) {
    const auto c = [leaf](float v) { return static_cast<std::int64_t>(std::floor(v / leaf)); };
    return cell_key(c(p.x()), c(p.y()), c(p.z()));
  };
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  for (std::size_t i = 0; i < cloud.size(); ++i) cells[key(cloud.xyz[i])].push_back(i);
  std::vector<Eigen::Vector3f> normals(cloud.size(), Eigen::Vector3f::Zero());
  for (const auto& [k, idx] : cells) {
    if (idx.size() < 5) continue;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (std::size_t i : idx) mean += cloud.xyz[i];
    mean /= static_cast<float>(idx.size());
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (std::size_t i : idx) cov += (cloud.xyz[i] - mean) * (cloud.xyz[i] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig(cov);
    const Eigen::Vector3f n = eig.eigenvectors().col(0);
    for (std::size_t i : idx) normals[i] = n;
  }
  return normals;
}

/// Of `cluster`'s bins with no return in `image`, those that count as seen through (the rule
/// above seen_free_or_no_return_in). With `expected` (the meta-room's range image around the same
/// origin; OcclusionParams::no_return_seen_through), none at all when more than kDropoutShare
/// of the bins around the cluster's own (within kNoReturnReach) that have no return hold a
/// meta-room point within `depth` - `margin`: those surfaces did not return either, so the view
/// has a dropout there (a missing region), no evidence.
std::size_t no_return_bins_seen_through(const PointCloud& cluster, const SphericalRangeImage& image,
                                        const Eigen::Vector3f& origin,
                                        std::pair<double, double> span, double depth, double margin,
                                        const RoomBounds& bounds, double shell_distance,
                                        const SphericalRangeImage* expected = nullptr) {
  const std::vector<Eigen::Vector3f> normals = cell_normals(cluster, kNormalCell);
  const auto grazing_cos = static_cast<float>(std::cos(kGrazing));
  struct Empty {
    std::uint32_t bin;
    float range;
    bool reach;
  };
  std::vector<Empty> bins;
  bins.reserve(cluster.size());
  std::vector<std::uint32_t> own;  // every bin of the cluster (expected only)
  for (std::size_t i = 0; i < cluster.size(); ++i) {
    const Eigen::Vector3f& p = cluster.xyz[i];
    std::uint32_t b = 0;
    float range = 0.f;
    if (!image.bin_of(p, b, range)) continue;
    if (expected) own.push_back(b);
    if (!std::isinf(image.nearest(b))) continue;
    const double pol =
        std::acos(std::clamp(static_cast<double>((p - origin).z()) / range, -1.0, 1.0));
    // No normal (a sparse cell): no evidence either.
    const bool grazing = std::abs(normals[i].dot(p - origin)) < grazing_cos * range;
    bins.push_back({b, range,
                    range + margin <= depth && pol >= span.first && pol <= span.second &&
                        !grazing && !on_room_shell(p, bounds, shell_distance)});
  }
  std::sort(bins.begin(), bins.end(), [](const Empty& x, const Empty& y) { return x.bin < y.bin; });
  std::sort(own.begin(), own.end());
  const int n_az = image.azimuth_bins(), n_pol = image.polar_bins();
  const auto m = static_cast<float>(margin);
  const auto due = static_cast<float>(depth - margin);  // a surface this near returns
  std::size_t beyond = 0;  // empty bins within reach, nothing short of them around
  for (std::size_t i = 0; i < bins.size();) {
    std::size_t j = i;
    bool reach = true;
    float r = 0.f;
    for (; j < bins.size() && bins[j].bin == bins[i].bin; ++j) {
      reach = reach && bins[j].reach;
      r = std::max(r, bins[j].range);
    }
    const int ip = static_cast<int>(bins[i].bin) / n_az, ia = static_cast<int>(bins[i].bin) % n_az;
    for (int dp = -kNoReturnReach; dp <= kNoReturnReach && reach; ++dp)
      for (int da = -kNoReturnReach; da <= kNoReturnReach && reach; ++da) {
        const int q = ip + dp;
        if (q < 0 || q >= n_pol) continue;
        const int a2 = ((ia + da) % n_az + n_az) % n_az;
        const float n = image.nearest(static_cast<std::uint32_t>(q * n_az + a2));
        reach = !(n <= r + m);  // empty (inf) or beyond the points
      }
    beyond += reach;
    i = j;
  }
  if (!expected || beyond == 0) return beyond;
  // The dropout guard, over the cluster's ring: the bins within kNoReturnReach of its own.
  own.erase(std::unique(own.begin(), own.end()), own.end());
  std::vector<std::uint32_t> ring;
  for (std::uint32_t b : own) {
    const int ip = static_cast<int>(b) / n_az, ia = static_cast<int>(b) % n_az;
    for (int dp = -kNoReturnReach; dp <= kNoReturnReach; ++dp)
      for (int da = -kNoReturnReach; da <= kNoReturnReach; ++da) {
        const int q = ip + dp;
        if (q < 0 || q >= n_pol) continue;
        const auto bq = static_cast<std::uint32_t>(q * n_az + ((ia + da) % n_az + n_az) % n_az);
        if (!std::binary_search(own.begin(), own.end(), bq)) ring.push_back(bq);
      }
  }
  std::sort(ring.begin(), ring.end());
  ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  std::size_t empty = 0, dropout = 0;  // ring bins without a return; of those, due ones
  for (std::uint32_t bq : ring) {
    if (!std::isinf(image.nearest(bq))) continue;
    ++empty;
    dropout += expected->nearest(bq) < due;  // the meta-room's surface there did not return
  }
  return static_cast<double>(dropout) > kDropoutShare * static_cast<double>(empty) ? 0 : beyond;
}

bool seen_free_or_no_return_in(const PointCloud& cluster, const SphericalRangeImage& image,
                               const Eigen::Vector3f& origin, std::pair<double, double> span,
                               double depth, double margin, double fraction,
                               const RoomBounds& bounds, double shell_distance) {
  const ViewTally t = view_tally(cluster, image, margin);
  const std::size_t free = t.free + no_return_bins_seen_through(cluster, image, origin, span, depth,
                                                                margin, bounds, shell_distance);
  return free > 0 && static_cast<double>(free) >= fraction * static_cast<double>(free + t.present);
}

/// OcclusionParams::no_return_seen_through: the occlusion rule's C1 test again for each cluster
/// it kept, with the bins no_return_bins_seen_through counts (against the meta-room's range
/// image, for the dropout guard) moved from unobserved to free. Flags them in `occ` (counts
/// kept consistent) and returns how many it removed.
std::size_t remove_where_no_return_was_due(const PointCloud& s1,
                                           const std::vector<std::vector<std::size_t>>& c1,
                                           const PointCloud& view, const MetaRoom& room,
                                           double depth, const OcclusionParams& op,
                                           OcclusionResult& occ) {
  std::unique_ptr<SphericalRangeImage> image, expected;
  std::pair<double, double> span;
  std::size_t removed = 0;
  for (std::size_t k = 0; k < c1.size(); ++k) {
    const OcclusionBins& b = occ.c1_bins[k];
    if (occ.remove[k] || b.unobserved == 0) continue;
    // Built once, when a kept cluster has empty bins (check_occlusions does not return its own).
    if (!image) {
      image = std::make_unique<SphericalRangeImage>(view.sensor_origin, op.angular_bin);
      image->insert(view);
      span = polar_span(view, view.sensor_origin);
    }
    const PointCloud pts = select(s1, c1[k]);
    const auto seen_through = [&](const SphericalRangeImage* guard) {
      return no_return_bins_seen_through(pts, *image, view.sensor_origin, span, depth,
                                         op.range_margin, room.bounds, op.structure_distance,
                                         guard);
    };
    // The guard gives the same count or none, so the meta-room's image (the whole core) is
    // built only for a cluster the count alone would remove.
    const std::size_t beyond = seen_through(nullptr);
    const std::size_t free = b.free_or_behind + beyond;
    const std::size_t counted = b.free_or_behind + b.present + b.unobserved;
    if (beyond == 0 ||
        static_cast<double>(free) < op.min_free_fraction * static_cast<double>(counted))
      continue;
    if (!expected) {
      expected = std::make_unique<SphericalRangeImage>(view.sensor_origin, op.angular_bin);
      expected->insert(room.cloud);
    }
    if (seen_through(expected.get()) == 0) continue;  // a dropout
    occ.remove[k] = 1;
    ++occ.c1_removed;
    --(b.free_or_behind + b.present == 0 ? occ.c1_kept_undecidable : occ.c1_kept_present);
    ++removed;
  }
  return removed;
}

/// The sliding window's came-and-went test (SlidingWindowParams::refuse_came_and_went):
/// seen_through(points, j) asks window[j], as seen from its own sensor origin (its range image
/// built on first use), whether it saw free space through the points: seen_free_before's test
/// of one observation. With `no_return_depth` > 0 (SlidingWindowParams::went_no_return, the
/// range filter's observation.max_range), a bin with no return within that depth is seen
/// through too (seen_free_or_no_return_in, off `bounds`' shell). `window` must outlive the
/// returned function.
std::function<bool(const PointCloud&, std::size_t)> window_seen_through(
    const std::deque<PointCloud>& window, const OcclusionParams& op, double no_return_depth = 0.0,
    const RoomBounds& bounds = {}) {
  auto images = std::make_shared<std::vector<std::unique_ptr<SphericalRangeImage>>>(window.size());
  auto spans = std::make_shared<std::vector<std::pair<double, double>>>(window.size());
  return [images, spans, &window, op, no_return_depth, bounds](const PointCloud& points,
                                                               std::size_t j) {
    std::unique_ptr<SphericalRangeImage>& image = (*images)[j];
    if (!image) {
      image = std::make_unique<SphericalRangeImage>(window[j].sensor_origin, op.angular_bin);
      image->insert(window[j]);
      (*spans)[j] = polar_span(window[j], window[j].sensor_origin);
    }
    if (no_return_depth > 0.0)
      return seen_free_or_no_return_in(points, *image, window[j].sensor_origin, (*spans)[j],
                                       no_return_depth, op.range_margin, op.min_free_fraction,
                                       bounds, op.structure_distance);
    return seen_free_in(points, *image, op.range_margin, op.min_free_fraction);
  };
}

/// The difference that asks whether a newer view holds a point (stamp_order_hold_distance).
DifferenceParams hold_params(DifferenceParams dp, const SlidingWindowParams& swp) {
  if (swp.stamp_order_hold_distance > 0.0) dp.distance = swp.stamp_order_hold_distance;
  return dp;
}

/// SlidingWindowParams::stamp_order: the views of the window newer (by stamp) than the
/// observation being merged, for the out-of-order rules. Holds pointers into room.history, which
/// the update leaves alone until its commit. Their range images are built on first use.
class NewerViews {
 public:
  NewerViews(const MetaRoom& room, std::int64_t stamp_ns, bool on, const OcclusionParams& op)
      : op_(op) {
    if (!on) return;
    const std::deque<std::int64_t> stamps = history_stamps(room);
    for (std::size_t j = 0; j < room.history.size(); ++j)
      if (stamps[j] > stamp_ns) views_.push_back(&room.history[j]);
    images_.resize(views_.size());
  }
  std::size_t size() const { return views_.size(); }
  bool empty() const { return views_.empty(); }
  const PointCloud& view(std::size_t j) const { return *views_[j]; }
  /// True when one of the newer views saw free space through `cluster` (seen_free_in: the
  /// occlusion rule's C1 test, asked of that view).
  bool saw_through(const PointCloud& cluster) const {
    for (std::size_t j = 0; j < views_.size(); ++j) {
      if (!images_[j]) {
        images_[j] =
            std::make_unique<SphericalRangeImage>(views_[j]->sensor_origin, op_.angular_bin);
        images_[j]->insert(*views_[j]);
      }
      if (seen_free_in(cluster, *images_[j], op_.range_margin, op_.min_free_fraction)) return true;
    }
    return false;
  }

 private:
  OcclusionParams op_;
  std::vector<const PointCloud*> views_;
  mutable std::vector<std::unique_ptr<SphericalRangeImage>> images_;
};

/// stamp_order: the C1 clusters flagged for removal that at least `views` of the newer views
/// hold (half the cluster's points within `dp`'s distance of that view's points) are
/// kept (unflagged): views enough after this one saw them there, as many as the window needs to
/// add a cluster (paper IV-C), so this older view's free space is not the room's state. One newer
/// view is not enough: a person it saw is not static structure. Returns how many were kept.
std::size_t keep_what_newer_views_hold(const PointCloud& s1,
                                       const std::vector<std::vector<std::size_t>>& clusters,
                                       OcclusionResult& occlusion, const NewerViews& newer,
                                       std::size_t views, const DifferenceParams& dp) {
  if (newer.size() < views) return 0;
  PointCloud flagged;
  std::vector<std::size_t> owner;
  for (std::size_t k = 0; k < clusters.size(); ++k)
    if (occlusion.remove[k])
      for (std::size_t i : clusters[k]) {
        flagged.xyz.push_back(s1.xyz[i]);
        owner.push_back(k);
      }
  if (flagged.empty()) return 0;
  std::vector<std::size_t> holding(clusters.size(), 0);  // newer views that hold the cluster
  for (std::size_t j = 0; j < newer.size(); ++j) {
    const DifferenceResult d = difference(flagged, newer.view(j), dp);
    if (!d.ok) return 0;
    std::vector<std::size_t> unmatched(clusters.size(), 0);
    for (std::size_t i : d.indices) ++unmatched[owner[i]];
    for (std::size_t k = 0; k < clusters.size(); ++k)
      if (occlusion.remove[k] && 2 * (clusters[k].size() - unmatched[k]) >= clusters[k].size())
        ++holding[k];
  }
  std::size_t kept = 0;
  for (std::size_t k = 0; k < clusters.size(); ++k) {
    if (!occlusion.remove[k] || holding[k] < views) continue;
    occlusion.remove[k] = 0;
    --occlusion.c1_removed;
    ++kept;
  }
  return kept;
}

/// stamp_order: `added` without its components (clustering tolerance) that a newer view saw free
/// space through; `refused` and `points` count what was left out.
PointCloud without_what_newer_views_saw_through(const PointCloud& added, const NewerViews& newer,
                                                const ClusteringParams& cp, std::size_t& refused,
                                                std::size_t& points) {
  const ClusteringResult c = cluster_euclidean(
      added, cp.tolerance, 1, static_cast<int>(std::max<std::size_t>(1, added.size())));
  if (!c.ok) return added;
  std::vector<char> drop(added.size(), 0);
  for (const std::vector<std::size_t>& cluster : c.clusters) {
    if (!newer.saw_through(select(added, cluster))) continue;
    for (std::size_t i : cluster) drop[i] = 1;
    ++refused;
    points += cluster.size();
  }
  std::vector<std::size_t> keep;
  keep.reserve(added.size());
  for (std::size_t i = 0; i < added.size(); ++i)
    if (!drop[i]) keep.push_back(i);
  return keep.size() == added.size() ? added : select(added, keep);
}

/// The entries the movers rules read: those with evidence that they moved (Mover::moved). A
/// sighting of something that only arrived (SlidingWindowParams::mover_needs_seen_elsewhere) is
/// kept in MetaRoom::movers as evidence for a later sighting elsewhere, nothing more.
std::vector<Mover> moved_movers(const std::vector<Mover>& movers) {
  std::vector<Mover> out;
  out.reserve(movers.size());
  for (const Mover& m : movers)
    if (m.moved) out.push_back(m);
  return out;
}

/// Seen at another place before (SlidingWindowParams::mover_needs_seen_elsewhere): `m` matches
/// the shape of a remembered entry whose footprint does not hold it (it stood or left there),
/// or of a mover that already moved to this place.
bool seen_elsewhere_before(const Mover& m, const std::vector<Mover>& movers, double tolerance) {
  return std::any_of(movers.begin(), movers.end(), [&](const Mover& o) {
    return matches_mover(m, o, tolerance) && (o.moved || !within_footprint(m, o, tolerance));
  });
}

/// A planar dynamic cluster that may be a mover (SlidingWindowParams::mover_from_small_planes):
/// a plane no longer than mover_planar_extent, standing on the floor. A chair seen from behind is
/// its back and rear legs in one plane, and rule 4 matches such a plane only at the footprint of a
/// mover seen standing there, so it must be remembered where it stands.
bool small_plane_mover(const PointCloud& pts, const RoomBounds& bounds,
                       const SlidingWindowParams& swp) {
  return swp.mover_from_small_planes && swp.mover_planar_extent > 0.0 &&
         static_cast<double>(oriented_box(pts).sides.maxCoeff()) <= swp.mover_planar_extent &&
         stands_on_floor(pts, bounds, swp.mover_tolerance);
}

/// Rule 4b's movers (SlidingWindowParams::mover_part_here): those that moved and were seen
/// standing (a dynamic cluster) in one of the window's earlier observations: the updates that
/// made versions `version` (the meta-room's before this update) back to version - window + 2.
/// What stood there then is what the window now sees again.
std::vector<Mover> standing_in_window(const std::vector<Mover>& movers, std::uint64_t version,
                                      int window) {
  const auto w = static_cast<std::uint64_t>(std::max(1, window));
  std::vector<Mover> out;
  for (const Mover& m : movers)
    if (m.moved && m.seen_standing && m.version + w > version + 1) out.push_back(m);
  return out;
}

/// What the occlusion rule removed from the meta-room this update (Algorithm 1, the C1 clusters
/// to remove of at least `min_points`), each as a place and shape without the room's shell:
/// change evidence for DynamicClusterParams::change_from_removal.
std::vector<Mover> removed_content(const PointCloud& s1, const ClusteringResult& c1,
                                   const std::vector<char>& remove, const RoomBounds& bounds,
                                   double shell_distance, int min_points) {
  std::vector<Mover> out;
  for (std::size_t k = 0; k < c1.clusters.size() && k < remove.size(); ++k)
    if (remove[k] && c1.clusters[k].size() >= static_cast<std::size_t>(std::max(1, min_points)))
      out.push_back(
          describe_mover(off_room_shell(select(s1, c1.clusters[k]), bounds, shell_distance)));
  return out;
}

/// SlidingWindowParams::mover_arrival_span: the bottom (1st percentile of z) of what arrived in
/// `cluster` (its points off the shell), leaving out the points an earlier view saw present (the
/// nearest return of their bin within `margin` of them): a desk's front clustered with the laptop
/// that arrived on the desk was there before. Every point seen before: the cluster's bottom.
float arrived_bottom(const PointCloud& cluster, const std::vector<SphericalRangeImage>& earlier,
                     double margin) {
  const auto m = static_cast<float>(margin);
  std::vector<std::size_t> arrived;
  for (std::size_t i = 0; i < cluster.size(); ++i) {
    const bool seen =
        std::any_of(earlier.begin(), earlier.end(), [&](const SphericalRangeImage& v) {
          std::uint32_t b = 0;
          float range = 0.f;
          if (!v.bin_of(cluster.xyz[i], b, range)) return false;
          const float rmin = v.nearest(b);
          return !std::isinf(rmin) && std::abs(rmin - range) <= m;
        });
    if (!seen) arrived.push_back(i);
  }
  return describe_mover(arrived.empty() ? cluster : select(cluster, arrived)).z_min;
}

/// Change evidence for every dynamic cluster from the window's earlier views (`earlier`, each
/// from its own sensor origin): DynamicCluster::free_before, present_before and mover_here. With
/// DynamicClusterParams::need_change_evidence, a cluster that an earlier view saw there, that no
/// earlier view saw through, and that stands where nothing moved or arrived is dropped: a surface
/// the meta-room never absorbed (seen from some viewpoints only), not a change (issue 4's
/// dynamic); a cluster seen free before arrived, and is remembered in MetaRoom::arrivals. With
/// DynamicClusterParams::change_from_removal, content the occlusion rule removed this update
/// (`removed`) is a change where it stood: the earlier view's "present" there was that content.
void weigh_change_evidence(DynamicClustersResult& dynamic, MetaRoom& room,
                           const std::vector<SphericalRangeImage>& earlier,
                           const std::vector<Mover>& removed, const CoreParams& params) {
  const SlidingWindowParams& swp = params.sliding_window;
  const double fraction = params.occlusion.min_free_fraction;
  std::vector<DynamicCluster> kept;
  kept.reserve(dynamic.clusters.size());
  for (DynamicCluster& c : dynamic.clusters) {
    for (const SphericalRangeImage& image : earlier) {
      // present_margin: a return a few cm behind the cluster is what it now covers (a jacket
      // laid on a chair), not its surface seen before.
      const ViewTally t = view_tally(c.points, image, params.occlusion.range_margin,
                                     params.dynamic_clusters.present_margin);
      if (t.free + t.present > 0)
        c.free_before = std::max(
            c.free_before, static_cast<double>(t.free) / static_cast<double>(t.free + t.present));
      if (t.free + t.present + t.occluded > 0)
        c.present_before =
            std::max(c.present_before, static_cast<double>(t.present - t.behind) /
                                           static_cast<double>(t.free + t.present + t.occluded));
    }
    const Mover m =
        describe_mover(off_room_shell(c.points, room.bounds, params.occlusion.structure_distance));
    // A place where something moved before, whatever its shape now: a partial view of a chair
    // has another top and extent than the mover remembered where it stood.
    const auto here = [&](const Mover& o) { return within_footprint(m, o, swp.mover_tolerance); };
    c.mover_here = std::any_of(room.movers.begin(), room.movers.end(), here) ||
                   std::any_of(room.arrivals.begin(), room.arrivals.end(), here) ||
                   (params.dynamic_clusters.change_from_removal &&
                    std::any_of(removed.begin(), removed.end(), here));
    const bool seen_free = c.free_before > 0.0 && c.free_before >= fraction;
    const bool rule = params.dynamic_clusters.need_change_evidence;
    // arrival_where_unseen: no earlier view had a return in any of its bins (both shares
    // unknown), and it has the shape of something that moved: it came to a place the window never
    // saw, where the next update's views will see it "present" and nothing else says it came.
    const bool unseen_mover =
        params.dynamic_clusters.arrival_where_unseen && c.free_before < 0.0 &&
        c.present_before < 0.0 &&
        c.point_count >= static_cast<std::size_t>(std::max(1, swp.min_points)) &&
        std::any_of(room.movers.begin(), room.movers.end(), [&](const Mover& o) {
          return o.moved && matches_mover(m, o, swp.mover_tolerance);
        });
    if (rule && (seen_free || unseen_mover)) {  // it arrived here
      Mover a = m;
      // Rule 4c asks what arrived, not what it stands beside; and nothing of a cluster an earlier
      // view also saw there (present_before: a far desk front seen free by one view and present
      // by another, office-week seed 2, desk 1009 at 4.3 m), which then holds no candidate.
      if (swp.mover_arrival_span)
        a.z_min = c.present_before >= fraction
                      ? std::numeric_limits<float>::infinity()
                      : arrived_bottom(off_room_shell(c.points, room.bounds,
                                                      params.occlusion.structure_distance),
                                       earlier, params.occlusion.range_margin);
      a.version = room.version;
      a.seen_standing = true;
      remember_mover(room.arrivals, a, swp.mover_tolerance, swp.mover_memory, true);
    }
    if (rule && !seen_free && !c.mover_here && c.present_before >= fraction) {
      ++dynamic.unchanged;
      continue;
    }
    kept.push_back(std::move(c));
  }
  dynamic.clusters = std::move(kept);
}

/// SlidingWindowParams::min_share_after_whole: a window candidate (an object: off the room's
/// shell, at most mover_max_extent across, not planar) that a later view found only part of (rule
/// 2b) came or went, so its place is change evidence for need_change_evidence (in
/// MetaRoom::arrivals, as a cluster seen arriving): a person who sat there in views 18 and 20
/// and was gone in view 19, whose rays then met nothing within the depth range, is no surface
/// the meta-room lacks (office-week seed 2, person 1025; BENCHMARKS.md issue 4, "Session 14
/// (window)").
void remember_shrunk_candidates(MetaRoom& room, const SlidingWindowResult& window,
                                const SlidingWindowParams& swp) {
  for (Mover m : window.shrunk_clusters) {
    m.version = room.version;
    m.seen_standing = true;
    remember_mover(room.arrivals, m, swp.mover_tolerance, swp.mover_memory, true);
  }
}

/// The unit normal of the bound plane (floor, ceiling or a bounding wall) nearest to `x`.
Eigen::Vector3f nearest_shell_normal(const Eigen::Vector3f& x, const RoomBounds& b) {
  const Eigen::Vector3d p = x.cast<double>();
  double best = std::abs(p.z() - b.floor_z);
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  if (std::abs(p.z() - b.ceiling_z) < best) {
    best = std::abs(p.z() - b.ceiling_z);
    n = -Eigen::Vector3d::UnitZ();
  }
  for (const Eigen::Vector4d& w : b.walls) {
    const double d = std::abs(w.head<3>().dot(p) + w.w());
    if (d < best) {
      best = d;
      n = w.head<3>().normalized();
    }
  }
  return n.cast<float>();
}

/// RegistrationParams::shell_refine_distance: point-to-plane ICP of `source` (at
/// `T_target_source`) onto the meta-room on the room's shell alone (floor, ceiling, bounding
/// walls; paper IV-A's primitives), which no furniture move shifts. Runs only when the source's
/// shell holds the floor and two walls at least 45 degrees apart with shell_refine_min_points
/// each: fewer planes leave a motion free that ICP would fill with noise.
RegistrationResult refine_on_shell(const PointCloud& source, const MetaRoom& room,
                                   const Eigen::Isometry3d& T_target_source,
                                   const RegistrationParams& rp) {
  const double d = rp.shell_refine_distance;
  const RoomBounds& b = room.bounds;
  const Eigen::Isometry3f T = T_target_source.cast<float>();
  PointCloud src;
  std::size_t floor = 0;
  std::vector<std::size_t> per_wall(b.walls.size(), 0);
  for (std::size_t i = 0; i < source.size(); ++i) {
    const Eigen::Vector3f x = T * source.xyz[i];
    if (!on_room_shell(x, b, d)) continue;
    src.xyz.push_back(source.xyz[i]);
    floor += std::abs(static_cast<double>(x.z()) - b.floor_z) < d;
    for (std::size_t w = 0; w < b.walls.size(); ++w)
      per_wall[w] += std::abs(b.walls[w].head<3>().dot(x.cast<double>()) + b.walls[w].w()) < d;
  }
  RegistrationResult out;
  out.T_target_source = T_target_source;
  const std::size_t need = static_cast<std::size_t>(std::max(1, rp.shell_refine_min_points));
  bool two_walls = false;
  for (std::size_t i = 0; i < b.walls.size() && !two_walls; ++i)
    for (std::size_t j = i + 1; j < b.walls.size() && !two_walls; ++j)
      two_walls = per_wall[i] >= need && per_wall[j] >= need &&
                  std::abs(b.walls[i].head<3>().dot(b.walls[j].head<3>())) < std::sqrt(0.5);
  if (floor < need || !two_walls) {
    out.failure = "the observation's shell holds too few planes to fix the pose";
    return out;
  }
  PointCloud tgt;
  for (const Eigen::Vector3f& x : room.cloud.xyz)
    if (on_room_shell(x, b, d)) tgt.xyz.push_back(x);
  src = voxel_downsample(src, rp.shell_refine_voxel);
  tgt = voxel_downsample(tgt, rp.target_voxel);
  // The target's normals are its planes' (the bounds, IV-A), not estimated: exact on the shell,
  // and the estimate from 15 neighbours was most of the polish's time.
  std::vector<Eigen::Vector3f> normals;
  if (rp.shell_refine_plane_normals) {
    normals.reserve(tgt.size());
    for (const Eigen::Vector3f& x : tgt.xyz) normals.push_back(nearest_shell_normal(x, b));
  }
  return refine_point_to_plane(src, tgt, normals, T_target_source, rp);
}

/// DynamicClusterParams::planar_top_held_face_reach: whether `metaroom` holds a face that `top`
/// continues: points within `reach` of `top`'s box (the box grown by reach) and within
/// `distance` of `top`'s plane, at least `min_points` in all and a quarter of that in each of
/// three of the four quadrants around `top`'s centre (in its plane). A desk top uncovered where
/// a laptop stood has the desk's top around it. But a chair that moved a little can have its old
/// seat, still held, on every side of the new seat's uncovered part (office-week seed 3, chair
/// 1015 at obs 5), which is why the key is off (BENCHMARKS.md issue 4, "Session 20 (lead)").
bool continues_held_face(const PointCloud& top, const PointCloud& metaroom, double reach,
                         double distance, std::size_t min_points) {
  if (top.size() < 3) return false;
  const PlaneFit plane = fit_plane(top.xyz);
  if (!plane.ok) return false;
  Eigen::Vector3f lo = top.xyz.front(), hi = top.xyz.front();
  for (const Eigen::Vector3f& x : top.xyz) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  lo.array() -= static_cast<float>(reach);
  hi.array() += static_cast<float>(reach);
  // Two in-plane axes; the quadrants are the signs of a held point's offset along them.
  const Eigen::Vector3d u = plane.normal.unitOrthogonal();
  const Eigen::Vector3d v = plane.normal.cross(u);
  std::size_t quadrant[4] = {0, 0, 0, 0};
  for (const Eigen::Vector3f& x : metaroom.xyz) {
    if (!(x.array() >= lo.array()).all() || !(x.array() <= hi.array()).all()) continue;
    const Eigen::Vector3d d = x.cast<double>() - plane.centre;
    if (std::abs(plane.normal.dot(d)) > distance) continue;
    ++quadrant[(u.dot(d) >= 0.0 ? 0 : 1) + (v.dot(d) >= 0.0 ? 0 : 2)];
  }
  const std::size_t each = std::max<std::size_t>(1, min_points / 4);
  const std::size_t total = quadrant[0] + quadrant[1] + quadrant[2] + quadrant[3];
  const auto sides = std::count_if(std::begin(quadrant), std::end(quadrant),
                                   [&](std::size_t n) { return n >= each; });
  return total >= min_points && sides >= 3;
}

/// DynamicClusterParams::planar_top_needs_free: a horizontal planar patch (a chair's seat seen
/// from above, or a table top the meta-room lacks) stays a dynamic cluster only when an earlier
/// view of the window saw free space there (the C1 test asked of an earlier view, as
/// mover_needs_free_space): something arrived there. Without an earlier view it is dropped.
void confirm_planar_tops(DynamicClustersResult& dynamic,
                         const std::function<const std::vector<SphericalRangeImage>&()>& earlier,
                         const CoreParams& params) {
  std::vector<DynamicCluster> kept;
  kept.reserve(dynamic.clusters.size());
  for (DynamicCluster& c : dynamic.clusters) {
    if (c.needs_free_before && !seen_free_before(c.points, earlier(), params.occlusion.range_margin,
                                                 params.occlusion.min_free_fraction)) {
      ++dynamic.planar_top_unconfirmed;
      continue;
    }
    kept.push_back(std::move(c));
  }
  dynamic.clusters = std::move(kept);
}

}  // namespace

bool restore_shell_layer(ShellLayer& layer, PointCloud candidates, std::vector<std::uint32_t> seen,
                         const std::vector<std::uint8_t>& entered, double voxel) {
  layer = ShellLayer{};
  const std::size_t n = candidates.size();
  if (!(voxel > 0.0) || seen.size() != n || entered.size() != n || !candidates.consistent())
    return false;
  ShellLayer l;
  l.cube.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (!candidates.xyz[i].allFinite() ||
        !l.cube.emplace(cube_key(candidates.xyz[i], voxel), i).second)
      return false;  // one sample per cube, as add_to_shell_layer() keeps them
  for (std::size_t i = 0; i < n; ++i)
    if (entered[i]) l.points.push_from(candidates, i);
  l.candidates = std::move(candidates);
  l.seen = std::move(seen);
  l.entered.assign(entered.begin(), entered.end());
  l.last.assign(n, 0);  // versions only grow: no stored update counts again
  layer = std::move(l);
  return true;
}

std::vector<char> admit_fill_samples(FillEvidence& evidence, const PointCloud& seen,
                                     const PointCloud& gaps, double cube, double cell,
                                     int min_observations, double min_fraction,
                                     std::uint64_t version) {
  std::vector<char> admit(gaps.size(), 0);
  if (!(cube > 0.0) || !(cell > 0.0)) return admit;
  // A gap sample's own cell counts as seen too: it lies on the surface, a sample of this view.
  for (const Eigen::Vector3f& p : seen.xyz)
    if (p.allFinite()) count_once(evidence.seen, cube_key(p, cell), version);
  std::vector<std::uint64_t> cubes(gaps.size());
  for (std::size_t i = 0; i < gaps.size(); ++i) {
    if (!gaps.xyz[i].allFinite()) continue;
    count_once(evidence.seen, cube_key(gaps.xyz[i], cell), version);
    cubes[i] = cube_key(gaps.xyz[i], cube);
    count_once(evidence.gap, cubes[i], version);
  }
  const std::uint32_t need = static_cast<std::uint32_t>(std::max(1, min_observations));
  for (std::size_t i = 0; i < gaps.size(); ++i) {
    if (!gaps.xyz[i].allFinite()) continue;
    const std::uint32_t hits = evidence.gap.at(cubes[i]).observations;
    const std::uint32_t saw = evidence.seen.at(cube_key(gaps.xyz[i], cell)).observations;
    admit[i] = hits >= need && static_cast<double>(hits) >= min_fraction * static_cast<double>(saw);
  }
  return admit;
}

namespace {

// What is published before denoising: the core and the shell layer (docs/metaroom.md).
PointCloud core_and_layer(const MetaRoom& room) {
  PointCloud out = room.cloud;
  if (!room.shell_layer.points.empty()) append(out, room.shell_layer.points);
  return out;
}

SurfaceProjectionParams projection_params(const PublishParams& publish) {
  SurfaceProjectionParams sp;
  sp.radius = publish.surface_radius;
  sp.max_curvature = publish.surface_max_curvature;
  sp.min_neighbours = publish.surface_min_neighbours;
  sp.max_shift = publish.surface_max_shift;
  return sp;
}

// Appends `points` to the core and counts them in `r`; returns how many.
std::size_t add_to_core(MetaRoom& room, const PointCloud& points, UpdateResult& r) {
  if (points.empty()) return 0;
  append(room.cloud, points);
  r.points_added += points.size();
  r.metaroom_points_after = room.cloud.size();
  return points.size();
}

}  // namespace

namespace {
/// PublishParams::shell_lattice, after the projection (the incremental path keeps the projected
/// positions for the next publication, so the lattice is laid over the whole cloud each time).
PointCloud on_lattice(PointCloud projected, const RoomBounds& bounds, const PublishParams& p) {
  if (!(p.shell_lattice > 0.0)) return projected;
  return shell_on_lattice(
      projected, bounds,
      ShellLatticeParams{p.shell_lattice, p.shell_lattice_distance, p.shell_lattice_gap});
}
}  // namespace

PointCloud published_cloud(const MetaRoom& room, const PublishParams& publish,
                           SurfaceProjectionResult* result) {
  PointCloud out = core_and_layer(room);
  if (result) {
    *result = SurfaceProjectionResult{};
    result->ok = true;
  }
  if (!(publish.surface_radius > 0.0) || out.empty()) return out;
  // The published meta-room is an estimate of the room, not the first observation's samples:
  // a wall's depth-noise band, which orders keep differently (paper Table I), becomes a sheet.
  const SurfaceProjectionParams sp = projection_params(publish);
  std::vector<std::size_t> all(out.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  // In place: the planes are those of the cloud as it is (project_onto_local_planes moves the
  // points only after fitting every plane).
  const SurfaceProjectionResult r = project_onto_local_planes(out, out, all, sp);
  if (result) *result = r;
  return on_lattice(std::move(out), room.bounds, publish);
}

PointCloud published_cloud_incremental(const MetaRoom& room, const PublishParams& publish,
                                       Publication& last, SurfaceProjectionResult* result) {
  if (!(publish.surface_radius > 0.0) || !publish.incremental) {
    last = Publication{};
    PointCloud out = published_cloud(room, publish, result);
    if (result && publish.surface_radius > 0.0) result->note = "incremental publishing off";
    return out;
  }
  PointCloud out = core_and_layer(room);
  const SurfaceProjectionParams sp = projection_params(publish);
  // The previous publication is of use only with the same projection (another room's `last`
  // is just one whose points all changed: the full path, by the fraction changed).
  const PublishParams& was = last.publish;
  const bool same = was.surface_radius == publish.surface_radius &&
                    was.surface_max_curvature == publish.surface_max_curvature &&
                    was.surface_min_neighbours == publish.surface_min_neighbours &&
                    was.surface_max_shift == publish.surface_max_shift;
  static const std::vector<Eigen::Vector3f> kNone;
  std::vector<Eigen::Vector3f> raw = out.xyz;
  SurfaceProjectionResult r = project_onto_local_planes_incremental(
      same ? last.raw : kNone, same ? last.published : kNone, out, sp);
  if (!same && !last.raw.empty()) r.note = "the previous publication had other params";
  last.version = room.version;
  last.publish = publish;
  last.raw = std::move(raw);
  last.published = out.xyz;
  if (result) *result = r;
  return on_lattice(std::move(out), room.bounds, publish);
}

UpdateResult update_metaroom(MetaRoom& room, const Observation& observation,
                             const CoreParams& params,
                             const Eigen::Isometry3d& T_map_observation_guess) {
  const auto t_start = Clock::now();
  UpdateResult r;
  r.observation_points = observation.cloud.size();
  if (observation.cloud.empty()) {
    r.failure = "the observation is empty";
    return r;
  }
  if (!observation.cloud.consistent()) {
    r.failure = "the observation's channels do not match its points";
    return r;
  }
  if (!T_map_observation_guess.matrix().allFinite()) {
    r.failure = "the registration guess is not finite";
    return r;
  }

  // ---- Initialisation (IV-A): the first observation is the meta-room; find the bounds once.
  if (!room.initialised) {
    auto t0 = Clock::now();
    const PointCloud first = transformed(observation.cloud, T_map_observation_guess);
    r.room_bounds = compute_room_bounds(first, params.room_bounds);
    r.seconds.room_bounds = since(t0);
    t0 = Clock::now();
    CropResult crop = crop_to_room(first, r.room_bounds.bounds, params.room_bounds);
    r.seconds.crop = since(t0);
    if (crop.inside.empty()) {
      r.failure = "no point of the first observation lies inside its room bounds (" +
                  r.room_bounds.note + ")";
      return r;
    }
    r.cropped_outside = crop.outside;
    room.bounds = r.room_bounds.bounds;
    if (params.room_bounds.refine_distance > 0.0)
      refine_room_bounds(room.bounds, crop.inside, params.room_bounds.refine_distance,
                         static_cast<std::size_t>(std::max(1, params.room_bounds.min_wall_points)));
    room.cloud = crop.inside;
    if (params.occlusion.surface_radius > 0.0) {  // the meta-room is a denoised surface (IV-A)
      t0 = Clock::now();
      std::vector<std::size_t> all(room.cloud.size());
      std::iota(all.begin(), all.end(), std::size_t{0});
      r.surface =
          project_onto_local_planes(crop.inside, room.cloud, all, surface_params(params.occlusion));
      r.seconds.surface = since(t0);
    }
    room.initialised = true;
    room.version = 1;
    room.history.clear();
    room.movers.clear();
    room.arrivals.clear();
    room.shell_layer = ShellLayer{};
    room.fill_evidence = FillEvidence{};
    // The first observation saw the spots of the shell it holds (shell_layer_view_cell): it is
    // one of the views a cube's share counts, as it is one of the merged observations.
    if (params.occlusion.shell_layer_view_cell > 0.0 && params.occlusion.shell_layer_voxel > 0.0)
      count_shell_views(room.shell_layer,
                        shell_samples_seen(crop.inside, nullptr, room.bounds,
                                           params.occlusion.structure_distance),
                        params.occlusion.shell_layer_view_cell, room.version);
    room.history_stamp_ns.clear();
    remember(room, std::move(crop.inside), observation.stamp_ns, params.sliding_window.window);
    r.ok = true;
    r.initialised = true;
    r.version = room.version;
    r.metaroom_points_after = room.cloud.size();
    r.points_added = room.cloud.size();
    r.seconds.total = since(t_start);
    return r;
  }
  r.metaroom_points_before = room.cloud.size();
  r.layer_points_before = room.shell_layer.points.size();

  // ---- Crop what was seen through doors and windows (bounds are in the meta-room frame, so
  // crop at the prior; the margin absorbs the registration's small correction).
  auto t0 = Clock::now();
  CropResult crop = crop_to_room(transformed(observation.cloud, T_map_observation_guess),
                                 room.bounds, params.room_bounds);
  r.cropped_outside = crop.outside;
  r.seconds.crop = since(t0);
  if (crop.inside.empty()) {
    r.failure = "no point of the observation lies inside the room bounds";
    r.version = room.version;
    return r;
  }

  // ---- Register the observation to the meta-room (IV-B).
  t0 = Clock::now();
  r.registration =
      register_clouds(crop.inside, room.cloud, Eigen::Isometry3d::Identity(), params.registration);
  r.seconds.registration = since(t0);
  if (!r.registration.converged) {
    r.failure = "registration failed: " + r.registration.failure;
    r.version = room.version;
    r.seconds.total = since(t_start);
    return r;
  }
  if (params.registration.shell_refine_distance > 0.0 && room.bounds.from_walls) {
    t0 = Clock::now();
    r.shell_refine =
        refine_on_shell(crop.inside, room, r.registration.T_target_source, params.registration);
    if (r.shell_refine.converged) r.registration.T_target_source = r.shell_refine.T_target_source;
    r.seconds.registration += since(t0);
  }
  // Crop again at the registered pose: the correction can move points cropped at the prior
  // across the margin, and the meta-room must hold nothing outside its bounds (on the real hall
  // scans an 8 cm correction did, real_data_test).
  t0 = Clock::now();
  CropResult registered = crop_to_room(transformed(crop.inside, r.registration.T_target_source),
                                       room.bounds, params.room_bounds);
  r.cropped_outside += registered.outside;
  r.seconds.crop += since(t0);
  if (registered.inside.empty()) {
    r.failure = "no point of the registered observation lies inside the room bounds";
    r.version = room.version;
    return r;
  }
  const PointCloud obs = std::move(registered.inside);

  // ---- Algorithm 1, lines 2-5: difference both ways, connected components of both.
  t0 = Clock::now();
  const DifferenceResult d1 = difference(room.cloud, obs, params.difference);  // S1 = mr (-) r
  const DifferenceResult d2 = difference(obs, room.cloud, params.difference);  // S2 = r (-) mr
  r.seconds.difference = since(t0);
  if (!d1.ok || !d2.ok) {
    r.failure = "difference: " + (d1.ok ? d2.failure : d1.failure);
    r.version = room.version;
    return r;
  }
  const PointCloud s1 = select(room.cloud, d1.indices);
  const PointCloud s2 = select(obs, d2.indices);
  r.s1_points = s1.size();
  r.s2_points = s2.size();
  t0 = Clock::now();
  const ClusteringResult c1 = cluster_euclidean(s1, params.clustering);
  const ClusteringResult c2 = cluster_euclidean(s2, params.clustering);
  r.seconds.clustering = since(t0);
  if (!c1.ok || !c2.ok) {
    r.failure = "clustering: " + (c1.ok ? c2.failure : c1.failure);
    r.version = room.version;
    return r;
  }
  r.c1_clusters = c1.clusters.size();
  r.c1_too_small = c1.too_small;
  r.c2_clusters = c2.clusters.size();
  r.c2_too_small = c2.too_small;

  // ---- Algorithm 1, lines 8-15: occlusion check -> toRemove (from C1), toAdd (from C2).
  t0 = Clock::now();
  r.occlusion = check_occlusions(s1, c1.clusters, s2, c2.clusters, obs, obs.sensor_origin,
                                 params.occlusion, &room.cloud);
  r.seconds.occlusion = since(t0);
  if (!r.occlusion.ok) {
    r.failure = "occlusion: " + r.occlusion.failure;
    r.version = room.version;
    return r;
  }

  // ---- No return where one was due (no_return_seen_through): a kept C1 cluster whose empty
  // bins the view should have filled had it still been there counts them as seen through.
  if (params.occlusion.no_return_seen_through) {
    t0 = Clock::now();
    r.no_return_removed = remove_where_no_return_was_due(
        s1, c1.clusters, obs, room, params.observation.max_range, params.occlusion, r.occlusion);
    r.seconds.occlusion += since(t0);
  }

  // ---- Out of order (stamp_order): an observation older than views of the window overrules
  // none of what they saw. Their content stays; what they saw through is not added (below).
  const SlidingWindowParams& swp = params.sliding_window;
  const NewerViews newer(room, observation.stamp_ns, swp.stamp_order, params.occlusion);
  r.newer_views = newer.size();
  if (!newer.empty()) {
    t0 = Clock::now();
    r.out_of_order_kept =
        keep_what_newer_views_hold(s1, c1.clusters, r.occlusion, newer, window_support(swp),
                                   hold_params(params.difference, swp));
    for (std::size_t k = 0; k < c2.clusters.size(); ++k)
      if (r.occlusion.add[k] && newer.saw_through(select(s2, c2.clusters[k]))) {
        r.occlusion.add[k] = 0;
        --r.occlusion.c2_added;
        ++r.out_of_order_refused;
        r.points_out_of_order_refused += c2.clusters[k].size();
      }
    r.seconds.occlusion += since(t0);
  }

  // ---- Movers: what the occlusion rule removed left its place; remember its shape so that the
  // window does not take it for new furniture where it stands next (docs/metaroom.md "Movers").
  t0 = Clock::now();
  std::vector<Mover> movers = room.movers;
  // What the rules below read: every entry, or (mover_needs_seen_elsewhere) those that moved.
  std::vector<Mover> active;
  for (std::size_t k = 0; k < c1.clusters.size() && swp.mover_memory > 0; ++k) {
    if (!r.occlusion.remove[k]) continue;
    if (c1.clusters[k].size() < static_cast<std::size_t>(std::max(1, swp.min_points))) continue;
    const PointCloud pts = off_room_shell(select(s1, c1.clusters[k]), room.bounds,
                                          params.occlusion.structure_distance);
    Mover m = describe_mover(pts);
    if (m.extent > swp.mover_max_extent) continue;  // furniture or structure
    if (planar_fraction(pts, swp.mover_plane_distance) > swp.mover_max_planar_fraction) continue;
    m.version = room.version + 1;
    remember_mover(movers, m, swp.mover_tolerance, swp.mover_memory, swp.mover_per_place);
    ++r.movers_remembered;
  }
  active = moved_movers(movers);
  // No occlusion addition that looks like a remembered mover either: a chair that moved behind
  // where a person stood is "behind" removed content, yet it has moved before (issue 4).
  for (std::size_t k = 0; k < c2.clusters.size() && !active.empty(); ++k) {
    if (!r.occlusion.add[k]) continue;
    const PointCloud pts = off_room_shell(select(s2, c2.clusters[k]), room.bounds,
                                          params.occlusion.structure_distance);
    // A small plane matches a mover of its shape anywhere here (planar_anywhere): it would
    // join the meta-room now, not after recurring (seed 2 obs 20: chair 1017 seen back-on).
    if (matches_any_mover(pts, active, swp, true)) {
      r.occlusion.add[k] = 0;
      --r.occlusion.c2_added;
      ++r.occlusion_mover_rejected;
    }
  }
  r.seconds.occlusion += since(t0);

  // ---- Algorithm 1, lines 16-17: mr += toAdd; mr -= toRemove.
  t0 = Clock::now();
  // No addition wholly in the shell's band (occlusion_band_share): the shell is held (IV-A).
  if (params.occlusion.occlusion_band_share > 0.0 && params.occlusion.structure_distance > 0.0) {
    const std::size_t before = r.occlusion_band_clusters;
    unflag_band_additions(c2.clusters, r.occlusion.add, d2.indices, obs, room.bounds,
                          params.occlusion, room.cloud, r.occlusion_band_clusters,
                          r.points_occlusion_band);
    r.occlusion.c2_added -= r.occlusion_band_clusters - before;
  }
  std::vector<std::size_t> to_remove = flagged_points(c1.clusters, r.occlusion.remove, d1.indices);
  // Never the shell with what it touched (removal_keeps_shell): it is static (IV-A).
  if (params.occlusion.removal_keeps_shell && params.occlusion.structure_distance > 0.0)
    to_remove = removals_off_shell(to_remove, room.cloud, room.bounds,
                                   params.occlusion.structure_distance, r.points_shell_kept);
  std::vector<std::size_t> to_add = flagged_points(c2.clusters, r.occlusion.add, d2.indices);
  // Not the shell's depth-noise band (structure_band): the shell is static and held already.
  const bool band =
      params.occlusion.structure_distance > 0.0 && params.occlusion.structure_band > 0.0;
  if (band) {
    const std::size_t flagged = to_add.size();
    to_add = outside_shell_band(obs, to_add, room.bounds, params.occlusion.structure_distance,
                                room.cloud, params.occlusion.structure_band);
    r.points_shell_band += flagged - to_add.size();
  }
  std::vector<char> removed(room.cloud.size(), 0);
  for (std::size_t i : to_remove) removed[i] = 1;
  std::vector<std::size_t> keep;
  keep.reserve(room.cloud.size());
  for (std::size_t i = 0; i < room.cloud.size(); ++i)
    if (!removed[i]) keep.push_back(i);
  PointCloud updated = select(room.cloud, keep);
  append(updated, select(obs, to_add));
  r.points_removed_occlusion = to_remove.size();
  r.points_added_occlusion = to_add.size();

  // Holes in the room's shell: S2 points on the floor, ceiling or a bounding wall (static by
  // definition, paper IV-A) far from every meta-room point. Far only: the 1-3 cm of depth noise
  // on a wall is not a hole, and adding it would change the meta-room at every update.
  const OcclusionParams& op = params.occlusion;
  if (op.structure_distance > 0.0 && op.structure_hole > 0.0) {
    std::vector<char> added(obs.size(), 0);
    for (std::size_t i : to_add) added[i] = 1;
    const PointCloud holes = shell_points_missing(
        obs, d2.indices, added, room.bounds, op.structure_distance, room.cloud, op.structure_hole);
    if (!holes.empty()) {
      append(updated, holes);
      r.points_added_structure = holes.size();
    }
  }
  r.seconds.apply = since(t0);

  // ---- IV-C: the sliding window re-adds static clusters that keep recurring.
  t0 = Clock::now();
  std::deque<PointCloud> window = room.history;
  std::deque<std::int64_t> window_stamps = history_stamps(room);
  next_window(window, window_stamps, obs, observation.stamp_ns, swp);
  // Movers rule only where the candidate's place was seen empty by an earlier observation
  // (mover_needs_seen_empty): range images of the history (the observations before this one),
  // built on the first candidate that needs them.
  std::vector<SphericalRangeImage> window_earlier;
  std::function<bool(const PointCloud&)> seen_empty;
  if (swp.mover_needs_seen_empty)
    seen_empty = [&](const PointCloud& candidate) {
      if (window_earlier.empty())
        for (const PointCloud& earlier : room.history) {  // every observation before this one
          window_earlier.emplace_back(earlier.sensor_origin, params.occlusion.angular_bin);
          window_earlier.back().insert(earlier);
        }
      return seen_free_before(candidate, window_earlier, params.occlusion.range_margin,
                              params.occlusion.min_free_fraction);
    };
  // A candidate that a later window observation saw through came and went
  // (refuse_came_and_went).
  std::function<bool(const PointCloud&, std::size_t)> seen_through;
  if (swp.refuse_came_and_went)
    seen_through =
        window_seen_through(window, params.occlusion,
                            swp.went_no_return ? params.observation.max_range : 0.0, room.bounds);
  // Rule 4b (mover_part_here): the movers seen standing within the window.
  const std::vector<Mover> standing = swp.mover_part_here
                                          ? standing_in_window(movers, room.version, swp.window)
                                          : std::vector<Mover>{};
  r.sliding_window = analyse_sliding_window(
      window, updated, params.difference, params.clustering, params.sliding_window, active,
      &room.bounds, params.occlusion.structure_distance, seen_empty, seen_through, standing,
      swp.mover_arrived_here ? room.arrivals : std::vector<Mover>{}, room.version + 1);
  r.seconds.sliding_window = since(t0);
  if (!r.sliding_window.ok) {
    r.failure = "sliding window: " + r.sliding_window.failure;
    r.version = room.version;
    return r;
  }
  if (band)  // nor the window's: a far wall's band recurs at every view (structure_band)
    r.sliding_window.to_add = without_shell_band(r.sliding_window.to_add, room.bounds, op,
                                                 room.cloud, r.points_shell_band);
  // Nor a window cluster wholly in the shell's band (window_band_share): the shell is held.
  if (op.window_band_share > 0.0 && op.structure_distance > 0.0)
    r.sliding_window.to_add = without_window_band_clusters(
        r.sliding_window.to_add, room.bounds, op, params.clustering.tolerance, room.cloud,
        r.window_band_clusters, r.points_window_band);
  // Nor a window cluster in the band where the published layer holds the shell
  // (window_layer_band): the spot is held, and views enough saw it.
  if (op.window_layer_band > 0.0 && op.structure_distance > 0.0)
    r.sliding_window.to_add = without_window_band_in_layer(
        r.sliding_window.to_add, room.bounds, op, params.clustering.tolerance, room.cloud,
        room.shell_layer, obs.sensor_origin, swp.window, r.window_band_trace,
        r.window_layer_band_clusters, r.points_window_layer_band);
  // Nor, for an observation that came out of order, what a newer view saw free space through.
  if (!newer.empty() && !r.sliding_window.to_add.empty())
    r.sliding_window.to_add =
        without_what_newer_views_saw_through(r.sliding_window.to_add, newer, params.clustering,
                                             r.out_of_order_refused, r.points_out_of_order_refused);
  r.points_added_window = r.sliding_window.to_add.size();
  append(updated, r.sliding_window.to_add);
  r.sliding_window.to_add.clear();
  // Every point added above joins the meta-room's denoised surface: projected onto the plane of
  // its neighbourhood in the updated meta-room (the old surface and the new points), so the
  // meta-room does not keep whichever observation's noise band reached it first (Table I).
  if (op.surface_radius > 0.0 && updated.size() > keep.size()) {
    t0 = Clock::now();
    std::vector<std::size_t> added(updated.size() - keep.size());
    std::iota(added.begin(), added.end(), keep.size());
    r.surface = project_onto_local_planes(updated, updated, added, surface_params(op));
    r.seconds.surface = since(t0);
  }

  // ---- Commit: nothing above touched `room`, so a failure anywhere left it as it was.
  room.cloud = std::move(updated);
  room.cloud.sensor_origin = obs.sensor_origin;
  ++room.version;
  room.history = std::move(window);
  room.history_stamp_ns = std::move(window_stamps);
  room.movers = std::move(movers);
  // The bounds (IV-A) on everything the meta-room now holds, not on its first observation alone.
  if (params.room_bounds.refine_distance > 0.0)
    refine_room_bounds(room.bounds, room.cloud, params.room_bounds.refine_distance,
                       static_cast<std::size_t>(std::max(1, params.room_bounds.min_wall_points)));
  r.points_added = r.points_added_occlusion + r.points_added_window + r.points_added_structure;
  r.points_removed = r.points_removed_occlusion;
  r.metaroom_points_after = room.cloud.size();

  // ---- Dynamic clusters: observation (-) updated meta-room.
  t0 = Clock::now();
  remember_shrunk_candidates(room, r.sliding_window, swp);
  active = moved_movers(room.movers);
  // planar_top_in_arrival: a horizontal planar patch that fits in a moved mover's shape seen
  // arriving at its place (rule 4c's test, asked of the arrivals earlier updates remembered).
  const auto arrived_top = [&](const PointCloud& top) {
    const DynamicClusterParams& dcp = params.dynamic_clusters;
    if (dcp.planar_top_held_face_reach > 0.0 &&
        continues_held_face(top, room.cloud, dcp.planar_top_held_face_reach, dcp.plane_distance,
                            static_cast<std::size_t>(std::max(1, dcp.min_points))))
      return false;
    return arrival_of_a_mover(top, room.movers, room.arrivals, swp, &room.bounds,
                              params.occlusion.structure_distance);
  };
  // The size gate follows the observation's camera (its samples vs the voxel grid).
  r.dynamic = extract_dynamic_clusters(
      obs, room.cloud, params.difference, params.dynamic_clusters, &room.bounds, &active,
      swp.mover_tolerance,
      full_density_range(observation.pixel_pitch, params.observation.voxel_leaf), arrived_top);
  // The earlier observations of the window (room.history ends with this one), each as seen
  // from its own sensor origin; built on the first cluster that needs them.
  std::vector<SphericalRangeImage> earlier;
  bool earlier_built = false;
  const auto earlier_views = [&]() -> const std::vector<SphericalRangeImage>& {
    if (!earlier_built) {
      for (std::size_t j = 0; j + 1 < room.history.size(); ++j) {
        earlier.emplace_back(room.history[j].sensor_origin, params.occlusion.angular_bin);
        earlier.back().insert(room.history[j]);
      }
      earlier_built = true;
    }
    return earlier;
  };
  if (r.dynamic.ok && room.history.size() > 1 && !r.dynamic.clusters.empty()) {
    const std::vector<Mover> removals =
        params.dynamic_clusters.change_from_removal
            ? removed_content(s1, c1, r.occlusion.remove, room.bounds,
                              params.occlusion.structure_distance,
                              params.dynamic_clusters.min_points)
            : std::vector<Mover>{};
    weigh_change_evidence(r.dynamic, room, earlier_views(), removals, params);
  }
  // Horizontal planar patches (planar_top_needs_free) and components through a fraction of the
  // size gate (protruding_gate_fraction) need an earlier view that saw free space there.
  if (r.dynamic.ok && (params.dynamic_clusters.planar_top_needs_free ||
                       params.dynamic_clusters.protruding_gate_fraction > 0.0))
    confirm_planar_tops(r.dynamic, earlier_views, params);
  // Movers seen where they arrived (SlidingWindowParams::mover_from_dynamic): an object-sized,
  // non-planar dynamic cluster is something that is not part of the room; if it stands still
  // there, the window must not take it for new furniture (issue 4 counts it as dynamic once it
  // has moved, and the meta-room never held it where it stood before, so no C1 removal
  // remembered it).
  if (swp.mover_from_dynamic && swp.mover_memory > 0 && r.dynamic.ok) {
    for (const DynamicCluster& c : r.dynamic.clusters) {
      if (c.point_count < static_cast<std::size_t>(std::max(1, swp.min_points))) continue;
      const PointCloud pts =
          off_room_shell(c.points, room.bounds, params.occlusion.structure_distance);
      Mover m = describe_mover(pts);
      if (m.extent > swp.mover_max_extent) continue;
      const bool plane =
          planar_fraction(pts, swp.mover_plane_distance) > swp.mover_max_planar_fraction;
      if (plane && !small_plane_mover(pts, room.bounds, swp)) continue;
      if (swp.mover_needs_free_space) {
        // One dynamic-cluster report is no evidence that something moved: a static face the
        // meta-room lacks is one too (office-week seed 2, shelf 1013: remembered at obs 2, then
        // refused by the window and a false cluster at most later updates).
        if (!seen_free_before(c.points, earlier_views(), params.occlusion.range_margin,
                              params.occlusion.min_free_fraction)) {
          // Still standing where it moved: its entry stays in the memory (mover_refresh_standing).
          if (swp.mover_refresh_standing)
            refresh_standing_mover(room.movers, m, swp.mover_tolerance, room.version);
          continue;
        }
      }
      m.version = room.version;
      m.seen_standing = true;
      // An arrival is no move: the free space before it holds for a new cupboard too (seed 1,
      // range-scaled outlier removal: the whole cupboard became a mover at its own place and
      // the window refused it at every update). A move is a sighting of its shape elsewhere.
      m.moved = !swp.mover_needs_seen_elsewhere ||
                seen_elsewhere_before(m, room.movers, swp.mover_tolerance);
      // A plane that only arrived is kept as no sighting (mover_from_small_planes): the chair's
      // other views are the sightings elsewhere, and the memory's newest mover_memory entries
      // must still hold the things standing still since they moved.
      if (plane && !m.moved) continue;
      remember_mover(room.movers, m, swp.mover_tolerance, swp.mover_memory, swp.mover_per_place);
      ++r.movers_remembered;
      ++r.movers_from_dynamic;
      r.sightings_arrived += !m.moved;
    }
  }
  r.seconds.dynamic_clusters = since(t0);

  // ---- Shell densification: the samples of the room's shell (static by definition, IV-A) that
  // this observation adds at structure_densify spacing, except the dynamic clusters' points. Each
  // meta-room then holds the shell samples of all its observations, not mostly its first one's:
  // two orders otherwise differ by two samplings of the far walls at 1 cm (Table I; BENCHMARKS.md
  // issue 4, session 4: 88 % of seed 2's A (-) B points had a B point within 2 cm).
  if (op.structure_distance > 0.0 && op.structure_densify > 0.0) {
    t0 = Clock::now();
    const PointCloud samples =
        shell_samples_outside_clusters(obs, r.dynamic, room, op, op.structure_densify);
    if (!samples.empty()) {
      append(room.cloud, samples);
      r.points_added_densify = samples.size();
      r.points_added += r.points_added_densify;
      r.metaroom_points_after = room.cloud.size();
    }
    r.seconds.apply += since(t0);
  }
  // ---- Surface gaps: this observation's shell samples (static by definition, IV-A; not in a
  // dynamic cluster) moved onto the meta-room's surface first, then added where that surface has
  // no sample within surface_fill. Across the sheet there is nothing to fill (the noise band is
  // gone), so only lateral gaps are filled, and they close within a few observations (Table I:
  // each order's surface then has a sample within surface_fill of every other order's).
  if (op.structure_distance > 0.0 && op.surface_radius > 0.0 && op.surface_fill > 0.0) {
    t0 = Clock::now();
    std::vector<char> in_cluster(obs.size(), 0);
    for (const DynamicCluster& c : r.dynamic.clusters)
      for (std::size_t i : c.indices) in_cluster[i] = 1;
    // The candidates: the shell's samples, or (surface_fill_beyond_shell) every static-looking
    // sample, furniture faces too; either way only those that land on a planar neighbourhood of
    // the meta-room below are added, so nothing the meta-room lacks enters here.
    std::vector<std::size_t> shell;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (!in_cluster[i] && (op.surface_fill_beyond_shell ||
                             on_room_shell(obs.xyz[i], room.bounds, op.structure_distance)))
        shell.push_back(i);
    // Fill evidence (surface_fill_min_observations / _min_fraction): the spots this view saw are
    // all its shell samples near the surface, before the pre-filter below.
    const bool need_evidence =
        op.surface_fill_min_observations > 1 || op.surface_fill_min_fraction > 0.0;
    const PointCloud seen = need_evidence ? select(obs, shell) : PointCloud{};
    // A sample within surface_fill / 2 of a meta-room point q is no gap: q lies on (or next to)
    // the local plane, so the sample moves about that far at most and ends within surface_fill
    // of q. Leaving those out first spares the plane fits of most samples.
    {
      const PointCloud raw = select(obs, shell);
      DifferenceParams half;
      half.distance = 0.5 * op.surface_fill;
      const DifferenceResult off = difference(raw, room.cloud, half);
      if (off.ok) {
        std::vector<std::size_t> kept;
        kept.reserve(off.indices.size());
        for (std::size_t i : off.indices) kept.push_back(shell[i]);
        shell = std::move(kept);
      }
    }
    PointCloud samples = select(obs, shell);
    std::vector<std::size_t> all(samples.size());
    std::iota(all.begin(), all.end(), std::size_t{0});
    std::vector<char> projected;
    const SurfaceProjectionResult sp =
        project_onto_local_planes(room.cloud, samples, all, surface_params(op), &projected);
    PointCloud gaps;  // moved onto the surface, no meta-room point within surface_fill
    if (sp.ok && sp.projected > 0) {
      std::vector<std::size_t> moved;  // only samples that found their plane
      for (std::size_t i = 0; i < samples.size(); ++i)
        if (projected[i]) moved.push_back(i);
      PointCloud on_surface = select(samples, moved);
      if (op.surface_fill_bridge > 0.0) append(on_surface, bridged_fill(on_surface, room, op));
      DifferenceParams gap;
      gap.distance = op.surface_fill;
      const DifferenceResult missing = difference(on_surface, room.cloud, gap);
      if (missing.ok) gaps = select(on_surface, missing.indices);
    }
    if (need_evidence) {
      // A gap enters once enough of the views that saw its spot sampled it there (see
      // admit_fill_samples): the sparse far surfaces, which each view samples only here and
      // there, then stop trickling in at every update (issue 4, convergence). Counted also when
      // this view leaves no gap: it saw the spots all the same.
      const std::vector<char> admit = admit_fill_samples(
          room.fill_evidence, seen, gaps, op.surface_fill, op.surface_radius,
          op.surface_fill_min_observations, op.surface_fill_min_fraction, room.version);
      std::vector<std::size_t> in;
      for (std::size_t i = 0; i < gaps.size(); ++i)
        if (admit[i]) in.push_back(i);
      r.fill_gaps_held = gaps.size() - in.size();
      gaps = select(gaps, in);
    }
    if (!gaps.empty()) {
      append(room.cloud, gaps);
      r.points_added_fill = gaps.size();
      r.points_added += r.points_added_fill;
      r.metaroom_points_after = room.cloud.size();
    }
    r.seconds.surface += since(t0);
  }
  // ---- Shell layer: the same samples as densification, but kept apart from the core, so the
  // registration target and the difference stages stay the core (densifying the core itself made
  // registration drift: BENCHMARKS.md issue 4, session 4), and counted per fixed 1 cm cube so
  // that only cubes seen twice or more are published and the noise band saturates.
  if (op.structure_distance > 0.0 && op.shell_layer_voxel > 0.0) {
    t0 = Clock::now();
    const PointCloud samples =
        shell_samples_outside_clusters(obs, r.dynamic, room, op, op.shell_layer_distance);
    if (op.shell_layer_view_cell > 0.0)
      count_shell_views(room.shell_layer,
                        shell_samples_seen(obs, &r.dynamic, room.bounds, op.structure_distance),
                        op.shell_layer_view_cell, room.version);
    r.points_added_layer = add_to_shell_layer(
        room.shell_layer, samples, op.shell_layer_voxel, op.shell_layer_min_observations,
        op.shell_layer_min_fraction, room.version, op.shell_layer_view_cell);
    if (op.shell_layer_hole > 0.0)
      r.points_added_layer +=
          fill_shell_layer_holes(room.shell_layer, samples, room.cloud, op.shell_layer_voxel,
                                 op.shell_layer_hole, params.publish);
    r.points_added += r.points_added_layer;
    r.seconds.apply += since(t0);
  }
  // ---- Furniture-face holes: this view's samples of the faces the core holds, where the
  // published faces have a lateral hole (furniture_hole). Into the core: furniture moves.
  if (op.furniture_hole > 0.0 && op.structure_distance > 0.0 && r.dynamic.ok) {
    t0 = Clock::now();
    const PointCloud holes = furniture_hole_samples(
        obs, r.dynamic, room, op.structure_distance, op.furniture_hole, op.furniture_hole_reach,
        op.furniture_hole_min_size, op.furniture_hole_join, params.publish);
    r.points_added_furniture_hole = add_to_core(room, holes, r);
    r.seconds.apply += since(t0);
  }
  // ---- Coplanar patches: this view's samples of a face the core holds, in a patch beside the
  // held one that no other view samples again (coplanar_patch). Into the core: furniture moves.
  if (op.coplanar_patch > 0.0 && r.dynamic.ok) {
    t0 = Clock::now();
    const PointCloud patches = coplanar_patch_samples(obs, r.dynamic, room, op, params.clustering,
                                                      params.difference.distance, params.publish);
    r.points_added_coplanar_patch = add_to_core(room, patches, r);
    r.seconds.apply += since(t0);
  }
  // ---- Report: one dynamic cluster where two objects touch is two where their colours meet
  // (colour_split_distance), and with colour_split_history_share only where one of them was here
  // in an earlier view of the window and the other not. After every use of the clusters above,
  // so the meta-room is the same.
  t0 = Clock::now();
  const DynamicClusterParams& dcp = params.dynamic_clusters;
  const bool split_by_history = dcp.colour_split_distance > 0.0 &&
                                dcp.colour_split_history_share > 0.0 && r.dynamic.ok &&
                                !r.dynamic.clusters.empty();
  const double split_margin =
      dcp.present_margin >= 0.0 ? dcp.present_margin : params.occlusion.range_margin;
  const std::vector<SphericalRangeImage> unexplained =
      split_by_history
          ? unexplained_views(room.history, room.history.size() - 1, room.cloud, r.dynamic,
                              params.difference, dcp, params.occlusion.angular_bin, split_margin,
                              &room.bounds, params.occlusion.structure_distance)
          : std::vector<SphericalRangeImage>{};
  split_by_colour(r.dynamic, dcp, obs.sensor_origin, &room.bounds,
                  split_by_history ? &earlier_views() : nullptr, &unexplained, split_margin);
  // ---- Report: each cluster's foot and sides, which the difference left within its distance
  // of the meta-room, where the cluster's own surface explains them (edge_grow_distance).
  grow_into_edges(r.dynamic, obs, room.cloud, params.difference, dcp);
  // ---- Report: components the size gate or the planar test refused that are pieces of a
  // found object (next to it, along no meta-room surface) join it (piece_join_distance). After
  // the edges: a desk sliver joined to a cup would give the cup's edge a plane that explains
  // the desk around it (seed 3 obs 13).
  join_pieces(r.dynamic, obs, room.cloud, dcp);
  r.seconds.report = since(t0);
  r.ok = true;
  r.version = room.version;
  r.seconds.total = since(t_start);
  return r;
}

}  // namespace metaroom
