#include "plugins/camera_errors/direct/formation_render.h"

#include <array>
#include <cmath>

namespace vical::direct {

bool FootprintHalfSide(const PixelSample& px, const Pose& T_target_cam, double psf_step_px, float* half_side_m) {
  // The target point of a ray, and its derivative along the ray's pixel derivatives.
  auto meet = [&](const Eigen::Vector3d& r, Eigen::Vector2d* p) {
    const Eigen::Vector3d d = T_target_cam.R * r;
    const double s = -T_target_cam.t.z() / d.z();
    if (!(s > 0)) return false;
    *p = (T_target_cam.t + s * d).head<2>();
    return true;
  };
  const Eigen::Vector3d r(px.ray[0], px.ray[1], px.ray[2]), du(px.ray_du[0], px.ray_du[1], px.ray_du[2]),
      dv(px.ray_dv[0], px.ray_dv[1], px.ray_dv[2]);
  Eigen::Vector2d p0, pu, pv;
  if (!meet(r, &p0) || !meet(r + du, &pu) || !meet(r + dv, &pv)) return false;
  const Eigen::Vector2d a = pu - p0, b = pv - p0;  // one pixel along u and v, on the target
  const double area = std::abs(a.x() * b.y() - a.y() * b.x()) * psf_step_px * psf_step_px;
  *half_side_m = static_cast<float>(0.5 * std::sqrt(area));
  return *half_side_m > 0;
}

float ImageRadius2(double u, double v, int width, int height) {
  const double cu = 0.5 * (width - 1), cv = 0.5 * (height - 1);
  const double half_diagonal2 = 0.25 * (double(width) * width + double(height) * height);
  return static_cast<float>(((u - cu) * (u - cu) + (v - cv) * (v - cv)) / half_diagonal2);
}

std::vector<float> RenderFormation(const CameraModel& camera, const TargetTexture& texture,
                                   const std::vector<Pose>& T_target_cam, const FormationParameters& p,
                                   const FormationOptions& options, double background) {
  options.Check();
  if (T_target_cam.empty()) VICAL_THROW("direct render: no pose to render");
  FormationOptions o = options;
  o.blur_poses = static_cast<int>(T_target_cam.size());
  std::vector<double> weights = p.psf_sqrt_weights;
  if (weights.empty()) weights.assign(o.psf_weights(), 1.0);
  if (static_cast<int>(weights.size()) != o.psf_weights())
    VICAL_THROW("direct render: " << weights.size() << " PSF weights for a " << o.psf_size << " x " << o.psf_size << " kernel");
  std::vector<std::array<double, 9>> R(T_target_cam.size());
  std::vector<const double*> R_ptr, t_ptr;
  for (size_t n = 0; n < T_target_cam.size(); ++n) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R[n].data()) = T_target_cam[n].R;
    R_ptr.push_back(R[n].data());
    t_ptr.push_back(T_target_cam[n].t.data());
  }
  const Pose& middle = T_target_cam[T_target_cam.size() / 2];
  const IlluminationFrame frame = IlluminationFrame::Of(texture);
  const int w = camera.width(), h = camera.height();
  std::vector<float> image(static_cast<size_t>(w) * h, static_cast<float>(background));
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      PixelSample px;
      px.u = static_cast<float>(u), px.v = static_cast<float>(v);
      if (!SampleRays(camera, u, v, &px) || !FootprintHalfSide(px, middle, o.psf_step_px, &px.half_footprint_m)) continue;
      px.radius2 = ImageRadius2(u, v, w, h);
      double b = 0;
      if (PredictIntensity<double>(px, o, texture, frame, R_ptr.data(), t_ptr.data(), p.illumination, p.reflectance_black,
                                   p.response_offset, weights.data(), p.vignetting, &b))
        image[static_cast<size_t>(v) * w + u] = static_cast<float>(b);
    }
  return image;
}

}  // namespace vical::direct
