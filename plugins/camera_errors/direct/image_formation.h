#pragma once
// Image formation of the direct camera error (2017 paper, section II-F, eqs. 11-23): the grey level
// a pixel records, predicted from the target's poses during the exposure and the photometric
// parameters. Written once, templated on the scalar: the cost functor, the simulator's renderer
// and the tests all evaluate this function.
//
//   B(p) = o + V(p) / (N sum_ij W_ij) * sum_n sum_ij W_ij alpha(X_ijn) rho(X_ijn; h_ijn)
//
// - Geometry (eqs. 12-15, for any central camera): the ray of sub-sample (i, j) of pixel p,
//   r_ij = r(p) + mu (i - (J-1)/2) dr/du + mu (j - (J-1)/2) dr/dv (the camera model's lens, not an
//   undistorted image: rays are the camera plugin's Unproject, linearised over the pixel), meets
//   the target plane z = 0 at X_ijn = t + s R r_ij, s = -t_z / (R r_ij)_z, with (R, t) =
//   T_target_cam at pose n of N spaced evenly over the exposure (eq. 21; the poses come from the
//   spline at t + d + t_e ExposureFraction(n, N), the exposure centred on the stamp). The poses are
//   the midpoints of N equal parts of the exposure: eq. 21's t_0 + n t_e / (N-1) puts them at both
//   ends too, a blur wider by sqrt((N+1)/(N-1)) for the same t_e (12 % at N = 9, measured: t_e
//   came out 2.67 ms for a true 3 ms), which the estimate then takes out of t_e.
// - Motion within a pose's share: each pose stands for the motion over its part t_e / N of the
//   exposure, so its sample's box on the target is smeared over that motion (PoseShare: the point's
//   travel between the neighbouring poses; SmearedHalfWidth: the box with the smeared box's second
//   moment along each of the print's axes). The poses' spread and their shares' smear then add up to
//   the exposure's second moment (t_e^2 / 12 times the speed squared) for any N, where the
//   midpoints alone fall short by 1/N^2, and the estimate no longer depends on N: on one sharp
//   frame (ExposureTimeFromTheMotionBlurOfOneFrame, render.h's 24-instant blur of 3 ms) t_e read
//   2.9838 and 2.9846 ms at N = 5 and 17 with the smear, 3.024, 2.996, 2.988 and 2.985 ms at N =
//   5, 9, 17 and 32 without it (the same limit, reached by the midpoints as 1/N^2).
// - Reflectance (eqs. 17-18): white 1, black rho_b (estimated), box-filtered over the sub-sample's
//   footprint on the target (a box of half-widths h_x, h_y along the print's axes with the
//   footprint's second moments, fixed per pixel when it is selected: FootprintHalfWidths in
//   formation_render.h, target_texture.h), smeared as above.
// - Illumination (eq. 19): alpha = a0 + a1 x + a2 y + a3 x^2 + a4 y^2 + a5 x y, with (x, y) the
//   target point relative to the pattern's centre in units of its half extent (the paper's
//   polynomial in better-conditioned units).
// - PSF (eq. 20): a J x J kernel at spacing mu [px], W_ij = w_ij^2 from the estimated square roots
//   w (positive weights, eq. 22's parametrisation), or with `signed_psf` W_ij = w_ij: weights of
//   either sign, for images a camera's processing sharpened (a phone's, a webcam's: edges that
//   undershoot on the dark side and overshoot on the bright one, which no positive kernel makes).
//   The kernel enters divided by its sum, so its scale is not a parameter (the paper normalises to
//   max W = 1 instead, which the report shows; the brightness it leaves is carried by a0 either way).
// - Exposure (eq. 21): the mean over the N poses. The paper's factor t_e / N would make the image
//   black at the initial t_e = 0; brightness is a0's, t_e only spreads the poses.
// - Vignetting (effect "vignetting"; neutral 0): V = 1 + v0 r^2 + v1 r^4, r the distance from the
//   image centre over the half diagonal.
// - Response (eq. 23 and beyond): I = o + S (L / S)^(1 / gamma), L the linear prediction above, S
//   = 255 levels (a 16-bit image's levels are on the 8-bit scale), offset o. gamma = 1 (the
//   paper's): linear, slope 1 (any slope is a0's). Effect "response-gamma": images a camera encoded
//   for display (a phone's, a webcam's: sRGB, about 2.2), whose bright regions look dilated to a
//   linear model (an edge's 50 % crossing moves towards the dark side).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/util/error.h"
#include "plugins/camera_errors/direct/target_texture.h"

