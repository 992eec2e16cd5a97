#include "plugins/camera_models/central/central_camera.h"

#include <Eigen/LU>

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
}

bool CentralCamera::Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv, Eigen::Matrix<double, 2, 3>* J) const {
  return ProjectWithParameters(p_cam, intrinsics_.data(), coeffs_.data(), uv, J, nullptr);
}

bool CentralCamera::ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics,
                                          const double* distortion, Eigen::Vector2d* uv,
                                          Eigen::Matrix<double, 2, 3>* J_p, double* J_params) const {
  if (!J_p && !J_params) return ProjectT(p_cam.data(), intrinsics, distortion, uv->data());
  if (!J_params) {
    using Jet3 = ceres::Jet<double, 3>;
    const Jet3 p[3] = {Jet3(p_cam.x(), 0), Jet3(p_cam.y(), 1), Jet3(p_cam.z(), 2)};
    Jet3 out[2];
    if (!ProjectT(p, intrinsics, distortion, out)) return false;
    (*uv) << out[0].a, out[1].a;
    J_p->row(0) = out[0].v.transpose();
    J_p->row(1) = out[1].v.transpose();
    return true;
  }
  // Jets over [p_cam (3), intrinsics (at most 6), distortion (at most 4)].
  using Jet = ceres::Jet<double, 3 + 6 + 4>;
  const int n_f = static_cast<int>(intrinsics_.size()), n_k = static_cast<int>(coeffs_.size());
  Jet p[3], f[6], k[4];
  for (int i = 0; i < 3; ++i) p[i] = Jet(p_cam[i], i);
  for (int i = 0; i < n_f; ++i) f[i] = Jet(intrinsics[i], 3 + i);
  for (int i = 0; i < n_k; ++i) k[i] = Jet(distortion[i], 3 + n_f + i);
  Jet out[2];
  if (!ProjectT(p, f, k, out)) return false;
  (*uv) << out[0].a, out[1].a;
  for (int r = 0; r < 2; ++r) {
    if (J_p) J_p->row(r) = out[r].v.head<3>().transpose();
    for (int c = 0; c < n_f + n_k; ++c) J_params[r * (n_f + n_k) + c] = out[r].v[3 + c];
  }
  return true;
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
      if (distortion_ != Distortion::kNone) {
        // Newton iterations on distort(m) = m_d, from the distorted point (as the pinhole model).
        using Jet2 = ceres::Jet<double, 2>;
        const double xd = mx, yd = my;
        bool converged = false;
        for (int it = 0; it < 30 && !converged; ++it) {
          Jet2 jx(mx, 0), jy(my, 1), ox, oy;
          DistortPoint(distortion_, coeffs_.data(), jx, jy, &ox, &oy);
          const Eigen::Vector2d r(ox.a - xd, oy.a - yd);
          if (r.norm() < 1e-12) {
            converged = true;
            break;
          }
          Eigen::Matrix2d Jd;
          Jd.row(0) = ox.v.transpose();
          Jd.row(1) = oy.v.transpose();
          const Eigen::Vector2d step = Jd.fullPivLu().solve(r);
          if (!step.allFinite()) return false;
          mx -= step.x();
          my -= step.y();
        }
        if (!converged) return false;
      }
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
