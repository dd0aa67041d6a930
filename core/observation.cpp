#include "core/observation.hpp"

namespace metaroom {

ObservationResult build_observation(const Sweep& /*sweep*/, const ObservationParams& /*params*/) {
  ObservationResult r;
  r.failure = "not implemented yet";
  return r;
}

ObservationResult observation_from_cloud(const PointCloud& /*cloud_map*/, std::int64_t /*stamp_ns*/,
                                         const ObservationParams& /*params*/) {
  ObservationResult r;
  r.failure = "not implemented yet";
  return r;
}

PointCloud remove_statistical_outliers(const PointCloud& cloud, int /*mean_k*/, double /*stddev*/,
                                       std::size_t* removed) {
  if (removed) *removed = 0;
  return cloud;
}

}  // namespace metaroom
