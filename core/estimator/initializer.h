#pragma once
// Initialisation from data (2017 paper, section II-H):
//  1. per-frame PnP on the target corners -> T_target_cam(t_k);
//  1b. frames whose pose disagrees with their neighbours' are rejected: two frames less than
//     `consistency_window_s` apart must differ in orientation by no more than the gyroscope's
//     largest rate allows over their time difference (plus `consistency_margin_deg`). Frames linked
//     by that rule form segments; a segment of fewer than `min_segment_frames` frames is rejected
//     (a single frame whose ids came out turned, say), and so is a segment whose gravity direction
//     in the target frame (step 5, per segment) is more than `max_gravity_disagreement_deg` from the
//     largest segment's (a run of frames whose ids are turned: the target frame is turned for them);
//  2. an orientation spline through each segment's camera orientations -> camera angular velocity
//     (never across a jump between segments, so wrong frames leave no spikes in it);
//  3. time offset by cross-correlating angular-velocity magnitudes of camera and gyroscope over
//     the whole plausible lag range (eq. 45), refined to sub-sample resolution by a parabola;
//  4. R_cam_imu and a constant gyro bias from the aligned angular velocities (eq. 44), by
//     alternating a closed-form rotation fit (Kabsch) and the bias mean;
//  5. gravity from the mean specific force in the target frame (eqs. 46-47; the sign follows from
//     the accelerometer model f = R^T (a - g), so g = -g0 * mean / |mean|);
//  6. the pose spline fitted to T_target_imu = T_target_cam * T_cam_imu (translation of
//     T_cam_imu zero unless given).
// Any of T_cam_imu and the time offset may be given instead (profile or camchain), in which
// case that step is skipped.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/estimator/pose_spline.h"
#include "core/geometry/pose.h"
#include "core/util/progress.h"

namespace vical {

struct InitializerOptions {
  int min_corners = 8;                 // frames with fewer corners are not used for PnP
  double max_pnp_rms_px = 5.0;         // frames whose PnP reprojection RMS exceeds this are outliers
  double max_time_offset_s = -1;       // lag search range; <= 0: the whole plausible range
                                       // (half the camera time span each way)
  double gravity_magnitude = 9.80655;  // [m/s^2]
  double consistency_window_s = 0.3;   // frames closer than this are compared (step 1b)
  double consistency_margin_deg = 3.0; // allowed beyond the gyroscope's largest rate x time
  int min_segment_frames = 5;
  double max_gravity_disagreement_deg = 25.0;
  std::optional<Pose> T_cam_imu;       // given: skip the rotation alignment
  std::optional<double> timeshift_cam_imu_s;  // given: skip the cross-correlation
  void Check() const;
};

struct FramePose {
  int frame_index = 0;  // index into CameraStream::frames
  int64_t t_ns = 0;     // camera clock
  Pose T_target_cam;
  double rms_px = 0;
};

// A frame left out of the calibration, and why.
struct RejectedFrame {
  int frame_index = 0;  // into CameraStream::frames
  int64_t t_ns = 0;     // camera clock
  std::string stage;    // "initialisation" (its pose disagrees with its neighbours') or "fit" (residuals)
  std::string reason;
};

struct InitialEstimate {
  std::vector<FramePose> frame_poses;  // the frames used (rejected ones left out)
  std::vector<RejectedFrame> rejected_frames;  // frames with a pose that were left out, and later the
                                               // frames the fit rejected (CalibrationProblem skips all)
  Pose T_cam_imu;
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d gravity_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  double xcorr_peak = 0;           // normalised correlation at the chosen lag (0..1)
  double gyro_alignment_rms = 0;   // rad/s, residual of eq. 44 at the solution
  int pnp_outliers = 0;
  // Reprojection RMS of the corners about each frame's own PnP pose, pooled over the frames used and
  // corrected for the 6 pose parameters each frame's fit absorbs (a frame of n corners: its sum of
  // squares times 2n / (2n - 6)): the corner noise the images alone show.
  double pnp_rms_px = 0;
};

InitialEstimate Initialize(const Dataset& dataset, int camera_index,
                           const InitializerOptions& options, const WarningCallback& warn);

// Per-frame camera pose from corners by PnP; false if it fails or the RMS is above max_rms_px.
bool EstimateFramePose(const CameraModel& camera, const Target& target, const CameraFrame& frame,
                       double max_rms_px, Pose* T_target_cam, double* rms_px);

// Fits `pose` (its knot layout and R_ref already set) to IMU poses T_target_imu at IMU times.
// R_ref stays as it is: factors built on the spline hold it.
// `smoothing` weighs the knot-difference regulariser of FitSpline (it fills knots without data).
void FitPoseSpline(const std::vector<int64_t>& t_imu_ns, const std::vector<Pose>& T_target_imu,
                   PoseSpline* pose, double smoothing = 1e-4);

}  // namespace vical
