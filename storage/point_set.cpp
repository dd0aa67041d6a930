#include "storage/point_set.hpp"

#include "storage/schema.hpp"  // StoreError

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

namespace metaroom::storage {

namespace {
constexpr std::int64_t kOffset = std::int64_t{1} << 20;
constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;

std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  return (static_cast<std::uint64_t>(x + kOffset) << 42) |
         (static_cast<std::uint64_t>(y + kOffset) << 21) | static_cast<std::uint64_t>(z + kOffset);
}
}  // namespace

PointSet to_point_set(const PointCloud& cloud, double quantum) {
  if (!cloud.consistent()) throw StoreError("point set: inconsistent channels");
  PointSet set;
  set.has_rgb = cloud.has_rgb();
  set.has_label = cloud.has_label();
  set.sensor_origin = cloud.sensor_origin;
  set.points.resize(cloud.size());
  const double inv = 1.0 / quantum;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::int64_t q[3];
    for (int a = 0; a < 3; ++a) {
      const double v = static_cast<double>(cloud.xyz[i][a]);
      if (!std::isfinite(v))
        throw StoreError("point set: point " + std::to_string(i) + " is not finite");
      const double r = std::nearbyint(v * inv);
      if (r < -static_cast<double>(kOffset) || r >= static_cast<double>(kOffset)) {
        throw StoreError("point set: point " + std::to_string(i) +
                         " lies beyond the store's map extent (+-2^20 quanta)");
      }
      q[a] = static_cast<std::int64_t>(r);
    }
    set.points[i].key = pack(q[0], q[1], q[2]);
    set.points[i].rgb = set.has_rgb ? cloud.rgb[i] : 0;
    set.points[i].label = set.has_label ? cloud.label[i] : 0;
  }
  std::stable_sort(set.points.begin(), set.points.end(),
                   [](const SetPoint& a, const SetPoint& b) { return a.key < b.key; });
  set.points.erase(std::unique(set.points.begin(), set.points.end(),
                               [](const SetPoint& a, const SetPoint& b) { return a.key == b.key; }),
                   set.points.end());
  return set;
}

PointCloud to_cloud(const PointSet& set, double quantum) {
  PointCloud cloud;
  cloud.sensor_origin = set.sensor_origin;
  cloud.xyz.resize(set.size());
  if (set.has_rgb) cloud.rgb.resize(set.size());
  if (set.has_label) cloud.label.resize(set.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    const std::uint64_t k = set.points[i].key;
    const auto x = static_cast<std::int64_t>((k >> 42) & kMask) - kOffset;
    const auto y = static_cast<std::int64_t>((k >> 21) & kMask) - kOffset;
    const auto z = static_cast<std::int64_t>(k & kMask) - kOffset;
    cloud.xyz[i] = Eigen::Vector3f(static_cast<float>(static_cast<double>(x) * quantum),
                                   static_cast<float>(static_cast<double>(y) * quantum),
                                   static_cast<float>(static_cast<double>(z) * quantum));
    if (set.has_rgb) cloud.rgb[i] = set.points[i].rgb;
    if (set.has_label) cloud.label[i] = set.points[i].label;
  }
  return cloud;
}

SetDelta diff_sets(const PointSet& before, const PointSet& after) {
  SetDelta d;
  d.added.has_rgb = after.has_rgb;
  d.added.has_label = after.has_label;
  d.added.sensor_origin = after.sensor_origin;
  std::size_t i = 0;
  std::size_t j = 0;
  const auto& a = before.points;
  const auto& b = after.points;
  while (i < a.size() || j < b.size()) {
    if (j == b.size() || (i < a.size() && a[i].key < b[j].key)) {
      d.removed.points.push_back({a[i].key, 0, 0});
      ++i;
    } else if (i == a.size() || b[j].key < a[i].key) {
      d.added.points.push_back(b[j]);
      ++j;
    } else {
      if (!(a[i] == b[j])) {  // same place, new colour or label: replace
        d.removed.points.push_back({a[i].key, 0, 0});
        d.added.points.push_back(b[j]);
      }
      ++i;
      ++j;
    }
  }
  return d;
}

PointSet apply_chain(const PointSet& base, const std::vector<SetDelta>& chain) {
  // Net change per key: the last operation on a key decides (removed, or added with a value).
  struct Net {
    bool present;
    SetPoint point;
  };
  std::unordered_map<std::uint64_t, Net> net;
  PointSet out;
  out.has_rgb = base.has_rgb;
  out.has_label = base.has_label;
  out.sensor_origin = base.sensor_origin;
  for (const SetDelta& d : chain) {
    for (const SetPoint& r : d.removed.points) net[r.key] = Net{false, r};
    for (const SetPoint& p : d.added.points) net[p.key] = Net{true, p};
    out.has_rgb = d.added.has_rgb;
    out.has_label = d.added.has_label;
    out.sensor_origin = d.added.sensor_origin;
  }
  std::vector<SetPoint> adds;
  for (const auto& [key, n] : net) {
    if (n.present) adds.push_back(n.point);
  }
  std::sort(adds.begin(), adds.end(),
            [](const SetPoint& x, const SetPoint& y) { return x.key < y.key; });
  out.points.reserve(base.size() + adds.size());
  std::size_t j = 0;
  for (const SetPoint& p : base.points) {
    while (j < adds.size() && adds[j].key < p.key) out.points.push_back(adds[j++]);
    if (net.count(p.key) != 0) continue;  // removed or replaced
    out.points.push_back(p);
  }
  while (j < adds.size()) out.points.push_back(adds[j++]);
  return out;
}

}  // namespace metaroom::storage
