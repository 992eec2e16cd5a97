#include "plugins/camera_errors/direct/direct_frame_error.h"

#include <ceres/jet.h>

#include <array>
#include <cmath>

#include "core/estimator/functors/corner_reprojection_error.h"

namespace vical::direct {
namespace {

constexpr int kChain = 13;  // a pose's [phi, p] (6), q_cam_imu (4), t_cam_imu (3)

// T_target_cam at one pose and its derivatives with respect to the 13 chain inputs.
struct PoseChain {
  double R[9], t[3];          // R_target_cam row-major, t_target_cam
  double dR[9][kChain], dt[3][kChain];
};

PoseChain TargetFromCam(const Eigen::Matrix3d& R_ref, const double* pose, const double* q, const double* t_cam_imu) {
  using Jet = ceres::Jet<double, kChain>;
  Jet phi[3], p[3], qj[4], tj[3];
  for (int k = 0; k < 3; ++k) phi[k] = Jet(pose[k], k), p[k] = Jet(pose[3 + k], 3 + k);
  for (int k = 0; k < 4; ++k) qj[k] = Jet(q[k], 6 + k);
  for (int k = 0; k < 3; ++k) tj[k] = Jet(t_cam_imu[k], 10 + k);
  Mat3<Jet> R_cam_target;
  Vec3<Jet> t_cam_target;
  CamFromTarget<Jet>(R_ref, phi, p, qj, tj, &R_cam_target, &t_cam_target);
  const Mat3<Jet> R = R_cam_target.transpose();
  const Vec3<Jet> t = -(R * t_cam_target);
  PoseChain c;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      c.R[3 * a + b] = R(a, b).a;
      for (int k = 0; k < kChain; ++k) c.dR[3 * a + b][k] = R(a, b).v[k];
    }
    c.t[a] = t[a].a;
    for (int k = 0; k < kChain; ++k) c.dt[a][k] = t[a].v[k];
  }
  return c;
}

}  // namespace

DirectFrameError::DirectFrameError(std::vector<PixelSample> pixels, std::shared_ptr<const RayTable> rays,
                                   const FormationOptions& options, std::shared_ptr<const TargetTexture> texture,
                                   const Eigen::Matrix3d& R_ref, double sigma, double huber_k)
    : pixels_(std::move(pixels)), rays_(std::move(rays)), options_(options), texture_(std::move(texture)), R_ref_(R_ref),
      inv_sigma_(1.0 / sigma), huber_k_(huber_k) {
  options_.Check();
  VICAL_CHECK(rays_ && texture_ && sigma > 0 && huber_k >= 0 && !pixels_.empty());
  for (const PixelSample& px : pixels_) VICAL_CHECK(rays_->ok(px.u, px.v));
  frame_ = IlluminationFrame::Of(*texture_);
  auto* sizes = mutable_parameter_block_sizes();
  for (int n = 0; n < options_.blur_poses; ++n) sizes->push_back(6);
  for (int s : {4, 3, kIlluminationSize, 1, 1, options_.psf_weights(), kVignettingSize, 1}) sizes->push_back(s);
  set_num_residuals(static_cast<int>(pixels_.size()));
}

