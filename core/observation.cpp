// Stage 1 (paper V): "The data acquired at each individual position is first filtered (and
// downsampled) through a voxel grid with a leaf size of 1 cm ... and then registered together
// using the ICP algorithm. The robot position ... gives a good initial estimate for the pose of
// each individual scan ... we run a statistical outlier removal procedure [21]."
// GCC 12 at -O3 reports false positives inside PCL's search templates: silenced for this file.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"

#include "core/observation.hpp"

#include "core/pcl_adapters.hpp"
#include "core/voxel_grid.hpp"

#include "core/sorted_grid.hpp"

#include <pcl/search/kdtree.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <unordered_map>
#include <utility>

namespace metaroom {
namespace {

using Clock = std::chrono::steady_clock;

// A frame's ICP correction is applied only when it lowers the mean squared residual to this
// share of the prior's, or raises the overlap by this much.
constexpr double kMinImprovement = 0.8;
constexpr double kMinOverlapGain = 0.05;
constexpr std::size_t kMinIcpPoints = 20;  // fewer cannot constrain 6 degrees of freedom
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string check_params(const ObservationParams& p) {
  if (!(p.voxel_leaf > 0.0) || !std::isfinite(p.voxel_leaf)) return "voxel_leaf must be positive";
  if (!(p.min_range >= 0.0) || !(p.max_range > p.min_range)) {
    return "min_range must be >= 0 and below max_range";
  }
  if (p.icp_max_iterations < 0 || p.outlier_mean_k < 0) return "counts must not be negative";
  if (p.icp_max_iterations > 0 && (!(p.icp_voxel > 0.0) || !(p.icp_max_correspondence > 0.0))) {
    return "icp_voxel and icp_max_correspondence must be positive";
  }
  return {};
}

/// Finite points within [min_range, max_range] of `origin`, channels kept.
PointCloud range_filter(const PointCloud& cloud, const Eigen::Vector3f& origin, double min_range,
                        double max_range, std::size_t* finite, std::size_t* dropped) {
  const float lo2 = static_cast<float>(min_range * min_range);
  const float hi2 = static_cast<float>(max_range * max_range);
  std::vector<std::size_t> keep;
  keep.reserve(cloud.size());
  std::size_t n_finite = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if (!p.allFinite()) continue;
    ++n_finite;
    const float r2 = (p - origin).squaredNorm();
    if (r2 >= lo2 && r2 <= hi2) keep.push_back(i);
  }
  *finite += n_finite;
  *dropped += n_finite - keep.size();
  return select(cloud, keep);
}

/// The points of `cloud` inside the box [lo, hi].
PointCloud crop_box(const PointCloud& cloud, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.xyz[i];
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) keep.push_back(i);
  }
  return select(cloud, keep);
}

/// Points hashed by cubic cells of side 2r: the points within r of a query lie in the 2 x 2 x 2
/// cells that the query's box [p - r, p + r] overlaps (8 probes instead of 27 with cells of r).
class CellHash {
 public:
  CellHash(const std::vector<Eigen::Vector3f>& pts, double radius)
      : r_(static_cast<float>(radius)), inv_(1.0 / (2.0 * radius * (1.0 + 1e-5))) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> kv(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      kv[i] = {key(cell_of(pts[i])), static_cast<std::uint32_t>(i)};
    }
    std::sort(kv.begin(), kv.end());
    pts_.resize(kv.size());
    index_.resize(kv.size());
    cells_.reserve(kv.size() / 4 + 8);
    std::size_t begin = 0;
    for (std::size_t i = 0; i < kv.size(); ++i) {
      pts_[i] = pts[kv[i].second];
      index_[i] = kv[i].second;
      if (i + 1 == kv.size() || kv[i + 1].first != kv[i].first) {
        cells_.emplace(kv[i].first,
                       std::pair<std::uint32_t, std::uint32_t>(static_cast<std::uint32_t>(begin),
                                                               static_cast<std::uint32_t>(i + 1)));
        begin = i + 1;
      }
    }
  }
  /// Calls f(original index, point) for every point of the cells that may hold points within r
  /// of p (a superset: the caller tests the distance).
  template <class F>
  void near(const Eigen::Vector3f& p, F&& f) const {
    const Eigen::Vector3i c = cell_of(p - Eigen::Vector3f::Constant(r_));
    for (int dx = 0; dx <= 1; ++dx) {
      for (int dy = 0; dy <= 1; ++dy) {
        for (int dz = 0; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (std::uint32_t j = it->second.first; j < it->second.second; ++j)
            f(index_[j], pts_[j]);
        }
      }
    }
  }

 private:
  static constexpr int kLimit = (1 << 20) - 2;  // 21 bits per axis, room for the +1 neighbour
  Eigen::Vector3i cell_of(const Eigen::Vector3f& p) const {
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a) {
      const double f = std::floor(static_cast<double>(p[a]) * inv_);
      c[a] = static_cast<int>(
          std::clamp(f, -static_cast<double>(kLimit), static_cast<double>(kLimit)));
    }
    return c;
  }
  static std::uint64_t key(const Eigen::Vector3i& c) {
    std::uint64_t k = 0;
    for (int a = 0; a < 3; ++a) {
      k |= (static_cast<std::uint64_t>(c[a] + (1 << 20)) & ((1u << 21) - 1)) << (21 * a);
    }
    return k;
  }
  float r_;
  double inv_;
  std::vector<Eigen::Vector3f> pts_;
  std::vector<std::uint32_t> index_;
  std::unordered_map<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>> cells_;
};

