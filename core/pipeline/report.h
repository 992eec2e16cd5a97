#pragma once
// The result of a calibration as plain structs: what results.json, the Kalibr YAML files and
// the text summary are written from (and what the UI will read).
#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/estimator/initializer.h"
#include "core/geometry/pose.h"
#include "core/estimator/models.h"
#include "core/io/json_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/frame_ledger.h"
#include "core/pipeline/imu_residuals.h"
#include "core/io/svg_plot.h"
#include "core/solver/solver.h"

namespace vical {

struct ParameterEstimate {
  std::string name;       // "T_cam_imu.translation", "timeshift_cam_imu", ...
  Eigen::VectorXd value;  // ambient value (quaternion x,y,z,w for rotations)
  Eigen::VectorXd sigma;  // 1-sigma per tangent coordinate (radians for rotations)
  std::string unit;
  // The clustered (cluster-robust) 1-sigma, where computed (CalibrationReport::clustered); empty else.
  Eigen::VectorXd sigma_clustered;
};

struct ResidualStats {
  int count = 0;          // measurements (corners or samples)
  long components = 0;    // their scalar residual components (the factors' measurement_dim each)
  double rms = 0;         // sqrt(mean |e|^2) per measurement, physical units
  double mean_norm = 0;   // mean |e| (Kalibr's "mean" error)
  double normalized_rms = 0;  // RMS of whitened residual components (1 if the noise model fits)
};

// One camera of a rig's calibration (CalibrationReport::cameras).
struct RigCameraResult {
  std::string name;
  std::string clock;  // the camera whose time offset it shares (tie_time_offsets); its own name otherwise
  Pose T_cam_imu;
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  // From the rig's previous camera (n >= 1): T_cn_cnm1 = T_cn_imu T_cnm1_imu^-1, with the sigmas of
  // its rotation [rad] (left perturbation, camera n's axes) and translation [m] from the joint
  // covariance, and the camera it is relative to.
  bool has_T_cn_cnm1 = false;
  std::string previous;
  Pose T_cn_cnm1;
  Eigen::Vector3d sigma_T_cn_cnm1_rotation_rad = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_T_cn_cnm1_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Matrix<double, 6, 6> covariance_T_cn_cnm1 = Eigen::Matrix<double, 6, 6>::Constant(NAN);
  InitialEstimate init;  // this camera's (the first camera's is also CalibrationReport::init)
  int frames_total = 0, frames_used = 0, frames_skipped = 0;
  ResidualStats reprojection;
};

// A rig's further IMU in a calibration (CalibrationReport::imus).
struct RigImuResult {
  std::string name;
  std::string imu_model, kalibr_model;  // vical's and Kalibr's names of its model
  std::vector<std::string> effects;
  Pose T_i_b;                 // reference IMU coordinates -> this IMU's (Kalibr's T_i_b)
  double time_offset_s = 0;   // t_reference = t_i + time_offset
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);  // left perturbation, IMU i's axes
  double sigma_time_offset_s = NAN;
  ImuIntrinsics intrinsics;   // estimated, or the ideal values of effects not estimated
  ImuNoise noise;             // its imu.yaml's
  // Initial values from the gyroscopes (core/estimator/imu_alignment.h).
  Pose init_T_i_b;
  double init_time_offset_s = 0, init_xcorr_peak = 0, init_alignment_rms = 0;
  Eigen::Vector3d init_gyro_bias = Eigen::Vector3d::Zero();
  int samples_total = 0, samples_used = 0;
  ResidualStats gyroscope, accelerometer;
};

// A sensor plugin's stream in a calibration (CalibrationReport::sensors, results.json's "sensors").
// Its parameters are in CalibrationReport::parameters ("<name>.<leaf>", with sigmas).
struct SensorResult {
  std::string name, type;  // "mag0", "magnetometer"
  std::string origin;      // the plugin's library ("built-in" for vical's own)
  std::vector<std::string> effects, fields;
  std::string unit;        // of its residuals: its fields' common unit ("uT"; "" where they differ)
  double time_offset_s = 0, sigma_time_offset_s = NAN;  // t_imu = t_sensor + time_offset
  int samples_total = 0, samples_used = 0;
};

