// GCC 12 at -O3 reports false positives inside PCL's and Eigen's registration templates
// (array-bounds in Eigen's SSE loads, maybe-uninitialized in JacobiSVD, both located in system
// headers): silenced for this file only, before any include (as core/registration.cpp does).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"

#include "core/sequential_registration.hpp"

#include "core/pcl_adapters.hpp"
#include "core/pcl_finite_point_to_plane.hpp"
#include "core/pcl_normals.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <iterator>
#include <limits>
#include <memory>

#include <Eigen/Eigenvalues>

namespace metaroom {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool finite_pose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

// Relative camera motion from frame a to frame b: T_cam_a_cam_b.
Eigen::Isometry3d odometry_delta(const SequenceInput& input, std::size_t a, std::size_t b,
                                 bool use_odometry) {
  const Frame& fa = input.frames[a];
  const Frame& fb = input.frames[b];
  if (use_odometry) {
    const Eigen::Isometry3d& T_bc = *input.T_base_camera;
    return T_bc.inverse() * fa.odometry->T_odom_base.inverse() * fb.odometry->T_odom_base * T_bc;
  }
  return fa.T_map_camera.inverse() * fb.T_map_camera;
}

// The constant-velocity motion model (params.motion_model_*, ours): the step from frame k-1 to
// k predicted as the registered step from k-2 to k-1 (KISS-ICP's prediction, Vizzo et al.,
// RA-L 2023), scaled by the ratio of the frames' time intervals, and fused with the odometry
// step by information, translation and rotation each an isotropic Gaussian. ICP starts from it;
// in the directions its pairs observe it converges to what they say, and in those they leave
// free (a corridor's axis, kept by the solution remapping) the step stays this mean, whose
// error is smaller than either's when the two err independently (bench/BENCHMARKS.md, "Session
// 10 (motion)"). Camera-frame steps; the camera is rigid on the base, so an isotropic weight is
// the same in either frame up to the lever arm of the yaw step.
Eigen::Isometry3d motion_model_step(const Eigen::Isometry3d& odometry_step,
                                    const Eigen::Isometry3d& previous_step, double time_ratio,
                                    const SequentialRegistrationParams& params) {
  auto weight = [](double sigma_model, double sigma_odometry) {
    if (!(sigma_model > 0.0)) return 0.0;  // no prediction of this component
    const double m2 = sigma_model * sigma_model, o2 = sigma_odometry * sigma_odometry;
    return o2 / (o2 + m2);
  };
  const double wt =
      weight(params.motion_model_sigma_translation, params.motion_model_odometry_sigma_translation);
  const double wr =
      weight(params.motion_model_sigma_rotation, params.motion_model_odometry_sigma_rotation);
  const Eigen::AngleAxisd previous_rotation(previous_step.linear());
  const Eigen::Quaterniond predicted_rotation(
      Eigen::AngleAxisd(previous_rotation.angle() * time_ratio, previous_rotation.axis()));
  const Eigen::Vector3d predicted_translation = previous_step.translation() * time_ratio;
  Eigen::Isometry3d fused = Eigen::Isometry3d::Identity();
  fused.linear() =
      Eigen::Quaterniond(odometry_step.linear()).slerp(wr, predicted_rotation).toRotationMatrix();
  fused.translation() = (1.0 - wt) * odometry_step.translation() + wt * predicted_translation;
  return fused;
}

// (t_k - t_{k-1}) / (t_{k-1} - t_{k-2}): the previous step's share of this one at a constant
// velocity; 1 when the stamps do not say (missing, equal or out of order).
double interval_ratio(const SequenceInput& input, std::size_t k) {
  const std::int64_t a = input.frames[k - 2].stamp_ns, b = input.frames[k - 1].stamp_ns,
                     c = input.frames[k].stamp_ns;
  if (!(b > a) || !(c > b)) return 1.0;
  return static_cast<double>(c - b) / static_cast<double>(b - a);
}

bool odometry_usable(const SequenceInput& input) {
  if (!input.T_base_camera || !finite_pose(*input.T_base_camera)) return false;
  for (const Frame& f : input.frames) {
    if (!f.odometry || !finite_pose(f.odometry->T_odom_base)) return false;
  }
  return true;
}

PointCloud range_filtered(const PointCloud& cloud, double max_range) {
  PointCloud out;
  out.xyz.reserve(cloud.size());
  const float r2 = static_cast<float>(max_range * max_range);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.xyz[i].allFinite() && cloud.xyz[i].squaredNorm() <= r2) out.push_from(cloud, i);
  }
  return out;
}

struct IcpOutcome {
  bool converged = false;
  double fitness = 0.0;
  Eigen::Vector3d information = Eigen::Vector3d::Zero();  // icp_planar: last J^T J eigenvalues
  Eigen::Vector3d weakest = Eigen::Vector3d::Zero();      // its eigenvector for the smallest one
  int kept_directions = 0;  // icp_planar: directions left at the prior in the last iteration
  // icp_planar: the last iteration's pairs' normal equations J^T W J in (x, y, yaw about
  // `centroid`, the moved source's centroid in the map), for the pose graph
  Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  bool too_few_pairs = false;  // icp_planar: an iteration had fewer than 3 pairs (no overlap)
  Eigen::Isometry3d T_map_camera = Eigen::Isometry3d::Identity();
};

// Two stages from the prior: coarse with max_correspondence (pulls in odometry errors of tens of
// centimetres), then fine with fine_correspondence from the coarse result (only close, reliable
// pairs: point-to-point ICP slides slowly along a corridor while far pairs still pull). The
// fitness is the fine stage's mean squared residual over pairs within fine_correspondence.
template <class Icp, class Cloud>
IcpOutcome run_icp(Icp& icp, const Cloud& source, const Cloud& target,
                   const Eigen::Isometry3d& guess, const SequentialRegistrationParams& params) {
  icp.setInputSource(source);
  icp.setInputTarget(target);
  icp.setMaximumIterations(params.max_iterations);
  icp.setTransformationEpsilon(params.epsilon * params.epsilon);  // PCL compares squared
  icp.setEuclideanFitnessEpsilon(0.0);
  typename Cloud::element_type aligned;
  IcpOutcome out;
  Eigen::Matrix4f T = guess.matrix().cast<float>();
  bool converged = true;
  for (double distance : {params.max_correspondence, params.fine_correspondence}) {
    icp.setMaxCorrespondenceDistance(distance);
    icp.align(aligned, T);
    converged = converged && icp.hasConverged();
    T = icp.getFinalTransformation();
  }
  out.converged = converged;
  out.fitness = icp.getFitnessScore(params.fine_correspondence);
  out.T_map_camera.matrix() = T.cast<double>();
  return out;
}

