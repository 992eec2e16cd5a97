#pragma once
// Reading results.json back (../shared/formats.md): what `vical report` and the workbench show of
// a finished calibration. Every key the format requires is checked for presence and type, and
// T_cam_imu for being a rigid transform; errors name the file and the key ("results.json:
// /sigma/timeshift_cam_imu_s: expected a number or null"). Numbers written as null (not finite:
// a sigma the covariance could not give) read as NaN.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/pipeline/report.h"

namespace vical {

struct ResultsFile {
  bool valid = false;
  std::vector<std::string> invalid_reasons;
  std::string dataset;
  // The rest is present when the run produced a calibration (`has_calibration`); a run that could
  // not (WriteFailedResultsJson) has only the three above.
  bool has_calibration = false;
  std::string imu_model, camera_error, camera;
  std::vector<std::string> effects;
  Eigen::Matrix4d T_cam_imu = Eigen::Matrix4d::Identity();
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  Eigen::Vector3d gravity_target = Eigen::Vector3d::Zero();
  ImuIntrinsics intrinsics;
  std::vector<ParameterEstimate> parameters;
  std::map<std::string, double> residuals;  // the "residuals" object's numbers by key
  // The noise levels estimated from the fit (CalibrationReport::noise_levels) and whether the
  // sigmas used them; absent in files written before they were recorded.
  std::vector<CalibrationReport::NoiseLevel> noise_levels;
  bool noise_levels_used = false;
  int num_parameters = 0;  // solver.num_parameters (0 where absent)
  int solver_iterations = 0;
  double solver_initial_cost = 0, solver_final_cost = 0, solver_wall_s = 0;
  bool solver_converged = false;
  int frames_total = 0, frames_used = 0, imu_samples_used = 0;
  std::vector<std::string> warnings;
  // A rig's cameras ("cameras", present for more than one camera), by name: name,
  // clock, T_cam_imu, time offset, their sigmas and, from the second on, T_cn_cnm1 with sigmas and
  // covariance, the previous camera, frames and corner residuals (init is not read).
  std::vector<RigCameraResult> cameras;
  // A rig's further IMUs ("imus"), by name: name, model, effects, T_i_b, time offset and their
  // sigmas, intrinsics, residual RMS and samples (the initialisation is not read).
  std::vector<RigImuResult> imus;
};

ResultsFile ReadResultsJson(const std::string& path);

}  // namespace vical
