// Real images rendered by the direct camera error's image formation (issue 13): one frame each of
// ../shared/data/images, its pose from the detected corners, and the PSF, illumination,
// reflectance and offset fitted to its kept pixels (EstimatePsf on the one frame: no motion blur in
// the model, so any blur a frame has goes into the kernel).
//
// The measure. An edge displaced by d shows d times its grey-level gradient: about the frame's own
// pose the corners scatter by pnp_rms (detection, the lens model's and the print's imperfections),
// so the RMS gradient over the kept pixels times pnp_rms / sqrt(2), with the image's noise (from
// the flat white between the tags), is the level of residuals a rendering at this geometry leaves.
// The tests allow 1.5 times that level.
//
// VICAL_DIRECT_RESIDUALS=DIR writes each image, its rendering and their difference side by side to
// DIR/<name>_residuals.png (and a part enlarged, _zoom.png). The images are not in the repository:
// they contain ../shared/data's frames.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/estimator/initializer.h"
#include "core/geometry/so3.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/camera_errors/direct/psf_estimation.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/data_sources/pixel_capture.h"
#include "plugins/detectors/aprilgrid_detector.h"
#include "plugins/targets/grid_targets.h"

namespace vical {
namespace {

const std::string kImages = std::string(VICAL_SOURCE_DIR) + "/../shared/data/images/aprilgrid/";

struct FrameFit {
  direct::PsfEstimate estimate;
  std::vector<uint8_t> kept;  // per pixel of the image: used by the fit
  size_t pixels = 0;
  double noise = 0;           // the image's grey-level noise [levels]
  double gradient_rms = 0;    // over the kept pixels [levels/px]
  double expected_rms = 0;    // hypot(noise, gradient_rms pnp_rms / sqrt(2))
};

// The fit of one frame (see the file's comment). `noise_region`: where the image's noise is
// measured (bright pixels not kept, neighbouring differences below 30 levels).
FrameFit FitFrame(const cv::Mat& grey, const CameraModel& camera, const Target& target, const CameraFrame& frame,
                  const Pose& T_target_cam, double pnp_rms, int psf_size, double psf_step_px, const cv::Rect& noise_region,
                  bool signed_psf = false, bool estimate_gamma = false) {
  // With the gamma estimated the offset is held at 0: an image encoded for display has none (the
  // camera took its black level off before encoding), and the two trade off (a free offset moved
  // a rendered recording's gamma by 4 sigma: PsfEstimation.ResponseGammaOfADisplayEncodedImage).
  const int W = grey.cols, H = grey.rows;
  auto rays = std::make_shared<direct::RayTable>(camera);
  auto texture = std::make_shared<direct::TargetTexture>(target);
  direct::PsfEstimationOptions po;
  po.formation.psf_size = psf_size;
  po.formation.psf_step_px = psf_step_px;
  po.formation.signed_psf = signed_psf;
  po.estimate_response_gamma = estimate_gamma;
  po.estimate_response_offset = !estimate_gamma;
  direct::StaticFrame sf{{}, T_target_cam};
  PixelCaptureOptions capture;
  capture.max_pixels = 8000;  // one frame: more of its edges than a calibration's default keeps
  for (const FramePixel& p : CapturePixels(grey, frame, capture)) {
    direct::PixelSample s;
    s.u = p.u, s.v = p.v, s.measured = p.level;
    if (direct::FootprintHalfWidths(*rays, T_target_cam, psf_step_px, &s) &&
        direct::SeesPattern(*rays, *texture, s, T_target_cam, psf_step_px, 3))
      sf.pixels.push_back(s);
  }
  FrameFit fit;
  fit.pixels = sf.pixels.size();
  if (sf.pixels.empty()) return fit;
  direct::FormationParameters start;
  start.illumination[0] = 200, start.reflectance_black = 0.1, start.response_offset = 0;
  fit.estimate = direct::EstimatePsf({sf}, rays, texture, start, po);
  fit.kept.assign(static_cast<size_t>(W) * H, 0);
  for (const auto& px : sf.pixels) fit.kept[px.v * W + px.u] = 1;
  std::vector<double> diffs;
  const cv::Rect r = noise_region & cv::Rect(1, 1, W - 3, H - 2);
  for (int v = r.y; v < r.y + r.height; ++v)
    for (int u = r.x; u < r.x + r.width; ++u) {
      const int a = grey.at<uint8_t>(v, u), b = grey.at<uint8_t>(v, u + 1);
      if (!fit.kept[v * W + u] && !fit.kept[v * W + u + 1] && a > 100 && b > 100 && std::abs(a - b) < 30)
        diffs.push_back(std::abs(a - b));
    }
  if (diffs.size() > 1000) {
    std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
    fit.noise = std::max(1.0, diffs[diffs.size() / 2] / 0.6745 / std::sqrt(2.0));
  }
  double g2 = 0;
  for (const auto& px : sf.pixels) {
    const int u = std::clamp<int>(px.u, 1, W - 2), v = std::clamp<int>(px.v, 1, H - 2);
    const double gu = 0.5 * (grey.at<uint8_t>(v, u + 1) - grey.at<uint8_t>(v, u - 1));
    const double gv = 0.5 * (grey.at<uint8_t>(v + 1, u) - grey.at<uint8_t>(v - 1, u));
    g2 += gu * gu + gv * gv;
  }
  fit.gradient_rms = std::sqrt(g2 / sf.pixels.size());
  fit.expected_rms = std::hypot(fit.noise, fit.gradient_rms * pnp_rms / std::sqrt(2.0));
  return fit;
}

// The kernel's spread: the square root of its second moments about its centroid along the image's
// u and v [px] (weights W at spacing mu).
Eigen::Vector2d KernelSpreadPx(const std::vector<double>& W, int J, double mu) {
  double s = 0, mu_u = 0, mu_v = 0;
  for (int i = 0; i < J; ++i)
    for (int j = 0; j < J; ++j) s += W[i * J + j], mu_u += W[i * J + j] * j, mu_v += W[i * J + j] * i;
  mu_u /= s, mu_v /= s;
  double vu = 0, vv = 0;
  for (int i = 0; i < J; ++i)
    for (int j = 0; j < J; ++j) vu += W[i * J + j] * (j - mu_u) * (j - mu_u), vv += W[i * J + j] * (i - mu_v) * (i - mu_v);
  return {mu * std::sqrt(vu / s), mu * std::sqrt(vv / s)};
}

// One board of a grid printed as several boards (the phone frame's two 6 x 6 halves of a 12 x 6
// AprilGrid): the grid's points, but only the tag rows [row0, row1) and their corner squares
// printed. With the whole grid's pattern a board's rendering would have the other board's tags
// where the real image has the monitor's margin and bezel.
class GridBoard final : public Target {
 public:
  GridBoard(std::shared_ptr<const AprilGridTarget> grid, int row0, int row1, double tag_size)
      : grid_(std::move(grid)), pitch_(tag_size * (1 + grid_->tag_spacing())), gap_(tag_size * grid_->tag_spacing()),
        row0_(row0), row1_(row1) {}
  std::string name() const override { return grid_->name(); }
  int point_rows() const override { return grid_->point_rows(); }
  int point_cols() const override { return grid_->point_cols(); }
  Eigen::Vector3d Point(int id) const override { return grid_->Point(id); }
  std::string Describe() const override {
    return grid_->Describe() + ", tag rows " + std::to_string(row0_) + " to " + std::to_string(row1_ - 1);
  }
  double Reflectance(double x, double y) const override { return Printed(y, y) ? grid_->Reflectance(x, y) : 1.0; }
  std::vector<DarkRect> DarkRegions() const override {
    std::vector<DarkRect> out;
    for (const DarkRect& d : grid_->DarkRegions())
      if (Printed(d.y0, d.y1)) out.push_back(d);
    return out;
  }