// What one frame of the local map could see: its camera (at its estimate), image and depth
// range. A point of the frame being registered that none of these views could have seen has no
// counterpart in the target; paired with the target's edge it pulls the estimate towards the
// pose where both views cover the same ground (zero motion). In a corridor, whose geometry leaves
// the motion along it almost free, that pull alone slid ICP back by the whole 1 m step. Such
// points are left out of the pairs (overlap gating, as Turk and Levoy reject pairs on a mesh's
// boundary).
struct TargetView {
  Eigen::Isometry3d T_camera_map = Eigen::Isometry3d::Identity();
  Intrinsics k;
  int width = 0;
  int height = 0;
  double z_min = 0.0;  ///< nearest depth of the frame's registered points [m]
  double z_max = 0.0;  ///< farthest depth [m]
};

// Inside a view by at least `margin` (in depth, and sideways at the point's depth).
bool seen_by(const std::vector<TargetView>& views, const Eigen::Vector3d& p_map, double margin) {
  for (const TargetView& v : views) {
    const Eigen::Vector3d q = v.T_camera_map * p_map;
    if (!(q.z() >= v.z_min + margin && q.z() <= v.z_max - margin)) continue;
    const double u = v.k.fx * q.x() / q.z() + v.k.cx;
    const double w = v.k.fy * q.y() / q.z() + v.k.cy;
    const double mu = v.k.fx * margin / q.z();
    const double mv = v.k.fy * margin / q.z();
    if (u >= mu && u <= v.width - 1 - mu && w >= mv && w <= v.height - 1 - mv) return true;
  }
  return false;
}