/// The ICP target: points with PCA normals (points whose neighbourhood is no plane are left out:
/// they cannot constrain point-to-plane ICP), hashed for nearest-neighbour queries.
struct IcpTarget {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<Eigen::Vector3f> normal;
  std::unique_ptr<CellHash> grid;
};

// PCA normals from the neighbours within this many ICP voxels; at least kMinNeighbours of them,
// and the smallest eigenvalue at most kMaxCurvature of the sum (a plane, not a corner or clutter).
constexpr double kNormalRadiusVoxels = 2.0;
constexpr int kMinNeighbours = 6;
constexpr double kMaxCurvature = 0.1;

IcpTarget make_target(const PointCloud& cloud, double voxel, double max_correspondence) {
  IcpTarget t;
  const double radius = kNormalRadiusVoxels * voxel;
  const CellHash all(cloud.xyz, radius);
  const float r2 = static_cast<float>(radius * radius);
  for (const auto& p : cloud.xyz) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int count = 0;
    all.near(p, [&](std::uint32_t, const Eigen::Vector3f& q) {
      if ((q - p).squaredNorm() > r2) return;
      const Eigen::Vector3d d = (q - p).cast<double>();  // relative: no cancellation
      sum += d;
      outer += d * d.transpose();
      ++count;
    });
    if (count < kMinNeighbours) continue;
    const Eigen::Vector3d mean = sum / count;
    const Eigen::Matrix3d cov = outer / count - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov);
    const Eigen::Vector3d ev = es.eigenvalues();
    const double trace = ev.sum();
    if (!(trace > 0.0) || !(ev[0] <= kMaxCurvature * trace)) continue;
    const Eigen::Vector3f n = es.eigenvectors().col(0).cast<float>();
    if (!n.allFinite()) continue;
    t.xyz.push_back(p);
    t.normal.push_back(n.normalized());
  }
  t.grid = std::make_unique<CellHash>(t.xyz, max_correspondence);
  return t;
}

/// Fit of `src` moved by T: the inliers (nearest target point within max_d), their share, their
/// mean squared distance and their mean squared point-to-plane residual.
struct Fit {
  double overlap = 0.0;  ///< [0, 1]
  double fitness = 0.0;  ///< [m^2]
  double plane = 0.0;    ///< [m^2]
};

struct IcpOutcome {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< correction, map frame
  bool converged = false;
  int iterations = 0;
  int degenerate = 0;  ///< directions left at the prior (the last iteration) [count]
  Fit fit;             ///< at T
  Fit initial;         ///< at the prior
  std::string failure;
};

// A step smaller than this ends the iterations (converged).
constexpr double kStepTranslation = 1e-4;  // [m]
constexpr double kStepRotation = 1e-4;     // [rad]
// A direction of the 6-DoF update is constrained when its eigenvalue of J^T J is at least this
// share of the correspondence count (a translation fully along every normal scores 1 per point).
constexpr double kMinEigenShare = 0.02;

/// Index of the target point nearest to `x` within sqrt(max_d2), or -1; `d2` gets its squared
/// distance.
std::int64_t nearest_target(const IcpTarget& tgt, const Eigen::Vector3f& x, float max_d2,
                            float* d2_out) {
  float best = max_d2;
  std::int64_t bi = -1;
  tgt.grid->near(x, [&](std::uint32_t j, const Eigen::Vector3f& q) {
    const float d2 = (q - x).squaredNorm();
    if (d2 <= best) {
      best = d2;
      bi = j;
    }
  });
  *d2_out = best;
  return bi;
}

