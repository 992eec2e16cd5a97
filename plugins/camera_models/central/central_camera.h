#pragma once
// The wide-angle central camera models Kalibr users have, under Kalibr's YAML names:
//  omni (Mei's unified model), intrinsics [xi, fu, fv, pu, pv], distortion radtan or none:
//      m = (x, y) / (z + xi |p|), then radtan, u = fu m_d,x + pu, v = fv m_d,y + pv
//  ds (double sphere, Usenko et al. 2018), intrinsics [xi, alpha, fu, fv, pu, pv], no distortion:
//      d1 = |p|, d2 = |(x, y, xi d1 + z)|, u = fu x / (alpha d2 + (1 - alpha)(xi d1 + z)) + pu, ...
//  eucm (extended unified, Khomutenko et al. 2016), intrinsics [alpha, beta, fu, fv, pu, pv]:
//      d = sqrt(beta (x^2 + y^2) + z^2), u = fu x / (alpha d + (1 - alpha) z) + pu, ...
// A point projects where the model maps its direction one to one onto the image: the
// denominators positive, and the angle limit z > -w d of the unified model (omni: d = |p|, w = xi
// for xi <= 1, 1 / xi above; eucm: the same on (sqrt(beta) x, sqrt(beta) y, z) with xi =
// alpha / (1 - alpha); ds: w2 of the double-sphere paper); for eucm and ds with alpha > 1/2 also
// inside the disc the unprojection covers (r^2 (2 alpha - 1) beta < 1, beta = 1 for ds). Unprojection gives the z = 1 ray of the interface, so directions at or
// beyond 90 degrees from the axis do not unproject (false).
#include <ceres/jet.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/sensors/camera_model.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"

namespace vical {

enum class CentralProjection { kOmni, kDoubleSphere, kExtendedUnified };

namespace central_internal {
inline double Value(double v) { return v; }
template <int N>
double Value(const ceres::Jet<double, N>& v) {
  return v.a;
}
}  // namespace central_internal

class CentralCamera final : public CameraModel {
 public:
  // `projection`: "omni", "ds" or "eucm"; `distortion`: "radtan" (omni only) or "none". Throws
  // vical::Error naming the Kalibr keys on wrong names, counts or values. No intrinsics and no
  // coefficients at all (a camchain for `vical calibrate-cameras`) give InitialParameters(width / 2, 0).
  CentralCamera(const std::string& projection, std::vector<double> intrinsics, const std::string& distortion,
                std::vector<double> coeffs, int width, int height);

  std::string name() const override { return projection_name_ + "-" + distortion_name_; }
  std::string projection_name() const override { return projection_name_; }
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
  int InitialShapes() const override { return 3; }

  // The projection with intrinsics `f` and distortion `k` (each double or jets).
  template <typename T, typename F, typename K>
  bool ProjectT(const T* p, const F* f, const K* k, T* uv) const {
    using central_internal::Value;
    using std::sqrt;
    const T &x = p[0], &y = p[1], &z = p[2];
    const T rho2 = x * x + y * y;
    switch (projection_) {
      case CentralProjection::kOmni: {
        const F& xi = f[0];
        if (!(Value(xi) >= 0)) return false;  // outside the model (the constructor's checks), e.g. an optimiser's step
        const T d = sqrt(rho2 + z * z);
        const double w = Value(xi) <= 1.0 ? Value(xi) : 1.0 / Value(xi);
        const T den = z + xi * d;
        if (!(Value(z) > -w * Value(d)) || !(Value(den) > kMinDenominator)) return false;
        T xd, yd;
        if (!DistortPoint(distortion_, k, T(x / den), T(y / den), &xd, &yd)) return false;
        uv[0] = f[1] * xd + f[3];
        uv[1] = f[2] * yd + f[4];
        return true;
      }
      case CentralProjection::kDoubleSphere: {
        const F &xi = f[0], &alpha = f[1];
        if (!(Value(alpha) > 0 && Value(alpha) < 1)) return false;  // outside the model
        const T d1 = sqrt(rho2 + z * z);
        const T t = xi * d1 + z;
        const T d2 = sqrt(rho2 + t * t);
        const double a = Value(alpha), s = Value(xi);
        const double w1 = a <= 0.5 ? a / (1 - a) : (1 - a) / a;
        const double w2 = (w1 + s) / std::sqrt(2 * w1 * s + s * s + 1);
        const T den = alpha * d2 + (1.0 - alpha) * t;
        if (!(Value(z) > -w2 * Value(d1)) || !(Value(den) > kMinDenominator)) return false;
        const T mx = x / den, my = y / den;
        if (a > 0.5 && !(Value(mx * mx + my * my) * (2 * a - 1) < 1.0)) return false;
        uv[0] = f[2] * mx + f[4];
        uv[1] = f[3] * my + f[5];
        return true;
      }
      case CentralProjection::kExtendedUnified: {
        const F &alpha = f[0], &beta = f[1];
        if (!(Value(alpha) > 0 && Value(alpha) < 1 && Value(beta) > 0)) return false;  // outside the model
        // The unified model's angle limit on (sqrt(beta) x, sqrt(beta) y, z) with xi = alpha / (1 - alpha).
        const T d = sqrt(beta * rho2 + z * z);
        const T den = alpha * d + (1.0 - alpha) * z;
        const double a = Value(alpha), w = a <= 0.5 ? a / (1 - a) : (1 - a) / a;
        if (!(Value(z) > -w * Value(d)) || !(Value(den) > kMinDenominator)) return false;
        const T mx = x / den, my = y / den;
        if (a > 0.5 && !(Value(mx * mx + my * my) * (2 * a - 1) * Value(beta) < 1.0)) return false;
        uv[0] = f[2] * mx + f[4];
        uv[1] = f[3] * my + f[5];
        return true;
      }
    }
    return false;
  }
  template <typename T>
  bool ProjectT(const T* p, T* uv) const {
    return ProjectT(p, intrinsics_.data(), coeffs_.data(), uv);
  }

 private:
  static constexpr double kMinDenominator = 1e-9;
  CentralProjection projection_;
  std::vector<double> intrinsics_, coeffs_;
  std::string projection_name_, distortion_name_;
  Distortion distortion_ = Distortion::kNone;
};

}  // namespace vical