// Point-to-plane ICP restricted to planar motion: x, y and yaw about the map's up axis (z). A
// robot driving on a flat floor moves only so; its odometry prior already carries the camera's
// height, roll and pitch, and the camera's 1.6 m above the base turn every roll or pitch error a
// free 6-DOF ICP makes into base position error (1 degree: 2.8 cm). Gauss-Newton on
// r = n.(R p + t - q) with the target's normals, rotation about the source centroid (better
// conditioned than the map origin), same two stages and fitness as run_icp(). Source points no
// target view could see are not paired (TargetView); `views` empty: no such gating.
// `weights`: one per source point (empty: all 1), multiplying its pairs' weights.
IcpOutcome planar_icp(const PointCloud& source_camera,
                      const pcl::PointCloud<pcl::PointNormal>::Ptr& target,
                      const std::vector<TargetView>& views, const Eigen::Isometry3d& guess,
                      const SequentialRegistrationParams& params,
                      const std::vector<double>& weights) {
  IcpOutcome out;
  out.T_map_camera = guess;
  if (!target || target->size() < 3 || source_camera.size() < 3) return out;
  pcl::KdTreeFLANN<pcl::PointNormal> tree;
  tree.setInputCloud(target);
  std::vector<int> k_index(1);
  std::vector<float> k_dist(1);
  Eigen::Isometry3d T = guess;
  auto nearest = [&](const Eigen::Vector3d& p, int* j, float* d2) {
    pcl::PointNormal q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    if (tree.nearestKSearch(q, 1, k_index, k_dist) != 1) return false;
    *j = k_index[0];
    *d2 = k_dist[0];
    return true;
  };
  const double margin = params.voxel_leaf;
  auto gated = [&](const Eigen::Vector3d& p) { return views.empty() || seen_by(views, p, margin); };
  bool converged = false;
  std::vector<Eigen::Vector3d> moved(source_camera.size());
  for (double distance : {params.max_correspondence, params.fine_correspondence}) {
    const float max_d2 = static_cast<float>(distance * distance);
    converged = false;
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    double damping = 1.0;
    for (int it = 0; it < params.max_iterations; ++it) {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < source_camera.size(); ++i) {
        moved[i] = T * source_camera.xyz[i].cast<double>();
        centroid += moved[i];
      }
      centroid /= static_cast<double>(moved.size());
      std::size_t pairs = 0;
      double weighted_sq = 0.0, weight_sum = 0.0;
      for (std::size_t i = 0; i < moved.size(); ++i) {
        const Eigen::Vector3d& p = moved[i];
        if (!gated(p)) continue;
        int j = -1;
        float d2 = 0.0f;
        if (!nearest(p, &j, &d2) || d2 > max_d2) continue;
        const pcl::PointNormal& q = (*target)[static_cast<std::size_t>(j)];
        const Eigen::Vector3d n(q.normal_x, q.normal_y, q.normal_z);
        if (!n.allFinite()) continue;
        const Eigen::Vector3d c = p - centroid;
        // d/d(tx, ty, yaw) of n.(R p + t - q) at zero motion; R about z through the centroid.
        const Eigen::Vector3d J(n.x(), n.y(), n.y() * c.x() - n.x() * c.y());
        const double r = n.dot(p - Eigen::Vector3d(q.x, q.y, q.z));
        // A pair's weight falls to zero at the correspondence distance (Tukey's biweight on the
        // pair's distance): with a hard cut a few pairs at the gate enter and leave on
        // alternate iterations and the estimate oscillates between two poses forever.
        const double u = 1.0 - static_cast<double>(d2) / static_cast<double>(max_d2);
        const double w = u * u * (weights.empty() ? 1.0 : weights[i]);
        A += w * (J * J.transpose());
        b -= w * (J * r);
        weighted_sq += w * r * r;
        weight_sum += w;
        ++pairs;
      }
      if (pairs < 3) {
        out.too_few_pairs = true;
        return out;
      }
      out.information = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A).eigenvalues();
      out.normal_matrix = A;
      out.centroid = centroid;
      // Solve; a direction the pairs hardly constrain (a straight corridor along its axis, with
      // no door or box facing the robot) is left where the odometry prior put it: the update is
      // projected out of eigen-directions of J^T J below min_constraint, about that many pairs
      // whose normal lies along the direction (solution remapping, Zhang, Kaess and Singh,
      // "On degeneracy of optimization-based state estimation problems", ICRA 2016).
      // With an odometry noise model (odometry_sigma_*), the prior enters as a measurement
      // instead: minimising sum w r^2 / s^2 + (x - x_prior)^T S^-1 (x - x_prior), with s^2 the
      // pairs' weighted mean squared residual and S the odometry step's covariance, gives
      // (A + s^2 S^-1) delta = b - s^2 S^-1 (x - x_prior): each direction is the information-
      // weighted mean of ICP and odometry (the textbook fusion; the hard projection below is its
      // limit of no information either way).
      const bool fuse =
          params.odometry_sigma_translation > 0.0 && params.odometry_sigma_rotation > 0.0;
      if (fuse) {
        const double s2 = weight_sum > 0.0 ? weighted_sq / weight_sum : 0.0;
        const Eigen::Vector3d prior_information(
            s2 / (params.odometry_sigma_translation * params.odometry_sigma_translation),
            s2 / (params.odometry_sigma_translation * params.odometry_sigma_translation),
            s2 / (params.odometry_sigma_rotation * params.odometry_sigma_rotation));
        // The current offset from the prior in this step's parameters (yaw about the centroid).
        const Eigen::Isometry3d D = T * guess.inverse();
        const double yaw = std::atan2(D.linear()(1, 0), D.linear()(0, 0));
        const Eigen::Vector3d d = D.translation() - centroid +
                                  Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * centroid;
        const Eigen::Vector3d offset(d.x(), d.y(), yaw);
        A += prior_information.asDiagonal();
        b -= prior_information.cwiseProduct(offset);
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
      Eigen::Vector3d delta = Eigen::Vector3d::Zero();
      out.weakest = eig.eigenvectors().col(0);
      out.kept_directions = 0;
      for (int k = 0; k < 3; ++k) {
        const double lambda = eig.eigenvalues()[k];
        if (!fuse && !(lambda > params.min_constraint)) {
          ++out.kept_directions;
          continue;
        }
        if (!(lambda > 0.0)) continue;
        const Eigen::Vector3d v = eig.eigenvectors().col(k);
        delta += v * (v.dot(b) / lambda);
      }
      // A step that turns back on the previous one halves the step size from then on: in the
      // weakly constrained direction the nearest neighbours change under the step, and the full
      // Gauss-Newton step overshoots, alternating with a growing amplitude (measured on the
      // corridor: +-5 mm steps along it for 100 iterations).
      if (it > 0 && delta.dot(previous) < 0.0) damping *= 0.5;
      previous = delta;
      delta *= damping;
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = Eigen::AngleAxisd(delta.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      step.translation() =
          centroid - step.linear() * centroid + Eigen::Vector3d(delta.x(), delta.y(), 0.0);
      T = step * T;
      if (std::hypot(delta.x(), delta.y()) < params.epsilon &&
          std::abs(delta.z()) < params.epsilon) {
        converged = true;
        break;
      }
    }
  }
  // Fitness as PCL's getFitnessScore: mean squared nearest distance of pairs within the fine
  // correspondence distance.
  double sum = 0.0;
  std::size_t count = 0;
  const float fine_d2 = static_cast<float>(params.fine_correspondence * params.fine_correspondence);
  for (std::size_t i = 0; i < source_camera.size(); ++i) {
    const Eigen::Vector3d p = T * source_camera.xyz[i].cast<double>();
    int j = -1;
    float d2 = 0.0f;
    if (gated(p) && nearest(p, &j, &d2) && d2 <= fine_d2) {
      sum += d2;
      ++count;
    }
  }
  out.converged = converged;
  out.fitness = count ? sum / static_cast<double>(count) : std::numeric_limits<double>::max();
  out.T_map_camera = T;
  return out;
}

/// Frame k's camera in each frame's camera: T_j_k[j] = T_camera_j_camera_k.
std::vector<Eigen::Isometry3d> cameras_from(std::size_t k,
                                            const std::vector<Eigen::Isometry3d>& T_map_camera) {
  std::vector<Eigen::Isometry3d> T_j_k(T_map_camera.size());
  for (std::size_t j = 0; j < T_map_camera.size(); ++j)
    T_j_k[j] = T_map_camera[j].inverse() * T_map_camera[k];
  return T_j_k;
}

/// The pixel (u, v) of point q of frame f's camera frame, rounded; false when q is not in front of
/// the camera (z <= 0.1 m). u, v may lie outside the image: the callers check their own window.
bool pixel_of(const Frame& f, const Eigen::Vector3d& q, int& u, int& v) {
  if (!(q.z() > 0.1)) return false;
  u = static_cast<int>(std::lround(f.intrinsics.fx * q.x() / q.z() + f.intrinsics.cx));
  v = static_cast<int>(std::lround(f.intrinsics.fy * q.y() / q.z() + f.intrinsics.cy));
  return true;
}

/// The depth noise margin at range z [m]: free_space_margin + free_space_margin_quadratic z^2.
double depth_margin(const SequentialRegistrationParams& params, double z) {
  return params.free_space_margin + params.free_space_margin_quadratic * z * z;
}

}  // namespace

