#include "plugins/camera_models/pinhole/pinhole_camera.h"

#include <Eigen/LU>

#include "core/util/error.h"

namespace vical {

PinholeCamera::PinholeCamera(std::vector<double> intrinsics, const std::string& distortion,
                             std::vector<double> coeffs, int width, int height)
    : intrinsics_(std::move(intrinsics)), coeffs_(std::move(coeffs)), distortion_name_(distortion) {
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
  if (coeffs_.size() != expected)
    VICAL_THROW("pinhole camera: distortion_model '" << distortion << "' needs " << expected
                                                      << " distortion_coeffs, got " << coeffs_.size());
  if (intrinsics_[0] <= 0 || intrinsics_[1] <= 0)
    VICAL_THROW("pinhole camera: focal lengths must be positive");
  set_resolution(width, height);
}

bool PinholeCamera::Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv,
                            Eigen::Matrix<double, 2, 3>* J) const {
  if (!J) return ProjectT(p_cam.data(), uv->data());
  using Jet3 = ceres::Jet<double, 3>;
  Jet3 p[3] = {Jet3(p_cam.x(), 0), Jet3(p_cam.y(), 1), Jet3(p_cam.z(), 2)};
  Jet3 out[2];
  if (!ProjectT(p, out)) return false;
  (*uv) << out[0].a, out[1].a;
  J->row(0) = out[0].v.transpose();
  J->row(1) = out[1].v.transpose();
  return true;
}

bool PinholeCamera::ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics,
                                          const double* distortion, Eigen::Vector2d* uv,
                                          Eigen::Matrix<double, 2, 3>* J_p, double* J_params) const {
  if (!J_p && !J_params) return ProjectT(p_cam.data(), intrinsics, distortion, uv->data());
  if (!J_params) {
    using Jet3 = ceres::Jet<double, 3>;
    Jet3 p[3] = {Jet3(p_cam.x(), 0), Jet3(p_cam.y(), 1), Jet3(p_cam.z(), 2)};
    Jet3 out[2];
    if (!ProjectT(p, intrinsics, distortion, out)) return false;
    (*uv) << out[0].a, out[1].a;
    J_p->row(0) = out[0].v.transpose();
    J_p->row(1) = out[1].v.transpose();
    return true;
  }
  // Jets over [p_cam (3), intrinsics (4), distortion (at most 4)].
  constexpr int kMaxParams = 3 + 4 + 4;
  using Jet = ceres::Jet<double, kMaxParams>;
  const int n_k = static_cast<int>(coeffs_.size());
  Jet p[3], f[4], k[4];
  for (int i = 0; i < 3; ++i) p[i] = Jet(p_cam[i], i);
  for (int i = 0; i < 4; ++i) f[i] = Jet(intrinsics[i], 3 + i);
  for (int i = 0; i < n_k; ++i) k[i] = Jet(distortion[i], 7 + i);
  Jet out[2];
  if (!ProjectT(p, f, k, out)) return false;
  (*uv) << out[0].a, out[1].a;
  for (int r = 0; r < 2; ++r) {
    if (J_p) J_p->row(r) = out[r].v.head<3>().transpose();
    if (J_params)
      for (int c = 0; c < 4 + n_k; ++c) J_params[r * (4 + n_k) + c] = out[r].v[3 + c];
  }
  return true;
}

std::shared_ptr<const CameraModel> PinholeCamera::WithParameters(const std::vector<double>& intrinsics,
                                                                 const std::vector<double>& distortion) const {
  return std::make_shared<PinholeCamera>(intrinsics, distortion_name_, distortion, width(), height());
}

bool PinholeCamera::Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const {
  const double xd = (uv.x() - intrinsics_[2]) / intrinsics_[0];
  const double yd = (uv.y() - intrinsics_[3]) / intrinsics_[1];
  // Newton iterations on distort(x, y) = (xd, yd), starting from the distorted point.
  using Jet2 = ceres::Jet<double, 2>;
  double x = xd, y = yd;
  for (int it = 0; it < 30; ++it) {
    Jet2 jx(x, 0), jy(y, 1), ox, oy;
    DistortPoint(model_, coeffs_.data(), jx, jy, &ox, &oy);
    const Eigen::Vector2d r(ox.a - xd, oy.a - yd);
    if (r.norm() < 1e-12) break;
    Eigen::Matrix2d Jd;
    Jd.row(0) = ox.v.transpose();
    Jd.row(1) = oy.v.transpose();
    const Eigen::Vector2d step = Jd.fullPivLu().solve(r);
    if (!step.allFinite()) return false;
    x -= step.x();
    y -= step.y();
    if (it == 29 && r.norm() > 1e-8) return false;
  }
  *ray = Eigen::Vector3d(x, y, 1.0);
  return true;
}

}  // namespace vical