/// The fit of `src` moved by T against the target.
Fit evaluate_fit(const std::vector<Eigen::Vector3f>& src, const IcpTarget& tgt,
                 const Eigen::Isometry3f& T, double max_d) {
  const float max_d2 = static_cast<float>(max_d * max_d);
  double sum = 0.0, plane = 0.0;
  std::size_t inliers = 0;
  for (const auto& s : src) {
    const Eigen::Vector3f x = T * s;
    float best = 0.f;
    const std::int64_t bi = nearest_target(tgt, x, max_d2, &best);
    if (bi < 0) continue;
    const auto j = static_cast<std::size_t>(bi);
    const double r = tgt.normal[j].dot(x - tgt.xyz[j]);
    sum += best;
    plane += r * r;
    ++inliers;
  }
  Fit f;
  f.overlap = src.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(src.size());
  f.fitness = inliers > 0 ? sum / static_cast<double>(inliers) : max_d * max_d;
  f.plane = inliers > 0 ? plane / static_cast<double>(inliers) : max_d * max_d;
  return f;
}

/// Point-to-plane ICP (Chen & Medioni 1992; linearised as Low 2004) of `src` onto `tgt` from the
/// identity. Directions that the correspondences do not constrain (a frame that overlaps the
/// merged cloud only on a wall can slide along it) are left at the prior by solution remapping
/// (Zhang, Kaess & Singh, ICRA 2016): the update is solved only in the span of the eigenvectors of
/// J^T J whose eigenvalues are large enough. Every step is checked to be finite, so no NaN pose
/// can come out of a degenerate system.
IcpOutcome frame_icp(const std::vector<Eigen::Vector3f>& src, const IcpTarget& tgt,
                     const ObservationParams& p) {
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  IcpOutcome out;
  out.initial = evaluate_fit(src, tgt, Eigen::Isometry3f::Identity(), p.icp_max_correspondence);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& s : src) c += s.cast<double>();
  c /= static_cast<double>(std::max<std::size_t>(src.size(), 1));
  const float max_d2 = static_cast<float>(p.icp_max_correspondence * p.icp_max_correspondence);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int it = 0; it < p.icp_max_iterations; ++it) {
    out.iterations = it + 1;
    const Eigen::Isometry3f Tf = T.cast<float>();
    Matrix6d A = Matrix6d::Zero();
    Vector6d b = Vector6d::Zero();
    std::size_t n = 0;
    for (const auto& s : src) {
      const Eigen::Vector3f x = Tf * s;
      float best = 0.f;
      const std::int64_t bi = nearest_target(tgt, x, max_d2, &best);
      if (bi < 0) continue;
      const Eigen::Vector3d nq = tgt.normal[static_cast<std::size_t>(bi)].cast<double>();
      const Eigen::Vector3d xd = x.cast<double>();
      const double r = nq.dot(xd - tgt.xyz[static_cast<std::size_t>(bi)].cast<double>());
      Vector6d a;
      a.head<3>() = (xd - c).cross(nq);  // rotation about the frame's centroid
      a.tail<3>() = nq;
      A.noalias() += a * a.transpose();
      b.noalias() += a * r;
      ++n;
    }
    if (n < 6) {
      out.failure = "too few correspondences (" + std::to_string(n) + ")";
      return out;
    }
    Eigen::SelfAdjointEigenSolver<Matrix6d> es(A);
    if (es.info() != Eigen::Success) {
      out.failure = "the ICP system could not be solved";
      return out;
    }
    Vector6d x = Vector6d::Zero();
    out.degenerate = 0;
    for (int i = 0; i < 6; ++i) {
      const double lambda = es.eigenvalues()[i];
      if (!(lambda >= kMinEigenShare * static_cast<double>(n))) {
        ++out.degenerate;
        continue;
      }
      const Vector6d v = es.eigenvectors().col(i);
      x -= v * (v.dot(b) / lambda);
    }
    if (out.degenerate == 6 || !x.allFinite()) {
      out.failure = "the correspondences constrain no direction";
      return out;
    }
    const Eigen::Vector3d w = x.head<3>();
    const Eigen::Vector3d t = x.tail<3>();
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    const double angle = w.norm();
    if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
    step.translation() = c + t - step.linear() * c;
    T = step * T;
    if (!T.matrix().allFinite()) {
      out.failure = "ICP produced a non-finite pose";
      return out;
    }
    if (t.norm() < kStepTranslation && angle < kStepRotation) {
      out.converged = true;
      break;
    }
  }
  out.T = T;
  out.fit = evaluate_fit(src, tgt, T.cast<float>(), p.icp_max_correspondence);
  if (!out.converged) out.failure = "ICP reached the iteration limit";
  return out;
}

PointCloud keep_below_threshold(const PointCloud& cloud, const std::vector<float>& distances,
                                double stddev, std::size_t* removed, double floor = 0.0);

PointCloud remove_outliers_for(const PointCloud& cloud, const ObservationParams& params,
                               const Eigen::Vector3f& origin, double pitch, std::size_t* removed);