std::vector<std::vector<std::size_t>> drop_seen_through(
    const std::vector<Frame>& frames, const std::vector<Eigen::Isometry3d>& T_map_camera,
    const std::vector<std::vector<std::size_t>>& map_indices,
    const SequentialRegistrationParams& params) {
  std::vector<std::vector<std::size_t>> kept;
  if (T_map_camera.size() != frames.size() || map_indices.size() != frames.size()) return kept;
  kept.resize(frames.size());
  const int r = std::max(0, params.free_space_window);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const Frame& fk = frames[k];
    const std::vector<Eigen::Isometry3d> T_j_k = cameras_from(k, T_map_camera);
    for (std::size_t i : map_indices[k]) {
      if (i >= fk.cloud_camera.size()) continue;
      const Eigen::Vector3d p = fk.cloud_camera.xyz[i].cast<double>();
      bool seen_past = false;
      for (std::size_t j = 0; j < frames.size() && !seen_past; ++j) {
        if (j == k) continue;
        const Frame& fj = frames[j];
        const Eigen::Vector3d q = T_j_k[j] * p;
        int u = 0, v = 0;
        if (!pixel_of(fj, q, u, v)) continue;
        if (u - r < 0 || v - r < 0 || u + r >= fj.width || v + r >= fj.height) continue;
        const double margin = depth_margin(params, q.z());
        const float behind = static_cast<float>(q.z() + margin);
        bool all_behind = true;
        std::size_t returns = 0;
        const bool no_return_is_past = q.z() < params.free_space_no_return_range;
        for (int dv = -r; dv <= r && all_behind; ++dv) {
          for (int du = -r; du <= r && all_behind; ++du) {
            const std::size_t n =
                static_cast<std::size_t>(v + dv) * static_cast<std::size_t>(fj.width) +
                static_cast<std::size_t>(u + du);
            const float z = fj.cloud_camera.xyz[n].z();
            // No return (NaN) is no evidence (a dropout as likely as open space), unless the
            // whole window has none within free_space_no_return_range.
            if (std::isfinite(z)) {
              ++returns;
              all_behind = z > behind;
            } else {
              all_behind = no_return_is_past;
            }
          }
        }
        seen_past = all_behind && (returns > 0 || no_return_is_past);
      }
      if (!seen_past) kept[k].push_back(i);
    }
  }
  return kept;
}

std::vector<std::vector<std::size_t>> confirmed_by_another_frame(
    const std::vector<Frame>& frames, const std::vector<Eigen::Isometry3d>& T_map_camera,
    const std::vector<std::vector<std::size_t>>& map_indices,
    const SequentialRegistrationParams& params) {
  std::vector<std::vector<std::size_t>> kept;
  if (T_map_camera.size() != frames.size() || map_indices.size() != frames.size()) return kept;
  kept.resize(frames.size());
  const int r = std::max(0, params.confirmation_window);
  // A frame's depth reach: a point farther than its farthest return it could not have seen.
  std::vector<float> reach(frames.size(), 0.0f);
  for (std::size_t j = 0; j < frames.size(); ++j) {
    for (const Eigen::Vector3f& p : frames[j].cloud_camera.xyz) {
      if (std::isfinite(p.z())) reach[j] = std::max(reach[j], p.z());
    }
  }
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const Frame& fk = frames[k];
    const std::vector<Eigen::Isometry3d> T_j_k = cameras_from(k, T_map_camera);
    for (std::size_t i : map_indices[k]) {
      if (i >= fk.cloud_camera.size()) continue;
      const Eigen::Vector3d p = fk.cloud_camera.xyz[i].cast<double>();
      bool viewable = false;
      bool confirmed = false;
      for (std::size_t j = 0; j < frames.size() && !confirmed; ++j) {
        if (j == k) continue;
        const Frame& fj = frames[j];
        const Eigen::Vector3d q = T_j_k[j] * p;
        int u = 0, v = 0;
        if (q.z() > reach[j] || !pixel_of(fj, q, u, v)) continue;
        if (u < 0 || v < 0 || u >= fj.width || v >= fj.height) continue;
        const double margin = depth_margin(params, q.z());
        bool returned = false;
        for (int dv = -r; dv <= r && !confirmed; ++dv) {
          for (int du = -r; du <= r && !confirmed; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= fj.width || vv >= fj.height) continue;
            const float z =
                fj.cloud_camera
                    .xyz[static_cast<std::size_t>(vv) * static_cast<std::size_t>(fj.width) +
                         static_cast<std::size_t>(uu)]
                    .z();
            returned = returned || std::isfinite(z);
            confirmed = std::isfinite(z) && std::abs(static_cast<double>(z) - q.z()) <= margin;
          }
        }
        // "returned": a frame with no return around the projection (range end, dropout) is no
        // judge; "viewable": a frame that could see the place is one, return or not.
        viewable = viewable || returned || params.map_confirmation != "returned";
      }
      if (confirmed || (!viewable && params.map_confirmation != "all")) kept[k].push_back(i);
    }
  }
  return kept;
}

