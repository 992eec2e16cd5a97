#pragma once
// The calibration controller: the named stages of a run (load, check, initialise, build,
// optimise, covariance, report) with progress callbacks. The headless runner calls it directly;
// a UI runs it in a worker thread.
#include <memory>
#include <unordered_map>

#include "core/data/data_source.h"
#include "core/data/dataset.h"
#include "core/estimator/calibration_problem.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"
#include "core/pipeline/report.h"
#include "core/util/progress.h"

namespace vical {

struct DiscoveryStep;

// What a run tells its caller while it runs, and how the caller stops it. Called from the run's
// threads; the workbench forwards them to its UI thread.
struct RunCallbacks {
  ProgressCallback progress;
  WarningCallback warn;
  // Honoured between stages, in every solver iteration, between images of the detection pass and
  // at each discovery step: the run then throws vical::Stopped and writes no results.
  StopCheck stop;
  IterationCallback iteration;                               // every solver iteration's cost
  std::function<void(const DiscoveryStep&)> discovery_step;  // each discovery step once decided
};

// Where image detections are cached and what else the detection pass should do.
struct LoadOptions {
  std::string output_dir;     // a run's output: detections are cached in <output_dir>/detections
                              // unless the profile's data.detection_cache names another folder
  bool redetect = false;      // ignore cached detections
  ImageCallback on_image;     // every decoded image with its detection (overlays)
  bool cameras_only = false;  // a camera calibration's recording (DataSourceRequest::cameras_only):
                              // no IMU, intrinsics optional, no screening (it concerns the IMU)
};

// Removes the frames the profile excludes by hand (data.exclude_frames) from their camera's stream
// and lists them in excluded_frames (with a note every fit reports). Throws naming the profile's
// key for a camera or timestamp the dataset does not have.
void ExcludeFrames(const Profile& profile, Dataset* dataset);

// Loads the profile's dataset with its data source plugin (then ExcludeFrames and screening).
Dataset LoadDataset(const Profile& profile, const PluginRegistry& registry, const RunCallbacks& cb,
                    const LoadOptions& options = {});

// `vical profile check`: loads the profile (keys, types, values: LoadProfile), loads its plugin
// path into `registry` and checks every plugin name it uses against the registry, so that a typo
// fails here and not after the data loaded. Throws vical::Error naming the file and the key or the
// unknown name with the known ones.
Profile CheckProfile(const std::string& file, PluginRegistry* registry);

// Creates the profile's IMU model with its estimated effects; throws naming the profile for an
// effect the model does not have.
std::unique_ptr<ImuModel> CreateImuModel(const Profile& profile, const PluginRegistry& registry);
// The profile with model.effects split between the IMU model and the camera error: effects the
// camera error provides move from imu_effects to camera_effects (idempotent).
Profile ResolveEffects(const Profile& profile, const PluginRegistry& registry);
// The camera error with its estimated effects; throws naming model.effects for an unknown effect.
std::unique_ptr<CameraError> CreateCameraError(const Profile& profile, const PluginRegistry& registry);

// A calibration that stays inspectable after the fit: the problem (graph holding the estimate),
// the models that built it, the covariance and the report. Model discovery builds on it.
struct FittedCalibration {
  Profile profile;
  int camera_index = 0;  // the first camera of the rig
  std::vector<int> rig;  // every camera of the estimate (dataset indices), camera_index first
  std::unique_ptr<ImuModel> imu_model;
  std::vector<std::unique_ptr<ImuModel>> more_imu_models;  // a rig's further IMUs' (data.imus), in order
  std::unique_ptr<CameraError> camera_error;
  // The models of the dataset's sensor streams (Dataset::sensors), in order; they hold their
  // parameter blocks' layout, so they live as long as the problem.
  std::vector<std::unique_ptr<SensorModel>> sensor_models;
  std::unique_ptr<CalibrationProblem> problem;
  CovarianceResult covariance;  // of the calibration variables, after OptimiseCalibration
  size_t build_warnings = 0;    // report.warnings made before the optimisation (initialisation, data)
  // The initialisation's warnings: a warm-started refit (same initial estimate) reports them again.
  std::vector<std::string> init_warnings;
  bool covariance_exact = false;  // computed at this estimate (not conditioned from a larger model)
  CalibrationReport report;
  // The estimate by variable name once `problem` was released (ReleaseProblem): enough for a warm
  // start.
  std::unordered_map<std::string, std::vector<double>> released_estimate;
};

// Frees a fit's graph and factorisation, keeping its estimate by variable name for a warm start
// (BuildCalibration): a refit then never holds two graphs at once.
void ReleaseProblem(FittedCalibration* fit);

// Checks the data, initialises (or, with `warm_start`, reuses its initial estimate) and builds the
// problem. With `warm_start`, every variable of the same name and size starts from its estimate
// (the others from the models' neutral values), so a refit of an extended model starts at the
// previous optimum.
std::unique_ptr<FittedCalibration> BuildCalibration(const Dataset& dataset, const Profile& profile,
                                                    const PluginRegistry& registry, const RunCallbacks& cb,
                                                    const FittedCalibration* warm_start = nullptr);
// Optimises, computes the covariance and fills the report. With `covariance_from`, the covariance is
// not computed but conditioned from that joint covariance of a larger model (ConditionalCovariance);
// fit->covariance_exact tells which.
// With `defer_covariance`, neither the covariance nor the report is made: call SetCovariance next.
void OptimiseCalibration(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb,
                         const CovarianceResult* covariance_from = nullptr, bool defer_covariance = false);
// Completes a fit whose estimate another optimiser reached (`summary`, e.g. SolveWithFixedInformation
// on a larger model's graph with this model's missing effects held neutral, the estimate then
// copied in): the covariance is conditioned from `covariance_from`, or without it computed exactly
// at the estimate, whose factorisation first certifies convergence to the profile's tolerance (a
// Gauss-Newton step with the exact information predicts less; where it does not,
// SolveWithFixedInformation iterates on with that factorisation and the covariance is computed
// again). Then the report. Returns false if the certification's iterations did not converge or the
// cost this model evaluates at the estimate is not the summary's final cost (the models disagree);
// the caller then runs OptimiseCalibration, which fills the report anew.
// With `keep_factor` (and no `covariance_from`) the exact covariance keeps its factorisation.
bool CompleteFit(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb, SolverSummary summary,
                 const CovarianceResult* covariance_from, bool keep_factor = false);
// Sets the fit's covariance (computed elsewhere; `exact`: at this estimate) and fills the report.
void SetCovariance(const Dataset& dataset, FittedCalibration* fit, CovarianceResult covariance, bool exact,
                   const RunCallbacks& cb);
// Computes the exact covariance at the current estimate and refills the report from it.
void UpdateCovariance(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb);
// Frames of a fit (of the rig's camera k) whose whitened residual RMS is more than `ratio` times the
// median frame's (detections with wrong ids or corners that the initialisation let through).
std::vector<RejectedFrame> FramesWithOutlyingResiduals(const Dataset& dataset, const FittedCalibration& fit, double ratio,
                                                       int k = 0);
// The whitened corner residuals of a fit, per camera frame (its index in the camera's stream): what
// frame rejection, the systematic share and the report's plots read.
struct FrameResiduals {
  int frame_index;
  std::vector<double> whitened;  // 2 per corner (u, v), in the frame's corner order
};
// Of the rig's camera k (the first by default).
std::vector<FrameResiduals> CornerResidualsByFrame(const Dataset& dataset, const FittedCalibration& fit, int k = 0);
// CalibrationReport::reprojection_systematic_share of a fit.
double SystematicReprojectionShare(const Dataset& dataset, const FittedCalibration& fit);
// Rejects the frames FramesWithOutlyingResiduals finds and fits again without them, at most
// profile.validation.max_rejection_rounds times; returns the last fit (`fit` itself when no frame
// is rejected). The rejected frames are listed in report.init.rejected_frames (stage "fit").
std::unique_ptr<FittedCalibration> RefitWithoutOutlyingFrames(const Dataset& dataset, std::unique_ptr<FittedCalibration> fit,
                                                              const PluginRegistry& registry, const RunCallbacks& cb,
                                                              bool defer_covariance = false);
// The verdict on a finished fit (profile.validation): residuals far beyond the noise model, a weak
// angular-rate correlation behind the initial time offset, or most frames rejected make it invalid,
// with the reasons in report.invalid_reasons.
void ValidateCalibration(const Profile& profile, CalibrationReport* report);

// BuildCalibration + OptimiseCalibration; a fresh fit (no warm start) then rejects frames with
// outlying residuals (RefitWithoutOutlyingFrames) and is validated. report.total_wall_s and
// stage_wall_s include the dataset's loading and detection.
// Each sensor's noise level from a fit whose covariance kept its factor: sigma_k^2 = r_k^T r_k /
// (n_k - tr(H^-1 H_k)) times the sigma it was weighted with (variance components, with the
// residual degrees of freedom that the splines and the calibration absorb taken out:
// ResidualRedundancy in core/solver/fixed_information.h). Empty without the factor.
std::vector<CalibrationReport::NoiseLevel> EstimateNoiseLevels(const Dataset& dataset, const FittedCalibration& fit);

// Re-weights a fit with the noise levels estimated from it until they agree with the ones it was
// weighted with (to 5 %; at most 3 refits): the sensors' weights against each other move the
// estimate, so one rescaling is not enough where they were far off. Each refit is a Gauss-Newton
// solve preconditioned with the last fit's factorisation (no factorisation per iteration), then the
// exact covariance. The fit's covariance factor is computed first where it was not kept. The
// returned fit's profile carries the new sigmas; its report the levels, with the values of
// `reported_against` (the user's profile, imu.yaml) as the assumed ones.
std::unique_ptr<FittedCalibration> FitWithEstimatedNoise(const Dataset& dataset, std::unique_ptr<FittedCalibration> fit,
                                                         const PluginRegistry& registry, const RunCallbacks& cb,
                                                         const Profile& reported_against);

std::unique_ptr<FittedCalibration> FitCalibration(const Dataset& dataset, const Profile& profile,
                                                  const PluginRegistry& registry, const RunCallbacks& cb,
                                                  const FittedCalibration* warm_start = nullptr,
                                                  const CovarianceResult* covariance_from = nullptr);
// Copies the values of the variables of `from` into the same-named, same-sized variables of `to`;
// returns how many were copied.
int CopyEstimate(const EstimatorGraph& from, EstimatorGraph* to);

// Calibrates a loaded dataset as the profile says. With `with_plots`, the report carries the fit's
// plots (fit_plots.h: about 0.5 s on EuRoC), for the runs that write a report.
CalibrationReport CalibrateDataset(const Dataset& dataset, const Profile& profile,
                                   const PluginRegistry& registry, const RunCallbacks& cb, bool with_plots = false);

}  // namespace vical
