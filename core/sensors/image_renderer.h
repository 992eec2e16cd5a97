#pragma once
// Renderers of simulated camera images, registered by name (PluginRegistry::AddImageRenderer) and
// chosen by a scenario's `camera.renderer`: the simulator's own supersampled renderer
// (core/simulation/render.h) is the default; a plugin may offer its own image formation (the
// direct camera error's, "direct"), so that its model can also be checked against recordings made
// by it. The simulator adds the noise and the hot pixels, the same for every renderer.
#include <cstdint>
#include <memory>
#include <vector>

#include "core/geometry/pose.h"
#include "core/sensors/camera_model.h"
#include "core/sensors/target.h"

namespace vical {

// What a scenario asks of its images (the names of its `camera.render_*` keys).
struct RenderSettings {
  double black = 20, white = 230;  // grey levels of the print's black and white in full light
  double blur_sigma_px = 0;        // defocus: a Gaussian of this sigma on the pixel's own area
  // Uneven light: 1 + gx (x - 1/2) + gy (y - 1/2) with (x, y) the position across the image
  // (render.h's, a light fixed to the camera) or across the pattern (a renderer whose light lives
  // on the target says so), and 1 - vignetting r^2 (r: distance from the image centre over the
  // half diagonal).
  double light_gradient_x = 0, light_gradient_y = 0, vignetting = 0;
  double background = 128;  // where a pixel's ray misses the target plane
};

class ImageRenderer {
 public:
  virtual ~ImageRenderer() = default;
  // The grey levels (row-major, the camera's width x height, before noise and not clipped) of the
  // target seen at the poses T_cam_target spread evenly over the exposure (their midpoints; one
  // pose: no motion blur).
  virtual std::vector<float> Render(const std::vector<Pose>& T_cam_target_over_exposure,
                                    const RenderSettings& settings) const = 0;
};

}  // namespace vical
