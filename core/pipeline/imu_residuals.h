#pragma once
// Every IMU sample's residual of a fit (predicted - measured, physical units), per sensor, written
// beside results.json as imu-residuals.csv: what the workbench subtracts to show how two fits'
// predictions differ sample by sample (the plots hold decimated envelopes, which cannot be
// subtracted).
#include <Eigen/Core>
#include <string>
#include <vector>

namespace vical {

struct ImuResidualSeries {
  std::string sensor;  // "gyroscope" [rad/s], "accelerometer" [m/s^2]
  double sigma = 1;    // the noise model's per-sample standard deviation the fit weighted it with
  std::vector<double> t_s;  // from the first sample used
  std::vector<Eigen::Vector3d> residual;
};

// One line per sample: sensor,t [s],rx,ry,rz (a "#sigma,sensor,value" line per sensor first).
void WriteImuResiduals(const std::vector<ImuResidualSeries>& series, const std::string& path);
// Throws vical::Error naming the file and line.
std::vector<ImuResidualSeries> ReadImuResiduals(const std::string& path);

}  // namespace vical
