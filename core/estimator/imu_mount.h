#pragma once
// The factors of a further IMU of a rig (CalibrationVariables::mounted()): its measurement predicted
// from the pose spline (the reference IMU's trajectory) at t + time_offset, carried to it by its
// mount T_i_b (core/estimator/functors/imu_mount_stage.h), then by the IMU model's own sensor stage.
// An IMU model plugin calls it for the samples of a mounted IMU instead of building its reference
// factors; the sensor stage is the same model as its reference factors'.
#include <ceres/cost_function.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/estimator/graph.h"
#include "core/estimator/models.h"

namespace vical {

// `sensor`'s parameter blocks: the IMU's kinematics [f0, omega, omega_dot] (9) when
// `sensor_angular_acceleration`, else [f0, omega] (6); the bias at the sample (3, from `bias`, which
// is vars.gyro_bias or vars.accel_bias); then `sensor_blocks` (the model's parameters). `kind`
// should carry vars.imu_prefix. False if the sample's padded time range leaves the splines.
bool AddMountedImuFactor(const CalibrationVariables& vars, int64_t t_ns, UniformBSpline* bias,
                         std::unique_ptr<ceres::CostFunction> sensor, bool sensor_angular_acceleration,
                         const std::vector<std::pair<double*, int>>& sensor_blocks, const std::string& kind, double sigma,
                         EstimatorGraph* graph);

}  // namespace vical
