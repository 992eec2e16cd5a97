#pragma once
// The 3D scene of a calibration as plain data (no VTK here): the target's points, the IMU
// trajectory at the frames (coloured by time or by the frame's reprojection error), the camera and
// IMU frames at one selected frame, the accelerometer axes' positions of a size-effect fit (drawn
// enlarged, with their sigma ellipsoids), and a ghost camera frame for each compared fit (its
// T_cam_imu on the same IMU pose). The workbench's VTK view draws it.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/geometry/pose.h"
#include "ui/models/comparison_model.h"
#include "ui/models/frames_model.h"

namespace vical {
class PluginRegistry;
}

namespace vical::ui {

struct SceneFrame {
  std::string label;    // "cam0", "imu", "intrinsic: cam0"
  Pose T_target_frame;  // where it is, in the target frame
  double axis_length = 0.05;
  double opacity = 1.0;  // ghosts are faint
  std::string colour;    // of its label
};

struct SceneEllipsoid {
  std::string label;
  Eigen::Vector3d center_target = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_target_ellipsoid = Eigen::Matrix3d::Identity();  // its axes (the IMU's) in the target frame
  Eigen::Vector3d radii = Eigen::Vector3d::Zero();  // along its axes: 3 sigma x the enlargement
  std::string colour;
};

enum class TrajectoryColour { kTime, kResidual };

struct Scene {
  std::vector<Eigen::Vector3d> target_points;  // p_target of every target point
  std::string target_note;                     // why they are missing, where they are
  std::vector<Eigen::Vector3d> trajectory;     // p_target_imu at the frames with a pose
  std::vector<double> trajectory_scalar;       // per vertex: time [s] or reprojection RMS [px] (NaN: unused frame)
  std::string scalar_label;                    // "time [s]", "frame reprojection RMS [px]"
  std::vector<SceneFrame> frames;              // camera and IMU at the selected frame, then ghosts
  std::vector<SceneEllipsoid> axes;            // accelerometer axis positions (enlarged)
  double axes_enlargement = 1;                 // how much the axis positions were enlarged
  std::string caption;                         // what the colours and shapes mean
};

struct SceneOptions {
  TrajectoryColour colour = TrajectoryColour::kTime;
  int frame = -1;  // ledger row of the frame whose camera and IMU are shown; -1: the middle used frame
  void Check() const;
};

// The scene of `comparison` (the fits' T_cam_imu, the best fit's intrinsics) on the trajectory of
// `frames` (a fit's ledger). The target comes from the run's target.yaml (profile.yaml names the
// dataset); where it cannot be read, target_note says why and the scene has no target points.
Scene BuildScene(const ComparisonData& comparison, const FramesData& frames, const PluginRegistry& registry,
                 const SceneOptions& options = {});

}  // namespace vical::ui
