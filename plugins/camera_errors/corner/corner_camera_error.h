#pragma once
// Camera error "corner": reprojection of detected target corners, one factor per frame
// (2013 paper, eq. 11a), with the time offset inside the spline evaluation and temporal padding
// (section IV) so the factor's knots stay fixed while the offset changes.
#include "core/estimator/models.h"

namespace vical {

class CornerCameraError final : public CameraError {
 public:
  std::string name() const override { return "corner"; }
  int AddFactors(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                 const CameraErrorOptions& options, EstimatorGraph* graph,
                 int* skipped_frames) override;
};

}  // namespace vical
