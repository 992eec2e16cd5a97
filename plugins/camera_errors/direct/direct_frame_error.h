#pragma once
// The direct camera error of one image (2017 paper, eq. 10): the grey levels of its selected
// pixels predicted by image_formation.h, minus the measured ones, over sigma_R. The inner cost of a
// SplineFactor whose N shifted terms are the IMU poses over the exposure (exposure fractions
// ExposureFraction(n, N)), so the factor compresses the frame's rows by QR to a fixed size (eqs. 25-27,
// SplineFactor's compression).
//
// Inner parameter blocks, in order:
//   pose_0 ... pose_{N-1}   [phi, p] of the IMU pose spline at each instant (6 each)
//   q_cam_imu (4, Eigen x, y, z, w), t_cam_imu (3)
//   illumination (6), reflectance_black (1), response_offset (1), psf parameters (J*J: square roots
//   of the weights, or the weights of a signed kernel), vignetting (2), response_gamma (1)
//
// Derivatives are written out (the chain rule through the ray-plane intersection, the box-filtered
// texture, its smear over each pose's share of the motion, which ties a pose's samples to the
// neighbouring poses, and the photometric terms, with the small pose chain differentiated by jets): a frame
// has thousands of pixels of J*J*N samples each, far too many for jets of every parameter. The
// test checks them against PredictIntensity differentiated by jets, itself checked against central
// differences.
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "plugins/camera_errors/direct/image_formation.h"

namespace vical::direct {

class DirectFrameError final : public ceres::CostFunction {
 public:
  // `R_ref`: the pose spline's reference rotation (T_target_imu = (R_ref Exp(phi), p)).
  // `rays`: the camera's ray table, shared by its frames.
  // `huber_k` > 0: a pixel's whitened residual e beyond k counts with Huber's loss, as the least-
  // squares residual psi(e) = sign(e) sqrt(2 k |e| - k^2) (so psi^2 is the loss; d psi / d e =
  // k / |psi|): hot or dead pixels and occlusions pull with bounded force, and the frame's rows
  // stay a least-squares problem, which the QR reduction needs.
  DirectFrameError(std::vector<PixelSample> pixels, std::shared_ptr<const RayTable> rays, const FormationOptions& options,
                   std::shared_ptr<const TargetTexture> texture, const Eigen::Matrix3d& R_ref, double sigma,
                   double huber_k = 0);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  const std::vector<PixelSample>& pixels() const { return pixels_; }
  const FormationOptions& options() const { return options_; }
  double sigma() const { return 1.0 / inv_sigma_; }
  double huber_k() const { return huber_k_; }

 private:
  std::vector<PixelSample> pixels_;
  std::shared_ptr<const RayTable> rays_;
  FormationOptions options_;
  std::shared_ptr<const TargetTexture> texture_;
  IlluminationFrame frame_;
  Eigen::Matrix3d R_ref_;
  double inv_sigma_;
  double huber_k_;
};

}  // namespace vical::direct
