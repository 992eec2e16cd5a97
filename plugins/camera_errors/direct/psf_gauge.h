#pragma once
// What the images cannot say about the J x J kernel (image_formation.h), held by a prior:
//  - its scale: the weights W (w^2, or w for a signed kernel) enter divided by their sum, so c w predicts the same image for
//    any c. Residual (sum W - S0) / (S0 sigma_scale), S0 the starting sum.
//  - its centroid: a kernel shifted by a pixel is the image shifted by a pixel, which the poses (in
//    a calibration: the camera's rotation) take up; the geometry, not the PSF, says where an edge
//    is. Residuals sum W (x, y) / sum W / sigma_centroid_px, (x, y) a sample's offset from the pixel
//    centre [px].
// sigma_scale = 0 leaves the scale residual at zero (a caller that holds a weight instead).
#include <cmath>

#include "plugins/camera_errors/direct/image_formation.h"

namespace vical::direct {

struct PsfGauge {
  int J = 1;
  double psf_step_px = 1;
  double start_sum = 1;          // S0
  double sigma_scale = 1e-3;     // [1], relative
  double sigma_centroid_px = 1e-3;
  bool signed_psf = false;       // W = w instead of w^2 (image_formation.h)

  static constexpr int kResiduals = 3;

  template <typename T>
  bool operator()(const T* w, T* r) const {
    T sum(0.0), mx(0.0), my(0.0);
    const double c = 0.5 * (J - 1);
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < J; ++i) {
        const T W = KernelWeight(w[j * J + i], signed_psf);
        sum += W;
        mx += W * (psf_step_px * (i - c));
        my += W * (psf_step_px * (j - c));
      }
    r[0] = sigma_scale > 0 ? (sum - start_sum) / (start_sum * sigma_scale) : T(0.0);
    r[1] = mx / (sum * sigma_centroid_px);
    r[2] = my / (sum * sigma_centroid_px);
    return true;
  }
  // Ceres' DynamicAutoDiffCostFunction form (one block: the J x J weights).
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    return (*this)(p[0], r);
  }
};

}  // namespace vical::direct
