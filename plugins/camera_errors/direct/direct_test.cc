// The direct camera error's image formation: the box-filtered target texture against point samples
// of Target::Reflectance, the prediction's derivatives against central differences, and whole
// rendered images against core/simulation/render.h, a renderer written independently (point
// samples per pixel, Gaussian defocus).
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/simulation/render.h"
#include "core/estimator/functors/corner_reprojection_error.h"
#include "core/estimator/spline_factor.h"
#include "core/geometry/so3.h"
#include "core/spline/uniform_bspline.h"
#include "plugins/camera_errors/direct/direct_frame_error.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/camera_errors/direct/image_formation.h"
#include "plugins/camera_errors/direct/psf_estimation.h"
#include "plugins/camera_errors/direct/psf_gauge.h"
#include "plugins/data_sources/pixel_capture.h"
#include "plugins/camera_errors/direct/target_texture.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/targets/grid_targets.h"
#include "tests/support/jacobian_check.h"

namespace vical::direct {
namespace {

const AprilGridTarget kGrid(6, 6, 0.088, 0.3);
const CheckerboardTarget kBoard(6, 7, 0.04, 0.04);

// The black fraction of a box by the midpoint rule on n x n point samples of Reflectance.
double SampledDarkness(const Target& t, double x, double y, double hx, double hy, int n) {
  double black = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      black += 1.0 - t.Reflectance(x - hx + (i + 0.5) * 2 * hx / n, y - hy + (j + 0.5) * 2 * hy / n);
  return black / (n * n);
}

// Against 400 x 400 point samples the box average is within the samples' own error: a straight
// edge through the box is off by at most half a sample row, 1/800 of the box; an AprilGrid cell's
// corner adds as much per edge. 0.004 bounds four such edges.
TEST(TargetTexture, DarknessIsTheBoxAverageOfTheReflectance) {
  std::mt19937 rng(11);
  for (const Target* t : {static_cast<const Target*>(&kGrid), static_cast<const Target*>(&kBoard)}) {
    const TargetTexture texture(*t);
    std::uniform_real_distribution<double> ux(texture.x_min() - 0.01, texture.x_max() + 0.01),
        uy(texture.y_min() - 0.01, texture.y_max() + 0.01), uh(0.0002, 0.006);
    double worst = 0;
    int partial = 0;
    for (int k = 0; k < 300; ++k) {
      const double x = ux(rng), y = uy(rng), hx = uh(rng), hy = uh(rng);
      const double d = texture.Darkness(x, y, hx, hy);
      worst = std::max(worst, std::abs(d - SampledDarkness(*t, x, y, hx, hy, 400)));
      partial += d > 0.01 && d < 0.99;
    }
    EXPECT_LT(worst, 0.004) << t->name();
    EXPECT_GT(partial, 30) << t->name() << ": too few boxes on an edge to test";
  }
}

TEST(TargetTexture, TargetsWithoutRectanglesAreRefusedByName) {
  class Dots final : public Target {
   public:
    std::string name() const override { return "dot-grid"; }
    int point_rows() const override { return 2; }
    int point_cols() const override { return 2; }
    Eigen::Vector3d Point(int id) const override { return {double(id % 2), double(id / 2), 0}; }
    std::string Describe() const override { return "dots 2x2"; }
  };
  try {
    TargetTexture texture{Dots()};
    FAIL() << "a target without dark regions was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("target 'dot-grid' (dots 2x2) is not made of black rectangles"), std::string::npos)
        << e.what();
  }
}

// A few pixels' predicted grey levels as one cost function of every parameter the formation takes:
// N poses (rotation vector and translation of T_target_cam each), illumination, rho_b, o, the PSF's
// square-root weights and the vignetting.
struct PixelsCost {
  std::vector<PixelSample> pixels;
  FormationOptions options;
  const RayTable* rays;
  const TargetTexture* texture;
  IlluminationFrame frame;
  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    const int N = options.blur_poses;
    std::vector<std::array<T, 9>> R(N);
    std::vector<const T*> R_ptr, t_ptr;
    for (int n = 0; n < N; ++n) {
      ceres::AngleAxisToRotationMatrix(p[2 * n], ceres::RowMajorAdapter3x3(R[n].data()));
      R_ptr.push_back(R[n].data());
      t_ptr.push_back(p[2 * n + 1]);
    }
    const int b = 2 * N;
    for (size_t k = 0; k < pixels.size(); ++k)
      if (!PredictIntensity<T>(pixels[k], *rays, options, *texture, frame, R_ptr.data(), t_ptr.data(), p[b], p[b + 1][0],
                               p[b + 2][0], p[b + 3], p[b + 4], p[b + 5][0], &residuals[k]))
        return false;
    return true;
  }
};

// The camera looking at the AprilGrid from 0.8 m, tilted.
Pose GridView(double tilt_x = 0.25, double tilt_y = -0.2) {
  return TargetFacingCamera(kGrid, {0.02, -0.01, 0.8}, {tilt_x, tilt_y, 0.1}).Inverse();  // T_target_cam
}

std::shared_ptr<PinholeCamera> Camera() {
  return std::make_shared<PinholeCamera>(std::vector<double>{460, 460, 376, 240}, "radtan",
                                         std::vector<double>{-0.28, 0.07, 0.0002, 0.00002}, 752, 480);
}

// Its rays, computed once.
std::shared_ptr<const RayTable> Rays() {
  static const std::shared_ptr<const RayTable> table = std::make_shared<RayTable>(*Camera());
  return table;
}

// The small formation the frame tests use: a 3 x 3 kernel at 0.7 px, 3 poses over the exposure.
FormationOptions SmallFormation() {
  FormationOptions o;
  o.psf_size = 3;
  o.psf_step_px = 0.7;
  o.blur_poses = 3;
  return o;
}

TEST(ImageFormation, DerivativesMatchCentralDifferences) {
  const TargetTexture texture(kGrid);
  PixelsCost cost{{}, SmallFormation(), Rays().get(), &texture, IlluminationFrame::Of(texture)};
  // Poses over an exposure: the view turning and sliding a little.
  std::vector<std::vector<double>> params;
  for (int n = 0; n < 3; ++n) {
    Pose T = GridView(0.25 + 0.004 * n, -0.2 - 0.003 * n);
    T.t += Eigen::Vector3d(0.001 * n, -0.0005 * n, 0);
    Eigen::Vector3d aa;
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Rr = T.R;
    ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(Rr.data()), aa.data());
    params.push_back({aa.x(), aa.y(), aa.z()});
    params.push_back({T.t.x(), T.t.y(), T.t.z()});
  }
  params.push_back({190, 8, -5, -12, 4, 3});                            // illumination
  params.push_back({0.08});                                              // rho_b
  params.push_back({12});                                                // o
  params.push_back({0.5, 0.8, 0.45, 0.9, 1.0, 0.85, 0.4, 0.75, 0.5});  // sqrt weights
  params.push_back({-0.1, 0.02});                                        // vignetting
  params.push_back({1.8});                                               // response gamma
  // Pixels near edges of the pattern (where the derivatives are not zero), from a rendered view.
  const Pose middle = GridView(0.254, -0.203);
  const auto image = RenderFormation(*Rays(), texture, {middle}, FormationParameters(), FormationOptions());
  std::mt19937 rng(3);
  for (int tries = 0; cost.pixels.size() < 12 && tries < 100000; ++tries) {
    const int u = 1 + static_cast<int>(rng() % 750), v = 1 + static_cast<int>(rng() % 478);
    const float g = image[v * 752 + u] - image[v * 752 + u - 1];
    if (std::abs(g) < 30) continue;
    PixelSample px;
    px.u = static_cast<uint16_t>(u), px.v = static_cast<uint16_t>(v);
    ASSERT_TRUE(FootprintHalfWidths(*Rays(), middle, cost.options.psf_step_px, &px));
    cost.pixels.push_back(px);
  }
  ASSERT_EQ(cost.pixels.size(), 12u);
  auto* f = new ceres::DynamicAutoDiffCostFunction<PixelsCost, 8>(new PixelsCost(cost));
  for (const auto& p : params) f->AddParameterBlock(static_cast<int>(p.size()));
  f->SetNumResiduals(static_cast<int>(cost.pixels.size()));
  std::unique_ptr<ceres::CostFunction> owned(f);
  // A small step: the texture is piecewise linear, and a step across a kink would not be a
  // derivative (1e-8 m at 0.8 m leaves 1e-6 of rounding against grey levels of 200).
  testing::ExpectJacobiansMatchNumeric(*owned, params, 1e-5, 1e-8);
  // And the derivatives are not all zero where it matters: every pose moves some pixel.
  const auto J = testing::AnalyticJacobians(*owned, params);
  for (int n = 0; n < 6; ++n) EXPECT_GT(J[n].cwiseAbs().maxCoeff(), 1.0) << "block " << n;
}