/// Merged voxel grid, then outlier removal: the tail both entry points share. `pitch` [rad]: the
/// camera's pixel (0: no camera model, plain SOR), `origin`: the sensor origin.
void finish(PointCloud merged, const ObservationParams& params, ObservationResult& r,
            const Eigen::Vector3f& origin, double pitch) {
  auto t = Clock::now();
  PointCloud voxelized = voxel_downsample(merged, params.voxel_leaf);
  merged.clear();
  r.merged_points = voxelized.size();
  r.seconds_merge = seconds_since(t);
  t = Clock::now();
  if (params.outlier_mean_k > 0)
    voxelized = remove_outliers_for(voxelized, params, origin, pitch, &r.outliers_removed);
  r.seconds_outliers = seconds_since(t);
  r.observation.cloud = std::move(voxelized);
  if (r.observation.cloud.empty()) {
    r.ok = false;
    r.failure = "no points left after filtering";
  } else {
    r.ok = true;
  }
}

}  // namespace

namespace {

std::vector<float> mean_neighbour_distances(const std::vector<Eigen::Vector3f>& xyz, int k) {
  const std::size_t n = xyz.size();
  std::vector<float> out(n, 0.0f);
  if (k <= 0 || n <= static_cast<std::size_t>(k)) return out;
  const std::size_t want = static_cast<std::size_t>(k) + 1;  // the point itself comes first
  // Cell side: the k-th neighbour of a point on a 1 cm voxelized surface is about 3 cm away for
  // k = 30, and a 3x3x3 block guarantees at least one cell of radius. Scaled with sqrt(k) (a
  // surface's neighbour count grows with the area) and doubled while cells are too sparse for
  // a block to hold k+1 points on average (sparse laser scans).
  double cell = 0.035 * std::sqrt(static_cast<double>(k) / 30.0);
  detail::GridFrame frame;
  detail::SortedPoints sp;
  std::string failure;
  for (int attempt = 0;; ++attempt) {
    detail::GridFrame trial;
    if (!trial.frame(xyz, cell, failure)) break;
    frame = trial;
    sp = detail::sort_points(xyz, frame, nullptr, nullptr);
    std::size_t cells = 0;
    for (std::size_t i = 0; i < sp.keys.size(); ++i)
      cells += i == 0 || sp.keys[i] != sp.keys[i - 1];
    if (attempt >= 4 || 9.0 * static_cast<double>(sp.keys.size()) >=
                            static_cast<double>(want) * static_cast<double>(cells)) {
      break;
    }
    cell *= 2.0;
  }
  if (sp.keys.size() != n) {
    // Non-finite input or an extent no grid frames: the kd-tree answers the same question.
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : xyz) pc->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pc->is_dense = false;  // the kd-tree then leaves the non-finite points out
    pcl::search::KdTree<pcl::PointXYZ> tree(false);
    tree.setInputCloud(pc);
    pcl::Indices idx(want);
    std::vector<float> d2(want);
    for (std::size_t i = 0; i < n; ++i) {
      if (!xyz[i].allFinite()) continue;
      if (tree.nearestKSearch(static_cast<pcl::index_t>(i), static_cast<int>(want), idx, d2) == 0) {
        continue;
      }
      double sum = 0.0;
      for (std::size_t j = 1; j < want; ++j) sum += std::sqrt(static_cast<double>(d2[j]));
      out[i] = static_cast<float>(sum / k);
    }
    return out;
  }

  const double inv = 1.0 / frame.cell;
  const auto nx = frame.nx, ny = frame.ny, nz = frame.nz;
  auto cell_coord = [&](double v, int axis, std::int64_t hi) {
    const double f = std::floor((v - frame.origin[axis]) * inv);
    return static_cast<std::int64_t>(std::clamp(f, 0.0, static_cast<double>(hi - 1)));
  };
  // Float rounding of cell assignment and distances stays far below this (coordinates of a
  // room are a few metres; 1e-6 relative is 40x float's epsilon).
  const double slack =
      1e-5 * frame.cell + 1e-6 * (frame.origin.cwiseAbs().maxCoeff() +
                                  frame.cell * static_cast<double>(std::max({nx, ny, nz})));
  // Every point of the cells [lo, hi] (inclusive): one binary search per (x, y) column.
  auto visit_box = [&](const std::int64_t lo[3], const std::int64_t hi[3], auto&& f) {
    for (std::int64_t ix = lo[0]; ix <= hi[0]; ++ix) {
      for (std::int64_t iy = lo[1]; iy <= hi[1]; ++iy) {
        const std::uint64_t k0 = frame.key(ix, iy, lo[2]);
        const std::uint64_t k1 = frame.key(ix, iy, hi[2]);
        auto it = std::lower_bound(sp.keys.begin(), sp.keys.end(), k0);
        for (auto j = static_cast<std::size_t>(it - sp.keys.begin());
             j < sp.keys.size() && sp.keys[j] <= k1; ++j) {
          f(j);
        }
      }
    }
  };
  // The mean distance of the k nearest others from the k+1 smallest squared distances: sorted
  // ascending and summed in double as PCL does, so the result is PCL's to the bit.
  auto mean_of_smallest = [&](float* d2, std::size_t count) {
    std::nth_element(d2, d2 + k, d2 + count);
    std::sort(d2, d2 + want);
    double sum = 0.0;
    for (std::size_t j = 1; j < want; ++j) sum += std::sqrt(static_cast<double>(d2[j]));
    return static_cast<float>(sum / k);
  };

