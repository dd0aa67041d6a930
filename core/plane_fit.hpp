#pragma once
// The least-squares plane through a handful of points (PCA), shared by the stages that judge a
// local surface: the detection points' floor band and the edges of dynamic clusters.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <vector>

namespace metaroom {

struct PlaneFit {
  bool ok = false;                                   ///< at least 3 points and a finite normal
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< unit, the direction of least variance
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< the points' mean [m]
  double rms = 0.0;                                  ///< the points' RMS distance from it [m]
};

/// The PCA plane of `points` (centroid and the eigenvector of the covariance's least
/// eigenvalue); not ok under 3 points or when the solver fails.
inline PlaneFit fit_plane(const std::vector<Eigen::Vector3f>& points) {
  PlaneFit f;
  if (points.size() < 3) return f;
  for (const auto& p : points) f.centre += p.cast<double>();
  f.centre /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - f.centre;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  f.normal = es.eigenvectors().col(0);  // eigenvalues ascending
  f.rms = std::sqrt(std::max(0.0, es.eigenvalues()[0]) / static_cast<double>(points.size()));
  f.ok = es.info() == Eigen::Success && f.normal.allFinite();
  return f;
}

}  // namespace metaroom