bool DirectFrameError::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int N = options_.blur_poses, J = options_.psf_size, JJ = J * J;
  const double* q = parameters[N];
  const double* t_cam_imu = parameters[N + 1];
  const double* a = parameters[N + 2];
  const double rho_b = parameters[N + 3][0], offset = parameters[N + 4][0];
  const double* w = parameters[N + 5];
  const double* v = parameters[N + 6];
  const double gamma = parameters[N + 7][0];
  std::vector<PoseChain> chain(N);
  for (int n = 0; n < N; ++n) chain[n] = TargetFromCam(R_ref_, parameters[n], q, t_cam_imu);
  bool need_pose = false;
  if (jacobians)
    for (int b = 0; b < N + 2; ++b) need_pose = need_pose || jacobians[b];
  // The kernel's weights and their slopes dW/dw, once per evaluation (not per pixel and pose).
  std::vector<double> Wk(JJ), slope(JJ);
  double S = 0;
  for (int k = 0; k < JJ; ++k) {
    Wk[k] = KernelWeight(w[k], options_.signed_psf);
    slope[k] = KernelWeightSlope(w[k], options_.signed_psf);
    S += Wk[k];
  }
  const double L = frame_.half_extent, centre = 0.5 * (J - 1);
  // The texture's derivatives with respect to the point (x, y) and the smeared box's half-widths.
  using Jet4 = ceres::Jet<double, 4>;

  // Per sub-sample point k = n JJ + j J + i of a pixel: where its ray meets the target (x, y), the
  // ray's scale s and direction d = R r there, and dE/dx, dE/dy gathered over every use of the
  // point (its own texture and the smeared boxes of the neighbouring poses).
  const size_t points = static_cast<size_t>(N) * JJ;
  std::vector<double> G(JJ), dRt(static_cast<size_t>(N) * 12), rays(3 * JJ);
  std::vector<double> X(points), Y(points), Sc(points), Dir(3 * points), Ex(points), Ey(points);
  for (size_t m = 0; m < pixels_.size(); ++m) {
    const PixelSample& px = pixels_[m];
    const double hx = px.half_footprint_x_m, hy = px.half_footprint_y_m;
    const float* ray = rays_->rays(px.u, px.v);
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < J; ++i) {
        const double du = options_.psf_step_px * (i - centre), dv = options_.psf_step_px * (j - centre);
        for (int k = 0; k < 3; ++k) rays[3 * (j * J + i) + k] = ray[k] + du * ray[3 + k] + dv * ray[6 + k];
      }
    for (int n = 0; n < N; ++n) {
      const PoseChain& c = chain[n];
      for (int k = 0; k < JJ; ++k) {
        const double* r = &rays[3 * k];
        double* d = &Dir[3 * (n * JJ + k)];
        for (int e = 0; e < 3; ++e) d[e] = c.R[3 * e] * r[0] + c.R[3 * e + 1] * r[1] + c.R[3 * e + 2] * r[2];
        const double s = -c.t[2] / d[2];
        if (!(s > 0)) return false;
        Sc[n * JJ + k] = s;
        X[n * JJ + k] = c.t[0] + s * d[0];
        Y[n * JJ + k] = c.t[1] + s * d[1];
      }
    }
    double E = 0, dE_drho = 0, dE_da[kIlluminationSize] = {0, 0, 0, 0, 0, 0};
    std::fill(G.begin(), G.end(), 0.0);
    if (need_pose) {
      std::fill(dRt.begin(), dRt.end(), 0.0);
      std::fill(Ex.begin(), Ex.end(), 0.0);
      std::fill(Ey.begin(), Ey.end(), 0.0);
    }
    for (int n = 0; n < N; ++n) {
      const PoseShare share = PoseShare::Of(n, N);
      for (int k = 0; k < JJ; ++k) {
        const size_t p = n * JJ + k, hi = share.hi * JJ + k, lo = share.lo * JJ + k;
        const double x = X[p], y = Y[p];
        const double mx = share.scale * (X[hi] - X[lo]), my = share.scale * (Y[hi] - Y[lo]);
        const double hxn = SmearedHalfWidth(hx, mx), hyn = SmearedHalfWidth(hy, my);
        // The texture's gradient only where the pose's Jacobian is asked for (cost-only
        // evaluations, every step the solver tries, need the value alone).
        const Jet4 D = need_pose ? texture_->Darkness(Jet4(x, 0), Jet4(y, 1), Jet4(hxn, 2), Jet4(hyn, 3))
                                 : Jet4(texture_->Darkness(x, y, hxn, hyn));
        const double rho = 1.0 - (1.0 - rho_b) * D.a;
        const double xn = (x - frame_.cx) / L, yn = (y - frame_.cy) / L;
        const double basis[kIlluminationSize] = {1, xn, yn, xn * xn, yn * yn, xn * yn};
        double alpha = 0;
        for (int e = 0; e < kIlluminationSize; ++e) alpha += a[e] * basis[e];
        const double g = alpha * rho;
        const double W = Wk[k];
        E += W * g;
        G[k] += g;
        if (!jacobians) continue;
        for (int e = 0; e < kIlluminationSize; ++e) dE_da[e] += W * rho * basis[e];
        dE_drho += W * alpha * D.a;
        if (!need_pose) continue;
        const double alpha_x = (a[1] + 2 * a[3] * xn + a[5] * yn) / L, alpha_y = (a[2] + 2 * a[4] * yn + a[5] * xn) / L;
        Ex[p] += W * (alpha_x * rho - alpha * (1.0 - rho_b) * D.v[0]);
        Ey[p] += W * (alpha_y * rho - alpha * (1.0 - rho_b) * D.v[1]);
        // The smeared box: h' = sqrt(h^2 + share^2 / 4), share = scale (X_hi - X_lo).
        const double ex = -W * alpha * (1.0 - rho_b) * D.v[2] * 0.25 * mx / hxn * share.scale;
        const double ey = -W * alpha * (1.0 - rho_b) * D.v[3] * 0.25 * my / hyn * share.scale;
        Ex[hi] += ex, Ex[lo] -= ex;
        Ey[hi] += ey, Ey[lo] -= ey;
      }
    }
    if (need_pose)
      for (int n = 0; n < N; ++n) {
        double* dn = &dRt[12 * n];
        for (int k = 0; k < JJ; ++k) {
          // x = t_x + s d_x, y = t_y + s d_y, s = -t_z / d_z, d = R r.
          const size_t p = n * JJ + k;
          const double gx = Ex[p], gy = Ey[p], s = Sc[p];
          const double* d = &Dir[3 * p];
          const double* r = &rays[3 * k];
          const double cd[3] = {gx * s, gy * s, -s * (gx * d[0] + gy * d[1]) / d[2]};
          for (int ra = 0; ra < 3; ++ra)
            for (int rb = 0; rb < 3; ++rb) dn[3 * ra + rb] += cd[ra] * r[rb];
          dn[9] += gx;
          dn[10] += gy;
          dn[11] += -(gx * d[0] + gy * d[1]) / d[2];
        }
      }
    const double r2 = rays_->radius2(px.u, px.v), gain = 1.0 + v[0] * r2 + v[1] * r2 * r2;
    const double K = gain / (N * S);
    // The response curve of the linear prediction L = K E (below the floor: L itself at gamma 1,
    // else the floor, a constant).
    const double L = K * E;
    const double response = ResponseCurve(L, gamma);
    const double e = (offset + response - px.measured) * inv_sigma_;
    double k = inv_sigma_;  // d residual / d grey level
    if (huber_k_ > 0 && std::abs(e) > huber_k_) {
      const double psi = std::sqrt(2 * huber_k_ * std::abs(e) - huber_k_ * huber_k_);
      residuals[m] = e > 0 ? psi : -psi;
      k *= huber_k_ / psi;
    } else {
      residuals[m] = e;
    }
    if (!jacobians) continue;
    const bool above_floor = L > kResponseFloor;
    const double dR_dL = above_floor ? response / (gamma * L) : gamma == 1.0 ? 1.0 : 0.0;
    const double kd = k * dR_dL;  // d residual / d linear prediction
    if (need_pose) {
      // Through T_target_cam's 12 entries to each pose and the extrinsics.
      double chain_total[kChain];
      std::fill(chain_total, chain_total + kChain, 0.0);
      for (int n = 0; n < N; ++n) {
        double total[kChain];
        std::fill(total, total + kChain, 0.0);
        for (int e = 0; e < 12; ++e) {
          const double g = K * dRt[12 * n + e];
          if (g == 0) continue;
          const double* de = e < 9 ? chain[n].dR[e] : chain[n].dt[e - 9];
          for (int col = 0; col < kChain; ++col) total[col] += g * de[col];
        }
        if (jacobians[n])
          for (int col = 0; col < 6; ++col) jacobians[n][m * 6 + col] = kd * total[col];
        for (int col = 6; col < kChain; ++col) chain_total[col] += total[col];
      }
      if (jacobians[N])
        for (int col = 0; col < 4; ++col) jacobians[N][m * 4 + col] = kd * chain_total[6 + col];
      if (jacobians[N + 1])
        for (int col = 0; col < 3; ++col) jacobians[N + 1][m * 3 + col] = kd * chain_total[10 + col];
    }
    if (jacobians[N + 2])
      for (int c = 0; c < kIlluminationSize; ++c) jacobians[N + 2][m * kIlluminationSize + c] = kd * K * dE_da[c];
    if (jacobians[N + 3]) jacobians[N + 3][m] = kd * K * dE_drho;
    if (jacobians[N + 4]) jacobians[N + 4][m] = k;
    if (jacobians[N + 5])
      for (int c = 0; c < JJ; ++c) jacobians[N + 5][m * JJ + c] = kd * slope[c] * K * (G[c] - E / S);
    if (jacobians[N + 6]) {
      jacobians[N + 6][m * 2] = kd * r2 * E / (N * S);
      jacobians[N + 6][m * 2 + 1] = kd * r2 * r2 * E / (N * S);
    }
    if (jacobians[N + 7])
      jacobians[N + 7][m] = above_floor ? -k * response * std::log(L / kResponseFullScale) / (gamma * gamma) : 0.0;
  }
  return true;
}

}  // namespace vical::direct