  // Candidates of a block in structure-of-arrays form: the distance loop vectorises, with the
  // same float arithmetic (x, y, z in order, no contraction) as detail::squared_distance.
  std::vector<float> cx, cy, cz, all, near;
  // Nine column cursors (dx, dy) that only move forward: cells are visited in key order.
  std::size_t cursor[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (std::size_t b = 0; b < sp.keys.size();) {
    std::size_t e = b + 1;
    while (e < sp.keys.size() && sp.keys[e] == sp.keys[b]) ++e;
    const std::uint64_t key = sp.keys[b];
    const auto iz = static_cast<std::int64_t>(key % static_cast<std::uint64_t>(nz));
    const auto col = static_cast<std::int64_t>(key / static_cast<std::uint64_t>(nz));
    const std::int64_t ix = col / ny, iy = col % ny;  // framed points are never in edge cells
    cx.clear();
    cy.clear();
    cz.clear();
    int c = 0;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy, ++c) {
        const std::uint64_t k0 = frame.key(ix + dx, iy + dy, iz - 1);
        const std::uint64_t k1 = k0 + 2;
        std::size_t& j = cursor[c];
        while (j < sp.keys.size() && sp.keys[j] < k0) ++j;
        for (std::size_t q = j; q < sp.keys.size() && sp.keys[q] <= k1; ++q) {
          cx.push_back(sp.xyz[q].x());
          cy.push_back(sp.xyz[q].y());
          cz.push_back(sp.xyz[q].z());
        }
      }
    }
    const std::size_t m = cx.size();
    // The block [ix-1, ix+1] x ... in space.
    const Eigen::Vector3d block_lo =
        frame.origin + frame.cell * Eigen::Vector3d(ix - 1, iy - 1, iz - 1);
    const Eigen::Vector3d block_hi = block_lo + Eigen::Vector3d::Constant(3.0 * frame.cell);
    float last_kth = std::numeric_limits<float>::infinity();  // of the previous point in the cell
    for (std::size_t i = b; i < e; ++i) {
      const Eigen::Vector3f& p = sp.xyz[i];
      const Eigen::Vector3d pd = p.cast<double>();
      const double g = std::min((pd - block_lo).minCoeff(), (block_hi - pd).minCoeff()) - slack;
      all.resize(m);  // the slow path below may have resized both
      near.resize(m);
      const float px = p.x(), py = p.y(), pz = p.z();
      for (std::size_t q = 0; q < m; ++q) {
        const float dx = px - cx[q];
        const float dy = py - cy[q];
        const float dz = pz - cz[q];
        float d2 = dx * dx;
        d2 += dy * dy;
        d2 += dz * dz;
        all[q] = d2;
      }
      // Every point outside the block is farther than g: when k+1 candidates lie within a bound
      // t <= g they are the k+1 nearest of the whole cloud. First a tighter bound from the
      // previous point of the cell (its neighbours are about as far: fewer values to select
      // from), then g itself.
      if (g > 0.0) {
        const auto g2 = static_cast<float>(g * g * (1.0 - 1e-6));
        bool done = false;
        for (const float t2 : {std::min(g2, 1.44f * last_kth), g2}) {
          std::size_t cnt = 0;
          for (std::size_t q = 0; q < m; ++q) {
            near[cnt] = all[q];
            cnt += all[q] <= t2;
          }
          if (cnt >= want) {
            out[sp.index[i]] = mean_of_smallest(near.data(), cnt);
            last_kth = near[static_cast<std::size_t>(k)];
            done = true;
            break;
          }
          if (t2 >= g2) break;
        }
        if (done) continue;
      }
      // Otherwise: grow a box until it holds k+1 points; the (k+1)-th smallest distance r found
      // there bounds the true one, and every point within r lies in the box around p of half
      // side r, which is searched exactly.
      float r2 = std::numeric_limits<float>::infinity();
      if (all.size() >= want) {
        std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
        r2 = all[static_cast<std::size_t>(k)];
      } else {
        for (std::int64_t w = 2;; w *= 2) {
          const std::int64_t lo[3] = {std::max<std::int64_t>(ix - w, 0),
                                      std::max<std::int64_t>(iy - w, 0),
                                      std::max<std::int64_t>(iz - w, 0)};
          const std::int64_t hi[3] = {std::min(ix + w, nx - 1), std::min(iy + w, ny - 1),
                                      std::min(iz + w, nz - 1)};
          all.clear();
          visit_box(lo, hi,
                    [&](std::size_t j) { all.push_back(detail::squared_distance(p, sp.xyz[j])); });
          const bool whole = lo[0] == 0 && lo[1] == 0 && lo[2] == 0 && hi[0] == nx - 1 &&
                             hi[1] == ny - 1 && hi[2] == nz - 1;
          if (all.size() >= want || whole) break;
        }
        std::nth_element(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end());
        r2 = all[static_cast<std::size_t>(k)];
      }
      const double r = std::sqrt(static_cast<double>(r2)) * (1.0 + 1e-6) + slack;
      const std::int64_t lo[3] = {cell_coord(pd.x() - r, 0, nx), cell_coord(pd.y() - r, 1, ny),
                                  cell_coord(pd.z() - r, 2, nz)};
      const std::int64_t hi[3] = {cell_coord(pd.x() + r, 0, nx), cell_coord(pd.y() + r, 1, ny),
                                  cell_coord(pd.z() + r, 2, nz)};
      near.clear();
      visit_box(lo, hi, [&](std::size_t j) {
        const float d2 = detail::squared_distance(p, sp.xyz[j]);
        if (d2 <= r2) near.push_back(d2);
      });
      out[sp.index[i]] = mean_of_smallest(near.data(), near.size());
    }
    b = e;
  }
  return out;
}

}  // namespace