// The frame error's written-out derivatives against PredictIntensity differentiated by jets (itself
// checked against central differences above), on the same pose chain (T_target_imu = (R_ref
// Exp(phi), p), T_cam_imu from q and t).
struct ReferenceFrameCost {
  std::vector<PixelSample> pixels;
  FormationOptions options;
  const RayTable* rays;
  const TargetTexture* texture;
  IlluminationFrame frame;
  Eigen::Matrix3d R_ref;
  double sigma;
  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    const int N = options.blur_poses;
    std::vector<std::array<T, 9>> R(N);
    std::vector<std::array<T, 3>> t(N);
    std::vector<const T*> R_ptr, t_ptr;
    for (int n = 0; n < N; ++n) {
      Mat3<T> R_ct;
      Vec3<T> t_ct;
      CamFromTarget<T>(R_ref, p[n], p[n] + 3, p[N], p[N + 1], &R_ct, &t_ct);
      const Mat3<T> R_tc = R_ct.transpose();
      const Vec3<T> t_tc = -(R_tc * t_ct);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) R[n][3 * a + b] = R_tc(a, b);
        t[n][a] = t_tc[a];
      }
      R_ptr.push_back(R[n].data());
      t_ptr.push_back(t[n].data());
    }
    for (size_t k = 0; k < pixels.size(); ++k) {
      T b;
      if (!PredictIntensity<T>(pixels[k], *rays, options, *texture, frame, R_ptr.data(), t_ptr.data(), p[N + 2], p[N + 3][0],
                               p[N + 4][0], p[N + 5], p[N + 6], p[N + 7][0], &b))
        return false;
      residuals[k] = (b - static_cast<double>(pixels[k].measured)) / sigma;
    }
    return true;
  }
};

// Pixels of a view near the pattern's edges, with their measured levels from a render of `view`.
std::vector<PixelSample> EdgePixels(const Pose& view, const FormationOptions& o, int count, uint32_t seed) {
  const TargetTexture texture(kGrid);
  const auto image = RenderFormation(*Rays(), texture, {view}, FormationParameters(), FormationOptions());
  std::mt19937 rng(seed);
  std::vector<PixelSample> out;
  for (int tries = 0; static_cast<int>(out.size()) < count && tries < 200000; ++tries) {
    const int u = 1 + static_cast<int>(rng() % 750), v = 1 + static_cast<int>(rng() % 478);
    if (std::abs(image[v * 752 + u] - image[v * 752 + u - 1]) < 30) continue;
    PixelSample px;
    px.u = static_cast<uint16_t>(u), px.v = static_cast<uint16_t>(v);
    px.measured = image[v * 752 + u] + 3.0f;
    if (!FootprintHalfWidths(*Rays(), view, o.psf_step_px, &px)) continue;
    out.push_back(px);
  }
  return out;
}

// A frame's parameter blocks at a view of the grid: N poses about T_target_imu = view (T_cam_imu
// near identity), the photometric blocks away from their neutral values.
std::vector<std::vector<double>> FrameParameters(const FormationOptions& o) {
  std::vector<std::vector<double>> p;
  for (int n = 0; n < o.blur_poses; ++n) p.push_back({0.003 * n, -0.002 * n, 0.001, 0.0008 * n, -0.0004 * n, 0.002});
  p.push_back({0.01, -0.02, 0.005, 0.9997});  // q_cam_imu (x, y, z, w), not quite unit
  p.push_back({0.01, -0.005, 0.02});
  p.push_back({190, 8, -5, -12, 4, 3});
  p.push_back({0.08});
  p.push_back({12});
  std::vector<double> w;
  for (int k = 0; k < o.psf_weights(); ++k) w.push_back(0.4 + 0.6 * std::exp(-0.3 * std::abs(k - o.psf_weights() / 2)));
  p.push_back(w);
  p.push_back({-0.1, 0.02});
  p.push_back({1.6});  // a gamma response
  return p;
}

void ExpectWrittenOutDerivativesOfTheFormation(const FormationOptions& o);

// Both kernel parametrisations: W = w^2, and a signed kernel (W = w, one weight negative).
TEST(DirectFrameError, WrittenOutDerivativesAreThoseOfTheFormation) {
  for (const bool signed_psf : {false, true}) {
    SCOPED_TRACE(signed_psf ? "signed kernel" : "W = w^2");
    FormationOptions o = SmallFormation();
    o.signed_psf = signed_psf;
    ExpectWrittenOutDerivativesOfTheFormation(o);
  }
}

void ExpectWrittenOutDerivativesOfTheFormation(const FormationOptions& o) {
  const Pose view = GridView();
  auto texture = std::make_shared<TargetTexture>(kGrid);
  const std::vector<PixelSample> pixels = EdgePixels(view, o, 20, 8);
  ASSERT_EQ(pixels.size(), 20u);
  const DirectFrameError ours(pixels, Rays(), o, texture, view.R, 2.0);
  auto* ref = new ceres::DynamicAutoDiffCostFunction<ReferenceFrameCost, 8>(
      new ReferenceFrameCost{pixels, o, Rays().get(), texture.get(), IlluminationFrame::Of(*texture), view.R, 2.0});
  auto params = FrameParameters(o);
  if (o.signed_psf) params[o.blur_poses + 5][1] = -0.3;  // a negative lobe
  for (const auto& b : params) ref->AddParameterBlock(static_cast<int>(b.size()));
  ref->SetNumResiduals(static_cast<int>(pixels.size()));
  std::unique_ptr<ceres::CostFunction> reference(ref);
  ASSERT_EQ(ours.parameter_block_sizes(), reference->parameter_block_sizes());
  std::vector<double> r_ours, r_ref;
  const auto J_ours = testing::AnalyticJacobians(ours, params, &r_ours);
  const auto J_ref = testing::AnalyticJacobians(*reference, params, &r_ref);
  for (size_t k = 0; k < r_ours.size(); ++k) EXPECT_NEAR(r_ours[k], r_ref[k], 1e-9 * (1 + std::abs(r_ref[k])));
  for (size_t b = 0; b < params.size(); ++b) {
    const double scale = 1.0 + J_ref[b].cwiseAbs().maxCoeff();
    EXPECT_LE((J_ours[b] - J_ref[b]).cwiseAbs().maxCoeff(), 1e-9 * scale) << "block " << b;
    EXPECT_GT(J_ref[b].cwiseAbs().maxCoeff(), 0.0) << "block " << b << " has no effect";
  }
  // And directly against central differences.
  testing::ExpectJacobiansMatchNumeric(ours, params, 1e-5, 1e-8);
}

