#pragma once
// Plugin interfaces for measurement models that contribute factors to the estimator graph:
// IMU models (gyroscope and accelerometer factors, their own parameters) and camera errors
// (factors from camera frames: corner reprojection now, a direct photometric error later —
// it receives the whole frame stream, so an error working on image intensities fits the same
// interface).
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/data/data_source.h"
#include "core/data/dataset.h"
#include "core/estimator/graph.h"
#include "core/estimator/pose_spline.h"

namespace vical {

// Parameters shared by all models, owned by the graph. A rig's cameras each have their own
// (CalibrationProblem): the same pose spline, biases and gravity, their own extrinsics and time
// offset (shared by cameras on one clock).
struct CalibrationVariables {
  PoseSpline* pose = nullptr;              // T_target_imu(t)
  UniformBSpline* gyro_bias = nullptr;     // b_g(t)
  UniformBSpline* accel_bias = nullptr;    // b_a(t)
  double* gravity_target = nullptr;        // g in the target frame (3, fixed norm)
  double* q_cam_imu = nullptr;             // R_cam_imu as quaternion (x, y, z, w)
  double* t_cam_imu = nullptr;             // translation of T_cam_imu
  double* timeshift_cam_imu = nullptr;     // d [s]: t_imu = t_cam + d
  double timeshift_center_s = 0;           // initial d: centre of the padded interval
  double timeshift_padding_s = 0.03;
  // Prefix of the names of this camera's own variables: "" for a rig's first camera (the names of
  // ../shared/formats.md), "<camera>." for the others ("cam1.T_cam_imu.rotation"). A camera error
  // names the variables it adds per camera (intrinsics, line delay) with it.
  std::string camera_prefix;
  // Prefix of the variables of this camera's clock (time offset, drift): the camera_prefix of the
  // first camera on the same clock (tied time offsets). A camera error reuses a clock variable an
  // earlier camera on that clock added, and variables of the target (target_scale) for every camera.
  std::string clock_prefix;
  // The first camera timestamp of the cameras on this clock, where its drift's time starts
  // (formats.md, time-drift); the lowest int64_t: the camera stream's own first timestamp.
  int64_t clock_first_ns = std::numeric_limits<int64_t>::min();

  // For an IMU model: which IMU of the rig its factors are of. The reference IMU (the first) has
  // no mount: the pose spline is its frame. A further IMU i is mounted at T_i_b from the reference
  // frame b, on its own clock (t_b = t_i + time_offset, padded like the cameras' offsets), with its
  // own bias splines (gyro_bias, accel_bias above); its factors are built by AddMountedImuFactor
  // (core/estimator/imu_mount.h).
  struct ImuMount {
    double* q_i_b = nullptr;        // R_i_b as quaternion (x, y, z, w)
    double* t_i_b = nullptr;        // translation of T_i_b [m]
    double* time_offset = nullptr;  // [s]
    double time_offset_center_s = 0;
  } mount;
  bool mounted() const { return mount.q_i_b != nullptr; }
  // Prefix of the IMU's variable and factor names: "" for the reference IMU, "imu1." for a further
  // one (its factors "imu1.gyroscope", its intrinsics "imu1.accel_M" where the reference's are
  // "imu.accel_M": ImuVariableName).
  std::string imu_prefix;
  std::string ImuVariableName(const std::string& leaf) const { return (imu_prefix.empty() ? "imu." : imu_prefix) + leaf; }
};

// Kinematics of the IMU frame at one time, for simulation and residual analysis.
struct ImuKinematics {
  Eigen::Matrix3d R_target_imu = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_imu = Eigen::Vector3d::Zero();      // [rad/s], IMU frame
  Eigen::Vector3d omega_dot_imu = Eigen::Vector3d::Zero();  // [rad/s^2], IMU frame
  Eigen::Vector3d a_target = Eigen::Vector3d::Zero();       // [m/s^2], target frame
  Eigen::Vector3d g_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
};

// IMU intrinsics (core/estimator/imu_intrinsics.h); the ideal values are the defaults.
struct ImuIntrinsics {
  Eigen::Matrix3d M_a = Eigen::Matrix3d::Identity();       // accelerometer scale/misalignment
  Eigen::Matrix3d M_g = Eigen::Matrix3d::Identity();       // gyroscope scale/misalignment
  Eigen::Matrix3d C_gyro_i = Eigen::Matrix3d::Identity();  // gyro frame from IMU frame
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();             // g-sensitivity [(rad/s)/(m/s^2)]
  Eigen::Vector3d r_y = Eigen::Vector3d::Zero(), r_z = Eigen::Vector3d::Zero();  // axis lever arms [m]
};

// An effect a model can add (model discovery lists these as candidates). Its parameters are the
// model's calibration variables whose group is the effect's name.
struct EffectInfo {
  std::string name;        // as in ../shared/formats.md
  std::string parameters;  // what is estimated, for people
  std::string neutral;     // the parameters' values when the effect is absent
  std::string signature;   // what the effect leaves in the residuals of a model without it
};

class ImuModel {
 public:
  virtual ~ImuModel() = default;
  virtual std::string name() const = 0;
  // The effects of ../shared/formats.md this model can estimate (beyond the basic model).
  virtual std::vector<std::string> effects() const = 0;
  // The same effects with their descriptions.
  virtual std::vector<EffectInfo> DescribeEffects() const { return {}; }
  // Which of effects() are estimated; the others stay at their values (ideal by default).
  // Throws vical::Error for an effect the model does not have, listing the ones it has.
  virtual void SetEstimatedEffects(const std::vector<std::string>& effects);
  const std::vector<std::string>& estimated_effects() const { return estimated_; }
  // Values of the intrinsics: the truth in the simulator, the initial guess before a calibration,
  // the estimate after it (read from the model's parameter blocks).
  virtual void SetIntrinsics(const ImuIntrinsics& intrinsics) { (void)intrinsics; }
  virtual ImuIntrinsics Intrinsics() const { return {}; }
  // Kalibr's name for imu.yaml ("calibrated", "scale-misalignment", ...).
  virtual std::string KalibrModelName() const { return "calibrated"; }
  // Adds the model's parameters and one gyroscope and one accelerometer factor per sample.
  virtual void AddFactors(const ImuStream& imu, const CalibrationVariables& vars,
                          EstimatorGraph* graph) = 0;
  // The same measurement model as the factors, for the simulator: noise-free measurements.
  virtual void Predict(const ImuKinematics& k, Eigen::Vector3d* gyro,
                       Eigen::Vector3d* accel) const = 0;

