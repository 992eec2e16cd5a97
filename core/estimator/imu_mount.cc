// The autodiff instantiations of the mount stage live in this translation unit.
#include "core/estimator/imu_mount.h"

#include "core/estimator/chained_cost.h"
#include "core/estimator/functors/imu_mount_stage.h"
#include "core/estimator/functors/intrinsic_imu_errors.h"
#include "core/estimator/spline_factor.h"
#include "core/util/error.h"

namespace vical {

bool AddMountedImuFactor(const CalibrationVariables& vars, int64_t t_ns, UniformBSpline* bias,
                         std::unique_ptr<ceres::CostFunction> sensor, bool sensor_angular_acceleration,
                         const std::vector<std::pair<double*, int>>& sensor_blocks, const std::string& kind, double sigma,
                         EstimatorGraph* graph) {
  VICAL_CHECK(vars.mounted() && vars.mount.time_offset && bias);
  SplineFactorSpec spec;
  spec.terms = {{&vars.pose->spline, t_ns, {0, 1, 2, 2}, true,
                 {kPhiComponents, kPhiComponents, kPhiComponents, kPositionComponents}},
                {bias, t_ns, {0}, false, {}}};
  spec.static_blocks = {{vars.gravity_target, 3}, {vars.mount.q_i_b, 4}, {vars.mount.t_i_b, 3}};
  spec.static_blocks.insert(spec.static_blocks.end(), sensor_blocks.begin(), sensor_blocks.end());
  spec.time_offset = vars.mount.time_offset;
  spec.offset_center_s = vars.mount.time_offset_center_s;
  spec.offset_padding_s = vars.timeshift_padding_s;
  // Inner blocks: 0 pose state (12), 1 bias, 2 gravity, 3 q_i_b, 4 t_i_b, 5... the sensor's.
  // Kinematics of the reference frame (pose, gravity), then of IMU i (+ q_i_b, t_i_b).
  std::unique_ptr<ceres::CostFunction> mount =
      sensor_angular_acceleration ? ImuMountStage<true>::Create() : ImuMountStage<false>::Create();
  auto kinematics = std::make_unique<ChainedCost>(ImuFrameKinematicsStage<true>::Create(vars.pose->R_ref),
                                                  std::vector<int>{0, 1}, std::move(mount), std::vector<int>{2, 3});
  std::vector<int> second = {1};
  for (size_t j = 0; j < sensor_blocks.size(); ++j) second.push_back(5 + static_cast<int>(j));
  spec.inner = std::make_unique<ChainedCost>(std::move(kinematics), std::vector<int>{0, 2, 3, 4}, std::move(sensor),
                                             std::move(second));
  return AddSplineFactor(std::move(spec), kind, 1, 3, sigma, graph);
}

}  // namespace vical
