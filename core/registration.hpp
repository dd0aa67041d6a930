#pragma once
// Stage 3 (paper IV-B): registration of a new observation to the meta-room. NDT (the paper's and
// the reference's choice), generalized ICP and point-to-plane ICP are behind
// RegistrationParams::method. Unlike the reference, convergence and plausibility are checked:
// a result that did not converge, fits badly or moves the guess implausibly far is reported as
// failed, with the reason.

#include "core/cloud.hpp"
#include "core/params.hpp"

#include <Eigen/Geometry>

#include <cstddef>
#include <string>
#include <vector>

namespace metaroom {

struct RegistrationResult {
  bool converged = false;  ///< the method converged AND the result is plausible
  double fitness = 0.0;    ///< mean squared distance of inlier correspondences [m^2]
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double seconds = 0.0;
  std::string failure;                  ///< why not converged (empty when converged)
  std::string method;                   ///< the method that ran
  bool method_converged = false;        ///< what the PCL method itself reported
  double correction_translation = 0.0;  ///< |t| of guess^-1 * result [m]
  double correction_rotation = 0.0;     ///< angle of guess^-1 * result [rad]
  double inlier_fraction = 0.0;  ///< source points with a target within max_correspondence [0,1]
  double initial_fitness = 0.0;  ///< `fitness` at the guess, before registration [m^2]
  double initial_inlier_fraction = 0.0;  ///< `inlier_fraction` at the guess [0,1]
  std::size_t source_points = 0;         ///< after downsampling [count]
  std::size_t target_points = 0;         ///< after downsampling [count]
  int retries = 0;  ///< runs from shifted guesses (RegistrationParams::retry_fitness) [count]
  bool retry_used = false;   ///< the result is a re-try's (it fit better than the first run)
  bool coarse_used = false;  ///< that re-try was the coarse-to-fine NDT run (ndt_coarse_resolution)
  bool refined = false;      ///< the point-to-plane polish was kept (refine_correspondence)
  double refine_translation = 0.0;  ///< how far the polish moved the method's result [m]
};

/// Finds T_target_source such that T_target_source * source lies on target, starting from the
/// guess. Bad input (empty, too few points, non-finite guess, unknown method) is reported in
/// `failure`, never thrown.
RegistrationResult register_clouds(const PointCloud& source, const PointCloud& target,
                                   const Eigen::Isometry3d& T_target_source_guess,
                                   const RegistrationParams& params);

/// Point-to-plane ICP from `T_target_source_start` with pairs within params.refine_correspondence,
/// on `source` and `target` as given (downsample them first): the shell polish of update_metaroom
/// (RegistrationParams::shell_refine_distance). `target_normals[i]` is target.xyz[i]'s unit
/// normal (the shell's: its plane's); empty: PCA normals of the 15 nearest target points.
/// `converged`: ICP converged and moved the start less than refine_correspondence; then
/// T_target_source is its result and refine_translation how far it moved the start. Otherwise
/// T_target_source is the start and `failure` says why.
RegistrationResult refine_point_to_plane(const PointCloud& source, const PointCloud& target,
                                         const std::vector<Eigen::Vector3f>& target_normals,
                                         const Eigen::Isometry3d& T_target_source_start,
                                         const RegistrationParams& params);

}  // namespace metaroom