namespace vical::direct {

constexpr int kIlluminationSize = 6;
constexpr int kVignettingSize = 2;
constexpr double kResponseFullScale = 255.0;  // S [levels]
// Linear predictions at or below this [levels] are taken at it by a gamma curve (no power of a
// negative number; a real image's black is far above it), and left as they are at gamma = 1.
constexpr double kResponseFloor = 1e-3;

// The response curve S (L / S)^(1 / gamma) of a linear prediction L [levels] (offset excluded).
template <typename T>
T ResponseCurve(const T& L, const T& gamma) {
  using std::pow;
  if (!(RealPart(L) > kResponseFloor)) return RealPart(gamma) == 1.0 ? L : T(kResponseFloor);
  return kResponseFullScale * pow(L / kResponseFullScale, 1.0 / gamma);
}

struct FormationOptions {
  int psf_size = 5;          // J: the kernel has J x J samples
  double psf_step_px = 0.5;  // mu: their spacing [px]
  int blur_poses = 5;        // N: poses over the exposure; 1: no motion blur
  bool signed_psf = false;   // W = w (either sign) instead of w^2
  void Check() const {
    if (psf_size < 1 || psf_size > 15) VICAL_THROW("direct: psf_size " << psf_size << " must be 1 to 15");
    if (!(psf_step_px > 0 && psf_step_px <= 2)) VICAL_THROW("direct: psf_step_px " << psf_step_px << " must be in (0, 2]");
    if (blur_poses < 1 || blur_poses > 32) VICAL_THROW("direct: blur_poses " << blur_poses << " must be 1 to 32");
  }
  int psf_weights() const { return psf_size * psf_size; }
};

// A kernel weight W from its parameter w, and dW/dw.
template <typename T>
T KernelWeight(const T& w, bool signed_psf) {
  return signed_psf ? w : w * w;
}
inline double KernelWeightSlope(double w, bool signed_psf) { return signed_psf ? 1.0 : 2.0 * w; }

// The parameters w of a kernel W (any scale; taken to max W = 1): square roots, or W itself for a
// signed kernel (an unsigned kernel's negative weights become 0).
inline std::vector<double> KernelParameters(const std::vector<double>& W, bool signed_psf) {
  double top = 0;
  for (double x : W) top = std::max(top, x);
  std::vector<double> w;
  for (double x : W) w.push_back(top > 0 ? (signed_psf ? x / top : std::sqrt(std::max(0.0, x / top))) : 1.0);
  return w;
}

// The kernel W of parameters w, normalised to max W = 1 (the paper's and the report's form).
inline std::vector<double> KernelWeights(const std::vector<double>& w, bool signed_psf) {
  std::vector<double> W;
  double top = 0;
  for (double x : w) W.push_back(KernelWeight(x, signed_psf)), top = std::max(top, W.back());
  if (top > 0)
    for (double& x : W) x /= top;
  return W;
}

// The time of pose n of N over an exposure t_e, as a fraction of t_e from its centre: the midpoint
// of its N-th part, (n + 1/2) / N - 1/2.
inline double ExposureFraction(int n, int N) { return (n + 0.5) / N - 0.5; }

// Where a target point is in the illumination polynomial's units.
struct IlluminationFrame {
  double cx = 0, cy = 0;  // the pattern's centre [m]
  double half_extent = 1;  // [m]
  static IlluminationFrame Of(const TargetTexture& t) {
    return {0.5 * (t.x_min() + t.x_max()), 0.5 * (t.y_min() + t.y_max()),
            0.5 * std::max(t.x_max() - t.x_min(), t.y_max() - t.y_min())};
  }
};

// The rays of every pixel of one camera, computed once from its model (Unproject at the pixel
// centre and half a pixel either side): the ray through the centre and its derivatives along u and
// v, 36 bytes per pixel shared by every frame, so that a frame keeps only its pixels' positions and
// levels. The lens is smooth on a pixel's scale, so the sub-samples' rays are linear in the offset.
class RayTable {
 public:
  template <typename Camera>
  explicit RayTable(const Camera& camera) : width_(camera.width()), height_(camera.height()) {
    VICAL_CHECK(width_ > 0 && height_ > 0 && width_ <= 65535 && height_ <= 65535);
    data_.assign(static_cast<size_t>(width_) * height_ * 9, 0.0f);
    ok_.assign(static_cast<size_t>(width_) * height_, 0);
    for (int v = 0; v < height_; ++v)
      for (int u = 0; u < width_; ++u) {
        Eigen::Vector3d r, ru0, ru1, rv0, rv1;
        if (!camera.Unproject({double(u), double(v)}, &r) || !camera.Unproject({u - 0.5, double(v)}, &ru0) ||
            !camera.Unproject({u + 0.5, double(v)}, &ru1) || !camera.Unproject({double(u), v - 0.5}, &rv0) ||
            !camera.Unproject({double(u), v + 0.5}, &rv1))
          continue;
        float* d = &data_[(static_cast<size_t>(v) * width_ + u) * 9];
        for (int k = 0; k < 3; ++k) {
          d[k] = static_cast<float>(r[k]);
          d[3 + k] = static_cast<float>(ru1[k] - ru0[k]);
          d[6 + k] = static_cast<float>(rv1[k] - rv0[k]);
        }
        ok_[static_cast<size_t>(v) * width_ + u] = 1;
      }
  }
  int width() const { return width_; }
  int height() const { return height_; }
  // Whether the model unprojects pixel (u, v) and its neighbourhood.
  bool ok(int u, int v) const { return u >= 0 && v >= 0 && u < width_ && v < height_ && ok_[static_cast<size_t>(v) * width_ + u]; }
  // Its ray, d ray / du and d ray / dv (3 floats each, camera frame). Precondition: ok(u, v).
  const float* rays(int u, int v) const { return &data_[(static_cast<size_t>(v) * width_ + u) * 9]; }
  // (distance from the image centre / half the diagonal)^2, the vignetting's r^2.
  double radius2(int u, int v) const {
    const double cu = 0.5 * (width_ - 1), cv = 0.5 * (height_ - 1);
    return ((u - cu) * (u - cu) + (v - cv) * (v - cv)) / (0.25 * (double(width_) * width_ + double(height_) * height_));
  }
  size_t bytes() const { return data_.size() * sizeof(float) + ok_.size(); }