// Hot pixels: with a Huber threshold k, a pixel's residual beyond k sigmas is psi with psi^2 =
// 2 k |e| - k^2 (Huber's loss of the plain residual e), those within it unchanged, and the written-out
// derivatives still those of the residuals (central differences).
TEST(DirectFrameError, HuberResidualsOfHotPixelsAndTheirDerivatives) {
  const FormationOptions o = SmallFormation();
  const Pose view = GridView();
  auto texture = std::make_shared<TargetTexture>(kGrid);
  std::vector<PixelSample> pixels = EdgePixels(view, o, 20, 8);
  for (size_t m = 0; m < pixels.size(); m += 4) pixels[m].measured += 60;  // hot
  const double k = 3;
  const DirectFrameError plain(pixels, Rays(), o, texture, view.R, 2.0);
  const DirectFrameError robust(pixels, Rays(), o, texture, view.R, 2.0, k);
  const auto params = FrameParameters(o);
  std::vector<double> e, psi;
  testing::AnalyticJacobians(plain, params, &e);
  testing::AnalyticJacobians(robust, params, &psi);
  int outlying = 0;
  for (size_t m = 0; m < e.size(); ++m) {
    if (std::abs(e[m]) <= k) {
      EXPECT_DOUBLE_EQ(psi[m], e[m]);
      continue;
    }
    ++outlying;
    EXPECT_NEAR(psi[m] * psi[m], 2 * k * std::abs(e[m]) - k * k, 1e-9 * e[m] * e[m]);
    EXPECT_EQ(psi[m] > 0, e[m] > 0);
  }
  EXPECT_GE(outlying, 5);
  testing::ExpectJacobiansMatchNumeric(robust, params, 1e-5, 1e-8);
}

// The frame's error as the estimator holds it: a SplineFactor over the IMU pose spline with N terms
// spread over the exposure (fractions ExposureFraction(n, N)), the time offset and the exposure time, its
// rows reduced by QR to the inner columns + 1 (eqs. 25-27). Reduced and unreduced give the same
// cost, gradient and Gauss-Newton matrix; the reduced one has as many rows whatever the view.
TEST(DirectFrameError, QrReducedFrameHasTheCostGradientAndGaussNewtonMatrixOfTheFullOne) {
  const FormationOptions o = SmallFormation();
  const Pose view = GridView();
  auto texture = std::make_shared<TargetTexture>(kGrid);
  std::vector<PixelSample> pixels = EdgePixels(view, o, 300, 9);
  ASSERT_EQ(pixels.size(), 300u);
  // T_target_imu(t) = (R_ref Exp(phi(t)), p(t)) near the view, moving slowly.
  UniformBSpline pose(4, 6, 0, 10'000'000, 40);
  for (int i = 0; i < pose.num_knots(); ++i) {
    double* c = pose.knot(i);
    const double f = 0.01 * i;
    c[0] = 0.02 * f, c[1] = -0.015 * f, c[2] = 0.01 * f;
    c[3] = view.t.x() + 0.01 * f, c[4] = view.t.y() - 0.005 * f, c[5] = view.t.z();
  }
  auto params = FrameParameters(o);  // its poses are replaced by the spline's knots
  std::vector<double> q = params[o.blur_poses], t = params[o.blur_poses + 1];
  std::vector<std::vector<double>> photometric(params.begin() + o.blur_poses + 2, params.end());
  double d = 0.002, te = 0.003;
  auto make = [&](bool compress) {
    SplineFactorSpec spec;
    for (int n = 0; n < o.blur_poses; ++n) {
      SplineTerm term{&pose, 150'000'000, {0}, true};
      term.exposure_fraction = ExposureFraction(n, o.blur_poses);
      spec.terms.push_back(term);
    }
    spec.static_blocks = {{q.data(), 4}, {t.data(), 3}};
    for (auto& b : photometric) spec.static_blocks.push_back({b.data(), static_cast<int>(b.size())});
    spec.time_offset = &d;
    spec.offset_padding_s = 0.02;
    spec.exposure_time = &te;
    spec.exposure_max_s = 0.02;
    spec.compress = compress;
    spec.inner.reset(new DirectFrameError(pixels, Rays(), o, texture, view.R, 2.0));
    return SplineFactor::Create(std::move(spec));
  };
  auto full = make(false), reduced = make(true);
  ASSERT_TRUE(full && reduced);
  ASSERT_TRUE(reduced->compressed());
  const int inner_cols = 6 * o.blur_poses + 4 + 3 + 6 + 1 + 1 + o.psf_weights() + 2 + 1;
  EXPECT_EQ(reduced->num_residuals(), inner_cols + 1);
  std::vector<std::vector<double>> p;
  for (size_t b = 0; b < full->blocks().size(); ++b)
    p.emplace_back(full->blocks()[b], full->blocks()[b] + full->parameter_block_sizes()[b]);
  std::vector<double> rf, rc;
  const auto Jf = testing::AnalyticJacobians(*full, p, &rf);
  const auto Jc = testing::AnalyticJacobians(*reduced, p, &rc);
  auto stack = [](const std::vector<testing::RowMajor>& J) {
    int cols = 0;
    for (const auto& b : J) cols += static_cast<int>(b.cols());
    Eigen::MatrixXd S(J[0].rows(), cols);
    for (int c = 0, b = 0; b < static_cast<int>(J.size()); c += static_cast<int>(J[b].cols()), ++b) S.middleCols(c, J[b].cols()) = J[b];
    return S;
  };
  const Eigen::Map<Eigen::VectorXd> vf(rf.data(), rf.size()), vc(rc.data(), rc.size());
  const Eigen::MatrixXd Sf = stack(Jf), Sc = stack(Jc);
  EXPECT_NEAR(vf.squaredNorm(), vc.squaredNorm(), 1e-10 * vf.squaredNorm());
  EXPECT_LE((Sf.transpose() * vf - Sc.transpose() * vc).norm(), 1e-8 * (Sf.transpose() * vf).norm());
  const Eigen::MatrixXd Hf = Sf.transpose() * Sf, Hc = Sc.transpose() * Sc;
  EXPECT_LE((Hf - Hc).norm(), 1e-9 * Hf.norm());
  // The exposure time is seen by the frame (its column is not zero), and the factor's derivatives,
  // exposure included, match central differences (on 20 of the pixels: with 300 x 27 samples a
  // step of 1e-8 m now and then straddles a kink of the piecewise-linear texture).
  EXPECT_GT(Jf.back().norm(), 0.0);
  pixels.resize(20);
  auto small = make(false);
  ASSERT_TRUE(small);
  testing::ExpectJacobiansMatchNumeric(*small, p, 1e-5, 3e-7);  // rounding of the sums: 1.5e-5 at 1e-7, 3.5e-5 at 3e-8
}

struct RenderComparison {
  long edge_pixels = 0;
  double mean = 0, rms = 0, worst_flat = 0;
};

// Our image against theirs: over edge pixels (not the level of all four neighbours in theirs) the
// mean and RMS difference, elsewhere the largest; `margin` pixels at the border left out.
RenderComparison Compare(const std::vector<float>& ours, const RenderedImage& theirs, int margin) {
  RenderComparison c;
  double sum = 0, sum_sq = 0;
  for (int v = margin; v < theirs.height - margin; ++v)
    for (int u = margin; u < theirs.width - margin; ++u) {
      const size_t i = static_cast<size_t>(v) * theirs.width + u;
      const double d = ours[i] - theirs.pixels[i];
      bool flat = true;
      for (size_t j : {i - 1, i + 1, i - theirs.width, i + theirs.width}) flat = flat && theirs.pixels[j] == theirs.pixels[i];
      if (flat) {
        c.worst_flat = std::max(c.worst_flat, std::abs(d));
        continue;
      }
      ++c.edge_pixels;
      sum += d;
      sum_sq += d * d;
    }
  c.mean = sum / std::max(1L, c.edge_pixels);
  c.rms = std::sqrt(sum_sq / std::max(1L, c.edge_pixels));
  return c;
}

