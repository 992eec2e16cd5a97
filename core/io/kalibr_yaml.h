#pragma once
// Kalibr's YAML formats: camchain (cameras), imu (noise), target; and the result files
// camchain-imucam.yaml and imu.yaml. Readers return plain structs; camera models and targets are
// created from them by the plugin registry.
#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"

namespace vical {

struct KalibrCamera {
  std::string name;  // "cam0"
  std::string camera_model, distortion_model;
  std::vector<double> intrinsics, distortion_coeffs;
  int width = 0, height = 0;
  std::string rostopic;
  std::optional<Eigen::Matrix4d> T_cam_imu;
  std::optional<double> timeshift_cam_imu;
  // Kalibr's camera-to-camera transform: camera n from camera n-1 (n >= 1), p_cn = T_cn_cnm1 p_cnm1.
  std::optional<Eigen::Matrix4d> T_cn_cnm1;
  // Kalibr's cam_overlaps: the indices of the cameras that see the target in the same views.
  std::vector<int> cam_overlaps;
};

struct KalibrImu {
  ImuNoise noise;
  std::string rostopic;
};

struct KalibrTarget {
  std::string path;
  std::string target_type;               // "aprilgrid", "checkerboard", ...
  std::map<std::string, double> values;  // the numeric keys (tagRows, tagSize, ...)
  double Get(const std::string& key) const;  // throws naming the file and key
  // A whole number in [min, max] (rows, columns); throws naming the file and key.
  int GetCount(const std::string& key, int min, int max) const;
};

// With `require_intrinsics` false (the input of a camera calibration) a camera may leave out
// `intrinsics` and `distortion_coeffs`; they are then empty.
std::vector<KalibrCamera> ReadKalibrCamchain(const std::string& path, bool require_intrinsics = true);
KalibrImu ReadKalibrImu(const std::string& path);
KalibrTarget ReadKalibrTarget(const std::string& path);

// A camchain entry for a camera model: its Kalibr names, parameters and resolution.
KalibrCamera KalibrCameraOf(const std::string& name, const CameraModel& model);

// camchain-imucam.yaml: the input camchain with T_cam_imu and timeshift_cam_imu per camera.
void WriteKalibrCamchain(const std::string& path, const std::vector<KalibrCamera>& cameras);

// imu.yaml result: noise keys plus the model's estimated intrinsics (Kalibr's keys).
struct KalibrImuResult {
  std::string model = "calibrated";
  KalibrImu imu;
  Eigen::Matrix3d accel_M = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rx_i = Eigen::Vector3d::Zero(), ry_i = Eigen::Vector3d::Zero(),
                  rz_i = Eigen::Vector3d::Zero();
  Eigen::Matrix3d gyro_M = Eigen::Matrix3d::Identity(), gyro_A = Eigen::Matrix3d::Zero(),
                  C_gyro_i = Eigen::Matrix3d::Identity();
  // A rig's further IMU (Kalibr's imu chain): its name, T_i_b from the reference IMU and time offset.
  std::string name = "imu0";
  std::optional<Eigen::Matrix4d> T_i_b;
  std::optional<double> time_offset;
};
void WriteKalibrImu(const std::string& path, const KalibrImuResult& result);

}  // namespace vical
