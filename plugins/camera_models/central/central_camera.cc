#include "plugins/camera_models/central/central_camera.h"

#include <algorithm>
#include <array>

#include "core/util/error.h"

namespace vical {

CentralCamera::CentralCamera(const std::string& projection, std::vector<double> intrinsics,
                             const std::string& distortion, std::vector<double> coeffs, int width, int height)
    : intrinsics_(std::move(intrinsics)), coeffs_(std::move(coeffs)), projection_name_(projection),
      distortion_name_(distortion) {
  size_t n_f = 0;
  const char* layout = "";
  if (projection == "omni") {
    projection_ = CentralProjection::kOmni;
    n_f = 5;
    layout = "[xi, fu, fv, pu, pv]";
  } else if (projection == "ds") {
    projection_ = CentralProjection::kDoubleSphere;
    n_f = 6;
    layout = "[xi, alpha, fu, fv, pu, pv]";
  } else if (projection == "eucm") {
    projection_ = CentralProjection::kExtendedUnified;
    n_f = 6;
    layout = "[alpha, beta, fu, fv, pu, pv]";
  } else {
    VICAL_THROW("camera_model '" << projection << "' is not a central wide-angle model (known: omni, ds, eucm)");
  }
  // No values at all: a camera still to be calibrated (see the header).
  const bool uncalibrated = intrinsics_.empty() && coeffs_.empty();
  if (uncalibrated) {
    intrinsics_.assign(n_f, 0.5);
    intrinsics_[n_f - 4] = intrinsics_[n_f - 3] = 1.0;  // placeholders that pass the checks below
  }
  if (intrinsics_.size() != n_f)
    VICAL_THROW(projection << " camera: 'intrinsics' needs " << n_f << " values " << layout << ", got "
                           << intrinsics_.size());
  size_t n_k = 0;
  if (distortion == "radtan" && projection_ == CentralProjection::kOmni) {
    distortion_ = Distortion::kRadtan;
    n_k = 4;
  } else if (distortion == "none") {
    distortion_ = Distortion::kNone;
  } else {
    VICAL_THROW(projection << " camera: unknown distortion_model '" << distortion << "' (known: "
                           << (projection_ == CentralProjection::kOmni ? "radtan, none" : "none") << ")");
  }
  if (uncalibrated) coeffs_.assign(n_k, 0.0);
  if (coeffs_.size() != n_k)
    VICAL_THROW(projection << " camera: distortion_model '" << distortion << "' needs " << n_k
                           << " distortion_coeffs, got " << coeffs_.size());
  const double* f = intrinsics_.data() + (projection_ == CentralProjection::kOmni ? 1 : 2);
  if (!(f[0] > 0) || !(f[1] > 0)) VICAL_THROW(projection << " camera: focal lengths must be positive");
  if (projection_ == CentralProjection::kOmni && !(intrinsics_[0] >= 0))
    VICAL_THROW("omni camera: xi must not be negative");
  if (projection_ == CentralProjection::kDoubleSphere && !(intrinsics_[1] > 0 && intrinsics_[1] < 1))
    VICAL_THROW("ds camera: alpha must lie in (0, 1)");
  if (projection_ == CentralProjection::kExtendedUnified &&
      !(intrinsics_[0] > 0 && intrinsics_[0] < 1 && intrinsics_[1] > 0))
    VICAL_THROW("eucm camera: alpha must lie in (0, 1) and beta be positive");
  set_resolution(width, height);
  if (uncalibrated) InitialParameters(0.5 * std::max(width, 2), 0, &intrinsics_, &coeffs_);
}

bool CentralCamera::Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J) const {
  return ProjectWithParameters(p_cam, intrinsics_.data(), coeffs_.data(), uv, J, nullptr);
}

bool CentralCamera::ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics,
                                          const double* distortion, Eigen::Vector2d* uv,
                                          Eigen::Matrix<double, 2, 3>* J_p, double* J_params) const {
  const auto project = [this](const auto* p, const auto* f, const auto* k, auto* out) { return ProjectT(p, f, k, out); };
  return ProjectWithJacobians(project, p_cam, intrinsics, static_cast<int>(intrinsics_.size()), distortion,
                              static_cast<int>(coeffs_.size()), uv, J_p, J_params);
}

