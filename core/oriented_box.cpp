#include "core/oriented_box.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <limits>

namespace metaroom {

OrientedBox oriented_box(const PointCloud& cloud) {
  OrientedBox box;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    mean += p.cast<double>();
    ++n;
  }
  if (n == 0) return box;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Matrix3d axes = es.eigenvectors();  // ascending eigenvalues
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = axes.transpose() * (p.cast<double>() - mean);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3d sides = hi - lo;
  std::array<int, 3> order = {0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sides[a] > sides[b]; });
  Eigen::Matrix3d sorted;
  Eigen::Vector3d sorted_sides;
  for (int k = 0; k < 3; ++k) {
    sorted.col(k) = axes.col(order[static_cast<std::size_t>(k)]);
    sorted_sides[k] = sides[order[static_cast<std::size_t>(k)]];
  }
  if (sorted.determinant() < 0) sorted.col(2) = -sorted.col(2);
  box.valid = true;
  box.centre = (mean + axes * (0.5 * (lo + hi))).cast<float>();
  box.axes = sorted.cast<float>();
  box.sides = sorted_sides.cast<float>();
  return box;
}

}  // namespace metaroom
