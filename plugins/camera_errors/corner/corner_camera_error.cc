// The autodiff instantiation of CornerReprojectionError lives in this translation unit.
#include "plugins/camera_errors/corner/corner_camera_error.h"

#include <algorithm>
#include <cmath>

#include "core/estimator/functors/camera_effects_corner_error.h"
#include "core/estimator/functors/corner_reprojection_error.h"
#include "core/estimator/spline_factor.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

std::vector<EffectInfo> CornerCameraError::DescribeEffects() const {
  return {
      {"time-drift", "rate error timeshift_drift of the camera clock against the IMU clock [s/s] (1)",
       "timeshift_drift = 0",
       "the time offset seen by the IMU residuals grows linearly over the recording: IMU residuals proportional "
       "to the motion's time derivative times the time since the start"},
      {"rolling-shutter", "rolling-shutter line delay line_delay [s/row] (1)", "line_delay = 0",
       "corner residuals along the image motion, growing with the row's distance from the image centre"},
      {"target-scale", "scale target_scale of the printed target against target.yaml (1)", "target_scale = 1",
       "none in the images (a scaled target at a scaled distance looks the same); the camera's translations and "
       "so the accelerations they imply are scaled, leaving accelerometer residuals proportional to the "
       "acceleration with gravity's magnitude unchanged"},
      {"camera-intrinsics", "the camera model's intrinsics and distortion coefficients, refined from the camchain's",
       "the camchain's values", "corner residuals that depend on the position in the image, the same in every frame"},
  };
}

namespace {

// The camera-side variables, allocated and registered in the graph.
struct CameraEffectVariables {
  double* target_scale = nullptr;
  double* line_delay = nullptr;
  double* intrinsics = nullptr;
  double* distortion = nullptr;
  double* drift = nullptr;
};

}  // namespace

int CornerCameraError::AddFactors(const CameraStream& camera, const Target& target,
                                  const CalibrationVariables& vars,
                                  const CameraErrorOptions& options, EstimatorGraph* graph,
                                  int* skipped_frames) {
  int used = 0;
  *skipped_frames = 0;
  // This camera's own effects carry its prefix (none for the first camera), its clock's drift the
  // clock's, the target's scale none.
  const std::string& cam = vars.camera_prefix;
  const bool rolling_shutter = Estimated(cam + "rolling-shutter"), intrinsics = Estimated(cam + "camera-intrinsics");
  const bool drift = Estimated(vars.clock_prefix + "time-drift");
  const bool with_effects = rolling_shutter || Estimated("target-scale") || intrinsics;
  CameraEffectVariables ev;
  if (with_effects) {
    ev.target_scale = graph->FindOrAddCalibrationVariable("target_scale", "target-scale", {1.0}, "1", Estimated("target-scale"));
    ev.line_delay = graph->FindOrAddCalibrationVariable(cam + "line_delay", cam + "rolling-shutter", {0.0}, "s/row", rolling_shutter);
    ev.intrinsics = graph->FindOrAddCalibrationVariable(cam + "camera.intrinsics", cam + "camera-intrinsics",
                                      camera.model->intrinsics(), "px", intrinsics);
    if (!camera.model->distortion().empty())
      ev.distortion = graph->FindOrAddCalibrationVariable(cam + "camera.distortion_coeffs", cam + "camera-intrinsics",
                                        camera.model->distortion(), "1", intrinsics);
  }
  // Where the drift's time starts: the first camera timestamp of the cameras on this clock.
  const int64_t t_first_ns = DriftOriginNs(camera, vars);
  if (drift) ev.drift = AddTimeDriftVariable(camera, vars, graph);
  for (const CameraFrame& frame : camera.frames) {
    if (frame.corners.empty()) continue;
    std::vector<Eigen::Vector3d> p_target;
    std::vector<Eigen::Vector2d> uv;
    p_target.reserve(frame.corners.size());  // kept by the factor: exactly sized
    uv.reserve(frame.corners.size());
    for (const auto& c : frame.corners) {
      p_target.push_back(target.Point(c.point_id));
      uv.push_back(c.uv);
    }
    const int n = static_cast<int>(uv.size());
    SplineFactorSpec spec;
    spec.time_offset = vars.timeshift_cam_imu;
    spec.offset_center_s = vars.timeshift_center_s;
    spec.offset_padding_s = vars.timeshift_padding_s;
    if (ev.drift) {
      spec.time_drift = ev.drift;
      spec.drift_dt_s = NsToSeconds(frame.t_ns - t_first_ns);
    }
    if (with_effects) {
      spec.terms = {{&vars.pose->spline, frame.t_ns, {0, 1, 2, 3}, true, {}}};
      spec.static_blocks = {{vars.q_cam_imu, 4}, {vars.t_cam_imu, 3}, {ev.target_scale, 1}, {ev.line_delay, 1},
                            {ev.intrinsics, static_cast<int>(camera.model->intrinsics().size())}};
      if (ev.distortion) spec.static_blocks.push_back({ev.distortion, static_cast<int>(camera.model->distortion().size())});
      spec.inner.reset(CameraEffectsCornerError::Create(camera.model, std::move(p_target), std::move(uv),
                                                        options.sigma_px, vars.pose->R_ref));
    } else {
      spec.terms = {{&vars.pose->spline, frame.t_ns, {0}, true, {}}};
      spec.static_blocks = {{vars.q_cam_imu, 4}, {vars.t_cam_imu, 3}};
      spec.inner.reset(CornerReprojectionError::Create(camera.model, std::move(p_target), std::move(uv),
                                                       options.sigma_px, vars.pose->R_ref));
    }
    if (!AddSplineFactor(std::move(spec), options.kind, n, 2, options.sigma_px, graph)) {
      ++*skipped_frames;  // its padded time range leaves the pose spline
      continue;
    }
    ++used;
  }
  return used;
}

}  // namespace vical