 private:
  int width_, height_;
  std::vector<float> data_;   // 9 per pixel, row-major
  std::vector<uint8_t> ok_;
};

// One pixel the error uses: 16 bytes, all that is kept of an image (the recording is never held).
struct PixelSample {
  uint16_t u = 0, v = 0;         // column, row (its rays: RayTable)
  float measured = 0;            // grey level
  float half_footprint_x_m = 0;  // (h_x, h_y): half-widths of a sub-sample's box on the target
  float half_footprint_y_m = 0;  // (FootprintHalfWidths, formation_render.h)
};

// Pose n's share of the motion: the sub-sample's point on the target moves over the n-th of the N
// equal parts of the exposure by about (X_hi - X_lo) / (hi - lo), from its points at the poses
// before and after (one-sided at the ends; N = 1 has no motion: scale 0).
struct PoseShare {
  int lo, hi;
  double scale;
  static PoseShare Of(int n, int N) {
    if (N == 1) return {0, 0, 0.0};
    const int lo = std::max(n - 1, 0), hi = std::min(n + 1, N - 1);
    return {lo, hi, 1.0 / (hi - lo)};
  }
};

// The half-width of a box with the second moment of a box of half-width h smeared uniformly over
// a motion `share` along its axis: h^2 / 3 + share^2 / 12 = h'^2 / 3.
template <typename T>
T SmearedHalfWidth(double h, const T& share) {
  using std::sqrt;
  return sqrt(h * h + 0.25 * share * share);
}

// The predicted grey level of `px` (the equation above), its rays from `table`. `R_target_cam[n]` (9 values, row-major)
// and `t_target_cam[n]` (3) for n < N; illumination a (6), rho_b, o, the J x J kernel parameters w
// (row j, column i), vignetting v (2), the response's gamma. False where a sub-sample's ray does not meet the target plane
// in front of the camera.
template <typename T>
bool PredictIntensity(const PixelSample& px, const RayTable& table, const FormationOptions& o,
                      const TargetTexture& texture, const IlluminationFrame& frame, const T* const* R_target_cam, const T* const* t_target_cam,
                      const T* illumination, const T& reflectance_black, const T& response_offset,
                      const T* psf_parameters, const T* vignetting, const T& response_gamma, T* intensity) {
  const int J = o.psf_size, JJ = J * J, N = o.blur_poses;
  const double hx = px.half_footprint_x_m, hy = px.half_footprint_y_m, centre = 0.5 * (J - 1);
  const float* ray = table.rays(px.u, px.v);
  T weight_sum(0.0);
  for (int k = 0; k < JJ; ++k) weight_sum += KernelWeight(psf_parameters[k], o.signed_psf);
  // Where each sub-sample's ray meets the target at each pose (k = n JJ + j J + i).
  std::vector<T> X(static_cast<size_t>(N) * JJ), Y(X.size());
  for (int n = 0; n < N; ++n) {
    const T* R = R_target_cam[n];
    const T* t = t_target_cam[n];
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < J; ++i) {
        const double du = o.psf_step_px * (i - centre), dv = o.psf_step_px * (j - centre);
        double r[3];
        for (int k = 0; k < 3; ++k) r[k] = ray[k] + du * ray[3 + k] + dv * ray[6 + k];
        const T dz = R[6] * r[0] + R[7] * r[1] + R[8] * r[2];
        const T s = -t[2] / dz;
        if (!(RealPart(s) > 0)) return false;
        X[n * JJ + j * J + i] = t[0] + s * (R[0] * r[0] + R[1] * r[1] + R[2] * r[2]);
        Y[n * JJ + j * J + i] = t[1] + s * (R[3] * r[0] + R[4] * r[1] + R[5] * r[2]);
      }
  }
  T exposure(0.0);
  for (int n = 0; n < N; ++n) {
    const PoseShare share = PoseShare::Of(n, N);
    for (int k = 0; k < JJ; ++k) {
      const T& x = X[n * JJ + k];
      const T& y = Y[n * JJ + k];
      const T hxn = SmearedHalfWidth(hx, T(share.scale * (X[share.hi * JJ + k] - X[share.lo * JJ + k])));
      const T hyn = SmearedHalfWidth(hy, T(share.scale * (Y[share.hi * JJ + k] - Y[share.lo * JJ + k])));
      const T rho = 1.0 - (1.0 - reflectance_black) * texture.Darkness(x, y, hxn, hyn);
      const T xn = (x - frame.cx) / frame.half_extent, yn = (y - frame.cy) / frame.half_extent;
      const T alpha = illumination[0] + illumination[1] * xn + illumination[2] * yn + illumination[3] * xn * xn +
                      illumination[4] * yn * yn + illumination[5] * xn * yn;
      exposure += KernelWeight(psf_parameters[k], o.signed_psf) * alpha * rho;
    }
  }
  const double r2 = table.radius2(px.u, px.v);
  const T gain = 1.0 + vignetting[0] * r2 + vignetting[1] * r2 * r2;
  const T linear = gain * exposure / (static_cast<double>(N) * weight_sum);
  *intensity = response_offset + ResponseCurve(linear, response_gamma);
  return true;
}

}  // namespace vical::direct
