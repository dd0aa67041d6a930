#include "core/registration.hpp"

namespace metaroom {

RegistrationResult register_clouds(const PointCloud& /*source*/, const PointCloud& /*target*/,
                                   const Eigen::Isometry3d& T_target_source_guess,
                                   const RegistrationParams& params) {
  RegistrationResult r;
  r.method = params.method;
  r.T_target_source = T_target_source_guess;
  r.failure = "not implemented yet";
  return r;
}

}  // namespace metaroom