PointCloud remove_statistical_outliers(const PointCloud& cloud, int mean_k, double stddev,
                                       std::size_t* removed) {
  if (removed) *removed = 0;
  if (mean_k <= 0 || cloud.size() <= static_cast<std::size_t>(mean_k)) return cloud;
  // pcl::StatisticalOutlierRemoval's rule (Rusu et al. 2008, the paper's [21]) on exact k-nearest
  // distances from a cell grid instead of a kd-tree: the same points are kept, an order of
  // magnitude faster (observation_test compares with PCL).
  return keep_below_threshold(cloud, mean_neighbour_distances(cloud.xyz, mean_k), stddev, removed);
}

namespace {

/// pcl::StatisticalOutlierRemoval's threshold (mean + stddev sigma over the cloud) on any
/// per-point statistic, raised to `floor` when below it; keeps the points at or below it.
PointCloud keep_below_threshold(const PointCloud& cloud, const std::vector<float>& distances,
                                double stddev, std::size_t* removed, double floor) {
  std::size_t valid = 0;
  double sum = 0.0, sq_sum = 0.0;
  for (std::size_t i = 0; i < distances.size(); ++i) {
    const float d = distances[i];
    valid += cloud.xyz[i].allFinite();
    sum += d;
    sq_sum += d * d;  // float product, as PCL computes it
  }
  const double mean = sum / static_cast<double>(valid);
  const double variance =
      (sq_sum - sum * sum / static_cast<double>(valid)) / (static_cast<double>(valid) - 1);
  const double threshold = std::max(floor, mean + stddev * std::sqrt(variance));
  std::vector<std::size_t> idx;
  idx.reserve(cloud.size());
  for (std::size_t i = 0; i < distances.size(); ++i) {
    if (!(distances[i] > threshold)) idx.push_back(i);
  }
  if (removed) *removed = cloud.size() - idx.size();
  return select(cloud, idx);
}

}  // namespace