 protected:
  std::vector<std::string> estimated_;
};

// The direct photometric camera error's settings (profile section `direct`;
// plugins/camera_errors/direct): plain values, the core links no image formation.
struct DirectErrorOptions {
  int psf_size = 5;           // J: the kernel has J x J samples
  double psf_step_px = 0.5;   // mu: their spacing [px]
  int blur_poses = 5;         // N: poses over the exposure (motion blur)
  double sigma_levels = 2.0;  // grey-level noise of one pixel (8-bit levels), estimated from the fit
  // Pixels whose residual exceeds this many sigmas count with a Huber loss (hot or dead pixels, an
  // occluding finger, a reflection); 0: plain least squares.
  double huber_sigmas = 3.0;
  // The exposure time [s]: held at this value, or with the effect exposure-time estimated from it
  // (0 then starts at 1 ms: the blur grows with t_e^2, so t_e = 0 has no gradient).
  double exposure_time_s = 0;
  double exposure_max_s = 0.02;  // the largest exposure time the factors' time padding allows
  // The PSF: a given kernel W (psf_size^2 values, row-major, any scale); empty: estimated from the
  // recording's static frames, or without any, the pixel's box blurred by a Gaussian of
  // psf_sigma_px (with a warning).
  std::vector<double> psf;
  double psf_sigma_px = 0.5;
  // Kernel weights of either sign (W = w, not w^2): for cameras whose image processing sharpens
  // (phones, webcams: edges undershoot and overshoot), which no positive kernel renders.
  bool psf_signed = false;
  // The response's gamma, I = o + 255 (L / 255)^(1 / gamma): held at this value, or with the effect
  // response-gamma estimated from it. 1: linear (machine-vision cameras); about 2.2: sRGB.
  double response_gamma = 1.0;
  // A frame counts as static when no target corner moves faster than this in the image (from the
  // corner calibration's trajectory); at most max_static_frames of them, spread over the recording,
  // estimate the PSF.
  double static_max_speed_px_s = 20;
  int max_static_frames = 6;
  // Frames that see the target farther than this from its normal [deg] are left out (a warning):
  // a sub-sample's footprint is then a long sliver, which the texture's square box does not stand for.
  double max_view_angle_deg = 75;
  PixelCaptureOptions capture;  // which pixels the detection pass keeps (enabled by the error)
  // The sigmas the misfit alike within this window does not fool (results.json's sigma_clustered:
  // ClusteredCovariance with clusters of this length, core/solver/fixed_information.h): the
  // formation renders an edge a little wrong in every pixel along it and in the neighbouring frames
  // of one view, which the model's sigmas take as independent. 0: not computed.
  double clustered_sigma_window_s = 0.25;
  void Check() const;
};

struct CameraErrorOptions {
  double sigma_px = 1.0;           // isotropic corner noise [px]
  std::string kind = "reprojection";  // kind of the factors (a rig's further cameras: "cam1.reprojection")
  DirectErrorOptions direct;
};

// A rig's further sensors' effects carry the sensor's name: "cam1.rolling-shutter",
// "imu1.accel-axis-displacement" (the groups of their variables); the reference camera's and IMU's
// have none. Splits such a name into (sensor, effect); ("", effect) without one.
std::pair<std::string, std::string> SplitEffectName(const std::string& effect);

// Effect time-drift of a camera's clock (../shared/formats.md), for every camera error: the time its
// drift counts from (CalibrationVariables::clock_first_ns, or without it the stream's first stamp),
// and its variable <clock>timeshift_drift [s/s], added by the clock's first camera (a later one
// on the same clock reuses it) and bounded so that the drifting offset stays within half the time
// offset's padded interval over the stream's span.
int64_t DriftOriginNs(const CameraStream& camera, const CalibrationVariables& vars);
double* AddTimeDriftVariable(const CameraStream& camera, const CalibrationVariables& vars, EstimatorGraph* graph);

// What a camera error shows of its fit beyond the residual statistics (CameraError::Findings).
struct CameraErrorFigure {
  std::string name;     // file stem, unique for the camera ("frame-1403715278262142976")
  std::string caption;  // what the panels show
  int width = 0, height = 0;
  std::vector<uint8_t> grey;  // row-major 8-bit grey, width x height
};
// A pixel whose residual lies beyond the error's robust threshold in most of the frames that use it:
// a hot or dead pixel, or dirt on the lens.
struct OutlyingPixel {
  int u = 0, v = 0;
  int frames_used = 0, frames_outlying = 0;
  double mean_residual = 0;  // over the frames that use it, in the error's unit (grey levels)
};
struct CameraErrorFindings {
  std::vector<CameraErrorFigure> figures;
  std::vector<OutlyingPixel> outlying_pixels;
  std::string outlying_rule;  // how they were found, for people; empty: the error has no such test
};

class CameraError {
 public:
  virtual ~CameraError() = default;
  virtual std::string name() const = 0;
  // The camera-side effects of ../shared/formats.md this error can estimate (time-drift,
  // rolling-shutter, target-scale, camera-intrinsics, ...), like ImuModel's.
  virtual std::vector<EffectInfo> DescribeEffects() const { return {}; }
  std::vector<std::string> effects() const;
  // Which of effects() are estimated; the others stay neutral. A rig's further camera's are named
  // for it ("cam1.rolling-shutter": CalibrationVariables::camera_prefix + effect), the first
  // camera's and the target's (target-scale) plainly, a clock's (time-drift) for the clock's first
  // camera (clock_prefix). Throws vical::Error for an effect the error does not have, listing the
  // ones it has.
  void SetEstimatedEffects(const std::vector<std::string>& effects);
  const std::vector<std::string>& estimated_effects() const { return estimated_; }
  bool Estimated(const std::string& effect) const;
  // Adds the factors of one camera stream; returns the number of frames used. Frames whose padded
  // time range falls outside the pose spline are skipped and counted in *skipped_frames.
  virtual int AddFactors(const CameraStream& camera, const Target& target,
                         const CalibrationVariables& vars, const CameraErrorOptions& options,
                         EstimatorGraph* graph, int* skipped_frames) = 0;
  // The kind of its factors, as named in the residual statistics and noise levels (a rig's further
  // cameras': "<camera>.<kind>").
  virtual std::string factor_kind() const { return "reprojection"; }
  // Whether it needs the images' pixels (DataSourceRequest::pixel_capture).
  virtual bool uses_pixels() const { return false; }
  // The camera error whose calibration this one starts from (the 2017 paper's II-H: the direct
  // error from the corners' optimum); empty: none. BuildCalibration then first fits that one's
  // calibration, calls Prepare for every camera of the rig with its result and starts from it.
  virtual std::string starts_from() const { return ""; }
  // Why a score test at the effect's neutral value cannot see `effect` with these options (the
  // direct error's exposure-time at t_e = 0: the blur grows with t_e^2, so the score is zero);
  // empty: it can. Discovery leaves such effects out of its candidates and says why.
  virtual std::string NotScoreTestable(const std::string& effect, const CameraErrorOptions& options) const {
    (void)effect, (void)options;
    return "";
  }
  // What the error learns from the starting calibration of rig camera `camera` (its fitted
  // variables), before AddFactors: the direct error's PSF from the static frames. `warn` reaches
  // the report.
  virtual void Prepare(const CameraStream& camera, const Target& target, const CalibrationVariables& fitted,
                       const CameraErrorOptions& options, const std::function<void(const std::string&)>& warn) {
    (void)camera, (void)target, (void)fitted, (void)options, (void)warn;
  }
  // What it shows of the fit of rig camera `camera` whose factors are in `graph` (of kind
  // options.kind), at the graph's current values: the direct error's image | rendering |
  // difference for a few frames and its outlying pixels. Default: nothing.
  virtual CameraErrorFindings Findings(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                                       const EstimatorGraph& graph, const CameraErrorOptions& options) const {
    (void)camera, (void)target, (void)vars, (void)graph, (void)options;
    return {};
  }

 protected:
  std::vector<std::string> estimated_;
};

}  // namespace vical
