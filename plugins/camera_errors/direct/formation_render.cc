#include "plugins/camera_errors/direct/formation_render.h"

#include <algorithm>
#include <cmath>

#include <array>
#include <cmath>

namespace vical::direct {

bool FootprintHalfWidths(const RayTable& table, const Pose& T_target_cam, double psf_step_px, PixelSample* px) {
  if (!table.ok(px->u, px->v)) return false;
  const float* ray = table.rays(px->u, px->v);
  // The target point of a ray, and its derivative along the ray's pixel derivatives.
  auto meet = [&](const Eigen::Vector3d& r, Eigen::Vector2d* p) {
    const Eigen::Vector3d d = T_target_cam.R * r;
    const double s = -T_target_cam.t.z() / d.z();
    if (!(s > 0)) return false;
    *p = (T_target_cam.t + s * d).head<2>();
    return true;
  };
  const Eigen::Vector3d r(ray[0], ray[1], ray[2]), du(ray[3], ray[4], ray[5]), dv(ray[6], ray[7], ray[8]);
  Eigen::Vector2d p0, pu, pv;
  if (!meet(r, &p0) || !meet(r + du, &pu) || !meet(r + dv, &pv)) return false;
  const Eigen::Vector2d a = pu - p0, b = pv - p0;  // one pixel along u and v, on the target
  px->half_footprint_x_m = static_cast<float>(0.5 * psf_step_px * std::hypot(a.x(), b.x()));
  px->half_footprint_y_m = static_cast<float>(0.5 * psf_step_px * std::hypot(a.y(), b.y()));
  return px->half_footprint_x_m > 0 && px->half_footprint_y_m > 0;
}

bool SeesPattern(const RayTable& table, const TargetTexture& texture, const PixelSample& px, const Pose& T_target_cam,
                 double psf_step_px, double margin_px) {
  if (!table.ok(px.u, px.v)) return false;
  const float* ray = table.rays(px.u, px.v);
  const Eigen::Vector3d d = T_target_cam.R * Eigen::Vector3d(ray[0], ray[1], ray[2]);
  const double s = -T_target_cam.t.z() / d.z();
  if (!(s > 0)) return false;
  const Eigen::Vector2d x = (T_target_cam.t + s * d).head<2>();
  // A pixel's extent on the target along x and y: 2 h / mu.
  const double mx = margin_px * 2 * px.half_footprint_x_m / psf_step_px;
  const double my = margin_px * 2 * px.half_footprint_y_m / psf_step_px;
  return x.x() >= texture.x_min() - mx && x.x() <= texture.x_max() + mx && x.y() >= texture.y_min() - my &&
         x.y() <= texture.y_max() + my;
}

std::vector<float> RenderFormation(const RayTable& table, const TargetTexture& texture,
                                   const std::vector<Pose>& T_target_cam, const FormationParameters& p,
                                   const FormationOptions& options, double background) {
  options.Check();
  if (T_target_cam.empty()) VICAL_THROW("direct render: no pose to render");
  FormationOptions o = options;
  o.blur_poses = static_cast<int>(T_target_cam.size());
  std::vector<double> weights = p.psf_parameters;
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
  const int w = table.width(), h = table.height();
  std::vector<float> image(static_cast<size_t>(w) * h, static_cast<float>(background));
  // Far from the pattern (beyond the kernel's reach and the motion over the exposure, taken as at
  // most `far_px`) the print is plain white: one sample at the middle pose gives the same.
  FormationOptions plain = o;
  plain.psf_size = 1, plain.blur_poses = 1;
  const double one = 1.0;
  const double* middle_R = R_ptr[T_target_cam.size() / 2];
  const double* middle_t = t_ptr[T_target_cam.size() / 2];
  const double far_px = 0.5 * o.psf_size * o.psf_step_px + 12;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      PixelSample px;
      px.u = static_cast<uint16_t>(u), px.v = static_cast<uint16_t>(v);
      if (!FootprintHalfWidths(table, middle, o.psf_step_px, &px)) continue;
      double b = 0;
      const bool near = SeesPattern(table, texture, px, middle, o.psf_step_px, far_px);
      const bool ok = near ? PredictIntensity<double>(px, table, o, texture, frame, R_ptr.data(), t_ptr.data(), p.illumination,
                                                      p.reflectance_black, p.response_offset, weights.data(), p.vignetting, p.response_gamma, &b)
                           : PredictIntensity<double>(px, table, plain, texture, frame, &middle_R, &middle_t, p.illumination,
                                                      p.reflectance_black, p.response_offset, &one, p.vignetting, p.response_gamma, &b);
      if (ok) image[static_cast<size_t>(v) * w + u] = static_cast<float>(b);
    }
  return image;
}

std::vector<double> DefocusKernel(int J, double mu, double sigma_px) {
  auto profile = [&](double x) {
    if (sigma_px <= 0) return std::abs(x) < 0.5 - 1e-9 ? 1.0 : std::abs(x) < 0.5 + 1e-9 ? 0.5 : 0.0;
    const double s = std::sqrt(2.0) * sigma_px;
    return 0.5 * (std::erf((x + 0.5) / s) - std::erf((x - 0.5) / s));
  };
  std::vector<double> W;
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < J; ++i) W.push_back(profile(mu * (i - 0.5 * (J - 1))) * profile(mu * (j - 0.5 * (J - 1))));
  const double top = *std::max_element(W.begin(), W.end());
  for (double& w : W) w /= top;
  return W;
}

FormationImageRenderer::FormationImageRenderer(const CameraModel& camera, const Target& target, const FormationOptions& options)
    : rays_(std::make_shared<RayTable>(camera)), texture_(std::make_shared<TargetTexture>(target)), options_(options) {
  options_.Check();
}

std::vector<float> FormationImageRenderer::Render(const std::vector<Pose>& T_cam_target, const RenderSettings& s) const {
  FormationParameters p;
  // The light on the target: its gradients across the pattern's half extent (x, y in [-1, 1]).
  p.illumination[0] = s.white;
  p.illumination[1] = 0.5 * s.light_gradient_x * s.white;
  p.illumination[2] = 0.5 * s.light_gradient_y * s.white;
  p.reflectance_black = s.black / s.white;
  p.response_offset = 0;
  p.psf_parameters = KernelParameters(DefocusKernel(options_.psf_size, options_.psf_step_px, s.blur_sigma_px), options_.signed_psf);
  p.vignetting[0] = -s.vignetting;
  std::vector<Pose> T_target_cam;
  for (const Pose& T : T_cam_target) T_target_cam.push_back(T.Inverse());
  FormationOptions o = options_;
  o.blur_poses = static_cast<int>(std::min<size_t>(T_target_cam.size(), 32));
  if (T_target_cam.size() > 32) VICAL_THROW("direct render: " << T_target_cam.size() << " poses over the exposure (at most 32)");
  return RenderFormation(*rays_, *texture_, T_target_cam, p, o, s.background);
}

}  // namespace vical::direct
