#pragma once
// The initial mount and clock of a rig's further IMU relative to the reference IMU, from their
// gyroscopes alone: both measure the one rigid body's angular velocity, in frames R_i_b apart.
//  1. time offset by normalised cross-correlation of |omega| (frame-independent) over lags of
//     whole reference samples, refined by a parabola: t_b = t_i + time_offset;
//  2. R_i_b and IMU i's gyro bias from the aligned samples, omega_i = R_i_b omega_b + b_i
//     (Kabsch alternated with the bias mean); the translation is left zero.
#include <Eigen/Core>

#include "core/data/dataset.h"
#include "core/geometry/pose.h"

namespace vical {

struct ImuAlignment {
  Pose T_i_b;  // rotation from the gyroscopes, zero translation
  double time_offset_s = 0;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // IMU i's, relative to the reference's
  double xcorr_peak = 0;           // normalised correlation at the chosen lag
  double alignment_rms = 0;        // rad/s, residual of the rotation fit
};

// Throws naming both IMUs when their recordings do not overlap in time (after `max_offset_s`, the
// largest offset searched; <= 0: a quarter of the overlap), or overlap too little to correlate.
ImuAlignment AlignImu(const ImuStream& reference, const ImuStream& imu, double max_offset_s,
                      const std::string& where);

}  // namespace vical