// One view rendered both ways, black 20 and white 230: ours with `o` and the PSF's square-root
// weights `psf` (empty: flat), render.h's with 16 x 16 samples per pixel and `blur_sigma_px`.
std::pair<std::vector<float>, RenderedImage> RenderBoth(const Pose& T_target_cam, const FormationOptions& o,
                                                       const std::vector<double>& psf, double blur_sigma_px) {
  const TargetTexture texture(kGrid);
  const auto camera = Camera();
  FormationParameters p;
  p.illumination[0] = 210;
  p.reflectance_black = 0;
  p.response_offset = 20;
  p.psf_parameters = psf;
  RenderOptions r;
  r.supersampling = 16;
  r.blur_sigma_px = blur_sigma_px;
  r.black = 20, r.white = 230, r.background = 128;
  return {RenderFormation(*Rays(), texture, {T_target_cam}, p, o, 128), RenderTarget(*camera, kGrid, T_target_cam.Inverse(), r)};
}

// The same view rendered by the direct error's formation (boxes of 1/4 px, 4 x 4 per pixel, a flat
// kernel: the pixel's area) and by core/simulation/render.h (16 x 16 point samples of Reflectance
// per pixel, 8-bit output), both black 20 and white 230, no blur. Where they may differ: the point
// samples' coverage of an edge is off by up to half a sample row (1/32 of 210 levels, RMS about
// 210 / 16^1.5 = 3.3 levels at worst over edge pixels), the 8-bit rounding (RMS 0.29), and the box
// being a box rather than the pixel's parallelogram (edges a little softer or sharper, no shift).
// So: the images agree exactly inside squares, the mean difference over edge pixels is near zero
// (no edge moved), and their RMS difference stays below 2 levels.
TEST(FormationRender, AgreesWithTheIndependentRenderer) {
  FormationOptions o;
  o.psf_size = 4;
  o.psf_step_px = 0.25;
  const auto [ours, theirs] = RenderBoth(GridView(), o, {}, 0);
  ASSERT_EQ(theirs.pixels.size(), ours.size());
  const RenderComparison c = Compare(ours, theirs, 1);
  ASSERT_GT(c.edge_pixels, 5000);
  RecordProperty("edge_pixels", static_cast<int>(c.edge_pixels));
  RecordProperty("mean_difference", std::to_string(c.mean));
  RecordProperty("rms_difference", std::to_string(c.rms));  // measured 0.73 (mean -0.006, 46,871 edge pixels)
  EXPECT_LE(c.worst_flat, 0.5 + 1e-3);  // 8-bit rounding only
  EXPECT_LT(std::abs(c.mean), 0.3) << "rms " << c.rms;
  EXPECT_LT(c.rms, 2.0) << "mean " << c.mean;
}

// A view 46 degrees from the target's normal, each pixel one box (J = 1, mu = 1: the pixel's own
// footprint, where its shape matters most), against render.h's 16 x 16 point samples per pixel.
// The footprint is foreshortened: on the target a parallelogram 1 / cos = 1.45 times longer along
// the tilt, sheared against the print's axes. A square box of its area (what FootprintHalfWidths
// replaced) blurs edges across the tilt 1.2 times too much and along it 0.83 times too little:
// measured 6.41 levels RMS over edge pixels. With the box's half-widths from the footprint's second
// moments along the print's axes (its edges' directions): 4.77. What remains is the profile of an
// edge seen through a sheared parallelogram (a trapezoid; the box's is a ramp of the same
// variance), and at the squares' corners the box's own corners (the flat pixels' worst: 2.8
// levels, not the 8-bit rounding alone). The bound asks for at least 15 % less than the square's.
TEST(FormationRender, ATiltedViewsFootprintBlursEachEdgeAsThePixelDoes) {
  FormationOptions o;
  o.psf_size = 1;
  o.psf_step_px = 1.0;
  const auto [ours, theirs] = RenderBoth(GridView(0.75, 0.35), o, {}, 0);
  const RenderComparison c = Compare(ours, theirs, 1);
  ASSERT_GT(c.edge_pixels, 5000);
  RecordProperty("rms_difference", std::to_string(c.rms));
  RecordProperty("mean_difference", std::to_string(c.mean));
  EXPECT_LT(std::abs(c.mean), 0.3) << "rms " << c.rms;  // no edge moved
  EXPECT_LT(c.rms, 0.85 * 6.41) << "mean " << c.mean;
}

// Defocus: render.h blurs its pixel-area image with a Gaussian sampled at whole pixels (sigma 1
// px, radius 3); the same kernel in the direct formation is J = 7 boxes of one pixel at spacing 1
// with W_ij = g_i g_j. The PSF path (weights' order, their normalisation, offsets) must then give
// render.h's image to the same few tenths of a level as without blur.
TEST(FormationRender, ItsPsfIsTheIndependentRenderersDefocus) {
  FormationOptions o;
  o.psf_size = 7;
  o.psf_step_px = 1.0;
  std::vector<double> g(7), psf;
  for (int i = 0; i < 7; ++i) g[i] = std::exp(-0.5 * (i - 3) * (i - 3));
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) psf.push_back(std::sqrt(g[i] * g[j]));
  const auto [ours, theirs] = RenderBoth(GridView(0.1, 0.35), o, psf, 1.0);
  const RenderComparison c = Compare(ours, theirs, 4);  // render.h clamps at the border
  ASSERT_GT(c.edge_pixels, 20000);
  RecordProperty("rms_difference", std::to_string(c.rms));
  EXPECT_LE(c.worst_flat, 0.5 + 1e-3);
  EXPECT_LT(std::abs(c.mean), 0.3) << "rms " << c.rms;
  EXPECT_LT(c.rms, 2.0) << "mean " << c.mean;
}

// Six views of the grid taken at rest, 0.65 to 0.9 m away, tilted differently and turned about the
// optical axis by 0 to 75 degrees: a grid's edges run along two directions only, and a 2-D kernel is
// seen through the directions of the edges it blurs (one direction shows only its projection).
std::vector<Pose> StaticViews() {
  std::vector<Pose> views;
  const double tilts[6][2] = {{0.25, -0.2}, {-0.3, 0.15}, {0.1, 0.35}, {-0.15, -0.3}, {0.35, 0.05}, {0.0, 0.0}};
  for (int k = 0; k < 6; ++k) {
    const Pose facing = TargetFacingCamera(kGrid, {0.01 * k - 0.02, 0.01, 0.65 + 0.05 * k}, {tilts[k][0], tilts[k][1], 0});
    const Pose roll(ExpSO3<double>(Eigen::Vector3d(0, 0, k * 15 * M_PI / 180)), Eigen::Vector3d::Zero());
    views.push_back((roll * facing).Inverse());  // T_target_cam
  }
  return views;
}

// The pixels the detection pass keeps of an 8-bit image of `view` (its corners: the target's
// points projected), with their footprints at `view`.
std::vector<PixelSample> CapturedPixels(const cv::Mat& grey, const Pose& view, const FormationOptions& o,
                                        int max_pixels = 8000) {
  const auto camera = Camera();
  CameraFrame frame;
  const Pose T_cam_target = view.Inverse();
  for (int id = 0; id < kGrid.num_points(); ++id) {
    Eigen::Vector2d uv;
    if (camera->Project(T_cam_target * kGrid.Point(id), &uv) && uv.x() > 0 && uv.y() > 0 && uv.x() < 751 && uv.y() < 479)
      frame.corners.push_back({id, uv});
  }
  std::vector<PixelSample> out;
  PixelCaptureOptions capture;
  capture.max_pixels = max_pixels;
  for (const FramePixel& p : CapturePixels(grey, frame, capture)) {
    PixelSample px;
    px.u = p.u, px.v = p.v, px.measured = p.level;
    if (FootprintHalfWidths(*Rays(), view, o.psf_step_px, &px)) out.push_back(px);
  }
  return out;
}

cv::Mat ToEightBit(const std::vector<float>& image, double noise, std::mt19937* rng) {
  std::normal_distribution<double> n(0, noise);
  cv::Mat out(480, 752, CV_8U);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 752; ++u) out.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(image[v * 752 + u] + n(*rng));
  return out;
}

