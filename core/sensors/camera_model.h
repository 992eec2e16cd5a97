#pragma once
// Camera model interface: projection from the camera frame to pixels with its 2x3 Jacobian,
// and unprojection to a ray. Camera errors (corner reprojection, later the direct photometric
// error) use only this interface, so any registered camera model works with any camera error.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace vical {

class CameraModel {
 public:
  virtual ~CameraModel() = default;

  // Registry name, "<projection>-<distortion>" as in Kalibr, e.g. "pinhole-radtan".
  virtual std::string name() const = 0;
  // Kalibr's camera_model / distortion_model keys.
  virtual std::string projection_name() const = 0;
  virtual std::string distortion_name() const = 0;

  // Projects p_cam to pixel coordinates; returns false when the point cannot be projected
  // (behind the camera or outside the model's valid domain). J (optional) is d uv / d p_cam.
  virtual bool Project(const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv,
                       Eigen::Matrix<double, 2, 3>* J = nullptr) const = 0;
  // A unit-depth ray (z = 1) through a pixel; false if undistortion does not converge.
  virtual bool Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray) const = 0;

  virtual const std::vector<double>& intrinsics() const = 0;   // [fu, fv, pu, pv]
  virtual const std::vector<double>& distortion() const = 0;   // coefficients

  // The same projection with other intrinsics and distortion coefficients (laid out like
  // intrinsics() and distortion()), for estimating them (effect "camera-intrinsics"). J_p
  // (optional) is d uv / d p_cam; J_params (optional) is d uv / d [intrinsics, distortion], 2 rows
  // of intrinsics().size() + distortion().size() values, row-major.
  virtual bool ProjectWithParameters(const Eigen::Vector3d& p_cam, const double* intrinsics,
                                     const double* distortion, Eigen::Vector2d* uv,
                                     Eigen::Matrix<double, 2, 3>* J_p = nullptr,
                                     double* J_params = nullptr) const = 0;
  // Starting values for a camera calibration (vical calibrate-cameras): the intrinsics and
  // distortion coefficients of a lens of this model whose focal length at the image centre is
  // `focal_px`, with the principal point at the image centre and no distortion. A model with shape
  // parameters (the unified family's xi, alpha, beta) offers several starting shapes,
  // 0 <= shape < InitialShapes(): a wide fisheye's shape parameters trade off with the focal length
  // along curved valleys, and a start in the wrong one ends in a local minimum. False where the
  // model cannot say; its cameras cannot be calibrated then.
  virtual int InitialShapes() const { return 1; }
  virtual bool InitialParameters(double focal_px, int shape, std::vector<double>* intrinsics,
                                 std::vector<double>* distortion) const {
    (void)focal_px, (void)shape, (void)intrinsics, (void)distortion;
    return false;
  }
  // A copy of this model with other intrinsics and distortion coefficients (a refined camchain).
  virtual std::shared_ptr<const CameraModel> WithParameters(const std::vector<double>& intrinsics,
                                                            const std::vector<double>& distortion) const = 0;
  int width() const { return width_; }
  int height() const { return height_; }
  void set_resolution(int w, int h) { width_ = w; height_ = h; }

 private:
  int width_ = 0, height_ = 0;
};

using CameraModelPtr = std::shared_ptr<const CameraModel>;

}  // namespace vical
