#include "core/reidentification.hpp"

#include "core/assignment.hpp"
#include "core/pcl_adapters.hpp"
#include "core/range_image.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/features/vfh.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <unordered_map>

namespace metaroom {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kLastPoints = 300;  // points of the last view kept for the presence test

}  // namespace

ColourHistogram colour_histogram(const PointCloud& cloud) {
  ColourHistogram h{};
  if (!cloud.has_rgb()) return h;
  std::size_t n = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.xyz[i].allFinite()) continue;
    const std::uint32_t c = cloud.rgb[i];
    const double r = ((c >> 16) & 0xff) / 255.0, g = ((c >> 8) & 0xff) / 255.0,
                 b = (c & 0xff) / 255.0;
    const double mx = std::max({r, g, b}), mn = std::min({r, g, b});
    const double v = mx, s = mx > 0.0 ? (mx - mn) / mx : 0.0;
    int bin = 0;
    if (s < 0.2 || v < 0.15) {
      // Grey: hue is meaningless; four brightness levels.
      bin = 24 + std::min(3, static_cast<int>(v * 4.0));
    } else {
      double hue = 0.0;  // [0, 6)
      const double d = mx - mn;
      if (mx == r) {
        hue = std::fmod((g - b) / d + 6.0, 6.0);
      } else if (mx == g) {
        hue = (b - r) / d + 2.0;
      } else {
        hue = (r - g) / d + 4.0;
      }
      const int hb = std::min(11, static_cast<int>(hue * 2.0));
      bin = hb * 2 + (s >= 0.6 ? 1 : 0);
    }
    h[static_cast<std::size_t>(bin)] += 1.0f;
    ++n;
  }
  if (n > 0) {
    for (auto& e : h) e /= static_cast<float>(n);
  }
  return h;
}

double histogram_distance(const float* p, const float* q, std::size_t n) {
  double bc = 0.0;
  for (std::size_t i = 0; i < n; ++i) bc += std::sqrt(static_cast<double>(p[i]) * q[i]);
  return std::sqrt(std::max(0.0, 1.0 - bc));
}

namespace {

std::vector<float> compute_vfh(const PointCloud& finite) {
  std::vector<float> out;
  if (finite.size() < 10) return out;
  auto cloud = to_pcl_xyz(finite);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(0.03);
  ne.compute(*normals);
  // VFH needs a normal at every point: keep the points whose normal could be estimated.
  pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr nrm(new pcl::PointCloud<pcl::Normal>);
  for (std::size_t i = 0; i < normals->size(); ++i) {
    const auto& nn = (*normals)[i];
    if (std::isfinite(nn.normal_x) && std::isfinite(nn.normal_y) && std::isfinite(nn.normal_z)) {
      pts->push_back((*cloud)[i]);
      nrm->push_back(nn);
    }
  }
  if (pts->size() < 10) return out;
  pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
  vfh.setInputCloud(pts);
  vfh.setInputNormals(nrm);
  vfh.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  vfh.setViewPoint(finite.sensor_origin.x(), finite.sensor_origin.y(), finite.sensor_origin.z());
  pcl::PointCloud<pcl::VFHSignature308> sig;
  vfh.compute(sig);
  if (sig.empty()) return out;
  out.assign(sig[0].histogram, sig[0].histogram + 308);
  double sum = 0.0;
  for (float v : out) sum += v;
  if (!(sum > 0.0)) return {};
  for (float& v : out) v = static_cast<float>(v / sum);
  return out;
}

}  // namespace

ViewDescriptor describe_view(const PointCloud& cloud, double floor_z, bool with_vfh) {
  ViewDescriptor d;
  const PointCloud finite = finite_only(cloud);
  d.points = finite.size();
  if (finite.empty()) return d;
  d.centroid = centroid(finite).cast<double>();
  d.box = fit_object_box(finite);
  d.top = d.box.centre.z() + 0.5 * d.box.sides.z() - floor_z;
  d.width = std::max(d.box.sides.x(), d.box.sides.y());
  d.has_colour = finite.has_rgb();
  d.colour = colour_histogram(finite);
  if (with_vfh) d.vfh = compute_vfh(finite);
  return d;
}