bool CentralCamera::InitialParameters(double focal_px, int shape, std::vector<double>* intrinsics,
                                      std::vector<double>* distortion) const {
  if (!(focal_px > 0) || shape < 0 || shape >= InitialShapes()) return false;
  const double cu = 0.5 * width(), cv = 0.5 * height();
  distortion->assign(coeffs_.size(), 0.0);
  switch (projection_) {
    case CentralProjection::kOmni: {
      // xi = 1 (Kalibr's start), 0.5, 2: u = fu x / (z + xi |p|), so fu = (1 + xi) f at the centre.
      const double xi = std::array<double, 3>{1.0, 0.5, 2.0}[shape];
      *intrinsics = {xi, (1 + xi) * focal_px, (1 + xi) * focal_px, cu, cv};
      return true;
    }
    case CentralProjection::kDoubleSphere: {
      // (xi, alpha) = (0, 0.5), (-0.2, 0.6) (fisheyes of 180 degrees and more, as basalt finds
      // them), (0.4, 0.6): the denominator is (1 + xi) z at the centre, so fu = (1 + xi) f.
      const double xi = std::array<double, 3>{0.0, -0.2, 0.4}[shape];
      const double alpha = std::array<double, 3>{0.5, 0.6, 0.6}[shape];
      *intrinsics = {xi, alpha, (1 + xi) * focal_px, (1 + xi) * focal_px, cu, cv};
      return true;
    }
    case CentralProjection::kExtendedUnified: {
      // (alpha, beta) = (0.5, 1), (0.6, 1.1), (0.4, 0.8): the denominator is z at the centre, so fu = f.
      const double alpha = std::array<double, 3>{0.5, 0.6, 0.4}[shape];
      const double beta = std::array<double, 3>{1.0, 1.1, 0.8}[shape];
      *intrinsics = {alpha, beta, focal_px, focal_px, cu, cv};
      return true;
    }
  }
  return false;
}

std::shared_ptr<const CameraModel> CentralCamera::WithParameters(const std::vector<double>& intrinsics,
                                                                 const std::vector<double>& distortion) const {
  return std::make_shared<CentralCamera>(projection_name_, intrinsics, distortion_name_, distortion, width(), height());
}

bool CentralCamera::Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const {
  const double* f = intrinsics_.data() + (projection_ == CentralProjection::kOmni ? 1 : 2);
  double mx = (uv.x() - f[2]) / f[0], my = (uv.y() - f[3]) / f[1];
  Eigen::Vector3d P;
  switch (projection_) {
    case CentralProjection::kOmni: {
      if (distortion_ != Distortion::kNone && !UndistortPoint(distortion_, coeffs_.data(), mx, my, &mx, &my))
        return false;
      const double xi = intrinsics_[0], r2 = mx * mx + my * my;
      const double disc = 1 + (1 - xi * xi) * r2;
      if (disc < 0) return false;
      const double s = (xi + std::sqrt(disc)) / (1 + r2);
      P = Eigen::Vector3d(s * mx, s * my, s - xi);
      break;
    }
    case CentralProjection::kDoubleSphere: {
      const double xi = intrinsics_[0], a = intrinsics_[1], r2 = mx * mx + my * my;
      if (a > 0.5 && !(r2 * (2 * a - 1) < 1)) return false;
      const double mz = (1 - a * a * r2) / (a * std::sqrt(1 - (2 * a - 1) * r2) + 1 - a);
      const double disc = mz * mz + (1 - xi * xi) * r2;
      if (disc < 0) return false;
      const double s = (mz * xi + std::sqrt(disc)) / (mz * mz + r2);
      P = Eigen::Vector3d(s * mx, s * my, s * mz - xi);
      break;
    }
    case CentralProjection::kExtendedUnified: {
      const double a = intrinsics_[0], b = intrinsics_[1], r2 = mx * mx + my * my;
      if (a > 0.5 && !(r2 * (2 * a - 1) * b < 1)) return false;
      const double mz = (1 - b * a * a * r2) / (a * std::sqrt(1 - (2 * a - 1) * b * r2) + 1 - a);
      P = Eigen::Vector3d(mx, my, mz);
      break;
    }
  }
  if (!(P.z() > 1e-9 * P.norm())) return false;  // at or beyond 90 degrees: no z = 1 ray
  *ray = P / P.z();
  return true;
}

}  // namespace vical
