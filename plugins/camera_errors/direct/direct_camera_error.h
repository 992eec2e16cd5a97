#pragma once
// Camera error "direct": the images' grey levels predicted by rendering the target through the
// camera along the trajectory during the exposure (2017 paper, section II-F; image_formation.h),
// one factor per frame over the pixels the detection pass kept (DataSourceRequest::pixel_capture),
// its rows reduced by QR to a fixed size (SplineFactor). It starts from the corner calibration's
// optimum (II-H: starts_from() "corner"), from which Prepare estimates the PSF on the recording's
// static frames.
//
// Variables (../shared/formats.md names; a rig's further cameras' with their prefix):
//   illumination [levels] (6)     eq. 19's polynomial on the target, always estimated
//   reflectance_black [1]         the black print's reflectance (the target's: shared by cameras)
//   exposure_time [s]             effect exposure-time; else held at direct.exposure_time_s
//   vignetting [1] (2)            effect vignetting; neutral 0
//   response_offset [levels]      effect response-offset; neutral 0 (with uniform light it trades
//                                 off with reflectance_black)
//   response_gamma [1]            effect response-gamma; else held at direct.response_gamma (1:
//                                 linear; sRGB-encoded images about 2.2)
//   psf [1] (J*J)                 the kernel's square-root weights, or with direct.psf_signed its
//                                 weights (reported as the kernel, max 1):
//                                 with effect psf estimated with every frame (psf_gauge.h holds
//                                 its scale and centroid), else held at the static frames'
//                                 estimate (or direct.psf, or the default kernel)
// and the corner error's time-drift.
#include <map>
#include <memory>

#include "core/estimator/models.h"

namespace vical {
namespace direct {
class RayTable;
}

class DirectCameraError final : public CameraError {
 public:
  std::string name() const override { return "direct"; }
  std::vector<EffectInfo> DescribeEffects() const override;
  std::string factor_kind() const override { return "direct"; }
  bool uses_pixels() const override { return true; }
  std::string starts_from() const override { return "corner"; }
  std::string NotScoreTestable(const std::string& effect, const CameraErrorOptions& options) const override;
  void Prepare(const CameraStream& camera, const Target& target, const CalibrationVariables& fitted,
               const CameraErrorOptions& options, const std::function<void(const std::string&)>& warn) override;
  int AddFactors(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                 const CameraErrorOptions& options, EstimatorGraph* graph, int* skipped_frames) override;
  // Image | rendering | difference of kFigureFrames frames (the slowest, a middling and the fastest
  // in the image) and the outlying pixels: used by at least kMinUses frames and beyond the Huber
  // threshold (direct.huber_sigmas, else 3 sigmas) in at least 80 % of them.
  CameraErrorFindings Findings(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                               const EstimatorGraph& graph, const CameraErrorOptions& options) const override;
  static constexpr int kFigureFrames = 3;
  static constexpr int kMinUses = 5;

  // What Prepare found for a camera (by name).
  struct Prepared {
    std::vector<double> psf_parameters;  // J x J
    std::string psf_source;                // "static frames", "profile", "default"
    int static_frames = 0;
    double psf_rms_levels = 0;             // the static frames' grey-level RMS after the PSF fit
    double illumination[6] = {0, 0, 0, 0, 0, 0};
    double reflectance_black = 0, response_offset = 0;
  };
  const Prepared* prepared(const std::string& camera) const;

 private:
  // The camera's ray table, made once (Findings, const, uses it too).
  std::shared_ptr<const direct::RayTable> Rays(const CameraStream& camera) const;
  std::map<std::string, Prepared> prepared_;
  mutable std::map<const CameraModel*, std::shared_ptr<const direct::RayTable>> rays_;
};

}  // namespace vical