namespace {

// Appearance part of the cost (all cues but proximity) between two views.
CueCosts appearance(const ViewDescriptor& a, const ViewDescriptor& b, const ReidParams& p) {
  CueCosts c;
  c.height = std::abs(a.top - b.top) / p.height_tolerance;
  c.width = std::abs(a.width - b.width) / p.width_tolerance;
  const double na = static_cast<double>(std::max<std::size_t>(a.points, 1));
  const double nb = static_cast<double>(std::max<std::size_t>(b.points, 1));
  c.count = std::abs(std::log(na / nb)) / p.count_tolerance;
  if (a.has_colour && b.has_colour)
    c.colour = histogram_distance(a.colour.data(), b.colour.data(), a.colour.size());
  if (!a.vfh.empty() && a.vfh.size() == b.vfh.size()) {
    double l1 = 0.0;
    for (std::size_t i = 0; i < a.vfh.size(); ++i) l1 += std::abs(a.vfh[i] - b.vfh[i]);
    c.vfh = 0.5 * l1;
  }
  c.total = p.weight_height * c.height + p.weight_width * c.width + p.weight_count * c.count +
            p.weight_colour * c.colour + p.weight_vfh * c.vfh;
  return c;
}

}  // namespace

CueCosts match_cost(const ViewDescriptor& view, const Track& track, bool same_room,
                    const ReidParams& params) {
  return match_cost(view, track, same_room, params, -1.0);
}

double proximity_cost(double d, double there_fraction, const ReidParams& p) {
  const double linear = p.weight_proximity * d / p.proximity_radius;
  // Motion history: a track whose last place the observation shows empty has moved (or left),
  // and semi-dynamic objects move up to move_radius between visits (issue 7; the simulator's
  // chairs up to 2 m): within that radius distance costs little, so a moved chair keeps its
  // track instead of paying d / proximity_radius. A track still there, or of unknown state,
  // keeps the paper's proximity cue (1 m radius).
  const bool left = there_fraction >= 0.0 && there_fraction <= p.left_place_fraction;
  if (!left || p.move_radius <= p.stay_radius) return linear;
  const double at_stay = p.weight_proximity * p.stay_radius / p.proximity_radius;
  // A track that left its place did not stay: a view near that place is the object put down
  // again, so it pays a move's base cost however near it stands. Otherwise a short move costs
  // more per metre than a long one, and for two look-alikes that both moved, one short and one
  // long move beat two medium ones (office-week seed 3, chairs 1015/1016 at observation 10).
  if (d <= p.stay_radius) return at_stay;
  double c = at_stay + p.weight_move * (std::min(d, p.move_radius) - p.stay_radius) /
                           (p.move_radius - p.stay_radius);
  if (d > p.move_radius) c += p.weight_proximity * (d - p.move_radius) / p.proximity_radius;
  return std::min(linear, c);
}

namespace {

constexpr double kBoxMargin = 0.05;  // box noise of a view at 2 cm voxels [m]

}  // namespace

