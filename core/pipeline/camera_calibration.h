#pragma once
// Camera calibration without an IMU (`vical calibrate-cameras`, Kalibr's kalibr_calibrate_cameras):
// the intrinsics and distortion of every camera of a rig and the cameras' transforms to each other,
// from target observations, by maximum likelihood with the sigma of every quantity.
//
// The model. The rig is seen in views: frames of different cameras stamped within
// `sync_tolerance_s` of each other (hardware-triggered cameras: the same stamp). Each view has one
// pose T_c0_target of the reference camera (the camchain's first); camera n >= 1 sees the target
// at T_cn_c0 T_c0_target. A corner m of camera n in view v is
//   uv_m = pi_n(T_cn_c0 T_c0_target(v) p_target_m) + e_m,   e_m ~ N(0, sigma_n^2 I_2),
// with pi_n the camera model with its intrinsics and distortion (TargetViewCornerError).
//
// The steps.
//  1. Initialisation per camera: a focal length from the target's homographies (Zhang's
//     orthogonality constraints with the principal point at the image centre, the median over the
//     views), refined by trying focal lengths about it with the model's InitialParameters and
//     keeping the one whose per-view PnP poses fit best (a lens far from pinhole, omni or fisheye,
//     starts where a pinhole homography says least). Then PnP per frame, T_cn_c0 from the views
//     that camera n shares with cameras already placed (the element-wise median), and each view's
//     pose from its cameras' PnP.
//  2. Levenberg-Marquardt on every view pose, intrinsic, distortion coefficient and transform,
//     first with a Cauchy loss (the start may be far, and gross detection errors must not pull
//     the fit), at the assumed noise and again at each camera's robust noise scale (1.4826 x the
//     median absolute residual); corners whose |e|^2 / scale^2 exceeds the chi-square(2) quantile
//     1 - outlier_p there are rejected (and listed). Then plain least squares without them, with
//     each camera's sigma_n estimated from its residuals (with the degrees of freedom the fit took).
//  3. The covariance of the calibration parameters from the last solve's information matrix, with
//     the sigma_n found: the sigmas of every intrinsic and of T_cn_c0; those of T_cn_cnm1 (Kalibr's
//     chain) propagated from them to first order.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/geometry/pose.h"
#include "core/io/kalibr_yaml.h"
#include "core/solver/solver.h"
#include "core/util/progress.h"

namespace vical {

struct CameraCalibrationOptions {
  int min_corners = 8;             // frames with fewer corners are not used
  double sync_tolerance_s = 1e-3;  // frames of different cameras this close in time are one view of the rig
  double max_init_rms_px = 10.0;   // a frame whose PnP fits worse than this at the start is left out of the start
  double outlier_p = 1e-4;         // a corner is rejected where a corner of the noise would be this rarely
                                   // (0: none is rejected)
  double initial_sigma_px = 1.0;   // corner noise assumed by the first round
  SolverOptions solver;
  void Check() const;              // throws vical::Error naming the field
};

struct RejectedCorner {
  int64_t t_ns = 0;
  int point_id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // as detected [px]
  double error_px = 0;                           // |predicted - detected| at the robust fit
  double error_sigmas = 0;                       // the same in units of the camera's robust noise scale
};

struct CalibratedCamera {
  std::string name;
  CameraModelPtr model;  // with the estimated intrinsics and distortion
  std::vector<double> intrinsics_sigma, distortion_sigma;
  Eigen::MatrixXd covariance;  // intrinsics then distortion coefficients
  double initial_focal_px = 0;  // the initialisation's focal length at the image centre
  int frames = 0;               // listed
  int frames_used = 0;          // with at least min_corners corners and a view pose
  int corners_used = 0;         // after the rejections
  std::vector<RejectedCorner> rejected;
  double sigma_px = 0;          // corner noise per axis estimated from the residuals
  double rms_px = 0;            // of |e| (both axes together: sqrt(mean(e_u^2 + e_v^2)))
  double rms_u_px = 0, rms_v_px = 0, median_px = 0, max_px = 0;
  // The same RMS for the corners near the image's edges (within a tenth of its smaller side) and
  // the others: a lens the distortion model does not fit shows at the edges first.
  double edge_rms_px = 0, interior_rms_px = 0;
  int edge_corners = 0;   // used
  int edge_rejected = 0;  // of the rejected corners, those near the edges
  std::vector<std::string> hints;  // what the residuals suggest (e.g. another distortion model)
  // Where two starts ended in different minima that fit the camera's views equally well (within
  // 1 %): the other one's parameters (the views do not determine the lens; a hint says so).
  std::vector<double> alternative_intrinsics, alternative_distortion;
  // Camera n >= 1: its transform from the reference camera and from camera n - 1 (Kalibr's
  // T_cn_cnm1), each with its 6x6 covariance [rotation (rad, left perturbation: about the axes of
  // camera n), translation (m)], and the views it shares with the cameras before it.
  std::optional<Pose> T_cn_c0, T_cn_cnm1;
  Eigen::Matrix<double, 6, 6> covariance_T_cn_c0 = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> covariance_T_cn_cnm1 = Eigen::Matrix<double, 6, 6>::Zero();
  int shared_views = 0;
  std::vector<int> overlaps;  // the other cameras it shares views with (Kalibr's cam_overlaps)
};

struct CameraCalibrationResult {
  std::vector<CalibratedCamera> cameras;
  int views = 0;   // views with a pose
  SolverSummary solver;  // of the final least-squares solve
  bool covariance_ok = false;
  std::string covariance_message;
  double wall_s = 0;
};

// Throws vical::Error naming the camera for a camera that never sees the target (in
// min_corners corners), one that shares no view with the cameras before it (its transform would
// be undetermined), and a camera model that cannot be initialised.
CameraCalibrationResult CalibrateCameras(const Dataset& dataset, const CameraCalibrationOptions& options,
                                         const ProgressCallback& progress = {}, const WarningCallback& warn = {});

// The calibrated cameras as Kalibr's camchain (intrinsics, distortion, resolution, rostopic and
// T_cn_cnm1 for n >= 1), ready for `vical calibrate`.
std::vector<KalibrCamera> CalibratedCamchain(const CameraCalibrationResult& result, const Dataset& dataset);

// Writes camchain.yaml, cameras.json, summary.txt and rejected-corners.csv into `dir` (each file
// atomically); returns the summary's text.
std::string WriteCameraCalibration(const CameraCalibrationResult& result, const Dataset& dataset,
                                   const std::string& dir);

}  // namespace vical
