// GCC 12 at -O3 reports false positives inside PCL's and Eigen's registration templates
// (maybe-uninitialized in JacobiSVD, array-bounds in Eigen's SSE loads, located in system
// headers that Eigen includes first): silenced for this file only, before any include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"

#include "core/registration.hpp"

#include "core/pcl_adapters.hpp"
#include "core/pcl_finite_point_to_plane.hpp"
#include "core/pcl_normals.hpp"
#include "core/voxel_grid.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/ndt.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

namespace metaroom {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

constexpr std::size_t kMinPoints = 20;  // fewer points cannot constrain 6 degrees of freedom

struct MethodOutcome {
  Eigen::Matrix4f T = Eigen::Matrix4f::Identity();
  bool converged = false;
  int iterations = 0;
  std::string failure;
};

MethodOutcome run_ndt(const pcl::PointCloud<pcl::PointXYZ>::Ptr& source,
                      const pcl::PointCloud<pcl::PointXYZ>::Ptr& target,
                      const Eigen::Matrix4f& guess, const RegistrationParams& p) {
  MethodOutcome out;
  pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
  // PCL 1.13 compares the epsilon with the SQUARED translation of the last step (older PCL, the
  // reference's, with the step length): square it so that `epsilon` keeps the reference's meaning.
  ndt.setTransformationEpsilon(p.epsilon * p.epsilon);
  ndt.setStepSize(p.ndt_step);
  ndt.setResolution(static_cast<float>(p.ndt_resolution));
  ndt.setMaximumIterations(p.max_iterations);
  ndt.setInputSource(source);
  ndt.setInputTarget(target);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  ndt.align(aligned, guess);
  out.T = ndt.getFinalTransformation();
  out.iterations = ndt.getFinalNumIteration();
  // PCL sets converged also when it ran out of iterations: that is not convergence.
  out.converged = ndt.hasConverged() && out.iterations < p.max_iterations;
  if (!ndt.hasConverged()) {
    out.failure = "NDT did not converge";
  } else if (out.iterations >= p.max_iterations) {
    out.failure = "NDT reached the iteration limit";
  }
  return out;
}

MethodOutcome run_gicp(const pcl::PointCloud<pcl::PointXYZ>::Ptr& source,
                       const pcl::PointCloud<pcl::PointXYZ>::Ptr& target,
                       const Eigen::Matrix4f& guess, const RegistrationParams& p) {
  MethodOutcome out;
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setMaxCorrespondenceDistance(p.max_correspondence);
  gicp.setMaximumIterations(p.max_iterations);
  gicp.setTransformationEpsilon(p.icp_epsilon);  // GICP: linear in metres
  gicp.setInputSource(source);
  gicp.setInputTarget(target);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  gicp.align(aligned, guess);
  out.T = gicp.getFinalTransformation();
  out.iterations = gicp.nr_iterations_;
  out.converged = gicp.hasConverged() && out.iterations < p.max_iterations;
  if (!gicp.hasConverged()) {
    out.failure = "GICP did not converge";
  } else if (out.iterations >= p.max_iterations) {
    out.failure = "GICP reached the iteration limit";
  }
  return out;
}

constexpr int kNormalNeighbours = 15;  // PCA normals from the 15 nearest points

/// Point-to-plane ICP on clouds that carry their normals (the target's are the planes; the
/// source's are not read: the objective is not the symmetric one).
MethodOutcome run_icp_with_normals(const pcl::PointCloud<pcl::PointNormal>::Ptr& src,
                                   const pcl::PointCloud<pcl::PointNormal>::Ptr& tgt,
                                   const Eigen::Matrix4f& guess, const RegistrationParams& p) {
  MethodOutcome out;
  if (src->size() < kMinPoints || tgt->size() < kMinPoints) {
    out.failure = "too few points with normals";
    return out;
  }
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  // A degenerate step (geometry leaving a motion free) is no step: pcl_finite_point_to_plane.hpp.
  icp.setTransformationEstimation(std::make_shared<FinitePointToPlaneLLS<pcl::PointNormal>>());
  icp.setMaxCorrespondenceDistance(p.max_correspondence);
  icp.setMaximumIterations(p.max_iterations);
  // DefaultConvergenceCriteria compares the epsilon with the squared translation of a step.
  icp.setTransformationEpsilon(p.icp_epsilon * p.icp_epsilon);
  icp.setInputSource(src);
  icp.setInputTarget(tgt);
  pcl::PointCloud<pcl::PointNormal> aligned;
  icp.align(aligned, guess);
  out.T = icp.getFinalTransformation();
  out.iterations = icp.nr_iterations_;
  out.converged = icp.hasConverged() && out.iterations < p.max_iterations;
  if (!icp.hasConverged()) {
    out.failure = "point-to-plane ICP did not converge";
  } else if (out.iterations >= p.max_iterations) {
    out.failure = "point-to-plane ICP reached the iteration limit";
  }
  return out;
}

MethodOutcome run_icp_plane(const pcl::PointCloud<pcl::PointXYZ>::Ptr& source,
                            const pcl::PointCloud<pcl::PointXYZ>::Ptr& target,
                            const Eigen::Matrix4f& guess, const RegistrationParams& p) {
  return run_icp_with_normals(with_normals(source, kNormalNeighbours),
                              with_normals(target, kNormalNeighbours), guess, p);
}

/// `cloud` as PCL points with the given unit normals (zero when `normals` is empty). Points or
/// normals that are not finite are left out, as with_normals does: PCL's kd-tree asserts on them.
pcl::PointCloud<pcl::PointNormal>::Ptr as_point_normals(
    const PointCloud& cloud, const std::vector<Eigen::Vector3f>& normals) {
  auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  out->reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f n = normals.empty() ? Eigen::Vector3f::Zero() : normals[i];
    if (!cloud.xyz[i].allFinite() || !n.allFinite()) continue;
    pcl::PointNormal q;
    q.getVector3fMap() = cloud.xyz[i];
    q.getNormalVector3fMap() = n;
    q.curvature = 0.f;
    out->push_back(q);
  }
  return out;
}