CueCosts match_cost(const ViewDescriptor& view, const Track& track, bool same_room,
                    const ReidParams& params, double there_fraction) {
  CueCosts best;
  best.total = kInf;
  if (track.trajectory.empty() || track.views.empty()) return best;
  double prox_cost = params.other_room_cost;
  double proximity = 0.0;
  // Seen where it stood, partly (a person sitting on the chair, a jacket over its back, the
  // desk in front): within stay_radius, and one centroid inside the other's footprint. Then the
  // shape cues measure the occlusion more than the object and are capped; colour still counts
  // (a person in a chair's place is not the chair).
  bool in_place = false;
  if (same_room) {
    const TrajectoryPoint& last = track.trajectory.back();
    const double d = (view.centroid - last.centroid).head<2>().norm();
    if (d > params.max_distance) return best;
    proximity = d / params.proximity_radius;
    prox_cost = proximity_cost(d, there_fraction, params);
    // A view whose bottom is higher than the track's by more than height_tolerance rests on
    // it (a laptop on the desk, a jacket on the seat): another object, not the track seen
    // partly, so its shape counts in full.
    const double last_bottom = last.box.centre.z() - 0.5 * last.box.sides.z();
    const double view_bottom = view.box.centre.z() - 0.5 * view.box.sides.z();
    const bool rests_higher = view_bottom > last_bottom + params.height_tolerance;
    in_place =
        !rests_higher && d <= params.stay_radius &&
        (box_footprint_contains(last.box, view.centroid.x(), view.centroid.y(), kBoxMargin) ||
         box_footprint_contains(view.box, last.centroid.x(), last.centroid.y(), kBoxMargin));
  }
  for (const auto& model_view : track.views) {
    CueCosts c = appearance(view, model_view, params);
    if (in_place) {
      const double shape = params.weight_height * c.height + params.weight_width * c.width +
                           params.weight_count * c.count;
      c.total += std::min(shape, params.stay_shape_cap) - shape;
    }
    if (c.total < best.total) best = c;
  }
  best.proximity = proximity;
  best.total += prox_cost;
  // The detector's class is a cue too: a laptop on the chair's seat, or a bicycle where a
  // backpack stood, is not that track, however alike their boxes.
  if (!view.kind.empty() && !track.kind.empty() && view.kind != track.kind) {
    best.kind = 1.0;
    best.total += params.kind_mismatch_cost;
  }
  return best;
}

namespace {

// Points of a cloud hashed into cubic cells of side `cell`, for "is there a point within r".
class PointHash {
 public:
  PointHash(const PointCloud& cloud, double cell) : inv_(1.0 / cell) {
    for (const auto& p : cloud.xyz) {
      if (p.allFinite()) cells_[key(p)].push_back(p);
    }
  }
  bool near(const Eigen::Vector3f& p, double r) const {
    const auto c = coords(p);
    const float r2 = static_cast<float>(r * r);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(pack(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == cells_.end()) continue;
          for (const auto& q : it->second)
            if ((q - p).squaredNorm() <= r2) return true;
        }
    return false;
  }

 private:
  std::array<std::int64_t, 3> coords(const Eigen::Vector3f& p) const {
    return {static_cast<std::int64_t>(std::floor(p.x() * inv_)),
            static_cast<std::int64_t>(std::floor(p.y() * inv_)),
            static_cast<std::int64_t>(std::floor(p.z() * inv_))};
  }
  static std::int64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
    return ((x & 0x1fffff) << 42) | ((y & 0x1fffff) << 21) | (z & 0x1fffff);
  }
  std::int64_t key(const Eigen::Vector3f& p) const {
    const auto c = coords(p);
    return pack(c[0], c[1], c[2]);
  }
  double inv_;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3f>> cells_;
};

// At most `at_most` of the cloud's finite points higher than `min_z`, evenly spread.
std::vector<Eigen::Vector3f> subsample(const PointCloud& cloud, std::size_t at_most, double min_z) {
  std::vector<Eigen::Vector3f> out;
  std::vector<const Eigen::Vector3f*> finite;
  for (const auto& p : cloud.xyz)
    if (p.allFinite() && p.z() > min_z) finite.push_back(&p);
  const std::size_t n = finite.size();
  const std::size_t k = std::min(n, at_most);
  out.reserve(k);
  for (std::size_t i = 0; i < k; ++i) out.push_back(*finite[i * n / k]);
  return out;
}

// Adds a matched view to a track's model; when the model is full the kept view most like the
// new one is replaced, so the model keeps the most different sides of the object.
void add_to_model(Track& t, const ViewDescriptor& v, const ReidParams& params) {
  if (static_cast<int>(t.views.size()) < params.model_views) {
    t.views.push_back(v);
    return;
  }
  std::size_t nearest = 0;
  double best = kInf;
  for (std::size_t i = 0; i < t.views.size(); ++i) {
    const double c = appearance(v, t.views[i], params).total;
    if (c < best) {
      best = c;
      nearest = i;
    }
  }
  t.views[nearest] = v;
}

