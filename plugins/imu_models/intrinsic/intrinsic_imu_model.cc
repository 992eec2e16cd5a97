// The autodiff instantiations of the intrinsic IMU functors live in this translation unit.
#include "plugins/imu_models/intrinsic/intrinsic_imu_model.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "core/estimator/functors/intrinsic_imu_errors.h"
#include "core/estimator/imu_mount.h"
#include "core/estimator/spline_factor.h"
#include "core/util/error.h"

namespace vical {

std::vector<EffectInfo> IntrinsicImuModel::DescribeEffects() const {
  std::vector<EffectInfo> e = {
      {"accel-scale-misalignment", "accelerometer scales and misalignments (lower-triangular M_a, 6)",
       "M_a = I", "accelerometer residual proportional to the specific force"},
      {"gyro-scale-misalignment", "gyroscope scales and misalignments (lower-triangular M_g, 6)", "M_g = I",
       "gyroscope residual proportional to the angular rate"},
      {"gyro-accel-rotation", "rotation C_gyro_i of the gyroscope frame from the accelerometer frame (3)",
       "C_gyro_i = I", "gyroscope residual proportional to the angular rate, across axes (a small rotation)"},
      {"g-sensitivity", "g-sensitivity of the gyroscopes (full 3x3 A)", "A = 0",
       "gyroscope residual proportional to the specific force"},
  };
  if (size_effect_)
    e.push_back({"accel-axis-displacement", "lever arms r_y, r_z of the y and z accelerometer axes (6)",
                 "r_y = r_z = 0",
                 "accelerometer y and z residuals proportional to the angular acceleration and the centripetal "
                 "terms w x (w x r)"});
  return e;
}

std::vector<std::string> IntrinsicImuModel::effects() const {
  std::vector<std::string> names;
  for (const EffectInfo& e : DescribeEffects()) names.push_back(e.name);
  return names;
}

bool IntrinsicImuModel::Estimated(const std::string& effect) const {
  return std::find(estimated_.begin(), estimated_.end(), effect) != estimated_.end();
}

std::string IntrinsicImuModel::KalibrModelName() const {
  return size_effect_ ? "scale-misalignment-size-effect" : "scale-misalignment";
}

void IntrinsicImuModel::AddFactors(const ImuStream& imu, const CalibrationVariables& vars, EstimatorGraph* graph) {
  const double sigma_g = imu.noise.gyro_sigma(), sigma_a = imu.noise.accel_sigma();
  VICAL_CHECK(sigma_g > 0 && sigma_a > 0);
  auto add = [&](const std::string& name, const std::string& effect, int size, ManifoldKind m, const char* unit,
                 const double* init) {
    double* data = graph->Allocate(size);
    std::copy(init, init + size, data);
    Variable v;
    v.name = name;
    v.group = vars.imu_prefix + effect;  // a further IMU's effects are its own
    v.data = data;
    v.size = size;
    v.manifold = m;
    v.calibration = true;
    v.unit = unit;
    graph->AddVariable(v);
    if (!Estimated(effect)) graph->config().fixed_groups.insert(v.group);
    return data;
  };
  const Eigen::Matrix<double, 6, 1> ma = LowerTriangularParameters(initial_.M_a);
  const Eigen::Matrix<double, 6, 1> mg = LowerTriangularParameters(initial_.M_g);
  const Eigen::Quaterniond q(initial_.C_gyro_i);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> A = initial_.A;
  M_a_ = add(vars.ImuVariableName("accel_M"), "accel-scale-misalignment", 6, ManifoldKind::kEuclidean, "1", ma.data());
  M_g_ = add(vars.ImuVariableName("gyro_M"), "gyro-scale-misalignment", 6, ManifoldKind::kEuclidean, "1", mg.data());
  q_gyro_i_ = add(vars.ImuVariableName("C_gyro_i"), "gyro-accel-rotation", 4, ManifoldKind::kRotation, "rad", q.normalized().coeffs().data());
  A_ = add(vars.ImuVariableName("A"), "g-sensitivity", 9, ManifoldKind::kEuclidean, "(rad/s)/(m/s^2)", A.data());
  r_y_ = add(vars.ImuVariableName("ry_i"), "accel-axis-displacement", 3, ManifoldKind::kEuclidean, "m", initial_.r_y.data());
  r_z_ = add(vars.ImuVariableName("rz_i"), "accel-axis-displacement", 3, ManifoldKind::kEuclidean, "m", initial_.r_z.data());
  if (!size_effect_) graph->config().fixed_groups.insert(vars.imu_prefix + "accel-axis-displacement");

  if (vars.mounted()) {
    // A further IMU of the rig: the same sensor stages, on its mount's kinematics.
    for (const ImuSample& s : imu.samples) {
      VICAL_CHECK(AddMountedImuFactor(
          vars, s.t_ns, vars.gyro_bias,
          std::make_unique<ceres::AutoDiffCostFunction<IntrinsicGyroscopeModelStage, 3, 6, 3, 6, 4, 9>>(
              new IntrinsicGyroscopeModelStage(s.gyro, sigma_g)),
          false, {{M_g_, 6}, {q_gyro_i_, 4}, {A_, 9}}, vars.imu_prefix + "gyroscope", sigma_g, graph));
      VICAL_CHECK(AddMountedImuFactor(
          vars, s.t_ns, vars.accel_bias,
          std::make_unique<ceres::AutoDiffCostFunction<IntrinsicAccelerometerModelStage, 3, 9, 3, 6, 3, 3>>(
              new IntrinsicAccelerometerModelStage(s.accel, sigma_a)),
          true, {{M_a_, 6}, {r_y_, 3}, {r_z_, 3}}, vars.imu_prefix + "accelerometer", sigma_a, graph));
    }
    return;
  }
  for (const ImuSample& s : imu.samples) {
    SplineFactorSpec gyro;
    gyro.terms = {{&vars.pose->spline, s.t_ns, {0, 1, 2}, false, {kPhiComponents, kPhiComponents, kPositionComponents}},
                  {vars.gyro_bias, s.t_ns, {0}, false, {}}};
    gyro.static_blocks = {{vars.gravity_target, 3}, {M_g_, 6}, {q_gyro_i_, 4}, {A_, 9}};
    gyro.inner.reset(IntrinsicGyroscopeError::Create(s.gyro, sigma_g, vars.pose->R_ref));
    VICAL_CHECK(AddSplineFactor(std::move(gyro), "gyroscope", 1, 3, sigma_g, graph));

    SplineFactorSpec accel;
    accel.terms = {{&vars.pose->spline, s.t_ns, {0, 1, 2, 2}, false,
                    {kPhiComponents, kPhiComponents, kPhiComponents, kPositionComponents}},
                   {vars.accel_bias, s.t_ns, {0}, false, {}}};
    accel.static_blocks = {{vars.gravity_target, 3}, {M_a_, 6}, {r_y_, 3}, {r_z_, 3}};
    accel.inner.reset(IntrinsicAccelerometerError::Create(s.accel, sigma_a, vars.pose->R_ref));
    VICAL_CHECK(AddSplineFactor(std::move(accel), "accelerometer", 1, 3, sigma_a, graph));
  }
}

ImuIntrinsics IntrinsicImuModel::Intrinsics() const {
  if (!M_a_) return initial_;
  ImuIntrinsics x;
  x.M_a = LowerTriangular<double>(M_a_);
  x.M_g = LowerTriangular<double>(M_g_);
  x.C_gyro_i = Eigen::Quaterniond(q_gyro_i_[3], q_gyro_i_[0], q_gyro_i_[1], q_gyro_i_[2]).normalized().toRotationMatrix();
  x.A = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(A_);
  x.r_y = Eigen::Map<const Eigen::Vector3d>(r_y_);
  x.r_z = Eigen::Map<const Eigen::Vector3d>(r_z_);
  return x;
}

void IntrinsicImuModel::Predict(const ImuKinematics& k, Eigen::Vector3d* gyro, Eigen::Vector3d* accel) const {
  const ImuIntrinsics x = Intrinsics();
  ImuFrameKinematics<double> f;
  f.f0 = k.R_target_imu.transpose() * (k.a_target - k.g_target);
  f.omega = k.omega_imu;
  f.omega_dot = k.omega_dot_imu;
  const Eigen::Matrix<double, 6, 1> ma = LowerTriangularParameters(x.M_a), mg = LowerTriangularParameters(x.M_g);
  const Eigen::Quaterniond q(x.C_gyro_i);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> A = x.A;
  const Eigen::Vector3d r_y = size_effect_ ? x.r_y : Eigen::Vector3d::Zero();
  const Eigen::Vector3d r_z = size_effect_ ? x.r_z : Eigen::Vector3d::Zero();
  *accel = PredictAccelerometer<double>(f, ma.data(), r_y, r_z, k.accel_bias);
  *gyro = PredictGyroscope<double>(f, mg.data(), q.coeffs().data(), A.data(), k.gyro_bias);
}

}  // namespace vical