namespace {

// Why an ICP result is refused for the pose it started from (the paper's fallback rule, III-A:
// "if the correction amount by localization using ICP is extremely large, the point cloud
// registration is judged as a failure"); empty when accepted. The correction is recorded.
std::string refusal(const IcpOutcome& icp, const Eigen::Isometry3d& start,
                    const SequentialRegistrationParams& params, double* translation,
                    double* rotation) {
  const Eigen::Isometry3d correction = start.inverse() * icp.T_map_camera;
  *translation = correction.translation().norm();
  *rotation = Eigen::AngleAxisd(correction.rotation()).angle();
  if (!icp.converged) return "ICP did not converge";
  if (!std::isfinite(icp.fitness) || icp.fitness > params.max_fitness)
    return "fitness above max_fitness";
  if (*translation > params.max_correction_translation)
    return "correction above max_correction_translation";
  if (*rotation > params.max_correction_rotation) return "correction above max_correction_rotation";
  return {};
}

// icp_planar with its retry: an implausibly large correction is the coarse stage's 0.3 m pairs
// drawing the estimate along the corridor (to a carried box or person moving with the robot, the
// zero-motion pose): retried once from the start with the fine pairs only before the fallback
// (corridor, 20 seeds: the one remaining slide of 100 frames then converges 2 cm from the truth,
// bench/BENCHMARKS.md).
IcpOutcome planar_registration(const PointCloud& source, const std::vector<double>& weights,
                               const PointCloud& target, const std::vector<TargetView>& views,
                               const Eigen::Isometry3d& start,
                               const SequentialRegistrationParams& params, bool* retried) {
  const auto target_normals = with_normals(to_pcl_xyz(target), 0, 3.0 * params.voxel_leaf);
  IcpOutcome icp = planar_icp(source, target_normals, views, start, params, weights);
  *retried = false;
  if ((start.inverse() * icp.T_map_camera).translation().norm() >
      params.max_correction_translation) {
    SequentialRegistrationParams fine = params;
    fine.max_correspondence = params.fine_correspondence;
    icp = planar_icp(source, target_normals, views, start, fine, weights);
    *retried = true;
  }
  return icp;
}

// The pose graph (params.skip_edges). Every frame's pose is corrected on the left by a planar
// motion delta = (x, y, yaw) about the vertical axis through r (frame 0's camera, for
// conditioning): p -> R(yaw) (p - r) + r + t. An edge from frame i to frame j measured that
// delta_j - delta_i = m (first order: corrections of centimetres and milliradians), with the
// information of its pairs' normal equations.
Eigen::Isometry3d planar_motion(const Eigen::Vector3d& delta, const Eigen::Vector2d& r) {
  const Eigen::Vector3d r3(r.x(), r.y(), 0.0);
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() = Eigen::AngleAxisd(delta.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  E.translation() = r3 - E.linear() * r3 + Eigen::Vector3d(delta.x(), delta.y(), 0.0);
  return E;
}

// The planar part of the map-frame motion D in planar_motion()'s parameters about r.
Eigen::Vector3d planar_parameters(const Eigen::Isometry3d& D, const Eigen::Vector2d& r) {
  const double yaw = std::atan2(D.linear()(1, 0), D.linear()(0, 0));
  const Eigen::Rotation2Dd R(yaw);
  const Eigen::Vector2d t = D.translation().head<2>() - (r - (R * r));
  return {t.x(), t.y(), yaw};
}

// Information in (x, y, yaw about c) as information in (x, y, yaw about r): a motion about c is
// the one about r with t_r = t_c + yaw (c - r) x z (first order), xi_r = M xi_c, and
// xi_c^T Omega_c xi_c = xi_r^T M^-T Omega_c M^-1 xi_r.
Eigen::Matrix3d information_about(const Eigen::Matrix3d& omega_c, const Eigen::Vector2d& c,
                                  const Eigen::Vector2d& r) {
  const Eigen::Vector2d d = c - r;
  Eigen::Matrix3d M_inv = Eigen::Matrix3d::Identity();
  M_inv(0, 2) = -d.y();
  M_inv(1, 2) = d.x();
  return M_inv.transpose() * omega_c * M_inv;
}

// A's eigen-directions with less than `floor` either raised to it (raise) or left out.
Eigen::Matrix3d floored(const Eigen::Matrix3d& A, double floor, bool raise) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  Eigen::Vector3d lambda = eig.eigenvalues();
  for (int k = 0; k < 3; ++k) {
    if (!(lambda[k] > floor)) lambda[k] = raise ? floor : 0.0;
  }
  return eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
}

struct GraphEdge {
  std::size_t from = 0;
  std::size_t to = 0;
  Eigen::Vector3d measurement = Eigen::Vector3d::Zero();  // delta_to - delta_from [m, m, rad]
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();  // about r [count]
};

// Least squares over delta_1 .. delta_{n-1} (frame 0 anchors the sequence: delta_0 = 0) of
// sum_edges (delta_to - delta_from - m)^T Omega (delta_to - delta_from - m): the normal
// equations of a linear problem, 3 (n - 1) unknowns, solved densely. Empty when singular.
std::vector<Eigen::Vector3d> solve_pose_graph(std::size_t n, const std::vector<GraphEdge>& edges) {
  if (n < 2) return {};
  const Eigen::Index dim = static_cast<Eigen::Index>(3 * (n - 1));
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(dim);
  auto at = [](std::size_t k) { return static_cast<Eigen::Index>(3 * (k - 1)); };
  for (const GraphEdge& e : edges) {
    const Eigen::Vector3d w = e.information * e.measurement;
    if (e.to > 0) {
      H.block<3, 3>(at(e.to), at(e.to)) += e.information;
      g.segment<3>(at(e.to)) += w;
    }
    if (e.from > 0) {
      H.block<3, 3>(at(e.from), at(e.from)) += e.information;
      g.segment<3>(at(e.from)) -= w;
    }
    if (e.to > 0 && e.from > 0) {
      H.block<3, 3>(at(e.to), at(e.from)) -= e.information;
      H.block<3, 3>(at(e.from), at(e.to)) -= e.information;
    }
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return {};
  const Eigen::VectorXd x = ldlt.solve(g);
  if (!x.allFinite()) return {};
  std::vector<Eigen::Vector3d> delta(n, Eigen::Vector3d::Zero());
  for (std::size_t k = 1; k < n; ++k) delta[k] = x.segment<3>(at(k));
  return delta;
}

// Registration points of one frame in the map frame at its estimate, with what the frame could
// see (TargetView): a frame's part of the target.
struct LocalMapFrame {
  PointCloud points_map;
  TargetView view;
};

// Skip edges and the pose graph (params.skip_edges, ours: the paper registers frame to frame
// only). Frame k's source is registered on its own to each frame j = k-2 .. k-1-skip_edges, from
// frame k's estimate to frame j's, with the same fallback rule (a refused edge is recorded and
// left out). Then every pose is solved again from all edges together:
//  - frame to frame (measurement 0: their estimates), with the pairs' normal equations; their
//    directions below min_constraint, which the remapping kept at the odometry prior, count as
//    min_constraint pairs (what the remapping takes the odometry to be worth); a refused
//    frame-to-frame edge is the odometry alone: min_constraint in every direction;
//  - each accepted skip edge with its pairs' normal equations less their directions below
//    min_constraint (there the edge kept its start, which is no measurement).
// A direction no edge constrains so keeps the frame-to-frame estimate; one a skip edge does
// (structure frame k and frame j both see, and the frames between them did not) moves. The skip
// edges are registered again from the solved poses until no pose moves by a millimetre (at most
// kGraphRounds): an edge started centimetres off stops short of its minimum (its step halves
// at every turn), and its pull then holds the frame there.
void refine_with_skip_edges(const std::vector<PointCloud>& sources,
                            const std::vector<std::vector<double>>& weights,
                            const std::vector<LocalMapFrame>& history,
                            const std::vector<std::optional<IcpOutcome>>& adjacent,
                            const SequentialRegistrationParams& params, SequenceResult* result) {
  const std::size_t n = result->frames.size();
  if (n < 3 || sources.size() != n || history.size() != n || adjacent.size() != n) return;
  const Eigen::Vector2d r = result->frames[0].T_map_camera.translation().head<2>();
  // The odometry's worth; kept positive so that the chain alone always determines every pose.
  const double odometry_worth = std::max(params.min_constraint, 1e-3);
  std::vector<GraphEdge> chain;
  for (std::size_t k = 1; k < n; ++k) {
    GraphEdge e;
    e.from = k - 1;
    e.to = k;
    if (adjacent[k]) {
      e.information = information_about(floored(adjacent[k]->normal_matrix, odometry_worth, true),
                                        adjacent[k]->centroid.head<2>(), r);
    } else {
      e.information = information_about(odometry_worth * Eigen::Matrix3d::Identity(),
                                        result->frames[k].T_map_camera.translation().head<2>(), r);
    }
    chain.push_back(e);
  }
  constexpr std::size_t kMinPoints = 20;
  constexpr int kGraphRounds = 5;
  const std::size_t last_step = static_cast<std::size_t>(params.skip_edges) + 1;
  // delta of every frame against its frame-to-frame estimate; the poses at the current deltas.
  std::vector<Eigen::Vector3d> delta(n, Eigen::Vector3d::Zero());
  std::vector<Eigen::Isometry3d> pose(n);
  for (std::size_t k = 0; k < n; ++k) pose[k] = result->frames[k].T_map_camera_sequential;
  for (int round = 0; round < kGraphRounds; ++round) {
    std::vector<GraphEdge> edges = chain;
    for (std::size_t k = 2; k < n; ++k) {
      const auto edge_start = Clock::now();
      SequenceFrameResult& fr = result->frames[k];
      fr.skip_edges.clear();
      for (std::size_t step = 2; step <= last_step && step <= k; ++step) {
        const std::size_t j = k - step;
        SkipEdgeResult se;
        se.from = j;
        if (sources[k].size() < kMinPoints || history[j].points_map.size() < kMinPoints) {
          se.fallback = true;
          se.note = "too few points to register (source " + std::to_string(sources[k].size()) +
                    ", target " + std::to_string(history[j].points_map.size()) + ")";
          fr.skip_edges.push_back(se);
          continue;
        }
        std::vector<TargetView> views;
        if (params.overlap_gating) {
          views.push_back(history[j].view);
          views.back().T_camera_map = pose[j].inverse();
        }
        const IcpOutcome icp =
            planar_registration(sources[k], weights[k], transformed(sources[j], pose[j]), views,
                                pose[k], params, &se.retried);
        se.registered = true;
        se.converged = icp.converged;
        se.fitness = icp.fitness;
        se.information = icp.information;
        se.information_along_weakest =
            fr.weakest_direction.dot(icp.normal_matrix * fr.weakest_direction);
        se.note =
            refusal(icp, pose[k], params, &se.correction_translation, &se.correction_rotation);
        // Frames three or more steps apart often share no view at all (a 4.5 m depth range,
        // 1 m steps): said so rather than "did not converge".
        if (icp.too_few_pairs) se.note = "fewer than 3 pairs (the views hardly overlap)";
        se.fallback = !se.note.empty();
        if (!se.fallback) {
          // Frame k where this edge puts it, given frame j at delta_j (first order).
          GraphEdge e;
          e.from = j;
          e.to = k;
          e.measurement =
              planar_parameters(icp.T_map_camera * fr.T_map_camera_sequential.inverse(), r) -
              delta[j];
          e.information = information_about(
              floored(icp.normal_matrix, params.min_constraint, false), icp.centroid.head<2>(), r);
          edges.push_back(e);
        }
        fr.skip_edges.push_back(se);
      }
      fr.seconds += seconds_since(edge_start);
    }
    const std::vector<Eigen::Vector3d> solved = solve_pose_graph(n, edges);
    if (solved.empty()) break;  // singular: the last solution (at first the estimates) stands
    double moved = 0.0;
    for (std::size_t k = 1; k < n; ++k) {
      const Eigen::Isometry3d next =
          planar_motion(solved[k], r) * result->frames[k].T_map_camera_sequential;
      moved = std::max(moved, (next.translation() - pose[k].translation()).norm());
      pose[k] = next;
      delta[k] = solved[k];
    }
    if (moved < 1e-3) break;
  }
  for (std::size_t k = 1; k < n; ++k) {
    SequenceFrameResult& fr = result->frames[k];
    fr.T_map_camera = pose[k];
    fr.graph_correction_translation =
        (fr.T_map_camera.translation() - fr.T_map_camera_sequential.translation()).norm();
  }
}

}  // namespace

std::vector<Eigen::Isometry3d> odometry_chain(const SequenceInput& input) {
  std::vector<Eigen::Isometry3d> chain;
  if (input.frames.empty()) return chain;
  for (const Frame& f : input.frames) {
    if (!finite_pose(f.T_map_camera)) return {};
  }
  const bool use_odometry = odometry_usable(input);
  chain.push_back(input.frames[0].T_map_camera);
  for (std::size_t k = 1; k < input.frames.size(); ++k) {
    chain.push_back(chain.back() * odometry_delta(input, k - 1, k, use_odometry));
  }
  return chain;
}

SequenceResult register_sequence(const SequenceInput& input, const SemanticClasses& classes,
                                 const DetectionPointsParams& points_params,
                                 const SemiDynamicParams& semi_params,
                                 const SequentialRegistrationParams& params) {
  const auto start = Clock::now();
  SequenceResult result;
  if (!parse_selection_mode(params.selection, &result.mode)) {
    result.failure = "unknown selection \"" + params.selection + "\"";
    return result;
  }
  if (params.method != "icp" && params.method != "icp_plane" && params.method != "icp_planar") {
    result.failure = "unknown method \"" + params.method + "\"";
    return result;
  }
  if (!(params.voxel_leaf > 0.0) || !(params.max_correspondence > 0.0) ||
      !(params.fine_correspondence > 0.0) || params.max_iterations < 1 ||
      params.local_map_frames < 1) {
    result.failure =
        "voxel_leaf, max_correspondence, fine_correspondence, max_iterations and local_map_frames "
        "must be positive";
    return result;
  }
  if (input.frames.empty()) {
    result.failure = "no frames";
    return result;
  }
  for (std::size_t k = 0; k < input.frames.size(); ++k) {
    if (!finite_pose(input.frames[k].T_map_camera)) {
      result.failure = "frame " + std::to_string(k) + ": T_map_camera is not finite";
      return result;
    }
  }
  if (params.map_confirmation != "off" && params.map_confirmation != "returned" &&
      params.map_confirmation != "viewable" && params.map_confirmation != "all") {
    result.failure = "unknown map_confirmation \"" + params.map_confirmation + "\"";
    return result;
  }
  if (semi_params.carried_rule != "lambda" && semi_params.carried_rule != "lambda_motion") {
    result.failure = "unknown carried_rule \"" + semi_params.carried_rule + "\"";
    return result;
  }
  const bool use_odometry = odometry_usable(input);
  const bool motion_model =
      params.motion_model_sigma_translation > 0.0 || params.motion_model_sigma_rotation > 0.0;

  // Every frame's selection first: the motion evidence compares adjacent frames' objects, in
  // the map frame under the odometry prior (only adjacent frames' relative odometry matters).
  std::vector<FrameSelection> selections;
  std::vector<double> selection_seconds;
  for (std::size_t k = 0; k < input.frames.size(); ++k) {
    const auto selection_start = Clock::now();
    selections.push_back(
        select_frame_points(input.frames[k], classes, points_params, semi_params, result.mode));
    if (!selections.back().ok) {
      result.failure = "frame " + std::to_string(k) + ": " + selections.back().failure;
      return result;
    }
    selection_seconds.push_back(seconds_since(selection_start));
  }
  if (result.mode == SelectionMode::semi_dynamic) {
    const std::vector<Eigen::Isometry3d> chain = odometry_chain(input);
    apply_motion_evidence(input.frames, chain, semi_params, &selections);
    // Under the odometry prior too: the selection precedes the registration it feeds (adjacent
    // frames' odometry errs by centimetres, less than predict_margin).
    predict_missed_detections(input.frames, chain, points_params, semi_params, &selections);
  }

  // Registration points of the previous frames, in the map frame, for the target, with what each
  // frame could see (TargetView).
  std::deque<LocalMapFrame> recent;
  // The pose graph's inputs (skip_edges): every frame's source, its weights and its local-map
  // entry; the accepted frame-to-frame ICP of each frame (its normal equations).
  const bool graph = params.skip_edges > 0 && params.method == "icp_planar";
  std::vector<PointCloud> sources;
  std::vector<std::vector<double>> weights;
  std::vector<LocalMapFrame> history;
  std::vector<std::optional<IcpOutcome>> adjacent(input.frames.size());
  for (std::size_t k = 0; k < input.frames.size(); ++k) {
    const auto frame_start = Clock::now();
    const Frame& frame = input.frames[k];
    SequenceFrameResult fr;
    const FrameSelection& sel = selections[k];
    fr.registration_points = sel.registration_indices.size();
    fr.map_points = sel.map_indices.size();
    fr.carried_objects = sel.carried_objects;
    fr.dynamic_points = sel.dynamic_points;
    fr.resting_by_motion = sel.resting_by_motion;
    fr.predicted_objects = sel.predicted_objects;
    fr.predicted_points = sel.predicted_indices.size();
    fr.predicted = sel.predicted_indices;

    // Registration points on a detected door or resting box (object_weight, icp_planar and the
    // semi-dynamic selection only: the baselines know no such thing) are voxelized apart so that
    // each source point has one weight.
    const bool weigh_objects = params.method == "icp_planar" &&
                               result.mode == SelectionMode::semi_dynamic &&
                               params.object_weight != 1.0;
    std::vector<std::size_t> plain_indices, object_indices;
    for (std::size_t i : sel.registration_indices) {
      const bool object =
          weigh_objects && i < sel.roles.size() &&
          (sel.roles[i] == PointRole::static_object || sel.roles[i] == PointRole::semi_dynamic);
      (object ? object_indices : plain_indices).push_back(i);
    }
    PointCloud source = voxel_downsample(
        range_filtered(select(frame.cloud_camera, plain_indices), params.max_range),
        params.voxel_leaf);
    std::vector<double> source_weights;
    if (weigh_objects) {
      const PointCloud objects = voxel_downsample(
          range_filtered(select(frame.cloud_camera, object_indices), params.max_range),
          params.voxel_leaf);
      source_weights.assign(source.size(), 1.0);
      source_weights.resize(source.size() + objects.size(), params.object_weight);
      append(source, objects);
      fr.object_points = objects.size();
    }
    fr.source_points = source.size();

    if (k == 0) {
      fr.T_map_camera_prior = frame.T_map_camera;
      fr.T_map_camera = frame.T_map_camera;
      fr.note = "first frame anchors the sequence";
    } else {
      Eigen::Isometry3d step = odometry_delta(input, k - 1, k, use_odometry);
      if (k >= 2 && motion_model) {
        const Eigen::Isometry3d previous =
            result.frames[k - 2].T_map_camera.inverse() * result.frames[k - 1].T_map_camera;
        const Eigen::Isometry3d fused =
            motion_model_step(step, previous, interval_ratio(input, k), params);
        fr.motion_model_shift = (fused.translation() - step.translation()).norm();
        step = fused;
      }
      fr.T_map_camera_prior = result.frames[k - 1].T_map_camera * step;
      fr.T_map_camera = fr.T_map_camera_prior;
      PointCloud target;
      std::vector<TargetView> views;
      for (const LocalMapFrame& m : recent) {
        append(target, m.points_map);
        if (params.overlap_gating) views.push_back(m.view);
      }
      target = voxel_downsample(target, params.voxel_leaf);
      fr.target_points = target.size();
      constexpr std::size_t kMinPoints = 20;
      if (source.size() < kMinPoints || target.size() < kMinPoints) {
        fr.fallback = true;
        fr.note = "too few points to register (source " + std::to_string(source.size()) +
                  ", target " + std::to_string(target.size()) + ")";
      } else {
        IcpOutcome icp;
        if (params.method == "icp") {
          pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> solver;
          icp = run_icp(solver, to_pcl_xyz(source), to_pcl_xyz(target), fr.T_map_camera_prior,
                        params);
        } else if (params.method == "icp_planar") {
          icp = planar_registration(source, source_weights, target, views, fr.T_map_camera_prior,
                                    params, &fr.retried);
        } else {
          pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> solver;
          // A corridor leaves the motion along it free: a degenerate step must not become NaN
          // (core/pcl_finite_point_to_plane.hpp).
          solver.setTransformationEstimation(
              std::make_shared<FinitePointToPlaneLLS<pcl::PointNormal>>());
          const double radius = 3.0 * params.voxel_leaf;
          icp = run_icp(solver, with_normals(to_pcl_xyz(source), 0, radius),
                        with_normals(to_pcl_xyz(target), 0, radius), fr.T_map_camera_prior, params);
        }
        fr.registered = true;
        fr.converged = icp.converged;
        fr.fitness = icp.fitness;
        fr.information = icp.information;
        fr.weakest_direction = icp.weakest;
        fr.kept_directions = icp.kept_directions;
        fr.note = refusal(icp, fr.T_map_camera_prior, params, &fr.correction_translation,
                          &fr.correction_rotation);
        if (fr.note.empty()) {
          fr.T_map_camera = icp.T_map_camera;
          adjacent[k] = icp;
        }
        fr.fallback = !fr.note.empty();
      }
      if (fr.fallback) ++result.fallbacks;
    }

    // This frame joins the local map (registration points) and the map (map points).
    LocalMapFrame lm;
    lm.points_map = transformed(source, fr.T_map_camera);
    lm.view.T_camera_map = fr.T_map_camera.inverse();
    lm.view.k = frame.intrinsics;
    lm.view.width = frame.width;
    lm.view.height = frame.height;
    if (!source.empty()) {
      lm.view.z_min = std::numeric_limits<double>::max();
      lm.view.z_max = 0.0;
      for (const Eigen::Vector3f& p : source.xyz) {
        lm.view.z_min = std::min(lm.view.z_min, static_cast<double>(p.z()));
        lm.view.z_max = std::max(lm.view.z_max, static_cast<double>(p.z()));
      }
    }
    if (graph) {
      history.push_back(lm);
      sources.push_back(source);
      weights.push_back(source_weights);
    }
    recent.push_back(std::move(lm));
    while (recent.size() > static_cast<std::size_t>(params.local_map_frames)) recent.pop_front();
    fr.T_map_camera_sequential = fr.T_map_camera;
    fr.seconds = seconds_since(frame_start) + selection_seconds[k];
    result.frames.push_back(std::move(fr));
  }
  if (graph) refine_with_skip_edges(sources, weights, history, adjacent, params, &result);

  // The map: every frame's map points at its estimate, less what other frames saw through.
  std::vector<std::vector<std::size_t>> map_indices;
  std::vector<Eigen::Isometry3d> estimates;
  for (std::size_t k = 0; k < input.frames.size(); ++k) {
    map_indices.push_back(selections[k].map_indices);
    estimates.push_back(result.frames[k].T_map_camera);
  }
  if (params.free_space_filter) {
    const auto filter_start = Clock::now();
    std::vector<std::vector<std::size_t>> kept =
        drop_seen_through(input.frames, estimates, map_indices, params);
    const double share = seconds_since(filter_start) / static_cast<double>(input.frames.size());
    for (std::size_t k = 0; k < input.frames.size(); ++k) {
      auto& dropped = result.frames[k].seen_through;
      std::set_difference(map_indices[k].begin(), map_indices[k].end(), kept[k].begin(),
                          kept[k].end(), std::back_inserter(dropped));
      result.frames[k].seen_through_points = dropped.size();
      result.frames[k].seconds += share;
    }
    map_indices = std::move(kept);
  }
  if (params.map_confirmation != "off") {
    std::vector<std::vector<std::size_t>> kept =
        confirmed_by_another_frame(input.frames, estimates, map_indices, params);
    for (std::size_t k = 0; k < input.frames.size(); ++k) {
      auto& dropped = result.frames[k].unconfirmed;
      std::set_difference(map_indices[k].begin(), map_indices[k].end(), kept[k].begin(),
                          kept[k].end(), std::back_inserter(dropped));
      result.frames[k].unconfirmed_points = dropped.size();
    }
    map_indices = std::move(kept);
  }
  PointCloud map_points;
  for (std::size_t k = 0; k < input.frames.size(); ++k) {
    append(map_points,
           transformed(finite_only(select(input.frames[k].cloud_camera, map_indices[k])),
                       estimates[k]));
  }
  result.map = voxel_downsample(map_points, params.map_voxel);
  result.map.sensor_origin = result.frames.front().T_map_camera.translation().cast<float>();
  result.ok = true;
  result.seconds = seconds_since(start);
  return result;
}

}  // namespace metaroom