void record_sighting(Track& t, const ObjectView& view, const ViewDescriptor& d,
                     const ReidInput& input, const ReidParams& params) {
  TrajectoryPoint tp;
  tp.stamp_ns = input.stamp_ns;
  tp.room = input.room;
  tp.centroid = d.centroid;
  tp.box = d.box;
  tp.points = d.points;
  t.trajectory.push_back(tp);
  add_to_model(t, d, params);
  // Points near the floor are left out: the floor is still there when the object is gone, and
  // would make an empty place look occupied.
  t.last_points =
      subsample(view.cloud, kLastPoints, input.floor_z + 2.0 * params.presence_distance);
  t.room = input.room;
  t.last_ns = input.stamp_ns;
  t.misses = 0;
  if (!view.kind.empty()) {
    const int votes = ++t.kind_votes[view.kind];
    if (t.kind.empty() || votes > t.kind_votes[t.kind]) t.kind = view.kind;
  }
}

}  // namespace

ReidResult reidentify(TrackSet& set, const ReidInput& input, const ReidParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  ReidResult result;
  if (input.room.empty()) {
    result.failure = "the observation has no room name";
    return result;
  }
  for (std::size_t i = 0; i < input.views.size(); ++i) {
    if (!input.views[i].cloud.consistent()) {
      result.failure = "view " + std::to_string(i) + " has channels of the wrong length";
      return result;
    }
  }
  if (input.observation && !input.observation->consistent()) {
    result.failure = "the observation cloud has channels of the wrong length";
    return result;
  }
  if (!std::isfinite(input.floor_z)) {
    result.failure = "floor_z is not finite";
    return result;
  }

  // Stale tracks are closed before matching: they are no candidates any more.
  const auto max_age_ns = static_cast<std::int64_t>(params.close_after_seconds * 1e9);
  for (auto& t : set.tracks) {
    if (t.open && input.stamp_ns - t.last_ns > max_age_ns) {
      t.open = false;
      result.closed.push_back(t.id);
    }
  }

  const bool with_vfh = params.weight_vfh > 0.0;
  std::vector<ViewDescriptor> desc(input.views.size());
  std::vector<std::size_t> rows;  // views with points
  for (std::size_t i = 0; i < input.views.size(); ++i) {
    desc[i] = describe_view(input.views[i].cloud, input.floor_z, with_vfh);
    desc[i].kind = input.views[i].kind;
    if (desc[i].points == 0) {
      ++result.empty_views;
    } else {
      rows.push_back(i);
    }
  }
  std::vector<std::size_t> cols;  // candidate track indices
  for (std::size_t j = 0; j < set.tracks.size(); ++j) {
    const Track& t = set.tracks[j];
    // A track of another room is a candidate only when it went missing there (at its room's
    // last observation): objects that travel leave their room; similar objects of a room that
    // is still full are not the same. A track that was seen in this room before is a candidate
    // too: a chair that visited the next room comes back.
    if (!t.open) continue;
    bool candidate = t.room == input.room || t.misses > 0;
    for (std::size_t k = 0; !candidate && k < t.trajectory.size(); ++k)
      candidate = t.trajectory[k].room == input.room;
    if (candidate) cols.push_back(j);
  }
  result.candidates = cols.size();

  // Where each candidate of this room stood at its last sighting: the share of its last points
  // that the observation still has there (-1: unknown). A share near 1 means it stayed (or was
  // absorbed into the structure), near 0 that its place is empty now: it moved or left.
  std::vector<double> there(set.tracks.size(), -1.0);
  // The same share over the last points the sweep observed: hidden ones (something nearer in
  // their direction: the chair in front of a desk) are no evidence either way, as in anomaly
  // (a); -1 when too few were observed to judge (presence_min_observed).
  std::vector<double> there_observed(set.tracks.size(), -1.0);
  std::unique_ptr<PointHash> hash;
  std::unique_ptr<RangeImage> image;
  if (input.observation) {
    for (std::size_t j : cols) {
      const Track& t = set.tracks[j];
      if (t.room != input.room || t.last_points.empty()) continue;
      if (!hash) hash = std::make_unique<PointHash>(*input.observation, params.presence_distance);
      if (!image && input.observation->sensor_origin.allFinite())
        image = std::make_unique<RangeImage>(*input.observation, input.observation->sensor_origin,
                                             params.presence_angular_bin);
      std::size_t k = 0, through = 0;
      for (const auto& p : t.last_points) {
        const bool near = hash->near(p, params.presence_distance);
        k += near;
        float r = 0.0f;
        if (!near && image &&
            image->nearest_around(p, 1, &r) > r + static_cast<float>(params.presence_range_margin))
          ++through;
      }
      const auto n = static_cast<double>(t.last_points.size());
      there[j] = static_cast<double>(k) / n;
      if (image && k + through > 0 &&
          static_cast<double>(k + through) >= params.presence_min_observed * n)
        there_observed[j] = static_cast<double>(k) / static_cast<double>(k + through);
    }
  }

  // n views x (m tracks + n "new track" columns): a view's own new-track column costs
  // new_track_cost, the others are forbidden; so a match is only chosen when it is cheaper than
  // starting a new track, and the choice is optimal over the whole observation.
  const auto n = static_cast<Eigen::Index>(rows.size());
  const auto m = static_cast<Eigen::Index>(cols.size());
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(n, m + n, kInf);
  std::vector<std::vector<CueCosts>> cues(rows.size(), std::vector<CueCosts>(cols.size()));
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::Index c = 0; c < m; ++c) {
      const std::size_t ti = cols[static_cast<std::size_t>(c)];
      const Track& t = set.tracks[ti];
      const CueCosts cc = match_cost(desc[rows[static_cast<std::size_t>(r)]], t,
                                     t.room == input.room, params, there[ti]);
      cues[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] = cc;
      if (cc.total <= params.new_track_cost) cost(r, c) = cc.total;
    }
    cost(r, m + r) = params.new_track_cost;
  }
  const AssignmentResult assignment = solve_assignment(cost);
  if (!assignment.ok) {
    result.failure = "assignment: " + assignment.failure;
    return result;
  }
  result.total_cost = assignment.total_cost;

  result.matches.assign(input.views.size(), ViewMatch{});
  std::vector<char> matched(set.tracks.size(), 0);
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::size_t vi = rows[static_cast<std::size_t>(r)];
    const int c = assignment.col_of_row[static_cast<std::size_t>(r)];
    ViewMatch& match = result.matches[vi];
    if (c >= 0 && c < m) {
      const std::size_t ti = cols[static_cast<std::size_t>(c)];
      Track& t = set.tracks[ti];
      match.track_id = t.id;
      match.other_room = t.room != input.room;
      match.costs = cues[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
      record_sighting(t, input.views[vi], desc[vi], input, params);
      matched[ti] = 1;
    } else {
      Track t;
      t.id = set.next_id++;
      t.first_ns = input.stamp_ns;
      record_sighting(t, input.views[vi], desc[vi], input, params);
      match.track_id = t.id;
      match.new_track = true;
      result.new_tracks.push_back(t.id);
      set.tracks.push_back(std::move(t));
      matched.push_back(1);
    }
  }

  // Visits, presence of the unmatched, misses and closing, for this room's open tracks.
  for (std::size_t ti = 0; ti < set.tracks.size(); ++ti) {
    Track& t = set.tracks[ti];
    if (!t.open || t.room != input.room) continue;
    ++t.visits;
    if (matched[ti]) continue;
    // Judged over the observed points when enough were observed (a desk half hidden by the
    // chair in front of it is still there), otherwise over all of them (hidden counts as gone).
    const double share = ti < there.size() && there_observed[ti] >= 0.0 ? there_observed[ti]
                         : ti < there.size()                            ? there[ti]
                                                                        : -1.0;
    const bool present = !t.trajectory.empty() && share >= 0.0 && share >= params.presence_fraction;
    if (present) {
      TrajectoryPoint tp = t.trajectory.back();
      tp.stamp_ns = input.stamp_ns;
      tp.as_structure = true;
      t.trajectory.push_back(tp);
      t.last_ns = input.stamp_ns;
      t.misses = 0;
      result.present_as_structure.push_back(t.id);
    } else if (++t.misses >= params.close_after_misses) {
      t.open = false;
      result.closed.push_back(t.id);
    }
  }
  result.ok = true;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace metaroom