/// Statistical outlier removal for a range camera. The mean distance to the k nearest neighbours
/// is measured in units of the spacing of the camera's samples at the point's range r from
/// `origin`, s = max(leaf, r * pitch) (`pitch`: the angular size of a pixel [rad]; the voxel grid
/// `leaf` floors it near the sensor), and a point is removed only when it is both unusual
/// (above pcl::StatisticalOutlierRemoval's mean + stddev sigma of that statistic) and sparser
/// than any surface the camera samples: a surface seen at incidence theta has about (k+1)
/// samples within s sqrt((k+1) / (pi cos theta)), mean distance 2/3 of that, and none is seen
/// past kMaxIncidence (the 85 degrees where the sensor model of docs/sim.md caps its lateral
/// noise).
/// Why: plain SOR compares absolute distances over the whole cloud and cuts its sigma tail even
/// when nothing is an outlier, and the tail is the far and grazing surfaces (samples r * pitch /
/// cos theta apart): on office-week it dropped 30-40 % of the sensor's returns at 3.5-4.5 m, a
/// different part in every observation, and later observations that kept them added them to the
/// meta-room as shell holes; range scaling alone still cut 12 % of the points, now the grazing
/// floor, ceiling and walls (BENCHMARKS.md issue 4, session 7 (conv)). A point floating in free
/// space, its neighbours on a surface many spacings away, is still removed.
PointCloud remove_range_scaled_outliers(const PointCloud& cloud, const Eigen::Vector3f& origin,
                                        double pitch, double leaf, int mean_k, double stddev,
                                        std::size_t* removed) {
  if (removed) *removed = 0;
  if (mean_k <= 0 || cloud.size() <= static_cast<std::size_t>(mean_k)) return cloud;
  constexpr double kMaxIncidence = 85.0 * 3.14159265358979323846 / 180.0;  // [rad]
  const double surface_bound = 2.0 / 3.0 * std::sqrt((mean_k + 1.0) / 3.14159265358979323846) /
                               std::sqrt(std::cos(kMaxIncidence));  // [spacings]
  std::vector<float> d = mean_neighbour_distances(cloud.xyz, mean_k);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double spacing = std::max(leaf, pitch * (cloud.xyz[i] - origin).norm());
    d[i] = static_cast<float>(d[i] / spacing);
  }
  return keep_below_threshold(cloud, d, stddev, removed, surface_bound);
}

namespace {

/// Stage 1's outlier removal (paper V, [21]): range-scaled for a camera (outlier_range_scaled
/// and a pixel pitch known), else pcl::StatisticalOutlierRemoval's rule.
PointCloud remove_outliers_for(const PointCloud& cloud, const ObservationParams& params,
                               const Eigen::Vector3f& origin, double pitch, std::size_t* removed) {
  if (params.outlier_range_scaled && pitch > 0.0)
    return remove_range_scaled_outliers(cloud, origin, pitch, params.voxel_leaf,
                                        params.outlier_mean_k, params.outlier_stddev, removed);
  return remove_statistical_outliers(cloud, params.outlier_mean_k, params.outlier_stddev, removed);
}

}  // namespace

