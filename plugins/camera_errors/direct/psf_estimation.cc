#include "plugins/camera_errors/direct/psf_estimation.h"

#include <ceres/ceres.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/geometry/so3.h"

#include "core/util/error.h"
#include "plugins/camera_errors/direct/direct_frame_error.h"
#include "plugins/camera_errors/direct/psf_gauge.h"

namespace vical::direct {
void PsfEstimationOptions::Check() const {
  FormationOptions f = formation;
  f.blur_poses = 1;
  f.Check();
  if (!(sigma > 0)) VICAL_THROW("psf estimation: sigma " << sigma << " must be positive");
  if (max_iterations < 1) VICAL_THROW("psf estimation: max_iterations must be at least 1");
}

PsfEstimate EstimatePsf(const std::vector<StaticFrame>& frames, std::shared_ptr<const RayTable> rays,
                        std::shared_ptr<const TargetTexture> texture, const FormationParameters& initial,
                        const PsfEstimationOptions& options) {
  options.Check();
  if (frames.empty())
    VICAL_THROW("psf estimation: no static frames (the PSF is estimated from images taken at rest: record a few "
                "seconds holding the rig still in front of the target, or give the kernel in the profile)");
  FormationOptions fo = options.formation;
  fo.blur_poses = 1;
  const int J = fo.psf_size, JJ = fo.psf_weights();
  const int centre = (J / 2) * J + J / 2;
  // The blocks: shared photometric ones, and a pose per frame about its initial rotation.
  std::vector<double> illumination(initial.illumination, initial.illumination + kIlluminationSize);
  double rho_b = initial.reflectance_black, offset = initial.response_offset;
  // Start: the given kernel, else a Gaussian of sigma 1 px (a pixel's area and a little defocus).
  // The paper starts flat; over a kernel of several pixels a flat start is a heavy blur, from which
  // the fit was seen to settle on a ring (neighbours high, centre low) with residuals twice the
  // noise; from 0.7 px it crawled for 100 iterations on render.h's sigma-1 defocus.
  std::vector<double> w = initial.psf_parameters;
  const double kStartSigma = 1.0;  // [px]
  if (w.empty())
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < J; ++i) {
        const double di = fo.psf_step_px * (i - 0.5 * (J - 1)), dj = fo.psf_step_px * (j - 0.5 * (J - 1));
        const double W = std::exp(-(di * di + dj * dj) / (2 * kStartSigma * kStartSigma));
        w.push_back(fo.signed_psf ? W : std::sqrt(W));
      }
  if (static_cast<int>(w.size()) != JJ) VICAL_THROW("psf estimation: " << w.size() << " initial weights for " << JJ);
  w[centre] = 1.0;  // the scale the centre holds
  std::vector<double> vignetting(initial.vignetting, initial.vignetting + kVignettingSize);
  double gamma = initial.response_gamma;
  double q[4] = {0, 0, 0, 1}, t_cam_imu[3] = {0, 0, 0};  // T_cam_imu = identity: the poses are T_target_cam
  std::vector<std::array<double, 6>> poses(frames.size());
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  long residuals = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    if (frames[k].pixels.empty()) VICAL_THROW("psf estimation: static frame " << k << " has no pixels");
    poses[k] = {0, 0, 0, frames[k].T_target_cam.t.x(), frames[k].T_target_cam.t.y(), frames[k].T_target_cam.t.z()};
    problem.AddResidualBlock(new DirectFrameError(frames[k].pixels, rays, fo, texture, frames[k].T_target_cam.R, options.sigma),
                             nullptr, {poses[k].data(), q, t_cam_imu, illumination.data(), &rho_b, &offset, w.data(),
                                       vignetting.data(), &gamma});
    residuals += static_cast<long>(frames[k].pixels.size());
  }
  if (JJ > 1) {
    // The centroid held (to 0.01 kernel steps); the scale by the held centre weight.
    auto* centroid = new ceres::DynamicAutoDiffCostFunction<direct::PsfGauge, 16>(
        new direct::PsfGauge{J, fo.psf_step_px, 1.0, 0.0, 0.01 * fo.psf_step_px, fo.signed_psf});
    centroid->AddParameterBlock(JJ);
    centroid->SetNumResiduals(direct::PsfGauge::kResiduals);
    problem.AddResidualBlock(centroid, nullptr, w.data());
  }
  problem.SetParameterBlockConstant(q);
  problem.SetParameterBlockConstant(t_cam_imu);
  if (!options.estimate_vignetting) problem.SetParameterBlockConstant(vignetting.data());
  if (!options.estimate_response_offset) problem.SetParameterBlockConstant(&offset);
  if (!options.estimate_response_gamma) problem.SetParameterBlockConstant(&gamma);
  else problem.SetParameterLowerBound(&gamma, 0, 0.2);
  if (JJ > 1) problem.SetManifold(w.data(), new ceres::SubsetManifold(JJ, {centre}));
  else problem.SetParameterBlockConstant(w.data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 2;
  so.function_tolerance = 1e-9;
  // Two stages: the photometric parameters alone first (linear in them: one step from any start),
  // with the poses and the kernel held; then everything. From the raw start (a0 = 128, o = 0)
  // the joint problem's first steps were seen to be rejected again and again on render.h's images
  // (a step large in grey levels but in metres too for the poses).
  ceres::Solver::Summary summary;
  for (auto& p : poses) problem.SetParameterBlockConstant(p.data());
  problem.SetParameterBlockConstant(w.data());
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) VICAL_THROW("psf estimation: the solver failed (" << summary.message << ")");
  for (auto& p : poses) problem.SetParameterBlockVariable(p.data());
  if (JJ > 1) problem.SetParameterBlockVariable(w.data());
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) VICAL_THROW("psf estimation: the solver failed (" << summary.message << ")");

  PsfEstimate out;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.rms = std::sqrt(2 * summary.final_cost / std::max(1L, residuals)) * options.sigma;
  std::copy(illumination.begin(), illumination.end(), out.parameters.illumination);
  out.parameters.reflectance_black = rho_b;
  out.parameters.response_offset = offset;
  out.parameters.psf_parameters = w;
  std::copy(vignetting.begin(), vignetting.end(), out.parameters.vignetting);
  out.parameters.response_gamma = gamma;
  for (size_t k = 0; k < frames.size(); ++k) {
    const Eigen::Vector3d phi(poses[k][0], poses[k][1], poses[k][2]);
    out.T_target_cam.push_back(Pose(frames[k].T_target_cam.R * ExpSO3<double>(phi), {poses[k][3], poses[k][4], poses[k][5]}));
  }
  double W_max = 0;
  for (double x : w) W_max = std::max(W_max, KernelWeight(x, fo.signed_psf));
  out.kernel = KernelWeights(w, fo.signed_psf);
  // Sigmas of W / max: |dW/dw| sigma(w) / max (the normalising weight taken as exact; it is the
  // held centre where the kernel peaks there).
  out.kernel_sigma.assign(JJ, 0.0);
  if (JJ > 1 || options.estimate_response_gamma) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks;
    if (JJ > 1) blocks.push_back({w.data(), w.data()});
    if (options.estimate_response_gamma) blocks.push_back({&gamma, &gamma});
    if (cov.Compute(blocks, &problem)) {
      if (JJ > 1) {
        std::vector<double> C(static_cast<size_t>(JJ) * JJ);
        cov.GetCovarianceBlock(w.data(), w.data(), C.data());
        for (int k = 0; k < JJ; ++k)
          out.kernel_sigma[k] = std::abs(KernelWeightSlope(w[k], fo.signed_psf)) * std::sqrt(std::max(0.0, C[k * JJ + k])) / W_max;
      }
      if (options.estimate_response_gamma) {
        double c = 0;
        cov.GetCovarianceBlock(&gamma, &gamma, &c);
        out.response_gamma_sigma = std::sqrt(std::max(0.0, c));
      }
    }
  }
  return out;
}

}  // namespace vical::direct
