// The autodiff instantiations of the basic IMU model's functors live in this translation unit.
#include "plugins/imu_models/basic/basic_imu_model.h"

#include "core/estimator/functors/accelerometer_error.h"
#include "core/estimator/functors/gyroscope_error.h"
#include "core/estimator/spline_factor.h"
#include "core/util/error.h"

namespace vical {

void BasicImuModel::AddFactors(const ImuStream& imu, const CalibrationVariables& vars,
                               EstimatorGraph* graph) {
  const double sigma_g = imu.noise.gyro_sigma(), sigma_a = imu.noise.accel_sigma();
  VICAL_CHECK(sigma_g > 0 && sigma_a > 0);
  for (const ImuSample& s : imu.samples) {
    {
      SplineFactorSpec spec;
      spec.terms = {{&vars.pose->rotation, s.t_ns, {0, 1}, false},
                    {vars.gyro_bias, s.t_ns, {0}, false}};
      spec.inner.reset(GyroscopeError::Create(s.gyro, sigma_g));
      auto f = SplineFactor::Create(std::move(spec));
      if (!f) continue;  // outside the splines: the problem builder passes only samples inside
      Factor factor;
      factor.kind = "gyroscope";
      factor.measurement_dim = 3;
      factor.sigma = sigma_g;
      factor.blocks = f->blocks();
      factor.cost = std::move(f);
      graph->AddFactor(std::move(factor));
    }
    {
      SplineFactorSpec spec;
      spec.terms = {{&vars.pose->rotation, s.t_ns, {0}, false},
                    {&vars.pose->translation, s.t_ns, {2}, false},
                    {vars.accel_bias, s.t_ns, {0}, false}};
      spec.static_blocks = {{vars.gravity_target, 3}};
      spec.inner.reset(AccelerometerError::Create(s.accel, sigma_a, vars.pose->R_ref));
      auto f = SplineFactor::Create(std::move(spec));
      if (!f) continue;
      Factor factor;
      factor.kind = "accelerometer";
      factor.measurement_dim = 3;
      factor.sigma = sigma_a;
      factor.blocks = f->blocks();
      factor.cost = std::move(f);
      graph->AddFactor(std::move(factor));
    }
  }
}

void BasicImuModel::Predict(const ImuKinematics& k, Eigen::Vector3d* gyro,
                            Eigen::Vector3d* accel) const {
  *gyro = k.omega_imu + k.gyro_bias;
  *accel = k.R_target_imu.transpose() * (k.a_target - k.g_target) + k.accel_bias;
}

}  // namespace vical