ObservationResult build_observation(const Sweep& sweep, const ObservationParams& params) {
  const auto t0 = Clock::now();
  ObservationResult r;
  r.observation.stamp_ns = sweep.start_ns;
  if (std::string why = check_params(params); !why.empty()) {
    r.failure = "invalid observation parameters: " + why;
    return r;
  }
  if (sweep.frames.empty()) {
    r.failure = "the sweep has no frames";
    return r;
  }

  PointCloud merged;      // full resolution (per-frame voxelized), map frame
  PointCloud merged_icp;  // at icp_voxel: the ICP target
  Eigen::Vector3d origin_sum = Eigen::Vector3d::Zero();
  std::size_t used = 0;
  double pitch = 0.0;  // [rad] the first usable frame's pixel, for the range-scaled removal
  for (std::size_t f = 0; f < sweep.frames.size(); ++f) {
    const Frame& frame = sweep.frames[f];
    FrameRefinement fr;
    fr.T_map_camera = frame.T_map_camera;
    auto unusable = [&](std::string why) {
      fr.note = "frame " + std::to_string(f) + " skipped: " + why;
      r.frames.push_back(fr);
    };
    if (!frame.cloud_camera.consistent()) {
      unusable("channel lengths differ from the point count");
      continue;
    }
    if (!frame.T_map_camera.matrix().allFinite()) {
      unusable("T_map_camera is not finite");
      continue;
    }
    auto t = Clock::now();
    PointCloud cam = range_filter(frame.cloud_camera, Eigen::Vector3f::Zero(), params.min_range,
                                  params.max_range, &r.input_points, &r.range_dropped);
    cam = voxel_downsample(cam, params.voxel_leaf);
    cam.sensor_origin = Eigen::Vector3f::Zero();
    r.seconds_filter += seconds_since(t);
    fr.points = cam.size();
    if (cam.empty()) {
      unusable("no returns within range");
      continue;
    }

    PointCloud map = transformed(cam, frame.T_map_camera);
    if (!merged.empty() && params.icp_max_iterations > 0) {
      t = Clock::now();
      const PointCloud source = voxel_downsample(map, params.icp_voxel);
      // Only the merged points near this frame can correspond: a local target is much smaller.
      const Bounds b = bounds(source);
      const Eigen::Vector3f grow =
          Eigen::Vector3f::Constant(static_cast<float>(2.0 * params.icp_max_correspondence));
      const IcpTarget target = make_target(
          voxel_downsample(crop_box(merged_icp, b.min - grow, b.max + grow), params.icp_voxel),
          params.icp_voxel, params.icp_max_correspondence);
      IcpOutcome icp;
      if (source.size() < kMinIcpPoints || target.xyz.size() < kMinIcpPoints) {
        icp.failure = "too few points for ICP (frame " + std::to_string(source.size()) +
                      ", target " + std::to_string(target.xyz.size()) + ")";
      } else {
        icp = frame_icp(source.xyz, target, params);
      }
      const Eigen::Isometry3d& C = icp.T;
      fr.fitness = icp.fit.fitness;
      fr.correction_translation = C.translation().norm();
      fr.correction_rotation = Eigen::AngleAxisd(C.linear()).angle();
      // A correction must also explain the data better than the prior: on frames that overlap
      // little the fit can move without improving anything. Judged on the point-to-plane
      // residual, which the 3 cm sampling of both clouds does not dominate (the point distance
      // between two samplings of one surface is about a third of the voxel even when aligned).
      const bool improves = icp.fit.plane < kMinImprovement * icp.initial.plane ||
                            icp.fit.overlap > icp.initial.overlap + kMinOverlapGain;
      std::string why;
      if (!icp.failure.empty()) {
        why = icp.failure;
      } else if (fr.correction_translation > params.icp_max_translation) {
        why = "implausible correction: translation " + std::to_string(fr.correction_translation) +
              " m > " + std::to_string(params.icp_max_translation) + " m";
      } else if (fr.correction_rotation > params.icp_max_rotation) {
        why = "implausible correction: rotation " + std::to_string(fr.correction_rotation) +
              " rad > " + std::to_string(params.icp_max_rotation) + " rad";
      } else if (icp.fit.overlap < params.icp_min_overlap) {
        why = "too little overlap: " + std::to_string(icp.fit.overlap) + " < " +
              std::to_string(params.icp_min_overlap);
      } else if (icp.fit.fitness > params.icp_max_fitness) {
        why = "poor fitness: " + std::to_string(icp.fit.fitness) + " m^2 > " +
              std::to_string(params.icp_max_fitness) + " m^2";
      }
      if (!why.empty()) {
        fr.note = "prior kept: " + why;
      } else if (!improves) {
        fr.converged = true;
        fr.note = "prior kept: the ICP correction does not improve the fit (point-to-plane " +
                  std::to_string(icp.initial.plane) + " -> " + std::to_string(icp.fit.plane) +
                  " m^2)";
      } else {
        fr.converged = true;
        fr.used_prior = false;
        fr.T_map_camera = C * frame.T_map_camera;
        map = transformed(cam, fr.T_map_camera);
        ++r.frames_refined;
      }
      r.seconds_icp += seconds_since(t);
    }
    origin_sum += fr.T_map_camera.translation();
    if (used == 0 && frame.intrinsics.fx > 0.0 && frame.intrinsics.fy > 0.0)
      pitch = 1.0 / std::sqrt(frame.intrinsics.fx * frame.intrinsics.fy);
    ++used;
    append(merged_icp, voxel_downsample(map, params.icp_voxel));
    append(merged, map);
    r.frames.push_back(fr);
  }
  if (used == 0) {
    r.failure = "no usable frame in the sweep";
    for (const auto& fr : r.frames) r.failure += "; " + fr.note;
    r.seconds_total = seconds_since(t0);
    return r;
  }
  merged_icp.clear();
  const Eigen::Vector3f origin = (origin_sum / static_cast<double>(used)).cast<float>();
  finish(std::move(merged), params, r, origin, pitch);
  r.observation.cloud.sensor_origin = origin;
  r.observation.pixel_pitch = pitch;
  r.seconds_total = seconds_since(t0);
  return r;
}

ObservationResult observation_from_cloud(const PointCloud& cloud_map, std::int64_t stamp_ns,
                                         const ObservationParams& params) {
  const auto t0 = Clock::now();
  ObservationResult r;
  r.observation.stamp_ns = stamp_ns;
  if (std::string why = check_params(params); !why.empty()) {
    r.failure = "invalid observation parameters: " + why;
    return r;
  }
  if (!cloud_map.consistent()) {
    r.failure = "channel lengths differ from the point count";
    return r;
  }
  if (!cloud_map.sensor_origin.allFinite()) {
    r.failure = "the sensor origin is not finite";
    return r;
  }
  auto t = Clock::now();
  PointCloud kept = range_filter(cloud_map, cloud_map.sensor_origin, params.min_range,
                                 params.max_range, &r.input_points, &r.range_dropped);
  r.seconds_filter = seconds_since(t);
  if (kept.empty()) {
    r.failure = r.input_points == 0 ? "the cloud has no finite points"
                                    : "no points within the range limits";
    r.seconds_total = seconds_since(t0);
    return r;
  }
  finish(std::move(kept), params, r, cloud_map.sensor_origin, 0.0);  // no camera model: SOR
  r.observation.cloud.sensor_origin = cloud_map.sensor_origin;
  r.seconds_total = seconds_since(t0);
  return r;
}

}  // namespace metaroom