 private:
  bool Printed(double y0, double y1) const { return y0 >= row0_ * pitch_ - gap_ - 1e-9 && y1 <= row1_ * pitch_ + 1e-9; }
  std::shared_ptr<const AprilGridTarget> grid_;
  double pitch_, gap_;
  int row0_, row1_;
};

// With VICAL_DIRECT_RESIDUALS set: image | rendering | difference x4 about grey at the kept pixels,
// and `zoom` of it three times enlarged.
void WriteResiduals(const std::string& name, const cv::Mat& grey, const CameraModel& camera, const Target& target,
                    const FrameFit& fit, int psf_size, double psf_step_px, const cv::Rect& zoom, bool signed_psf = false) {
  const char* out = std::getenv("VICAL_DIRECT_RESIDUALS");
  if (!out) return;
  const int W = grey.cols, H = grey.rows;
  direct::FormationOptions fo;
  fo.psf_size = psf_size, fo.psf_step_px = psf_step_px, fo.blur_poses = 1, fo.signed_psf = signed_psf;
  const std::vector<float> rendered = direct::RenderFormation(direct::RayTable(camera), direct::TargetTexture(target),
                                                              fit.estimate.T_target_cam, fit.estimate.parameters, fo, 128);
  cv::Mat side(H, W * 3, CV_8U, cv::Scalar(128));
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const double r = rendered[v * W + u];
      side.at<uint8_t>(v, u) = grey.at<uint8_t>(v, u);
      side.at<uint8_t>(v, W + u) = cv::saturate_cast<uint8_t>(r);
      if (fit.kept[v * W + u]) side.at<uint8_t>(v, 2 * W + u) = cv::saturate_cast<uint8_t>(128 + 4 * (grey.at<uint8_t>(v, u) - r));
    }
  cv::imwrite(std::string(out) + "/" + name + "_residuals.png", side);
  const int z = 3;
  cv::Mat enlarged(zoom.height * z, 3 * zoom.width * z, CV_8U);
  for (int y = 0; y < zoom.height * z; ++y)
    for (int x = 0; x < 3 * zoom.width * z; ++x)
      enlarged.at<uint8_t>(y, x) =
          side.at<uint8_t>(zoom.y + y / z, (x / (zoom.width * z)) * W + zoom.x + (x % (zoom.width * z)) / z);
  cv::imwrite(std::string(out) + "/" + name + "_residuals_zoom.png", enlarged);
}

void RecordFit(const std::string& prefix, const FrameFit& f, double pnp_rms) {
  ::testing::Test::RecordProperty(prefix + "pixels", std::to_string(f.pixels));
  ::testing::Test::RecordProperty(prefix + "residual_rms_levels", std::to_string(f.estimate.rms));
  ::testing::Test::RecordProperty(prefix + "image_noise_levels", std::to_string(f.noise));
  ::testing::Test::RecordProperty(prefix + "pnp_rms_px", std::to_string(pnp_rms));
  ::testing::Test::RecordProperty(prefix + "gradient_rms_levels_px", std::to_string(f.gradient_rms));
  ::testing::Test::RecordProperty(prefix + "expected_rms_levels", std::to_string(f.expected_rms));
  ::testing::Test::RecordProperty(prefix + "reflectance_black", std::to_string(f.estimate.parameters.reflectance_black));
  ::testing::Test::RecordProperty(prefix + "illumination_a0", std::to_string(f.estimate.parameters.illumination[0]));
  ::testing::Test::RecordProperty(prefix + "response_offset", std::to_string(f.estimate.parameters.response_offset));
  ::testing::Test::RecordProperty(prefix + "response_gamma", std::to_string(f.estimate.parameters.response_gamma) + " +- " +
                                                                 std::to_string(f.estimate.response_gamma_sigma));
}

// EuRoC's frames (MT9V034, 752x480) with EuRoC's intrinsics. Measured on the three frames: 1.26
// to 1.32 times the level above (12.9 levels against 10.3 on euroc_0.png; the linear response, the
// print's white margin and the lens model are what the model has that the corners do not see).
// Before the pixels were held to the printed pattern (SeesPattern) the room below the board counted
// and euroc_0.png was at 17.6.
class DirectRealImages : public ::testing::TestWithParam<std::string> {};

TEST_P(DirectRealImages, FrameIsRenderedByTheModel) {
  const std::string name = GetParam();
  const std::string path = kImages + name + ".png";
  if (!std::filesystem::exists(path))
    GTEST_SKIP() << "real data not found at " << path << " (../shared/data next to the source tree); skipping";
  cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(grey.cols, 752);
  const auto grid = std::make_shared<AprilGridTarget>(6, 6, 0.088, 0.3);
  const PinholeCamera camera({458.654, 457.296, 367.215, 248.375}, "radtan",
                             {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}, 752, 480);
  AprilGridDetector detector(grid);
  const TargetDetection td = detector.Detect(ImageView{grey.cols, grey.rows, 1, 1, grey.step, grey.data});
  ASSERT_TRUE(td.accepted) << td.reason;
  CameraFrame frame;
  for (size_t k = 0; k < td.ids.size(); ++k) frame.corners.push_back({td.ids[k], td.uv[k]});
  Pose T_target_cam;
  double pnp_rms = 0;
  ASSERT_TRUE(EstimateFramePose(camera, *grid, frame, 5.0, &T_target_cam, &pnp_rms));
  const FrameFit fit = FitFrame(grey, camera, *grid, frame, T_target_cam, pnp_rms, 5, 0.5, cv::Rect(40, 40, 671, 400));
  ASSERT_GT(fit.pixels, 3000u);
  ASSERT_GT(fit.noise, 0) << "too little flat white to measure the image's noise";
  RecordFit("", fit, pnp_rms);
  EXPECT_LT(fit.estimate.rms, 1.5 * fit.expected_rms)
      << "the model explains the image's edges far worse than the corners' geometry allows";
  WriteResiduals(name, grey, camera, *grid, fit, 5, 0.5, cv::Rect(200, 150, 200, 150));
}

INSTANTIATE_TEST_SUITE_P(Euroc, DirectRealImages,
                         ::testing::Values("euroc_0", "euroc_cam_april_cam0", "euroc_cam_april_1"));

// A phone's frame (1920x1080) of two 6x6 AprilGrids shown side by side on a monitor: tags 0-35 on
// the left, 36-71 on the right, so the two are one 12x6 grid's two halves, each board its own pose.
// No intrinsics come with the image, and the tag size does not matter (one frame: a board twice
// the size twice as far looks the same), the tag spacing does. Both come from the frame's 576
// corners: the focal length searched at the image centre, then fu, fv, the principal point,
// radtan's four coefficients, the tag spacing and the two poses by Levenberg-Marquardt. (Both
// boards lie in the monitor's plane, so the principal point is weakly determined; the rendering
// needs a camera that maps the boards' points where they are seen, not the lens's true values.)
// Each board is then fitted as a frame of its own (its own illumination: a monitor's brightness
// varies with the viewing angle), first with the paper's model, then with a phone's processing
// modelled: the response's gamma (the image is encoded for display) and a signed kernel (it is
// sharpened: edges undershoot on the dark side). Measured: the paper's model leaves 21.4 and 22.8
// levels RMS on the two boards, and reads the encoded edges as a white print dilated (a0 2300,
// response offset -2050); the extended one 14.0 and 16.3, gamma 2.85 on both boards, a kernel of
// 0.55 px spread with negative lobes. Against the level the corners' geometry allows (see the file's
// comment: 8.2 and 18.4 levels here, the right board's corners scattering twice as much) the left
// board is at 1.7 times, the right at 0.9 (EuRoC's frames: 1.3); what is left on the left board is
// not identified (candidates: the monitor's pixel grid, on which a tag of 86 display pixels puts
// its bits up to half a display pixel off, and the video's compression), so the test holds the
// extension's gain and the two boards' agreement, not that level.
TEST(DirectRealImages, PhoneFrameOfTwoBoardsOnAMonitorIsRenderedByTheModel) {
  const std::string path = kImages + "phone_two_boards.png";
  if (!std::filesystem::exists(path))
    GTEST_SKIP() << "real data not found at " << path << " (../shared/data next to the source tree); skipping";
  const cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
  const int W = grey.cols, H = grey.rows;
  ASSERT_EQ(W, 1920);
  // Each half of the image on its own (the other half white), with the whole 12 x 6 grid.
  std::vector<CameraFrame> boards(2);
  {
    AprilGridDetector detector(std::make_shared<AprilGridTarget>(12, 6, 1.0, 0.3));
    for (int b = 0; b < 2; ++b) {
      cv::Mat half = grey.clone();
      half(cv::Rect(b == 0 ? W / 2 : 0, 0, W / 2, H)).setTo(255);
      const TargetDetection td = detector.Detect(ImageView{half.cols, half.rows, 1, 1, half.step, half.data});
      ASSERT_TRUE(td.accepted) << "board " << b << ": " << td.reason;
      ASSERT_EQ(td.ids.size(), 144u) << "board " << b;
      for (size_t k = 0; k < td.ids.size(); ++k) boards[b].corners.push_back({td.ids[k], td.uv[k]});
    }
  }
  // The start: the focal length at the image centre, no distortion, spacing 0.3, whose PnP fits best.
  const double cu = 0.5 * (W - 1), cv0 = 0.5 * (H - 1);
  Pose start[2];
  double best_rms = 1e9, best_f = 0;
  for (double f = 600; f < 8000; f *= 1.04) {
    const PinholeCamera camera({f, f, cu, cv0}, "radtan", {0, 0, 0, 0}, W, H);
    const AprilGridTarget grid(12, 6, 1.0, 0.3);
    Pose T[2];
    double rms[2];
    if (!EstimateFramePose(camera, grid, boards[0], 50, &T[0], &rms[0]) ||
        !EstimateFramePose(camera, grid, boards[1], 50, &T[1], &rms[1]))
      continue;
    if (std::hypot(rms[0], rms[1]) < best_rms) best_rms = std::hypot(rms[0], rms[1]), best_f = f, start[0] = T[0], start[1] = T[1];
  }
  ASSERT_GT(best_f, 0) << "no focal length fits the corners";
  // x: fu, fv, cu, cv, k1, k2, p1, p2, spacing, then per board a rotation and a translation
  // increment of T_target_cam (right-multiplied rotation).
  Eigen::VectorXd x(9 + 12);
  x << best_f, best_f, cu, cv0, 0, 0, 0, 0, 0.3, Eigen::VectorXd::Zero(12);
  auto pose_of = [&](const Eigen::VectorXd& x, int b) {
    return Pose(start[b].R * ExpSO3<double>(Eigen::Vector3d(x.segment<3>(9 + 6 * b))), start[b].t + x.segment<3>(12 + 6 * b));
  };
  auto residuals = [&](const Eigen::VectorXd& x) {
    const PinholeCamera camera({x[0], x[1], x[2], x[3]}, "radtan", {x[4], x[5], x[6], x[7]}, W, H);
    const AprilGridTarget grid(12, 6, 1.0, x[8]);
    Eigen::VectorXd r(2 * (boards[0].corners.size() + boards[1].corners.size()));
    int n = 0;
    for (int b = 0; b < 2; ++b) {
      const Pose T_cam_target = pose_of(x, b).Inverse();
      for (const auto& c : boards[b].corners) {
        Eigen::Vector2d uv;
        if (!camera.Project(T_cam_target * grid.Point(c.point_id), &uv)) uv = c.uv + Eigen::Vector2d(1e3, 1e3);
        r.segment<2>(n) = uv - c.uv;
        n += 2;
      }
    }
    return r;
  };
  Eigen::VectorXd r = residuals(x);
  double lambda = 1e-3;
  for (int it = 0; it < 200 && lambda < 1e8; ++it) {
    Eigen::MatrixXd J(r.size(), x.size());
    for (int k = 0; k < x.size(); ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
      Eigen::VectorXd xp = x, xm = x;
      xp[k] += h, xm[k] -= h;
      J.col(k) = (residuals(xp) - residuals(xm)) / (2 * h);
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd step = -(A + lambda * Eigen::MatrixXd(A.diagonal().asDiagonal())).ldlt().solve(J.transpose() * r);
    const Eigen::VectorXd r_new = residuals(x + step);
    if (r_new.squaredNorm() < r.squaredNorm()) {
      const bool done = r.squaredNorm() - r_new.squaredNorm() < 1e-10 * r.squaredNorm();
      x += step, r = r_new, lambda *= 0.3;
      if (done) break;
    } else {
      lambda *= 10;
    }
  }
  double pnp_rms[2] = {0, 0};
  for (int b = 0, n = 0; b < 2; ++b) {
    for (size_t k = 0; k < boards[b].corners.size(); ++k, n += 2) pnp_rms[b] += r.segment<2>(n).squaredNorm();
    pnp_rms[b] = std::sqrt(pnp_rms[b] / boards[b].corners.size());
  }
  RecordProperty("corner_start_rms_px", std::to_string(best_rms / std::sqrt(2.0)));
  RecordProperty("camera", std::to_string(x[0]) + " " + std::to_string(x[1]) + " " + std::to_string(x[2]) + " " +
                               std::to_string(x[3]) + " radtan " + std::to_string(x[4]) + " " + std::to_string(x[5]) + " " +
                               std::to_string(x[6]) + " " + std::to_string(x[7]));
  RecordProperty("tag_spacing", std::to_string(x[8]));
  // The corners fitted to well under a pixel: the camera maps the boards where they are seen.
  EXPECT_LT(std::max(pnp_rms[0], pnp_rms[1]), 0.6) << "the camera fitted to the frame's corners does not map them";
  const auto camera = std::make_shared<PinholeCamera>(std::vector<double>{x[0], x[1], x[2], x[3]}, "radtan",
                                                      std::vector<double>{x[4], x[5], x[6], x[7]}, W, H);
  const auto grid = std::make_shared<AprilGridTarget>(12, 6, 1.0, x[8]);
  const int J = 7;
  const double mu = 0.75;  // the phone's blur is wider than EuRoC's: a kernel 5.25 px across
  Eigen::Vector2d spread[2], spread_sigma[2];
  double gamma[2], gamma_sigma[2];
  for (int b = 0; b < 2; ++b) {
    Eigen::Vector2d lo(W, H), hi(0, 0);
    for (const auto& c : boards[b].corners) lo = lo.cwiseMin(c.uv), hi = hi.cwiseMax(c.uv);
    const cv::Rect hull(static_cast<int>(lo.x()), static_cast<int>(lo.y()), static_cast<int>(hi.x() - lo.x()),
                        static_cast<int>(hi.y() - lo.y()));
    const std::string prefix = "board" + std::to_string(b) + "_";
    const GridBoard board(grid, 6 * b, 6 * b + 6, 1.0);
    // The paper's model (linear response, positive kernel), then the extended one.
    const FrameFit paper = FitFrame(grey, *camera, board, boards[b], pose_of(x, b), pnp_rms[b], J, mu, hull, false, false);
    RecordFit(prefix + "paper_", paper, pnp_rms[b]);
    const FrameFit fit = FitFrame(grey, *camera, board, boards[b], pose_of(x, b), pnp_rms[b], J, mu, hull, true, true);
    ASSERT_GT(fit.pixels, 3000u) << prefix;
    ASSERT_GT(fit.noise, 0) << prefix << "too little flat white to measure the image's noise";
    RecordFit(prefix, fit, pnp_rms[b]);
    std::string kernel;
    for (double w : fit.estimate.kernel) kernel += std::to_string(w).substr(0, 6) + " ";
    RecordProperty(prefix + "kernel", kernel);
    // The gamma and the sharpening take out a fifth of the paper's residuals at least (measured:
    // 21.4 -> 14.0 levels on the left board, 22.8 -> 16.3 on the right).
    EXPECT_LT(fit.estimate.rms, 0.8 * paper.estimate.rms) << prefix;
    gamma[b] = fit.estimate.parameters.response_gamma, gamma_sigma[b] = fit.estimate.response_gamma_sigma;
    ASSERT_GT(gamma_sigma[b], 0) << prefix;
    spread[b] = KernelSpreadPx(fit.estimate.kernel, J, mu);
    // The spread's sigma, to first order from the weights' sigmas (taken as independent).
    Eigen::Vector2d var = Eigen::Vector2d::Zero();
    for (size_t k = 0; k < fit.estimate.kernel.size(); ++k) {
      std::vector<double> w = fit.estimate.kernel;
      const double h = 1e-6;
      w[k] += h;
      const Eigen::Vector2d d = (KernelSpreadPx(w, J, mu) - spread[b]) / h;
      var += (d * fit.estimate.kernel_sigma[k]).cwiseAbs2();
    }
    spread_sigma[b] = var.cwiseSqrt();
    RecordProperty(prefix + "kernel_spread_u_px", std::to_string(spread[b].x()) + " +- " + std::to_string(spread_sigma[b].x()));
    RecordProperty(prefix + "kernel_spread_v_px", std::to_string(spread[b].y()) + " +- " + std::to_string(spread_sigma[b].y()));
    const cv::Rect zoom(static_cast<int>(lo.x()) + 100, static_cast<int>(lo.y()) + 100, 250, 180);
    WriteResiduals("phone_two_boards_board" + std::to_string(b) + "_paper", grey, *camera, board, paper, J, mu, zoom, false);
    WriteResiduals("phone_two_boards_board" + std::to_string(b), grey, *camera, board, fit, J, mu, zoom, true);
  }
  // The same camera seen through both boards, fitted independently: its response's gamma and its
  // kernel's spread agree within 4 sigma of their difference.
  EXPECT_LT(std::abs(gamma[0] - gamma[1]), 4 * std::hypot(gamma_sigma[0], gamma_sigma[1]))
      << "gamma " << gamma[0] << " (left board) vs " << gamma[1] << " (right board)";
  for (int axis = 0; axis < 2; ++axis)
    EXPECT_LT(std::abs(spread[0][axis] - spread[1][axis]), 4 * std::hypot(spread_sigma[0][axis], spread_sigma[1][axis]))
        << (axis ? "v" : "u") << ": kernel spread " << spread[0][axis] << " px (left board) vs " << spread[1][axis]
        << " px (right board)";
}

}  // namespace
}  // namespace vical
