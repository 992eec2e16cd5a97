#pragma once
// Camera error "corner": reprojection of detected target corners, one factor per frame
// (2013 paper, eq. 11a), with the time offset inside the spline evaluation and temporal padding
// (section IV) so the factor's knots stay fixed while the offset changes.
//
// Its camera-side effects (../shared/formats.md), each with its parameters as calibration
// variables whose group is the effect's name:
//   time-drift         timeshift_drift [s/s]: the camera clock's rate error; the frame at camera
//                      time t_cam is taken at t_cam + timeshift_cam_imu + timeshift_drift (t_cam -
//                      t_cam_first) (SplineFactor's drift block);
//   rolling-shutter    line_delay [s/row]: row v is exposed at t_cam + line_delay (v - height/2);
//   target-scale       target_scale: the printed target is target.yaml's scaled by it;
//   camera-intrinsics  camera.intrinsics, camera.distortion_coeffs, from the camchain's values.
// The last three use CameraEffectsCornerError (core/estimator/functors/camera_effects_corner_error.h)
// with all three present, those not estimated held at their neutral values; without them the
// lighter CornerReprojectionError is used.
#include "core/estimator/models.h"

namespace vical {

class CornerCameraError final : public CameraError {
 public:
  std::string name() const override { return "corner"; }
  std::vector<EffectInfo> DescribeEffects() const override;
  int AddFactors(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                 const CameraErrorOptions& options, EstimatorGraph* graph,
                 int* skipped_frames) override;
};

}  // namespace vical
