#include "plugins/camera_models/pinhole/pinhole_camera.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "core/util/error.h"

namespace vical {

PinholeCamera::PinholeCamera(std::vector<double> intrinsics, const std::string& distortion,
                             std::vector<double> coeffs, int width, int height)
    : intrinsics_(std::move(intrinsics)), coeffs_(std::move(coeffs)), distortion_name_(distortion) {
  // No values at all: a camera still to be calibrated (see the header).
  const bool uncalibrated = intrinsics_.empty() && coeffs_.empty();
  if (uncalibrated) intrinsics_ = {1, 1, 0, 0};
  if (intrinsics_.size() != 4)
    VICAL_THROW("pinhole camera: 'intrinsics' needs 4 values [fu, fv, pu, pv], got "
                << intrinsics_.size());
  size_t expected = 0;
  if (distortion == "radtan") {
    model_ = Distortion::kRadtan;
    expected = 4;
  } else if (distortion == "equidistant") {
    model_ = Distortion::kEquidistant;
    expected = 4;
  } else if (distortion == "fov") {
    model_ = Distortion::kFov;
    expected = 1;
  } else if (distortion == "none") {
    model_ = Distortion::kNone;
  } else {
    VICAL_THROW("pinhole camera: unknown distortion_model '" << distortion
                                                             << "' (known: radtan, equidistant, fov, none)");
  }
  if (uncalibrated) coeffs_.assign(expected, 0.0);
  if (coeffs_.size() != expected)
    VICAL_THROW("pinhole camera: distortion_model '" << distortion << "' needs " << expected
                                                      << " distortion_coeffs, got " << coeffs_.size());
  if (intrinsics_[0] <= 0 || intrinsics_[1] <= 0)
    VICAL_THROW("pinhole camera: focal lengths must be positive");
  set_resolution(width, height);
  if (uncalibrated) InitialParameters(0.5 * std::max(width, 2), 0, &intrinsics_, &coeffs_);
}

bool PinholeCamera::Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv,
                            Eigen::Matrix<double, 2, 3>* J) const {
  return ProjectWithParameters(p_cam, intrinsics_.data(), coeffs_.data(), uv, J, nullptr);
}

bool PinholeCamera::ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics,
                                          const double* distortion, Eigen::Vector2d* uv,
                                          Eigen::Matrix<double, 2, 3>* J_p, double* J_params) const {
  const auto project = [this](const auto* p, const auto* f, const auto* k, auto* out) { return ProjectT(p, f, k, out); };
  return ProjectWithJacobians(project, p_cam, intrinsics, 4, distortion, static_cast<int>(coeffs_.size()), uv, J_p,
                              J_params);
}

std::shared_ptr<const CameraModel> PinholeCamera::WithParameters(const std::vector<double>& intrinsics,
                                                                 const std::vector<double>& distortion) const {
  return std::make_shared<PinholeCamera>(intrinsics, distortion_name_, distortion, width(), height());
}

bool PinholeCamera::InitialParameters(double focal_px, int shape, std::vector<double>* intrinsics,
                                      std::vector<double>* distortion) const {
  if (!(focal_px > 0) || shape != 0) return false;
  double scale = 1;  // the distortion's r_d / r at the centre
  distortion->assign(coeffs_.size(), 0.0);
  if (model_ == Distortion::kFov) {
    // w = 0 is a stationary point of the projection (r_d is even in w): start at a mild 0.5 rad.
    (*distortion)[0] = 0.5;
    scale = 2.0 * std::tan(0.25) / 0.5;
  }
  const double f = focal_px / scale;
  *intrinsics = {f, f, 0.5 * width(), 0.5 * height()};
  return true;
}

bool UndistortPoint(Distortion model, const double* k, double xd, double yd, double* x_out, double* y_out) {
  using Jet2 = ceres::Jet<double, 2>;
  double x = xd, y = yd, residual = 0;
  for (int it = 0; it < 30; ++it) {
    Jet2 jx(x, 0), jy(y, 1), ox, oy;
    DistortPoint(model, k, jx, jy, &ox, &oy);
    const Eigen::Vector2d r(ox.a - xd, oy.a - yd);
    residual = r.norm();
    if (residual < 1e-12) break;
    Eigen::Matrix2d Jd;
    Jd.row(0) = ox.v.transpose();
    Jd.row(1) = oy.v.transpose();
    const Eigen::Vector2d step = Jd.fullPivLu().solve(r);
    if (!step.allFinite()) return false;
    x -= step.x();
    y -= step.y();
  }
  if (!(residual <= 1e-8)) return false;  // 30 steps and still not converged
  *x_out = x;
  *y_out = y;
  return true;
}

bool PinholeCamera::Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const {
  const double xd = (uv.x() - intrinsics_[2]) / intrinsics_[0];
  const double yd = (uv.y() - intrinsics_[3]) / intrinsics_[1];
  double x, y;
  if (!UndistortPoint(model_, coeffs_.data(), xd, yd, &x, &y)) return false;
  *ray = Eigen::Vector3d(x, y, 1.0);
  return true;
}

}  // namespace vical
