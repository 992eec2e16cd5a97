#pragma once
// Pinhole projection with Kalibr's two distortion models:
//  radtan (k1, k2, p1, p2): x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2), ...
//  equidistant (k1..k4):   theta = atan(r), theta_d = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8),
//                          x_d = (theta_d / r) x
//  fov (w):                r_d = atan(2 r tan(w / 2)) / w, x_d = (r_d / r) x (Devernay and Faugeras)
// followed by u = fu x_d + pu, v = fv y_d + pv. The projection is templated on the scalar; the
// 2x3 Jacobian comes from 3-dimensional jets.
#include <ceres/jet.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/sensors/camera_model.h"

namespace vical {

enum class Distortion { kNone, kRadtan, kEquidistant, kFov };

template <typename T, typename K>
bool DistortPoint(Distortion model, const K* k, const T& x, const T& y, T* xd, T* yd) {
  using std::atan;
  using std::sqrt;
  switch (model) {
    case Distortion::kNone:
      *xd = x;
      *yd = y;
      return true;
    case Distortion::kRadtan: {
      const T r2 = x * x + y * y;
      const T radial = T(1) + k[0] * r2 + k[1] * r2 * r2;
      *xd = x * radial + T(2) * k[2] * x * y + k[3] * (r2 + T(2) * x * x);
      *yd = y * radial + k[2] * (r2 + T(2) * y * y) + T(2) * k[3] * x * y;
      return true;
    }
    case Distortion::kEquidistant: {
      const T r2 = x * x + y * y;
      if (r2 < T(1e-16)) {  // theta_d / r -> 1 at the centre
        *xd = x;
        *yd = y;
        return true;
      }
      const T r = sqrt(r2);
      const T th = atan(r), th2 = th * th;
      const T thd = th * (T(1) + th2 * (k[0] + th2 * (k[1] + th2 * (k[2] + th2 * k[3]))));
      const T s = thd / r;
      *xd = s * x;
      *yd = s * y;
      return true;
    }
    case Distortion::kFov: {
      using std::tan;
      const T r2 = x * x + y * y;
      if (k[0] * k[0] < K(1e-16)) {  // r_d / r -> 1 as w -> 0
        *xd = x;
        *yd = y;
        return true;
      }
      // r_d / r, which tends to 2 tan(w / 2) / w at the centre (its first-order term there).
      const T r = sqrt(r2 + T(1e-300));
      const T s = r2 < T(1e-16) ? T(2.0 * tan(k[0] / 2.0) / k[0]) : T(atan(T(2.0) * r * tan(k[0] / 2.0)) / (k[0] * r));
      *xd = s * x;
      *yd = s * y;
      return true;
    }
  }
  return false;
}

// The inverse of DistortPoint (double coefficients): Newton iterations from the distorted point
// to |distort(x, y) - (xd, yd)| < 1e-12; false if after 30 it is still above 1e-8.
bool UndistortPoint(Distortion model, const double* k, double xd, double yd, double* x, double* y);

// uv and d uv / d p_cam (if J) of `project(p, uv)`, a projection templated on the scalar, by
// 3-dimensional jets; and with J_params also d uv / d [f (n_f values), k (n_k)], row-major, by
// jets over point, intrinsics and coefficients (n_f + n_k <= 10). `project(p, f, k, uv)`.
template <typename ProjectFn>
bool ProjectWithJacobians(const ProjectFn& project, const Eigen::Vector3d& p_cam, const double* f, int n_f,
                          const double* k, int n_k, Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J_p,
                          double* J_params) {
  if (!J_p && !J_params) return project(p_cam.data(), f, k, uv->data());
  if (!J_params) {
    using Jet3 = ceres::Jet<double, 3>;
    const Jet3 p[3] = {Jet3(p_cam.x(), 0), Jet3(p_cam.y(), 1), Jet3(p_cam.z(), 2)};
    Jet3 out[2];
    if (!project(p, f, k, out)) return false;
    (*uv) << out[0].a, out[1].a;
    J_p->row(0) = out[0].v.transpose();
    J_p->row(1) = out[1].v.transpose();
    return true;
  }
  using Jet = ceres::Jet<double, 13>;
  Jet p[3], fj[6], kj[4];
  for (int i = 0; i < 3; ++i) p[i] = Jet(p_cam[i], i);
  for (int i = 0; i < n_f; ++i) fj[i] = Jet(f[i], 3 + i);
  for (int i = 0; i < n_k; ++i) kj[i] = Jet(k[i], 3 + n_f + i);
  Jet out[2];
  if (!project(p, fj, kj, out)) return false;
  (*uv) << out[0].a, out[1].a;
  for (int r = 0; r < 2; ++r) {
    if (J_p) J_p->row(r) = out[r].v.template head<3>().transpose();
    for (int c = 0; c < n_f + n_k; ++c) J_params[r * (n_f + n_k) + c] = out[r].v[3 + c];
  }
  return true;
}

class PinholeCamera final : public CameraModel {
 public:
  // intrinsics [fu, fv, pu, pv]; distortion "radtan" (4 coefficients), "equidistant" (4), "fov"
  // (1) or "none" (0). Throws vical::Error on a wrong number of values. No intrinsics and no
  // coefficients at all (a camchain for `vical calibrate-cameras`) give InitialParameters(width / 2, 0).
  PinholeCamera(std::vector<double> intrinsics, const std::string& distortion,
                std::vector<double> coeffs, int width, int height);

  std::string name() const override { return "pinhole-" + distortion_name_; }
  std::string projection_name() const override { return "pinhole"; }
  std::string distortion_name() const override { return distortion_name_; }
  bool Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  bool Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const override;
  const std::vector<double>& intrinsics() const override { return intrinsics_; }
  const std::vector<double>& distortion() const override { return coeffs_; }
  bool ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics, const double* distortion,
                             Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J_p = nullptr,
                             double* J_params = nullptr) const override;
  std::shared_ptr<const CameraModel> WithParameters(const std::vector<double>& intrinsics,
                                                    const std::vector<double>& distortion) const override;
  bool InitialParameters(double focal_px, int shape, std::vector<double>* intrinsics,
                         std::vector<double>* distortion) const override;

  // Projection with intrinsics `f` [fu, fv, pu, pv] and distortion coefficients `k`; the point,
  // intrinsics and coefficients may each be double or jets.
  template <typename T, typename F, typename K>
  bool ProjectT(const T* p, const F* f, const K* k, T* uv) const {
    if (p[2] < T(kMinDepth)) return false;
    const T x = p[0] / p[2], y = p[1] / p[2];
    T xd, yd;
    if (!DistortPoint(model_, k, x, y, &xd, &yd)) return false;
    uv[0] = f[0] * xd + f[2];
    uv[1] = f[1] * yd + f[3];
    return true;
  }
  template <typename T>
  bool ProjectT(const T* p, T* uv) const {
    return ProjectT(p, intrinsics_.data(), coeffs_.data(), uv);
  }

 private:
  static constexpr double kMinDepth = 1e-6;
  std::vector<double> intrinsics_, coeffs_;
  std::string distortion_name_;
  Distortion model_ = Distortion::kNone;
};

}  // namespace vical
