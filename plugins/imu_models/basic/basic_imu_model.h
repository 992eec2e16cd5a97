#pragma once
// IMU model "basic" (2013 paper, eqs. 9a-9b): perfectly calibrated, co-located axes, with spline
// biases. gyro = omega_imu + b_g,  accel = R_target_imu^T (a_target - g_target) + b_a.
#include "core/estimator/models.h"

namespace vical {

class BasicImuModel final : public ImuModel {
 public:
  std::string name() const override { return "basic"; }
  std::vector<std::string> effects() const override { return {}; }
  void AddFactors(const ImuStream& imu, const CalibrationVariables& vars,
                  EstimatorGraph* graph) override;
  void Predict(const ImuKinematics& k, Eigen::Vector3d* gyro, Eigen::Vector3d* accel) const override;
};

}  // namespace vical
