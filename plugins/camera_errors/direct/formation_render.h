#pragma once
// Whole images rendered with the direct error's own image formation (image_formation.h): for the
// simulator's images of a direct calibration, the report's rendered frames, and the tests. (The
// tests check it against core/simulation/render.h, an independent renderer: point samples of
// Target::Reflectance, Gaussian defocus.)
#include <memory>
#include <vector>

#include "core/geometry/pose.h"
#include "core/sensors/camera_model.h"
#include "core/sensors/image_renderer.h"
#include "plugins/camera_errors/direct/image_formation.h"

namespace vical::direct {

// The photometric parameters' values (the estimator's blocks, image_formation.h's order).
struct FormationParameters {
  double illumination[kIlluminationSize] = {200, 0, 0, 0, 0, 0};
  double reflectance_black = 0.1;
  double response_offset = 10;
  std::vector<double> psf_parameters;  // J x J; empty: all 1 (a box of J mu pixels)
  double vignetting[kVignettingSize] = {0, 0};
  double response_gamma = 1;  // 1: a linear response
};

// (h_x, h_y) of `px` (at its u, v) seen at T_target_cam, into px->half_footprint_x_m and _y_m: the half-widths along the target's x and y of
// the box whose second moments along those axes are those of the patch one mu x mu sub-sample
// covers there. That patch is the parallelogram mu (s a + t b), s, t in [-1/2, 1/2], with a and b
// one pixel along u and v on the target; its variance along x is mu^2 (a_x^2 + b_x^2) / 12 and a
// box's h_x^2 / 3, so h_x = mu |(a_x, b_x)| / 2. The print's edges run along x and y, and an edge
// along x sees the footprint only through its spread along y: so a tilted view's foreshortening
// blurs each edge as the pixel does. (The square of the patch's area, the same for both axes, was
// too narrow across the foreshortened direction and too wide along the other by 1 / sqrt(cos)
// each: for a view 40 degrees from the target's normal a variance error of 0.02 px^2 at mu = 1,
// more than the motion blur of 1 ms holds.) False where the pixel's ray misses the target plane or
// the table has no ray there.
bool FootprintHalfWidths(const RayTable& table, const Pose& T_target_cam, double psf_step_px, PixelSample* px);

// Whether `px`, seen at T_target_cam with its sub-sample footprint's half-widths (FootprintHalfWidths),
// looks at the printed pattern or within `margin_px` pixels of it (its blurred edge): beyond, a real
// board ends at an unknown white margin and then the room, which the texture (white to infinity)
// does not know. Seen on EuRoC's frames: a capture hull reaching 12 % past the corners took in the
// room below the board, and the residual RMS of a fitted frame rose from 12.5 to 17.6 levels.
bool SeesPattern(const RayTable& table, const TargetTexture& texture, const PixelSample& px, const Pose& T_target_cam,
                 double psf_step_px, double margin_px);

// Every pixel of the table's camera through PredictIntensity with the target at the poses
// `T_target_cam` (N = their number, spaced over the exposure), footprints from the middle pose;
// `background` where a pixel's ray misses the target plane. Row-major grey levels, not clipped.
std::vector<float> RenderFormation(const RayTable& rays, const TargetTexture& texture,
                                   const std::vector<Pose>& T_target_cam, const FormationParameters& parameters,
                                   const FormationOptions& options, double background = 128);

// A J x J defocus kernel's weights W at spacing mu: a pixel's box blurred by a Gaussian of sigma
// [px] (0: the box alone), sampled at the kernel's points, max 1 (as parameters: KernelParameters).
std::vector<double> DefocusKernel(int J, double mu, double sigma_px);

// The simulator's renderer "direct" (core/sensors/image_renderer.h): RenderFormation with the
// scenario's settings as the direct error's parameters: white as a0, the light gradients across
// the pattern (a light on the target, not on the camera as in render.h), black / white as rho_b,
// no offset, the defocus as DefocusKernel, vignetting -v r^2. Its own kernel size and spacing
// (`options`; blur_poses is the number of poses given).
class FormationImageRenderer final : public ImageRenderer {
 public:
  FormationImageRenderer(const CameraModel& camera, const Target& target, const FormationOptions& options);
  std::vector<float> Render(const std::vector<Pose>& T_cam_target_over_exposure, const RenderSettings& settings) const override;

 private:
  std::shared_ptr<const RayTable> rays_;
  std::shared_ptr<const TargetTexture> texture_;
  FormationOptions options_;
};

}  // namespace vical::direct