// Initial poses as the corners' PnP would give them: 0.3 mm and 0.3 mrad off.
Pose Perturbed(const Pose& T, int k) {
  return Pose(T.R * ExpSO3<double>(Eigen::Vector3d(3e-4, -2e-4 * k, 1e-4)), T.t + Eigen::Vector3d(3e-4, -3e-4, 2e-4 * k));
}

// The paper's start (II-H) in grey levels: a0 = 128, the other illumination terms, rho_b and o 0;
// the estimator's default kernel; `o`'s kernel size.
PsfEstimationOptions PaperStart(const FormationOptions& o, FormationParameters* start) {
  *start = FormationParameters();
  start->illumination[0] = 128;
  start->reflectance_black = 0;
  start->response_offset = 0;
  PsfEstimationOptions po;
  po.formation = o;
  return po;
}

// Eq. 22 on six static views rendered by the formation with a known 5 x 5 kernel, grey-level noise
// 2 (and 8-bit rounding): every weight of the max-normalised kernel within 4 of its sigmas of the
// truth, starting from a0 = 128, rho_b = o = 0 (the paper's II-H start, in grey levels) and the
// estimator's default narrow kernel.
TEST(PsfEstimation, RecoversTheRenderedKernelFromStaticFramesWithinItsSigmas) {
  FormationOptions o;
  o.psf_size = 5;
  o.psf_step_px = 0.5;
  o.blur_poses = 1;
  FormationParameters truth;
  const double a[6] = {180, 10, -6, -8, 3, 2};
  std::copy(a, a + 6, truth.illumination);
  truth.reflectance_black = 0.12;
  truth.response_offset = 15;
  // An elliptical kernel turned by 30 degrees: not separable, centred (a kernel's centroid is the
  // geometry's, held at the pixel centre).
  std::vector<double> W;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) {
      const double di = 0.5 * (i - 2), dj = 0.5 * (j - 2);
      const double a = std::cos(M_PI / 6) * di + std::sin(M_PI / 6) * dj, b = -std::sin(M_PI / 6) * di + std::cos(M_PI / 6) * dj;
      W.push_back(std::exp(-0.5 * (a * a / (0.75 * 0.75) + b * b / (0.45 * 0.45))));
    }
  const double W_max = *std::max_element(W.begin(), W.end());
  for (double x : W) truth.psf_parameters.push_back(std::sqrt(x));
  auto texture = std::make_shared<TargetTexture>(kGrid);
  std::mt19937 rng(21);
  std::vector<StaticFrame> frames;
  for (const Pose& view : StaticViews()) {
    const cv::Mat grey = ToEightBit(RenderFormation(*Rays(), *texture, {view}, truth, o, 128), 2.0, &rng);
    frames.push_back({CapturedPixels(grey, view, o), Perturbed(view, static_cast<int>(frames.size()))});
    ASSERT_GT(frames.back().pixels.size(), 2000u);
  }
  FormationParameters start;
  PsfEstimationOptions po = PaperStart(o, &start);
  po.sigma = 2.0;
  const PsfEstimate e = EstimatePsf(frames, Rays(), texture, start, po);
  double worst = 0, worst_z = 0;
  for (int k = 0; k < 25; ++k) {
    const double err = e.kernel[k] - W[k] / W_max;
    if (k == 12) continue;  // the centre: held (sigma 0), 1 in both
    ASSERT_GT(e.kernel_sigma[k], 0) << k;
    worst = std::max(worst, std::abs(err));
    worst_z = std::max(worst_z, std::abs(err) / e.kernel_sigma[k]);
    EXPECT_LE(std::abs(err), 4 * e.kernel_sigma[k]) << "weight " << k << ": " << e.kernel[k] << " vs " << W[k] / W_max;
  }
  RecordProperty("largest_kernel_error", std::to_string(worst));
  RecordProperty("largest_kernel_z", std::to_string(worst_z));
  RecordProperty("rms", std::to_string(e.rms));
  // The residuals are the noise: 2 levels and the 8-bit rounding's 0.29.
  EXPECT_NEAR(e.rms, std::sqrt(4 + 1.0 / 12), 0.1);
  EXPECT_NEAR(e.parameters.reflectance_black, 0.12, 0.01);
}

TEST(PsfEstimation, NoStaticFramesIsAClearError) {
  auto texture = std::make_shared<TargetTexture>(kGrid);
  PsfEstimationOptions po;
  try {
    EstimatePsf({}, Rays(), texture, FormationParameters(), po);
    FAIL() << "a PSF was estimated from nothing";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("psf estimation: no static frames (the PSF is estimated from images taken at rest"),
              std::string::npos)
        << e.what();
  }
}

// The kernel's gauge prior (psf_gauge.h): zero for a centred kernel of the starting sum, the
// centroid in pixels and the relative scale error divided by their sigmas otherwise, and its
// derivatives those of central differences.
TEST(PsfGauge, HoldsTheScaleAndCentroidWithItsDerivatives) {
  const int J = 5;
  const double mu = 0.75;
  std::vector<double> w = KernelParameters(DefocusKernel(J, mu, 0.7), false);  // square roots
  double sum = 0;
  for (double x : w) sum += x * x;
  const PsfGauge gauge{J, mu, sum, 1e-3, 1e-3};
  double r[PsfGauge::kResiduals];
  ASSERT_TRUE(gauge(w.data(), r));
  for (double x : r) EXPECT_NEAR(x, 0, 1e-9) << "a centred kernel of the starting sum";
  // Scaled by 1.01 (W by 1.0201): the scale residual is 0.0201 / 1e-3; the centroid stays.
  std::vector<double> scaled = w;
  for (double& x : scaled) x *= 1.01;
  ASSERT_TRUE(gauge(scaled.data(), r));
  EXPECT_NEAR(r[0], 20.1, 1e-9);
  EXPECT_NEAR(r[1], 0, 1e-9);
  // Weight moved to the right-hand column: the centroid's x in pixels over its sigma.
  std::vector<double> shifted = w;
  shifted[2 * J + (J - 1)] += 0.5;  // W there grows from w^2 to (w + 0.5)^2
  ASSERT_TRUE(gauge(shifted.data(), r));
  double total = 0, mx = 0;
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < J; ++i) total += shifted[j * J + i] * shifted[j * J + i], mx += shifted[j * J + i] * shifted[j * J + i] * mu * (i - 2);
  EXPECT_NEAR(r[1], mx / total / 1e-3, 1e-6);
  EXPECT_GT(r[1], 0);
  EXPECT_NEAR(r[2], 0, 1e-9) << "the kernel is still symmetric in y";
  auto* cost = new ceres::DynamicAutoDiffCostFunction<PsfGauge, 16>(new PsfGauge(gauge));
  cost->AddParameterBlock(J * J);
  cost->SetNumResiduals(PsfGauge::kResiduals);
  std::unique_ptr<ceres::CostFunction> owned(cost);
  testing::ExpectJacobiansMatchNumeric(*owned, {shifted}, 1e-6);
}

// A signed kernel's gauge: W = w itself, so a negative weight pulls the centroid the other way.
TEST(PsfGauge, SignedKernelsCentroidAndDerivatives) {
  const int J = 3;
  const double mu = 1.0;
  std::vector<double> w = {-0.05, -0.1, -0.05, -0.1, 1.0, -0.1, -0.05, -0.1, -0.05};  // sum 0.4
  const PsfGauge gauge{J, mu, 0.4, 1e-3, 1e-3, true};
  double r[PsfGauge::kResiduals];
  ASSERT_TRUE(gauge(w.data(), r));
  for (double x : r) EXPECT_NEAR(x, 0, 1e-9) << "a centred kernel of the starting sum";
  // More negative weight on the right: the sum drops to 0.3, the centroid moves left to
  // (right column -0.3, left column -0.2) -0.1 / 0.3 px.
  w[5] = -0.2;
  ASSERT_TRUE(gauge(w.data(), r));
  EXPECT_NEAR(r[0], (0.3 - 0.4) / (0.4 * 1e-3), 1e-6);
  EXPECT_NEAR(r[1], -0.1 / 0.3 / 1e-3, 1e-6);
  EXPECT_NEAR(r[2], 0, 1e-9);
  auto* cost = new ceres::DynamicAutoDiffCostFunction<PsfGauge, 16>(new PsfGauge(gauge));
  cost->AddParameterBlock(J * J);
  cost->SetNumResiduals(PsfGauge::kResiduals);
  std::unique_ptr<ceres::CostFunction> owned(cost);
  testing::ExpectJacobiansMatchNumeric(*owned, {w}, 1e-6);
}

