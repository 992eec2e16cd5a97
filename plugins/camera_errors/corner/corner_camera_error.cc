// The autodiff instantiation of CornerReprojectionError lives in this translation unit.
#include "plugins/camera_errors/corner/corner_camera_error.h"

#include "core/estimator/functors/corner_reprojection_error.h"
#include "core/estimator/spline_factor.h"

namespace vical {

int CornerCameraError::AddFactors(const CameraStream& camera, const Target& target,
                                  const CalibrationVariables& vars,
                                  const CameraErrorOptions& options, EstimatorGraph* graph,
                                  int* skipped_frames) {
  int used = 0;
  *skipped_frames = 0;
  for (const CameraFrame& frame : camera.frames) {
    if (frame.corners.empty()) continue;
    std::vector<Eigen::Vector3d> p_target;
    std::vector<Eigen::Vector2d> uv;
    for (const auto& c : frame.corners) {
      p_target.push_back(target.Point(c.point_id));
      uv.push_back(c.uv);
    }
    const int n = static_cast<int>(uv.size());
    SplineFactorSpec spec;
    spec.terms = {{&vars.pose->spline, frame.t_ns, {0}, true, {}}};
    spec.static_blocks = {{vars.q_cam_imu, 4}, {vars.t_cam_imu, 3}};
    spec.time_offset = vars.timeshift_cam_imu;
    spec.offset_center_s = vars.timeshift_center_s;
    spec.offset_padding_s = vars.timeshift_padding_s;
    spec.inner.reset(CornerReprojectionError::Create(camera.model, std::move(p_target),
                                                     std::move(uv), options.sigma_px,
                                                     vars.pose->R_ref));
    if (!AddSplineFactor(std::move(spec), "reprojection", n, 2, options.sigma_px, graph)) {
      ++*skipped_frames;  // its padded time range leaves the pose spline
      continue;
    }
    ++used;
  }
  return used;
}

}  // namespace vical