/// The polish after the method (RegistrationParams::refine_correspondence): point-to-plane ICP
/// from the method's result with pairs only within refine_correspondence, so that it moves the
/// result within the basin it is in. NDT scores a point against the Gaussians of 0.5 m cells,
/// whose covariance blurs a plane's position, and its step rule can stop a few mm to cm short of
/// the minimum with a fit no gate tells from a good one (BENCHMARKS.md issue 4, sessions 10
/// (thick) and 12 (cons)); point-to-plane residuals pull each plane of the observation onto its
/// own plane of the meta-room (Chen and Medioni 1992), which is what the 1 cm difference needs.
MethodOutcome refine_point_to_plane(const pcl::PointCloud<pcl::PointNormal>::Ptr& source,
                                    const pcl::PointCloud<pcl::PointNormal>::Ptr& target,
                                    const Eigen::Isometry3d& start, const RegistrationParams& p) {
  RegistrationParams fine = p;
  fine.max_correspondence = p.refine_correspondence;
  return run_icp_with_normals(source, target, start.matrix().cast<float>(), fine);
}

double rotation_angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

bool finite_isometry(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

/// A method's transform as a proper isometry (the float round trip leaves the rotation
/// slightly non-orthogonal: re-orthonormalise).
Eigen::Isometry3d isometry(const Eigen::Matrix4f& M) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M.cast<double>();
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  return T;
}

}  // namespace

RegistrationResult refine_point_to_plane(const PointCloud& source, const PointCloud& target,
                                         const std::vector<Eigen::Vector3f>& target_normals,
                                         const Eigen::Isometry3d& T_target_source_start,
                                         const RegistrationParams& params) {
  const auto t0 = Clock::now();
  RegistrationResult r;
  r.method = "icp_plane";
  r.T_target_source = T_target_source_start;
  auto fail = [&](std::string why) {
    r.failure = std::move(why);
    r.seconds = seconds_since(t0);
    return r;
  };
  if (!finite_isometry(T_target_source_start)) return fail("the start is not finite");
  if (!(params.refine_correspondence > 0.0)) return fail("refine_correspondence must be positive");
  if (!source.consistent() || !target.consistent()) return fail("inconsistent cloud channels");
  if (!target_normals.empty() && target_normals.size() != target.size())
    return fail("the target's normals do not match its points");
  r.source_points = source.size();
  r.target_points = target.size();
  if (source.size() < kMinPoints || target.size() < kMinPoints)
    return fail("too few points to refine (" + std::to_string(source.size()) + " / " +
                std::to_string(target.size()) + ")");
  const MethodOutcome m = refine_point_to_plane(
      as_point_normals(source, {}),
      target_normals.empty() ? with_normals(to_pcl_xyz(target), kNormalNeighbours)
                             : as_point_normals(target, target_normals),
      T_target_source_start, params);
  r.iterations = m.iterations;
  r.method_converged = m.converged;
  if (!m.converged || !m.T.allFinite())
    return fail(m.failure.empty() ? "point-to-plane ICP failed" : m.failure);
  const Eigen::Isometry3d T = isometry(m.T);
  const Eigen::Isometry3d correction = T_target_source_start.inverse() * T;
  r.refine_translation = correction.translation().norm();
  if (!(r.refine_translation < params.refine_correspondence))
    return fail("the refinement moved " + std::to_string(r.refine_translation) +
                " m, not less than refine_correspondence");
  r.T_target_source = T;
  r.correction_translation = r.refine_translation;
  r.correction_rotation = rotation_angle(correction.linear());
  r.converged = true;
  r.refined = true;
  r.seconds = seconds_since(t0);
  return r;
}