// render.h's (independent) images of `views` at `r` (noise off, each view's seed drawn from
// `rng`), each passed through a camera's processing `process` (8-bit image in, any depth out),
// then grey-level noise 2 and 8-bit rounding.
std::vector<cv::Mat> ProcessedIndependentViews(const std::vector<Pose>& views, RenderOptions r,
                                               const std::function<cv::Mat(const cv::Mat&)>& process, std::mt19937* rng) {
  const auto camera = Camera();
  r.noise_sigma = 0;
  std::vector<cv::Mat> images;
  for (const Pose& view : views) {
    r.seed = (*rng)();
    const RenderedImage img = RenderTarget(*camera, kGrid, view.Inverse(), r);
    cv::Mat processed;
    process(cv::Mat(480, 752, CV_8U, const_cast<uint8_t*>(img.pixels.data()))).convertTo(processed, CV_32F);
    std::normal_distribution<double> noise(0, 2.0);
    cv::Mat out(480, 752, CV_8U);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 752; ++u) out.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(processed.at<float>(v, u) + noise(*rng));
    images.push_back(out);
  }
  return images;
}

// The static frames of `images` (of `views`) for EstimatePsf: their pixels as `o` captures them
// (at most 3000 each), each from a perturbed view.
std::vector<StaticFrame> StaticFramesOf(const std::vector<cv::Mat>& images, const std::vector<Pose>& views,
                                        const FormationOptions& o) {
  std::vector<StaticFrame> frames;
  for (size_t k = 0; k < views.size(); ++k)
    frames.push_back({CapturedPixels(images[k], views[k], o, 3000), Perturbed(views[k], static_cast<int>(k))});
  return frames;
}

// A sharpened image, as a phone's or a webcam's processing makes it: render.h's (independent)
// static views, defocus sigma 0.7 px, then an unsharp mask I + a (I - G_s * I) by OpenCV (a = 1,
// s = 1 px), then noise 2 and 8-bit rounding. Its edges undershoot and overshoot, which no positive
// kernel renders. The effective kernel is (1 + a) g - a G_s * g for render.h's defocus g, both on
// the pixel grid: at mu = 1 px this formation's kernel is exactly such a kernel (a pixel's box at
// each weight), and 9 x 9 holds it to 0.5 % of its peak. A signed kernel finds it and leaves the
// noise; the positive one (W = w^2) cannot and leaves edge residuals.
TEST(PsfEstimation, SignedKernelFindsTheSharpenedImagesKernel) {
  const int J = 9;
  const double blur = 0.7, a = 1.0, s = 1.0;
  auto texture = std::make_shared<TargetTexture>(kGrid);
  std::mt19937 rng(23);
  const std::vector<Pose> views = StaticViews();
  RenderOptions r;
  r.supersampling = 8;
  r.blur_sigma_px = blur;
  r.black = 40, r.white = 200;
  r.vignetting = 0.3;
  auto unsharp_mask = [&](const cv::Mat& image) {
    cv::Mat I, blurred;
    image.convertTo(I, CV_32F);
    cv::GaussianBlur(I, blurred, cv::Size(0, 0), s);
    return cv::Mat((1 + a) * I - a * blurred);
  };
  const std::vector<cv::Mat> images = ProcessedIndependentViews(views, r, unsharp_mask, &rng);
  // The effective kernel: the same operations on render.h's defocus kernel.
  cv::Mat g(31, 31, CV_32F, cv::Scalar(0));
  const int radius = static_cast<int>(std::ceil(3 * blur));  // render.h's GaussianBlur's
  for (int j = -radius; j <= radius; ++j)
    for (int i = -radius; i <= radius; ++i)
      g.at<float>(15 + j, 15 + i) = static_cast<float>(std::exp(-0.5 * (i * i + j * j) / (blur * blur)));
  cv::Mat g_blurred;
  cv::GaussianBlur(g, g_blurred, cv::Size(0, 0), s);
  const cv::Mat effective = (1 + a) * g - a * g_blurred;
  std::vector<double> truth;
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < J; ++i) truth.push_back(effective.at<float>(15 + j - J / 2, 15 + i - J / 2));
  const double top = *std::max_element(truth.begin(), truth.end());
  for (double& x : truth) x /= top;
  double truth_min = *std::min_element(truth.begin(), truth.end());
  ASSERT_LT(truth_min, -0.02) << "the mask makes negative lobes";
  double rms[2] = {0, 0};
  for (const bool signed_psf : {false, true}) {
    FormationOptions o;
    o.psf_size = J;
    o.psf_step_px = 1.0;
    o.blur_poses = 1;
    o.signed_psf = signed_psf;
    const std::vector<StaticFrame> frames = StaticFramesOf(images, views, o);
    FormationParameters start;
    PsfEstimationOptions po = PaperStart(o, &start);
    po.estimate_vignetting = true;
    const PsfEstimate e = EstimatePsf(frames, Rays(), texture, start, po);
    rms[signed_psf] = e.rms;
    if (!signed_psf) continue;
    double worst = 0, e_min = 0;
    for (int k = 0; k < J * J; ++k) worst = std::max(worst, std::abs(e.kernel[k] - truth[k])), e_min = std::min(e_min, e.kernel[k]);
    RecordProperty("largest_kernel_error", std::to_string(worst));
    RecordProperty("kernel_min", std::to_string(e_min));
    RecordProperty("truth_min", std::to_string(truth_min));
    // As in FindsTheIndependentRenderersDefocus: no weight further than 0.1 of the peak from the
    // effective kernel (the renderers' difference and the noise), and the negative lobe found.
    EXPECT_LT(worst, 0.1);
    EXPECT_NEAR(e_min, truth_min, 0.05);
  }
  RecordProperty("rms_positive_kernel", std::to_string(rms[0]));
  RecordProperty("rms_signed_kernel", std::to_string(rms[1]));
  // The signed kernel's residuals are the noise: 2 levels and the final rounding, and what the
  // mask M = (1 + a) delta - a G_s passes of render.h's own rounding (1/12 level^2) and of its
  // difference from this formation at edges, amplified by M's white-noise gain |M|_2 (M sums to
  // 1). That difference, at 8 x 8 samples per pixel and a defocus like this one, is 0.73 levels RMS
  // (FindsTheIndependentRenderersDefocus below: its residuals 2.149 against the noise's 2.021).
  // The positive kernel's residuals are not the noise.
  cv::Mat delta(31, 31, CV_32F, cv::Scalar(0)), delta_blurred;
  delta.at<float>(15, 15) = 1;
  cv::GaussianBlur(delta, delta_blurred, cv::Size(0, 0), s);
  const cv::Mat mask = (1 + a) * delta - a * delta_blurred;
  const double gain2 = mask.dot(mask);
  const double floor = std::sqrt(4 + 1.0 / 12 + gain2 * (1.0 / 12 + 0.73 * 0.73));
  RecordProperty("noise_floor", std::to_string(floor));
  RecordProperty("mask_gain", std::to_string(std::sqrt(gain2)));
  EXPECT_LT(rms[1], floor);
  EXPECT_GT(rms[0], 3 * rms[1]);
}

