#pragma once
// The point spread function from static images of the target (2017 paper, eq. 22): the J x J
// kernel's parameters (its weights' square roots, or with formation.signed_psf the weights
// themselves), the photometric parameters and each image's pose, estimated
// together from images taken at rest (no motion blur: N = 1, the exposure time unobservable). The
// kernel's scale is not observable (it enters divided by its sum): its centre weight is held at 1
// and the result is reported normalised to max W = 1, as the paper does. Nor is its centroid: a
// kernel shifted by a pixel is an image shifted by a pixel, which the poses take up; the centroid
// is held at the pixel centre (to about 0.01 px: the geometry says where an edge is). The
// photometric parameters are fitted alone first (poses and kernel held), then everything.
#include <memory>
#include <vector>

#include "core/geometry/pose.h"
#include "plugins/camera_errors/direct/formation_render.h"

namespace vical::direct {

struct StaticFrame {
  std::vector<PixelSample> pixels;
  Pose T_target_cam;  // initial (from the corners' PnP); estimated
};

struct PsfEstimate {
  std::vector<double> kernel;        // W, J x J row-major, normalised to max 1
  std::vector<double> kernel_sigma;  // their standard deviations (same normalisation)
  double response_gamma_sigma = 0;   // with estimate_response_gamma (else 0)
  FormationParameters parameters;    // the estimated photometric parameters (psf_parameters: as estimated)
  std::vector<Pose> T_target_cam;    // per frame
  double rms = 0;                    // of the grey-level residuals at the end
  int iterations = 0;
};

struct PsfEstimationOptions {
  FormationOptions formation;      // psf_size and psf_step_px; blur_poses is taken as 1
  double sigma = 2.0;              // grey-level noise, for the kernel's sigmas
  int max_iterations = 100;
  bool estimate_vignetting = false;
  bool estimate_response_gamma = false;  // else held at the initial parameters' response_gamma
  bool estimate_response_offset = true;  // else held at the initial parameters' response_offset
  void Check() const;
};

// Throws vical::Error when there is no frame, a frame has no pixels, or the solver fails.
PsfEstimate EstimatePsf(const std::vector<StaticFrame>& frames, std::shared_ptr<const RayTable> rays,
                        std::shared_ptr<const TargetTexture> texture, const FormationParameters& initial,
                        const PsfEstimationOptions& options);

}  // namespace vical::direct