RegistrationResult register_clouds(const PointCloud& source, const PointCloud& target,
                                   const Eigen::Isometry3d& T_target_source_guess,
                                   const RegistrationParams& params) {
  const auto t0 = Clock::now();
  RegistrationResult r;
  r.method = params.method;
  r.T_target_source = T_target_source_guess;
  auto fail = [&](std::string why) {
    r.converged = false;
    r.failure = std::move(why);
    r.seconds = seconds_since(t0);
    return r;
  };
  if (params.method != "ndt" && params.method != "gicp" && params.method != "icp_plane") {
    return fail("unknown registration method '" + params.method + "' (ndt, gicp, icp_plane)");
  }
  if (!finite_isometry(T_target_source_guess)) return fail("the initial guess is not finite");
  if (!(params.source_voxel > 0.0) || !(params.target_voxel > 0.0) ||
      !(params.max_correspondence > 0.0) || params.max_iterations <= 0) {
    return fail("registration parameters must be positive");
  }
  if (!source.consistent() || !target.consistent()) return fail("inconsistent cloud channels");

  const PointCloud src_ds = voxel_downsample(source, params.source_voxel);
  const PointCloud tgt_ds = voxel_downsample(target, params.target_voxel);
  r.source_points = src_ds.size();
  r.target_points = tgt_ds.size();
  if (src_ds.size() < kMinPoints) {
    return fail("the source has too few points (" + std::to_string(src_ds.size()) + ")");
  }
  if (tgt_ds.size() < kMinPoints) {
    return fail("the target has too few points (" + std::to_string(tgt_ds.size()) + ")");
  }

  auto src = to_pcl_xyz(src_ds);
  auto tgt = to_pcl_xyz(tgt_ds);
  auto run = [&](const Eigen::Isometry3d& start) {
    const Eigen::Matrix4f guess = start.matrix().cast<float>();
    if (params.method == "ndt") return run_ndt(src, tgt, guess, params);
    if (params.method == "gicp") return run_gicp(src, tgt, guess, params);
    return run_icp_plane(src, tgt, guess, params);
  };
  // Our own fitness, the same for every method: nearest target point of each transformed source
  // point; inliers are within max_correspondence. `score` counts an outlier at max_correspondence^2
  // (a truncated mean over all points), so that fewer inliers cannot look like a better fit.
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(tgt);
  const double max_d2 = params.max_correspondence * params.max_correspondence;
  auto evaluate = [&](const Eigen::Isometry3d& T_eval, double* fitness, double* fraction) {
    const Eigen::Isometry3f Tf = T_eval.cast<float>();
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    double sum = 0.0;
    std::size_t inliers = 0;
    for (const auto& p : src_ds.xyz) {
      const Eigen::Vector3f q3 = Tf * p;
      const pcl::PointXYZ qp(q3.x(), q3.y(), q3.z());
      if (tree.nearestKSearch(qp, 1, idx, d2) == 1 && d2[0] <= max_d2) {
        sum += d2[0];
        ++inliers;
      }
    }
    const double n = static_cast<double>(src_ds.size());
    *fraction = static_cast<double>(inliers) / n;
    *fitness = inliers > 0 ? sum / static_cast<double>(inliers) : max_d2;
    return (sum + static_cast<double>(src_ds.size() - inliers) * max_d2) / n;
  };
  evaluate(T_target_source_guess, &r.initial_fitness, &r.initial_inlier_fraction);

  MethodOutcome m = run(T_target_source_guess);
  r.iterations = m.iterations;
  r.method_converged = m.converged;
  if (!m.T.allFinite()) return fail(params.method + " produced a non-finite transform");
  Eigen::Isometry3d T = isometry(m.T);
  double score = evaluate(T, &r.fitness, &r.inlier_fraction);
  if (!m.converged) score = std::numeric_limits<double>::infinity();  // any converged re-try wins

  // Re-tries from shifted guesses when the fit is poor: a converged method can still stop in a
  // local minimum (NDT, 9 cm short along one axis on office-week; BENCHMARKS.md issue 4,
  // session 5). The localisation error is planar, so the guess is shifted along +-x and +-y of
  // the target frame; the converged result with the lowest truncated score is kept.
  auto keep_if_better = [&](const MethodOutcome& retry) {
    if (!retry.converged || !retry.T.allFinite()) return false;
    const Eigen::Isometry3d T_retry = isometry(retry.T);
    double fitness = 0.0, fraction = 0.0;
    const double s_retry = evaluate(T_retry, &fitness, &fraction);
    if (!(s_retry < score)) return false;
    score = s_retry;
    m = retry;
    T = T_retry;
    r.fitness = fitness;
    r.inlier_fraction = fraction;
    r.iterations = retry.iterations;
    r.method_converged = true;
    r.retry_used = true;
    return true;
  };
  if (params.retry_fitness > 0.0 && params.retry_offset > 0.0 && r.fitness > params.retry_fitness) {
    const double o = params.retry_offset;
    for (const Eigen::Vector3d& shift : {Eigen::Vector3d(o, 0, 0), Eigen::Vector3d(-o, 0, 0),
                                         Eigen::Vector3d(0, o, 0), Eigen::Vector3d(0, -o, 0)}) {
      const MethodOutcome retry = run(Eigen::Translation3d(shift) * T_target_source_guess);
      ++r.retries;
      keep_if_better(retry);
    }
  }
  // Still a poor fit: NDT coarse to fine (Magnusson 2009, ch. 6). PCL's NDT scores a point only
  // against the cells within one resolution of it, so from a guess off by more than about
  // ndt_resolution it stops in a local minimum that no 10 cm shift leaves (room_scan2: the
  // tutorial's guess is 0.68 m off; NDT at 0.5 m moved it 8 cm; BENCHMARKS.md issue 4, session 6
  // (real)). Coarse cells from the guess, then the configured ones from there.
  if (params.retry_fitness > 0.0 && r.fitness > params.retry_fitness && params.method == "ndt" &&
      params.ndt_coarse_resolution > params.ndt_resolution) {
    RegistrationParams coarse = params;
    coarse.ndt_resolution = params.ndt_coarse_resolution;
    const MethodOutcome c = run_ndt(src, tgt, T_target_source_guess.matrix().cast<float>(), coarse);
    if (c.T.allFinite()) r.coarse_used = keep_if_better(run_ndt(src, tgt, c.T, params));
  }
  // The polish is kept whenever it converged within its own pair distance of the result: our
  // point-to-point score against 5 cm voxel centroids cannot rank two poses a few mm apart (its
  // floor, v^2 / 6 = 4.2 cm^2, is the sampling), and the plausibility checks below still apply.
  if (params.refine_correspondence > 0.0 && m.converged) {
    const MethodOutcome polish = refine_point_to_plane(
        with_normals(src, kNormalNeighbours), with_normals(tgt, kNormalNeighbours), T, params);
    if (polish.converged && polish.T.allFinite()) {
      const Eigen::Isometry3d T_polish = isometry(polish.T);
      r.refine_translation = (T.inverse() * T_polish).translation().norm();
      if (r.refine_translation < params.refine_correspondence &&
          r.refine_translation >= params.refine_min_correction) {
        T = T_polish;
        evaluate(T, &r.fitness, &r.inlier_fraction);
        r.iterations += polish.iterations;
        r.refined = true;
      }
    }
  }
  r.T_target_source = T;

  const Eigen::Isometry3d correction = T_target_source_guess.inverse() * T;
  r.correction_translation = correction.translation().norm();
  r.correction_rotation = rotation_angle(correction.linear());

  if (!m.converged) return fail(m.failure);
  if (r.correction_translation > params.max_translation) {
    return fail("implausible correction: translation " + std::to_string(r.correction_translation) +
                " m > " + std::to_string(params.max_translation) + " m");
  }
  if (r.correction_rotation > params.max_rotation) {
    return fail("implausible correction: rotation " + std::to_string(r.correction_rotation) +
                " rad > " + std::to_string(params.max_rotation) + " rad");
  }
  if (r.inlier_fraction < params.min_inlier_fraction) {
    return fail("too few inliers: " + std::to_string(r.inlier_fraction) + " < " +
                std::to_string(params.min_inlier_fraction));
  }
  if (r.fitness > params.max_fitness) {
    return fail("poor fitness: " + std::to_string(r.fitness) + " m^2 > " +
                std::to_string(params.max_fitness) + " m^2");
  }
  r.converged = true;
  r.failure.clear();
  r.seconds = seconds_since(t0);
  return r;
}

}  // namespace metaroom
