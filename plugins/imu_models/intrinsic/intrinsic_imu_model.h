#pragma once
// IMU models "intrinsic" and "size-effect" (2017 paper, section II-G, eqs. 35-42):
//   accel = M_a f + b_a,  gyro = M_g C_gyro_i w + A C_gyro_i f_0 + b_g,
// with the lever arms r_y, r_z of the y and z accelerometers in f (size-effect only; r_x = 0).
// Each group is one effect of ../shared/formats.md and is estimated only when switched on:
//   accel-scale-misalignment (M_a), gyro-scale-misalignment (M_g), gyro-accel-rotation (C_gyro_i),
//   g-sensitivity (A), accel-axis-displacement (r_y, r_z; size-effect).
// Switched-off groups stay at their values (ideal unless SetIntrinsics says otherwise).
#include "core/estimator/models.h"

namespace vical {

class IntrinsicImuModel final : public ImuModel {
 public:
  explicit IntrinsicImuModel(bool size_effect) : size_effect_(size_effect) {}
  std::string name() const override { return size_effect_ ? "size-effect" : "intrinsic"; }
  std::vector<std::string> effects() const override;
  std::vector<EffectInfo> DescribeEffects() const override;
  void SetIntrinsics(const ImuIntrinsics& intrinsics) override { initial_ = intrinsics; }
  ImuIntrinsics Intrinsics() const override;
  std::string KalibrModelName() const override;
  void AddFactors(const ImuStream& imu, const CalibrationVariables& vars, EstimatorGraph* graph) override;
  void Predict(const ImuKinematics& k, Eigen::Vector3d* gyro, Eigen::Vector3d* accel) const override;

 private:
  bool Estimated(const std::string& effect) const;
  bool size_effect_;
  ImuIntrinsics initial_;
  // Parameter blocks in the graph (null before AddFactors).
  double* M_a_ = nullptr;   // 6
  double* M_g_ = nullptr;   // 6
  double* q_gyro_i_ = nullptr;  // 4 (x, y, z, w)
  double* A_ = nullptr;     // 9, row-major
  double* r_y_ = nullptr;   // 3
  double* r_z_ = nullptr;   // 3
};

}  // namespace vical
