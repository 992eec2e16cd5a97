#pragma once
// Renders a target's printed pattern through a camera model: for detector tests with known corners
// and, later, simulated datasets with images. Each pixel averages n x n sub-pixel samples (box
// anti-aliasing); then an optional Gaussian blur (defocus), uneven light and Gaussian noise in grey
// levels. Motion blur: given the target's poses at evenly spaced instants of the exposure, each of a
// pixel's samples sees the target at one of them, so a pixel integrates over the exposure.
#include <cstdint>
#include <vector>

#include "core/geometry/pose.h"
#include "core/sensors/camera_model.h"
#include "core/sensors/image.h"
#include "core/sensors/target.h"

namespace vical {

struct RenderOptions {
  int supersampling = 4;       // n x n samples per pixel
  double blur_sigma_px = 0.0;  // Gaussian blur after sampling (0: none)
  double noise_sigma = 0.0;    // grey levels
  double black = 20, white = 230;  // grey levels of the pattern's black and white
  double background = 128;     // where a pixel's ray misses the target plane
  // Uneven light: the grey level is scaled by 1 + gx (u / width - 1/2) + gy (v / height - 1/2)
  // (a light from one side), and by 1 - vignetting r^2 (r: distance from the centre over the half
  // diagonal).
  double light_gradient_x = 0, light_gradient_y = 0, vignetting = 0;
  uint64_t seed = 1;
  void Check() const;
};

struct RenderedImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;  // row-major, 8-bit grey
  ImageView view() const;
};

// Rays through the pixel corners (u - 0.5, v - 0.5) of a camera, computed once per camera: the
// samples of a pixel interpolate them bilinearly (the distortion is smooth on a pixel's scale).
struct PixelRays {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3d> rays;  // (width + 1) x (height + 1), unit depth
  std::vector<uint8_t> ok;            // undistortion converged
};
PixelRays ComputePixelRays(const CameraModel& camera);

// T_cam_target maps target points into the camera frame. Throws vical::Error if the target cannot
// be rendered (Target::Reflectance negative).
RenderedImage RenderTarget(const PixelRays& rays, const Target& target, const Pose& T_cam_target,
                           const RenderOptions& options = {});
RenderedImage RenderTarget(const CameraModel& camera, const Target& target, const Pose& T_cam_target,
                           const RenderOptions& options = {});
// Motion blur: T_cam_target at evenly spaced instants over the exposure (at least one). Sample s of
// a pixel's n x n sees pose (k s mod n^2 + pixel offset) mod count, k a lattice rule's multiplier
// that scrambles the instant against the sample's place in the pixel; with count = n^2 every pixel
// sees every pose once.
RenderedImage RenderTargetDuringExposure(const PixelRays& rays, const Target& target,
                                         const std::vector<Pose>& T_cam_target_over_exposure,
                                         const RenderOptions& options = {});

// T_cam_target with the target's point centroid at `centre_cam` in the camera frame and its printed
// side (+z) facing the camera, then tilted by the rotation vector `tilt` [rad] (camera frame).
Pose TargetFacingCamera(const Target& target, const Eigen::Vector3d& centre_cam, const Eigen::Vector3d& tilt);

}  // namespace vical