// An image encoded for display (sRGB-like: I = 255 (L / 255)^(1 / 2.2) of the linear L), as
// phones and webcams deliver them: render.h's (independent) static views, defocus 1 px, black 20
// and white 230 in linear light, encoded by OpenCV's lookup table, then noise 2 and 8-bit rounding.
// A linear response reads the encoded edges as moved towards the dark side (the white print
// dilated) and leaves residuals of opposite signs either side of every edge; with the response's
// gamma estimated (starting linear, gamma 1) the fit finds 2.2 within 4 of its sigmas, the kernel
// render.h's, and leaves the noise.
TEST(PsfEstimation, ResponseGammaOfADisplayEncodedImage) {
  const double gamma = 2.2;
  auto texture = std::make_shared<TargetTexture>(kGrid);
  cv::Mat lut(1, 256, CV_8U);
  for (int k = 0; k < 256; ++k) lut.at<uint8_t>(k) = cv::saturate_cast<uint8_t>(255 * std::pow(k / 255.0, 1 / gamma));
  std::mt19937 rng(24);
  std::vector<Pose> views = StaticViews();
  views.resize(4);
  RenderOptions r;
  r.supersampling = 8;
  r.blur_sigma_px = 1.0;
  r.black = 20, r.white = 230;
  auto encode = [&](const cv::Mat& image) {
    cv::Mat encoded;
    cv::LUT(image, lut, encoded);
    return encoded;
  };
  const std::vector<cv::Mat> images = ProcessedIndependentViews(views, r, encode, &rng);
  FormationOptions o;
  o.psf_size = 7;
  o.psf_step_px = 1.0;
  o.blur_poses = 1;
  double rms[2] = {0, 0};
  for (const bool estimate_gamma : {false, true}) {
    const std::vector<StaticFrame> frames = StaticFramesOf(images, views, o);
    FormationParameters start;
    PsfEstimationOptions po = PaperStart(o, &start);
    po.estimate_response_gamma = estimate_gamma;
    po.estimate_response_offset = false;  // an encoded image has none (the camera took its black level off)
    const PsfEstimate e = EstimatePsf(frames, Rays(), texture, start, po);
    rms[estimate_gamma] = e.rms;
    if (!estimate_gamma) continue;
    RecordProperty("gamma", std::to_string(e.parameters.response_gamma));
    RecordProperty("gamma_sigma", std::to_string(e.response_gamma_sigma));
    RecordProperty("offset", std::to_string(e.parameters.response_offset));
    RecordProperty("a0", std::to_string(e.parameters.illumination[0]));
    RecordProperty("rho_b", std::to_string(e.parameters.reflectance_black));
    ASSERT_GT(e.response_gamma_sigma, 0);
    EXPECT_NEAR(e.parameters.response_gamma, gamma, 4 * e.response_gamma_sigma);
    double worst = 0;
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i)
        worst = std::max(worst, std::abs(e.kernel[j * 7 + i] - std::exp(-0.5 * ((i - 3) * (i - 3) + (j - 3) * (j - 3)))));
    RecordProperty("largest_kernel_error", std::to_string(worst));
    EXPECT_LT(worst, 0.1) << "as in FindsTheIndependentRenderersDefocus";
  }
  RecordProperty("rms_linear", std::to_string(rms[0]));
  RecordProperty("rms_gamma", std::to_string(rms[1]));
  // The noise (2 levels, rounding) and render.h's difference from this formation at edges (0.73
  // levels RMS, FindsTheIndependentRenderersDefocus), the latter steepened by the encoding's slope
  // where it is largest on the edges (at the black level: (1 / 2.2) (20 / 255)^(1 / 2.2 - 1) = 1.9).
  EXPECT_LT(rms[1], std::sqrt(4 + 1.0 / 12 + 1.9 * 1.9 * (1.0 / 12 + 0.73 * 0.73)));
  EXPECT_GT(rms[0], 2 * rms[1]);
}

// The same estimate from render.h's images (independent: point samples, a Gaussian defocus of
// sigma 1 px sampled at whole pixels, which in this formation is W_ij = g_i g_j at mu = 1 px,
// J = 7; FormationRender.ItsPsfIsTheIndependentRenderersDefocus), 3,000 pixels per view. render.h
// scales its black level by the vignetting too (1 - 0.3 r^2 on 20 and 230), which this formation
// reads as o = 0, a0 = 230, rho_b = 20/230: the vignetting also separates o from rho_b, which a
// uniform light leaves tied. The kernel found is render.h's to within the difference of the two
// renderers (0.5 levels RMS at edges, FormationRender tests) plus the noise.
TEST(PsfEstimation, FindsTheIndependentRenderersDefocus) {
  FormationOptions o;
  o.psf_size = 7;
  o.psf_step_px = 1.0;
  o.blur_poses = 1;
  auto texture = std::make_shared<TargetTexture>(kGrid);
  const auto camera = Camera();
  std::mt19937 rng(22);
  std::vector<StaticFrame> frames;
  for (const Pose& view : StaticViews()) {
    RenderOptions r;
    r.supersampling = 8;
    r.blur_sigma_px = 1.0;
    r.noise_sigma = 2.0;
    r.black = 20, r.white = 230;
    r.vignetting = 0.3;
    r.seed = rng();
    const RenderedImage img = RenderTarget(*camera, kGrid, view.Inverse(), r);
    const cv::Mat grey(480, 752, CV_8U, const_cast<uint8_t*>(img.pixels.data()));
    frames.push_back({CapturedPixels(grey.clone(), view, o, 3000), Perturbed(view, static_cast<int>(frames.size()))});
  }
  FormationParameters start;
  PsfEstimationOptions po = PaperStart(o, &start);
  po.estimate_vignetting = true;
  const PsfEstimate e = EstimatePsf(frames, Rays(), texture, start, po);
  double worst = 0, worst_z = 0;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) {
      const double truth = std::exp(-0.5 * ((i - 3) * (i - 3) + (j - 3) * (j - 3)));
      const double err = e.kernel[j * 7 + i] - truth;
      worst = std::max(worst, std::abs(err));
      worst_z = std::max(worst_z, std::abs(err) / e.kernel_sigma[j * 7 + i]);
    }
  // The width of the blur, the kernel's second moment per axis: sum W (i - 3)^2 / sum W.
  auto width = [](const std::vector<double>& W, bool along_x) {
    double s = 0, m = 0;
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 7; ++i) {
        const double d = along_x ? i - 3 : j - 3;
        s += W[j * 7 + i];
        m += W[j * 7 + i] * d * d;
      }
    return std::sqrt(m / s);
  };
  std::vector<double> truth;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) truth.push_back(std::exp(-0.5 * ((i - 3) * (i - 3) + (j - 3) * (j - 3))));
  const double wx = width(e.kernel, true), wy = width(e.kernel, false), w0 = width(truth, true);
  RecordProperty("largest_kernel_error", std::to_string(worst));
  RecordProperty("largest_kernel_z", std::to_string(worst_z));
  RecordProperty("rms", std::to_string(e.rms));
  RecordProperty("width_x", std::to_string(wx));
  RecordProperty("width_y", std::to_string(wy));
  RecordProperty("width_true", std::to_string(w0));
  // The fit is as good as the truth's (the residuals are the noise, 2 levels with rounding, and the
  // renderers' difference): its RMS within 0.05 levels of sqrt(4 + 1/12 + 0.5^2 * edge share).
  EXPECT_LT(e.rms, 2.2);
  // The blur's width: render.h's 8 x 8 point samples change the pixel box's variance by 1/64 of
  // 1/12 (px^2), nothing at this scale; 3 % of the width is the noise's and the weights' scatter
  // (their sigmas, about 0.006 of the peak, over the 49 weights).
  EXPECT_NEAR(wx, w0, 0.03 * w0);
  EXPECT_NEAR(wy, w0, 0.03 * w0);
  // Weight by weight the two renderers' difference shows (several sigmas, measured 0.039 of the
  // peak at most): no weight further than 0.1 of the peak from render.h's.
  EXPECT_LT(worst, 0.1);
}

