#pragma once
// Point-to-plane ICP that never steps to a non-finite transform. PCL's linear least-squares
// point-to-plane estimate solves a 6x6 system that is singular when the geometry leaves a motion
// unconstrained (a frame that sees one wall and the floor slides along the wall). The solve then
// yields NaN, ICP transforms the source with it, and the next KdTreeFLANN::nearestKSearch asserts
// on the NaN query (Debian's PCL keeps asserts: the process aborts). A non-finite step is replaced
// by no step, so ICP stops where it was and the caller's plausibility checks decide.
// PCL header: include from .cpp files only (core/pcl_adapters.hpp rule).

#include <pcl/point_types.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>

namespace metaroom {

template <typename PointT>
class FinitePointToPlaneLLS
    : public pcl::registration::TransformationEstimationPointToPlaneLLS<PointT, PointT> {
  using Base = pcl::registration::TransformationEstimationPointToPlaneLLS<PointT, PointT>;

 public:
  using Matrix4 = typename Base::Matrix4;
  using Base::estimateRigidTransformation;

  /// The overload ICP calls (with correspondences).
  void estimateRigidTransformation(const pcl::PointCloud<PointT>& source,
                                   const pcl::PointCloud<PointT>& target,
                                   const pcl::Correspondences& correspondences,
                                   Matrix4& T) const override {
    Base::estimateRigidTransformation(source, target, correspondences, T);
    if (!T.allFinite()) T.setIdentity();
  }
};

}  // namespace metaroom
