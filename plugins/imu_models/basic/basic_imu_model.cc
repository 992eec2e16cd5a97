// The autodiff instantiations of the basic IMU model's functors live in this translation unit.
#include "plugins/imu_models/basic/basic_imu_model.h"

#include "core/estimator/functors/accelerometer_error.h"
#include "core/estimator/functors/gyroscope_error.h"
#include "core/estimator/functors/imu_mount_stage.h"
#include "core/estimator/imu_mount.h"
#include "core/estimator/spline_factor.h"
#include "core/util/error.h"

namespace vical {

void BasicImuModel::AddFactors(const ImuStream& imu, const CalibrationVariables& vars,
                               EstimatorGraph* graph) {
  const double sigma_g = imu.noise.gyro_sigma(), sigma_a = imu.noise.accel_sigma();
  VICAL_CHECK(sigma_g > 0 && sigma_a > 0);
  // The problem builder passes only samples inside the splines, so every factor can be built.
  if (vars.mounted()) {
    // A further IMU of the rig: the same model, on its mount's kinematics.
    for (const ImuSample& s : imu.samples) {
      VICAL_CHECK(AddMountedImuFactor(vars, s.t_ns, vars.gyro_bias, BasicImuSensorStage<true>::Create(s.gyro, sigma_g),
                                      false, {}, vars.imu_prefix + "gyroscope", sigma_g, graph));
      VICAL_CHECK(AddMountedImuFactor(vars, s.t_ns, vars.accel_bias, BasicImuSensorStage<false>::Create(s.accel, sigma_a),
                                      false, {}, vars.imu_prefix + "accelerometer", sigma_a, graph));
    }
    return;
  }
  for (const ImuSample& s : imu.samples) {
    SplineFactorSpec gyro;
    gyro.terms = {{&vars.pose->spline, s.t_ns, {0, 1}, false, {kPhiComponents, kPhiComponents}},
                  {vars.gyro_bias, s.t_ns, {0}, false, {}}};
    gyro.inner.reset(GyroscopeError::Create(s.gyro, sigma_g));
    VICAL_CHECK(AddSplineFactor(std::move(gyro), "gyroscope", 1, 3, sigma_g, graph));

    SplineFactorSpec accel;
    accel.terms = {{&vars.pose->spline, s.t_ns, {0, 2}, false, {kPhiComponents, kPositionComponents}},
                   {vars.accel_bias, s.t_ns, {0}, false, {}}};
    accel.static_blocks = {{vars.gravity_target, 3}};
    accel.inner.reset(AccelerometerError::Create(s.accel, sigma_a, vars.pose->R_ref));
    VICAL_CHECK(AddSplineFactor(std::move(accel), "accelerometer", 1, 3, sigma_a, graph));
  }
}

void BasicImuModel::Predict(const ImuKinematics& k, Eigen::Vector3d* gyro,
                            Eigen::Vector3d* accel) const {
  *gyro = k.omega_imu + k.gyro_bias;
  *accel = k.R_target_imu.transpose() * (k.a_target - k.g_target) + k.accel_bias;
}

}  // namespace vical
