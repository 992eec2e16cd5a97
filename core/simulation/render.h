#pragma once
// Renders a target's printed pattern through a camera model: for detector tests with known corners
// and, later, simulated datasets with images. Each pixel averages n x n sub-pixel samples (box
// anti-aliasing); then an optional Gaussian blur and Gaussian noise in grey levels.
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

// T_cam_target with the target's point centroid at `centre_cam` in the camera frame and its printed
// side (+z) facing the camera, then tilted by the rotation vector `tilt` [rad] (camera frame).
Pose TargetFacingCamera(const Target& target, const Eigen::Vector3d& centre_cam, const Eigen::Vector3d& tilt);

}  // namespace vical
