#pragma once
// Profiles: versioned YAML files that select data, models and settings. Each section maps 1:1 onto
// an options struct; unknown keys are errors naming the file, line and key and listing the valid
// keys. `vical profile check P` prints the effective values (ProfileToYaml).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/data/screening.h"
#include "core/pipeline/camera_calibration.h"
#include "core/estimator/calibration_problem.h"
#include "core/estimator/initializer.h"
#include "core/pipeline/discovery_options.h"
#include "core/solver/solver.h"

namespace vical {

constexpr int kProfileSchemaVersion = 1;

struct DataSection {
  std::string source = "asl";  // data source plugin: asl, kalibr-folder, rosbag
  std::string path;            // dataset folder or bag; relative paths are relative to the profile file
  std::string camera = "cam0"; // camera of the camchain to calibrate
  // A rig: the cameras calibrated jointly, the first the reference (its results are the top-level
  // ones of results.json); {"all"}: every camera of the camchain in its order. Empty: `camera` alone.
  // Given, `camera` is its first.
  std::vector<std::string> cameras;
  // A rig's IMUs: the first the reference (the dataset's IMU, whose frame carries the trajectory),
  // the others rigidly mounted on it, each on its own clock. Empty: the reference alone.
  std::vector<std::string> imus;
  // Kalibr's YAML files; empty: the source's default (the folder's top, or beside the bag).
  std::string camchain, imu, target;
  // Bag topics by sensor name (imu0, cam0, ...); others from the YAML files' rostopic keys.
  std::map<std::string, std::string> topics;
  TimeWindow time_window;      // [from, to] s from the recording's start, like Kalibr's --bag-from-to
  std::string detection_cache; // folder for cached detections; empty: <output>/detections
  // Frames left out by hand, per camera: their timestamps [ns, camera clock] as in the dataset
  // (the workbench's frame ledger writes them). LoadDataset removes them and lists them in
  // Dataset::excluded_frames; a timestamp that is no frame of the camera is an error.
  std::map<std::string, std::vector<int64_t>> exclude_frames;
  void Check() const;
};

struct ModelSection {
  std::string imu_model = "basic";
  std::string camera_error = "corner";
  bool time_offset = true;     // effect "time-offset": estimate timeshift_cam_imu
  std::vector<std::string> imu_effects;  // further effects, estimated by the IMU model
  // Effects estimated by the camera error (time-drift, rolling-shutter, target-scale,
  // camera-intrinsics). The loader lists every effect but time-offset in imu_effects;
  // ResolveEffects (controller.h) moves the camera error's own here.
  std::vector<std::string> camera_effects;
  // Effects of sensor plugins' streams (mag-soft-iron, or mag1.mag-soft-iron for one stream);
  // ResolveEffects moves them here.
  std::vector<std::string> sensor_effects;
  std::string effects_where;   // "file:line" of model.effects, for messages
  // Cameras of a rig that share one time offset (and drift), e.g. hardware-triggered ones: each
  // list one clock; {"all"} as a list: every camera of the rig. Other cameras have their own.
  std::vector<std::vector<std::string>> tie_time_offsets;
  // A rig's further IMUs' models (data.imus): IMU model and its effects per IMU name; an IMU not
  // listed has the basic model.
  struct FurtherImuModel {
    std::string imu_model = "basic";
    std::vector<std::string> effects;
  };
  std::map<std::string, FurtherImuModel> imus;
  std::string tie_where;       // "file:line" of model.tie_time_offsets, for messages
  void Check() const;
};

// Live ingest over LCM (vical ingest). Plain settings: the core links no LCM.
struct IngestSection {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";  // ttl=0: the loopback interface only
  double max_message_mib = 16;   // larger messages are counted and dropped, never decoded
  double duration_s = 0;         // stop after this long (0: on Ctrl-C or the sigma targets)
  double estimate_every_s = 5;   // live estimate of the sigmas, on the data so far
  double min_data_s = 10;        // before the first live estimate
  double sync_every_s = 0.5;     // fsync of the log; every message is flushed as it is written
  // Stop when every sigma is below its target (0: no target for that quantity; all 0: never).
  double target_sigma_translation_mm = 0;
  double target_sigma_rotation_deg = 0;
  double target_sigma_timeshift_ms = 0;
  void Check() const;
};

// When a calibration counts as failed, and which frames a fit rejects (see README, "Failed
// calibrations").
struct ValidationSection {
  double max_normalized_rms = 5.0;     // a sensor's normalised residual RMS above this: failed
  double min_xcorr_peak = 0.5;         // an initial time offset from a weaker correlation: failed
  double max_rejected_fraction = 0.5;  // more of the frames with a pose rejected than this: failed
  // The corners' RMS about the fitted trajectory against their RMS about each frame's own PnP pose
  // (InitialEstimate::pnp_rms_px, corrected for the pose's 6 dof): about 1 when camera, IMU and
  // clocks fit one model; above this: failed (the camchain of another camera, IMU data of
  // another recording, a broken time base, an unmodelled rolling shutter). Measured: 1.00 on
  // simulated data, 1.07 on EuRoC, 1.20 with a focal length 17 % off.
  double max_rms_over_pnp = 1.15;
  // Share of the corner residuals that is systematic over the image (report's
  // reprojection_systematic_share) above which a warning says the intrinsics may not fit.
  double warn_systematic_share = 0.3;
  // After a fit, a frame whose whitened residual RMS is more than this many times the median
  // frame's is rejected and the fit repeated (at most max_rejection_rounds times). 0: never.
  double max_frame_rms_ratio = 5.0;
  double min_outlier_frame_rms_px = 1.0;  // and whose RMS is above this (a wrong id or corner is
                                          // pixels off; a blurred frame tenths)
  int max_rejection_rounds = 3;
  void Check() const;
};

struct Profile {
  int schema_version = kProfileSchemaVersion;
  std::string path;  // file it was loaded from (empty for defaults)
  DataSection data;
  ModelSection model;
  CalibrationOptions estimation;
  InitializerOptions init;
  SolverOptions solver;
  ValidationSection validation;
  ScreeningOptions screening;  // stretches of the recording left out (core/data/screening.h)
  IngestSection ingest;
  DiscoveryOptions discovery;  // `vical discover` and `study --discover`; --alpha, --candidates override
  CameraCalibrationOptions camera_calibration;  // `vical calibrate-cameras` (its solver: the profile's)
  std::vector<std::string> plugin_path;
  void Check() const;
};

// Loads and validates a profile; throws vical::Error naming file, line and key.
Profile LoadProfile(const std::string& path);
// The effective profile as YAML (every value, including defaults).
std::string ProfileToYaml(const Profile& profile);
// The profile with every path (data, Kalibr files, detection cache, plugin path) made absolute, so
// that its YAML runs from any folder.
Profile WithAbsolutePaths(const Profile& profile);

}  // namespace vical
