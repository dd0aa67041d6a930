#include "core/track.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>

namespace metaroom {

ObjectBox fit_object_box(const PointCloud& cloud) {
  ObjectBox box;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  std::size_t n = 0;
  double zmin = std::numeric_limits<double>::infinity();
  double zmax = -std::numeric_limits<double>::infinity();
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    mean += p.head<2>().cast<double>();
    zmin = std::min(zmin, static_cast<double>(p.z()));
    zmax = std::max(zmax, static_cast<double>(p.z()));
    ++n;
  }
  if (n == 0) return box;
  mean /= static_cast<double>(n);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector2d d = p.head<2>().cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  // The largest eigenvector is the first side's axis; its sign is fixed so that the yaw is in
  // (-pi/2, pi/2] and the box of the same points is always the same.
  Eigen::Vector2d e1 = eig.eigenvectors().col(1);
  if (e1.x() < 0.0 || (e1.x() == 0.0 && e1.y() < 0.0)) e1 = -e1;
  const Eigen::Vector2d e2(-e1.y(), e1.x());
  double a0 = std::numeric_limits<double>::infinity(), a1 = -a0, b0 = a0, b1 = -a0;
  for (const auto& p : cloud.xyz) {
    if (!p.allFinite()) continue;
    const Eigen::Vector2d d = p.head<2>().cast<double>() - mean;
    const double a = d.dot(e1), b = d.dot(e2);
    a0 = std::min(a0, a);
    a1 = std::max(a1, a);
    b0 = std::min(b0, b);
    b1 = std::max(b1, b);
  }
  box.yaw = std::atan2(e1.y(), e1.x());
  box.sides = Eigen::Vector3d(a1 - a0, b1 - b0, zmax - zmin);
  const Eigen::Vector2d c = mean + e1 * 0.5 * (a0 + a1) + e2 * 0.5 * (b0 + b1);
  box.centre = Eigen::Vector3d(c.x(), c.y(), 0.5 * (zmin + zmax));
  return box;
}

bool box_footprint_contains(const ObjectBox& box, double x, double y, double margin) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const double dx = x - box.centre.x(), dy = y - box.centre.y();
  const double a = c * dx + s * dy, b = -s * dx + c * dy;
  return std::abs(a) <= 0.5 * box.sides.x() + margin && std::abs(b) <= 0.5 * box.sides.y() + margin;
}

const Track* TrackSet::find(std::int64_t id) const {
  for (const auto& t : tracks) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

}  // namespace metaroom