// Motion blur: the exposure time from the blur of one frame. render.h (independent) renders the
// grid moving at constant velocity (body rate 1.6 rad/s, 0.3 m/s: about 2.2 px of blur) over a 3 ms
// exposure, averaged over 24 instants; the direct error, N poses over t_e from a spline holding the
// true motion, recovers t_e from the blur alone with the poses, the offset and the kernel held,
// starting at 1 ms. (At t_e = 0 the exposure's first-order effect vanishes for an exposure centred
// on its stamp: the blur grows with t_e^2, so Gauss-Newton cannot start there; the paper's exposure
// starts at t_0 and its first order is a shift of the time offset.) With each pose's box smeared
// over its share of the motion (image_formation.h) the estimate does not depend on N: 5 poses
// give what 17 give to a small part of the noise's sigma (the midpoints alone, measured: 3.024,
// 2.996, 2.988 and 2.985 ms at N = 5, 9, 17, 32).
TEST(DirectFrameError, ExposureTimeFromTheMotionBlurOfOneFrame) {
  const Pose start = GridView();
  const Eigen::Vector3d omega(0.8, -1.3, 0.5), velocity(0.2, -0.15, 0.15);  // rad/s (camera axes), m/s
  auto at = [&](double t) { return Pose(start.R * ExpSO3<double>(omega * t), start.t + velocity * t); };
  // T_target_cam(t) = (R_ref Exp(phi(t)), p(t)) with phi = omega t, p linear: a cubic spline is exact.
  UniformBSpline pose(4, 6, 0, 10'000'000, 22);
  std::vector<int64_t> times;
  Eigen::MatrixXd values(6, 181);
  for (int k = 0; k <= 180; ++k) {
    const double t = 1e-3 * k;
    times.push_back(1'000'000LL * k);
    values.col(k) << omega * t, start.t + velocity * t;
  }
  FitSpline(times, values, 1e-12, &pose);
  const int64_t t_frame = 100'000'000;
  const double te = 0.003;
  // The exposure as the mean of 24 sharp render.h images at instants spread evenly over it (each
  // 8 x 8 point samples per pixel), then the noise. (render.h's own RenderTargetDuringExposure
  // gives each of a pixel's samples one instant in sample order, so within a pixel position and time
  // go together; with 2 px of blur that image differed from the time integral by 12.6 levels RMS.)
  RenderOptions r;
  r.supersampling = 8;
  r.black = 20, r.white = 230;
  std::vector<double> sum(752 * 480, 0.0);
  const PixelRays render_rays = ComputePixelRays(*Camera());
  for (int k = 0; k < 24; ++k) {
    const RenderedImage sharp = RenderTarget(render_rays, kGrid, at(0.1 + te * ((k + 0.5) / 24 - 0.5)).Inverse(), r);
    for (size_t i = 0; i < sum.size(); ++i) sum[i] += sharp.pixels[i] / 24.0;
  }
  // render.h's own motion blur, 64 instants over the 8 x 8 samples of each pixel, is that time
  // integral to within its point sampling (the sharp comparison above: about 2.3 levels RMS on edges).
  {
    std::vector<Pose> during;
    for (int k = 0; k < 64; ++k) during.push_back(at(0.1 + te * ((k + 0.5) / 64 - 0.5)).Inverse());
    const RenderedImage blurred = RenderTargetDuringExposure(render_rays, kGrid, during, r);
    double ss = 0;
    long edge = 0;
    for (size_t i = 0; i < sum.size(); ++i)
      if (sum[i] > 25 && sum[i] < 225) ss += (blurred.pixels[i] - sum[i]) * (blurred.pixels[i] - sum[i]), ++edge;
    const double rms = std::sqrt(ss / std::max(1L, edge));
    RecordProperty("render_h_blur_rms", std::to_string(rms));
    EXPECT_LT(rms, 4.0) << "render.h's motion blur is not the exposure's time integral";
  }
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 2.0);
  RenderedImage img;
  img.width = 752, img.height = 480;
  for (double v : sum) img.pixels.push_back(cv::saturate_cast<uint8_t>(v + noise(rng)));
  const cv::Mat grey(480, 752, CV_8U, const_cast<uint8_t*>(img.pixels.data()));
  auto texture = std::make_shared<TargetTexture>(kGrid);
  // t_e and its sigma from N poses.
  auto fit = [&](int N) -> std::pair<double, double> {
    FormationOptions o;
    o.psf_size = 2;  // four boxes of half a pixel: the pixel's area, a flat kernel
    o.psf_step_px = 0.5;
    o.blur_poses = N;
    std::vector<PixelSample> pixels = CapturedPixels(grey.clone(), at(0.1), o);
    EXPECT_GT(pixels.size(), 3000u);
    double q[4] = {0, 0, 0, 1}, t_cam_imu[3] = {0, 0, 0};
    double illumination[6] = {210, 0, 0, 0, 0, 0}, rho_b = 0, offset = 20, w[4] = {1, 1, 1, 1}, vignetting[2] = {0, 0}, gamma = 1;
    double d = 0, exposure = 0.001;
    SplineFactorSpec spec;
    for (int n = 0; n < N; ++n) {
      SplineTerm term{&pose, t_frame, {0}, true};
      term.exposure_fraction = ExposureFraction(n, N);
      spec.terms.push_back(term);
    }
    spec.static_blocks = {{q, 4}, {t_cam_imu, 3}, {illumination, 6}, {&rho_b, 1}, {&offset, 1}, {w, 4}, {vignetting, 2}, {&gamma, 1}};
    spec.time_offset = &d;
    spec.offset_padding_s = 0.01;
    spec.exposure_time = &exposure;
    spec.exposure_max_s = 0.02;
    spec.inner.reset(new DirectFrameError(pixels, Rays(), o, texture, start.R, 2.0));
    auto factor = SplineFactor::Create(std::move(spec));
    if (!factor) {
      ADD_FAILURE() << "no factor at N = " << N;
      return {0.0, 0.0};
    }
    const std::vector<double*> blocks = factor->blocks();
    ceres::Problem problem;
    problem.AddResidualBlock(factor.release(), nullptr, blocks);
    for (double* b : blocks)
      if (b != illumination && b != &offset && b != &exposure) problem.SetParameterBlockConstant(b);
    problem.SetParameterLowerBound(&exposure, 0, 0.0);
    problem.SetParameterUpperBound(&exposure, 0, 0.02);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 50;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    EXPECT_TRUE(summary.IsSolutionUsable()) << summary.message;
    ceres::Covariance::Options co;
    ceres::Covariance cov(co);
    const std::vector<std::pair<const double*, const double*>> pairs = {{&exposure, &exposure}};
    double var = 0;
    if (cov.Compute(pairs, &problem)) cov.GetCovarianceBlock(&exposure, &exposure, &var);
    EXPECT_GT(var, 0.0) << "no covariance at N = " << N;
    RecordProperty("rms_" + std::to_string(N), std::to_string(std::sqrt(2 * summary.final_cost / pixels.size()) * 2.0));
    return {exposure, std::sqrt(var)};
  };
  const auto [exposure, sigma] = fit(5);
  const auto [exposure_17, sigma_17] = fit(17);
  RecordProperty("exposure_ms", std::to_string(exposure * 1e3));
  RecordProperty("sigma_ms", std::to_string(sigma * 1e3));
  RecordProperty("exposure_17_ms", std::to_string(exposure_17 * 1e3));
  EXPECT_NEAR(exposure, te, 0.02e-3) << "sigma " << sigma * 1e3 << " ms";  // the 0.02 ms
  EXPECT_LE(std::abs(exposure - te), 4 * sigma) << "and within its own sigmas";
  // The poses' number is a quadrature of the exposure, not a model: 17 change 5's estimate by less
  // than a quarter of its sigma.
  EXPECT_LE(std::abs(exposure_17 - exposure), 0.25 * sigma) << "N = 17: " << exposure_17 * 1e3 << " ms";
}

}  // namespace
}  // namespace vical::direct
