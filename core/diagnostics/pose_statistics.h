#pragma once
// Statistics of rigid transforms: a robust central value of many estimates of one transform, and
// the covariance of a transform composed of two estimated ones.
#include <Eigen/Core>
#include <vector>

#include "core/geometry/pose.h"

namespace vical {

// Element-wise median of transforms: of their rotation vectors relative to the first, and of their
// translations. Robust to a minority of wrong estimates (a frame whose PnP flipped).
Pose MedianPose(const std::vector<Pose>& poses);

// Covariance of T_a * T_b^-1 from the joint covariance C of (T_a, T_b) (12x12: rotation of a,
// translation of a, rotation of b, translation of b; rotations as left perturbations
// Exp(d) R, translations additive, as CovarianceResult's), to first order by central differences of
// the composition. The result is [rotation, translation] of T_a * T_b^-1 in the same convention.
Eigen::Matrix<double, 6, 6> ComposedCovariance(const Pose& T_a, const Pose& T_b, const Eigen::Matrix<double, 12, 12>& C);

}  // namespace vical