struct CalibrationReport {
  // A failed calibration is reported, never passed off as a result: `valid` is false and the
  // reasons say why (ValidateCalibration); its camchain is written under another name.
  bool valid = true;
  std::vector<std::string> invalid_reasons;
  std::string dataset, camera;
  std::string imu_model, camera_error;
  std::vector<std::string> effects;
  Pose T_cam_imu;
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d gravity_target = Eigen::Vector3d::Zero();
  bool covariance_ok = false;
  std::string covariance_message;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  std::vector<ParameterEstimate> parameters;
  // "reprojection" (the first camera's), "gyroscope", "accelerometer"; a rig's further cameras'
  // as "<camera>.reprojection".
  std::map<std::string, ResidualStats> residuals;
  // Every camera of the estimate, in the rig's order (one for a single camera; the first is the
  // top-level T_cam_imu, timeshift_cam_imu and sigmas). results.json's "cameras" for a rig.
  std::vector<RigCameraResult> cameras;
  // A rig's further IMUs, in the profile's order (results.json's "imus"); the top-level IMU fields
  // are the reference IMU's.
  std::vector<RigImuResult> imus;
  std::vector<SensorResult> sensors;  // streams of sensor plugins, in the dataset's order
  // Share of the corner residuals' RMS that is systematic over the image: the RMS of the mean
  // residual in each cell of an 8x6 grid against the RMS of all (noise alone: sqrt(48 / corners)).
  double reprojection_systematic_share = 0;
  // Each sensor's noise level estimated from the fit (variance components; controller.h
  // EstimateNoiseLevels) next to the profile's / imu.yaml's; `used`: the sigmas come from it.
  struct NoiseLevel {
    std::string kind, unit;       // "reprojection" px, "gyroscope" rad/s, "accelerometer" m/s^2
    double assumed = 0;           // the profile's sigma per component (discrete: density sqrt(rate))
    double estimated = 0;         // from the data
    double components = 0, redundancy = 0;  // residual components, and those not absorbed by the fit
  };
  std::vector<NoiseLevel> noise_levels;
  bool noise_levels_used = false;
  // The clustered covariance behind ParameterEstimate::sigma_clustered (clusters of window_s of
  // the recording; 0: not computed; its cost is the stage "clustered covariance").
  struct Clustered {
    double window_s = 0;
    int clusters = 0;
  } clustered;
  SolverSummary solver;
  double evaluated_cost = 0;  // 1/2 sum of squared whitened residuals, evaluated for the report
  // The calibration this one started from, where its camera error starts from another's optimum
  // (the direct error from the corners', 2017 paper II-H): that error's result on the same data,
  // side by side with this one (results.json "start_fit").
  struct StartFit {
    std::string camera_error;
    Pose T_cam_imu;
    double timeshift_cam_imu_s = 0;
    Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
    Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
    double sigma_timeshift_s = NAN;
    double wall_s = 0;
  };
  std::optional<StartFit> start_fit;
  std::map<std::string, double> stage_wall_s;
  std::map<std::string, double> stage_peak_rss_mib;  // process peak RSS at the end of each stage
  double total_wall_s = 0;
  InitialEstimate init;
  int frames_total = 0, frames_used = 0, frames_skipped = 0, imu_samples_used = 0;
  std::optional<DetectionStats> detection;  // when the corners were detected in images
  std::vector<ChannelStats> channels;       // when the data came from a message stream
  std::vector<DataExclusion> exclusions;    // stretches the screening left out of this camera's calibration
  int pose_knots_held = 0;                  // pose knots without a measurement (inside exclusions)
  std::vector<std::string> warnings;
  std::vector<KalibrCamera> camchain;  // input camchain with the result added
  ImuIntrinsics intrinsics;            // estimated, or the ideal values of effects not estimated
  KalibrImuResult imu;
  // The fit's plots (fit_plots.h), written to plots.json and drawn in report.html; empty where the
  // run made none (e.g. the models discovery fits on its way).
  std::vector<PlotSection> plots;
  // The profile the run was given, as YAML with absolute paths (profile.yaml beside results.json:
  // the run again is `vical calibrate --profile profile.yaml`); empty: not written.
  std::string profile_yaml;
  // The reference camera's frame ledger (frames.json, corner-residuals.csv), made with the plots.
  std::optional<FrameLedger> frames;
  // Every IMU sample's residual (imu-residuals.csv), made with the plots; empty: not written.
  std::vector<ImuResidualSeries> imu_residuals;
  // What the camera error shows of each rig camera's fit (CameraError::Findings), made with the
  // plots: results.json "camera_error_findings", the figures as figures/<camera>-<name>.png.
  struct CameraFindings {
    std::string camera;
    CameraErrorFindings findings;
  };
  std::vector<CameraFindings> camera_findings;
};

// JSON fragments shared by results.json, comparison.json and truth.json: the T_cam_imu,
// timeshift_cam_imu and sigma keys; and the "imu" object of ../shared/formats.md.
void WriteExtrinsicsJson(JsonWriter& w, const CalibrationReport& report);
void WriteImuIntrinsicsJson(JsonWriter& w, const ImuIntrinsics& intrinsics);
void WriteParametersJson(JsonWriter& w, const std::vector<ParameterEstimate>& parameters);
// The "residuals" object of results.json (also per step in discovery.json).
void WriteResidualsJson(JsonWriter& w, const std::map<std::string, ResidualStats>& residuals);

// Writes results.json, camchain-imucam.yaml, imu.yaml, summary.txt, plots.json (with plots) and
// report.html into `out_dir` (created).
void WriteCalibrationOutputs(const CalibrationReport& report, const std::string& out_dir);
std::string FormatSummary(const CalibrationReport& report);
// results.json of a run that could not produce a calibration at all: "valid": false, the reason.
void WriteFailedResultsJson(const std::string& dataset, const std::string& reason, const std::string& out_dir);
void WriteResultsJson(const CalibrationReport& report, const std::string& path);
// The results.json object, written into `w` (for files that embed a result, e.g. discovery.json).
void WriteResultsJsonObject(JsonWriter& w, const CalibrationReport& report);

}  // namespace vical
