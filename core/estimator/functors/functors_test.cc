// Jacobians of every cost functor against central differences, and the properties of the
// SplineFactor adapter (chain rule through knots and time offset; exact residual compression).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <random>
#include <set>

#include "core/estimator/functors/accelerometer_error.h"
#include "core/estimator/functors/bias_random_walk_error.h"
#include "core/estimator/functors/camera_effects_corner_error.h"
#include "core/estimator/functors/corner_reprojection_error.h"
#include "core/estimator/functors/gyroscope_error.h"
#include "core/estimator/functors/imu_mount_stage.h"
#include "core/estimator/functors/intrinsic_imu_errors.h"
#include "core/estimator/functors/target_view_corner_error.h"
#include "core/estimator/graph.h"
#include "core/estimator/imu_mount.h"
#include "core/estimator/pose_spline.h"
#include "core/estimator/spline_factor.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "tests/support/jacobian_check.h"

namespace vical {
namespace {

using testing::ExpectJacobiansMatchNumeric;

std::vector<double> Random(int n, std::mt19937* rng, double scale = 1.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<double> v(n);
  for (double& x : v) x = u(*rng);
  return v;
}

std::vector<double> Quaternion(double angle, const Eigen::Vector3d& axis) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, axis.normalized()));
  return {q.x(), q.y(), q.z(), q.w()};
}

const Eigen::Matrix3d kRef = Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.2, 1, -0.3).normalized()).toRotationMatrix();

TEST(GyroscopeError, JacobianMatchesNumeric) {
  std::mt19937 rng(1);
  std::unique_ptr<ceres::CostFunction> cost(GyroscopeError::Create({0.1, -0.2, 0.3}, 0.01));
  ExpectJacobiansMatchNumeric(*cost, {Random(6, &rng), Random(3, &rng, 0.01)});
  ExpectJacobiansMatchNumeric(*cost, {{1e-8, 2e-8, -1e-8, 0.5, 0.1, -0.3}, Random(3, &rng, 0.01)});
}

TEST(AccelerometerError, JacobianMatchesNumeric) {
  std::mt19937 rng(2);
  std::unique_ptr<ceres::CostFunction> cost(AccelerometerError::Create({0.1, 9.7, 0.3}, 0.02, kRef));
  ExpectJacobiansMatchNumeric(*cost, {Random(6, &rng), Random(3, &rng, 0.1), {0.1, 9.8, 0.2}});
}

TEST(AccelerometerError, ResidualIsZeroForTheModelledMeasurement) {
  const Eigen::Vector3d phi(0.1, 0.2, -0.3), a(0.5, -0.2, 0.1), b(0.01, 0.02, 0.03), g(0, 9.81, 0);
  const Eigen::Vector3d f = (kRef * ExpSO3<double>(phi)).transpose() * (a - g) + b;
  AccelerometerError e(f, 0.02, kRef);
  double pose[6] = {phi.x(), phi.y(), phi.z(), a.x(), a.y(), a.z()};
  double r[3];
  ASSERT_TRUE(e(pose, b.data(), g.data(), r));
  EXPECT_NEAR(Eigen::Map<Eigen::Vector3d>(r).norm(), 0.0, 1e-12);
}

TEST(IntrinsicAccelerometerError, JacobianMatchesNumeric) {
  std::mt19937 rng(7);
  std::unique_ptr<ceres::CostFunction> cost(IntrinsicAccelerometerError::Create({0.1, 9.7, 0.3}, 0.02, kRef));
  const std::vector<double> M_a = {1.01, 0.98, 1.02, 0.003, -0.002, 0.001};
  ExpectJacobiansMatchNumeric(*cost, {Random(12, &rng), Random(3, &rng, 0.1), {0.1, 9.8, 0.2}, M_a,
                                      Random(3, &rng, 0.01), Random(3, &rng, 0.01)});
}

TEST(IntrinsicGyroscopeError, JacobianMatchesNumeric) {
  std::mt19937 rng(8);
  std::unique_ptr<ceres::CostFunction> cost(IntrinsicGyroscopeError::Create({0.1, -0.2, 0.3}, 0.01, kRef));
  const std::vector<double> M_g = {0.99, 1.01, 1.0, -0.004, 0.002, 0.001};
  ExpectJacobiansMatchNumeric(*cost, {Random(9, &rng), Random(3, &rng, 0.01), {0.1, 9.8, 0.2}, M_g,
                                      Quaternion(0.01, {1, -1, 2}), Random(9, &rng, 1e-3)});
}

TEST(ChainedCost, PartialJacobianRequestsMatchTheFullOnes) {
  // Ceres asks for a subset of the Jacobians when blocks are constant; each requested block must
  // be the same as when all are requested.
  std::mt19937 rng(9);
  std::unique_ptr<ceres::CostFunction> cost(IntrinsicAccelerometerError::Create({0.1, 9.7, 0.3}, 0.02, kRef));
  std::vector<std::vector<double>> p = {Random(12, &rng), Random(3, &rng, 0.1), {0.1, 9.8, 0.2},
                                        {1.01, 0.98, 1.02, 0.003, -0.002, 0.001}, Random(3, &rng, 0.01),
                                        Random(3, &rng, 0.01)};
  std::vector<const double*> ptr;
  std::vector<std::vector<double>> full(p.size()), part(p.size());
  std::vector<double*> jf, jp;
  for (size_t b = 0; b < p.size(); ++b) {
    ptr.push_back(p[b].data());
    full[b].assign(3 * p[b].size(), 0.0);
    part[b].assign(3 * p[b].size(), 0.0);
    jf.push_back(full[b].data());
    jp.push_back(b == 0 || b == 3 ? nullptr : part[b].data());  // pose state and M_a constant
  }
  double rf[3], rp[3];
  ASSERT_TRUE(cost->Evaluate(ptr.data(), rf, jf.data()));
  ASSERT_TRUE(cost->Evaluate(ptr.data(), rp, jp.data()));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(rf[i], rp[i]);
  for (size_t b = 0; b < p.size(); ++b)
    if (jp[b])
      for (size_t i = 0; i < full[b].size(); ++i) EXPECT_EQ(full[b][i], part[b][i]) << "block " << b;
}

TEST(IntrinsicImuModel, IdealIntrinsicsReduceToTheBasicModel) {
  // With identity scales, no misalignment, C = I, A = 0 and no lever arms the intrinsic model
  // predicts what the basic model predicts.
  const Eigen::Vector3d phi(0.1, -0.2, 0.3), phid(0.5, 0.1, -0.4), phidd(1.0, -2.0, 0.5), a(0.3, -0.2, 0.4),
      g(0, 9.81, 0), bg(0.01, 0, -0.01), ba(0.05, 0.02, -0.03);
  const auto k = ComputeImuFrameKinematics<double>(kRef, phi, phid, &phidd, a, g);
  const double ideal_M[6] = {1, 1, 1, 0, 0, 0}, q[4] = {0, 0, 0, 1}, A[9] = {0};
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  EXPECT_LE((PredictAccelerometer<double>(k, ideal_M, zero, zero, ba) -
             ((kRef * ExpSO3<double>(phi)).transpose() * (a - g) + ba)).norm(), 1e-12);
  EXPECT_LE((PredictGyroscope<double>(k, ideal_M, q, A, bg) - (BodyAngularVelocity<double>(phi, phid) + bg)).norm(), 1e-12);
  // A lever arm adds the Euler and centripetal terms on its own axis only.
  const Eigen::Vector3d r_y(0.01, 0.0, 0.0);
  const Eigen::Vector3d d = PredictAccelerometer<double>(k, ideal_M, r_y, zero, ba) - PredictAccelerometer<double>(k, ideal_M, zero, zero, ba);
  const Eigen::Vector3d expected = k.omega_dot.cross(r_y) + k.omega.cross(k.omega.cross(r_y));
  EXPECT_NEAR(d.x(), 0.0, 1e-15);
  EXPECT_NEAR(d.y(), expected.y(), 1e-15);
  EXPECT_NEAR(d.z(), 0.0, 1e-15);
}

class CornerErrorTest : public ::testing::TestWithParam<std::string> {};

TEST_P(CornerErrorTest, JacobianMatchesNumeric) {
  std::vector<double> coeffs =
      GetParam() == "radtan" ? std::vector<double>{-0.28, 0.07, 2e-4, 2e-5} : std::vector<double>{0.02, -0.01, 0.003, -0.001};
  auto cam = std::make_shared<PinholeCamera>(std::vector<double>{458, 457, 367, 248}, GetParam(), coeffs, 752, 480);
  // The camera 0.8 m in front of a small board; T_target_imu near R_ref.
  const Eigen::Matrix3d R_target_imu = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Vector3d> pts = {{0.0, 0.0, 0.0}, {0.1, 0.0, 0.0}, {0.0, 0.1, 0.0}, {0.12, 0.08, 0.0}};
  std::vector<Eigen::Vector2d> uv = {{300, 200}, {350, 210}, {310, 260}, {360, 250}};
  std::unique_ptr<ceres::CostFunction> cost(CornerReprojectionError::Create(cam, pts, uv, 0.5, R_target_imu));
  // phi small, p places the IMU at z = -0.8 m; T_cam_imu close to identity.
  ExpectJacobiansMatchNumeric(*cost, {{0.05, -0.03, 0.02, 0.05, 0.04, -0.8}, Quaternion(0.1, {1, 2, 3}), {0.01, -0.02, 0.005}},
                              1e-6);
}

INSTANTIATE_TEST_SUITE_P(Distortions, CornerErrorTest, ::testing::Values("radtan", "equidistant"));

TEST(BiasRandomWalkError, JacobianMatchesNumericAndCostIsTheIntegral) {
  UniformBSpline s(4, 3, 0, 100'000'000, 4);  // one segment, 10 Hz knots
  std::mt19937 rng(4);
  for (double& c : s.knot_storage()) c = std::uniform_real_distribution<double>(-1, 1)(rng);
  const double sigma = 0.03;
  BiasRandomWalkError cost(s, sigma);
  std::vector<std::vector<double>> params;
  for (int i = 0; i < 4; ++i) params.emplace_back(s.knot(i), s.knot(i) + 3);
  ExpectJacobiansMatchNumeric(cost, params);
  // 1/2 |r|^2 equals 1/2 integral |b_dot|^2 / sigma^2 over the segment (midpoint rule, fine grid).
  std::vector<double> r(cost.num_residuals());
  std::vector<const double*> ptr;
  for (auto& p : params) ptr.push_back(p.data());
  cost.Evaluate(ptr.data(), r.data(), nullptr);
  double cost_r = 0;
  for (double x : r) cost_r += 0.5 * x * x;
  double integral = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double t = (i + 0.5) / n * s.dt_s();
    integral += s.EvaluateRelative(t, 1).squaredNorm() * s.dt_s() / n;
  }
  EXPECT_NEAR(cost_r, 0.5 * integral / (sigma * sigma), 1e-6 * cost_r);
}

// A pose spline ([phi; p] knots, 100 Hz) with random knots.
struct TestSplines {
  UniformBSpline pose{6, 6, 0, 10'000'000, 30};
  TestSplines() {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    for (double& c : pose.knot_storage()) c = u(rng);
    for (int i = 0; i < pose.num_knots(); ++i) pose.knot(i)[5] -= 0.8;  // in front of the board
  }
};

std::vector<std::vector<double>> Params(const SplineFactor& f) {
  std::vector<std::vector<double>> p;
  for (size_t b = 0; b < f.blocks().size(); ++b)
    p.emplace_back(f.blocks()[b], f.blocks()[b] + f.parameter_block_sizes()[b]);
  return p;
}

TEST(SplineFactor, GyroscopeFactorJacobianMatchesNumeric) {
  TestSplines s;
  UniformBSpline bias(4, 3, 0, 50'000'000, 8);
  for (int i = 0; i < bias.num_knots(); ++i) bias.knot_vector(i) = Eigen::Vector3d(0.01 * i, -0.02, 0.005 * i);
  SplineFactorSpec spec;
  spec.terms = {{&s.pose, 73'000'000, {0, 1}, false, {kPhiComponents, kPhiComponents}}, {&bias, 73'000'000, {0}, false}};
  spec.inner.reset(GyroscopeError::Create({0.3, -0.1, 0.2}, 0.01));
  auto f = SplineFactor::Create(std::move(spec));
  ASSERT_TRUE(f);
  EXPECT_FALSE(f->compressed());
  ExpectJacobiansMatchNumeric(*f, Params(*f));
}

// A further IMU's mount stage (issue 14): its Jacobians, and its kinematics against the rigid
// motion itself (IMU i's frame pose T_target_b(t) T_b_i differentiated numerically).
TEST(ImuMountStage, JacobianMatchesNumeric) {
  std::mt19937 rng(11);
  const std::vector<double> q = Quaternion(2.1, {0.3, -1, 0.5}), t = {0.04, -0.07, 0.02};
  ExpectJacobiansMatchNumeric(*ImuMountStage<true>::Create(), {Random(9, &rng, 2.0), q, t});
  ExpectJacobiansMatchNumeric(*ImuMountStage<false>::Create(), {Random(9, &rng, 2.0), q, t});
  ExpectJacobiansMatchNumeric(*BasicImuSensorStage<true>::Create({0.1, 0.2, -0.3}, 0.01),
                              {Random(6, &rng), Random(3, &rng, 0.01)});
  ExpectJacobiansMatchNumeric(*BasicImuSensorStage<false>::Create({0.1, 9.2, -0.3}, 0.1),
                              {Random(6, &rng), Random(3, &rng, 0.1)});
}

TEST(ImuMountStage, KinematicsAreThoseOfTheRigidMotion) {
  // T_target_b(t) = (R0 Exp(w t + 0.5 a t^2), p0 + v t + 0.5 c t^2 + sin terms).
  const Eigen::Vector3d w(0.7, -0.4, 0.9), a(0.5, 0.8, -0.6), g(0.3, 9.7, -0.2);
  auto R_b = [&](double t) -> Eigen::Matrix3d { return kRef * ExpSO3<double>(Eigen::Vector3d(w * t + 0.5 * a * t * t)); };
  auto p_b = [&](double t) -> Eigen::Vector3d {
    return Eigen::Vector3d(0.2 + 0.3 * std::sin(2 * t), -0.1 + 0.1 * t * t, 0.9 + 0.2 * std::cos(3 * t));
  };
  const Eigen::Matrix3d R_i_b = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t_i_b(0.04, -0.07, 0.02);
  const Eigen::Quaterniond q(R_i_b);
  const double qv[4] = {q.x(), q.y(), q.z(), q.w()};
  const Eigen::Vector3d p_b_i = -R_i_b.transpose() * t_i_b;  // IMU i's origin in b
  auto R_i = [&](double t) -> Eigen::Matrix3d { return R_b(t) * R_i_b.transpose(); };
  auto p_i = [&](double t) -> Eigen::Vector3d { return p_b(t) + R_b(t) * p_b_i; };
  const double t0 = 0.37, h = 1e-4;
  // Body rates of b and i by differences of their orientations.
  auto body_rate = [&](const std::function<Eigen::Matrix3d(double)>& R, double t) -> Eigen::Vector3d {
    return LogSO3(Eigen::Matrix3d(R(t - h).transpose() * R(t + h))) / (2 * h);
  };
  ImuFrameKinematics<double> b;
  b.omega = body_rate(R_b, t0);
  b.omega_dot = (body_rate(R_b, t0 + h) - body_rate(R_b, t0 - h)) / (2 * h);
  b.f0 = R_b(t0).transpose() * ((p_b(t0 + h) - 2 * p_b(t0) + p_b(t0 - h)) / (h * h) - g);
  const ImuFrameKinematics<double> i = MountedImuKinematics<double>(b, qv, t_i_b.data());
  const Eigen::Vector3d f_i = R_i(t0).transpose() * ((p_i(t0 + h) - 2 * p_i(t0) + p_i(t0 - h)) / (h * h) - g);
  EXPECT_LT((i.omega - body_rate(R_i, t0)).norm(), 1e-6);
  EXPECT_LT((i.omega_dot - (body_rate(R_i, t0 + h) - body_rate(R_i, t0 - h)) / (2 * h)).norm(), 1e-5);
  EXPECT_LT((i.f0 - f_i).norm(), 1e-5);
}

// A further IMU's whole factor: spline knots (shifted by its clock offset), bias, gravity, mount and
// the intrinsic model's parameters.
TEST(MountedImuFactor, JacobianMatchesNumericIncludingTheClockOffset) {
  TestSplines s;
  UniformBSpline bias(4, 3, 0, 50'000'000, 8);
  for (int i = 0; i < bias.num_knots(); ++i) bias.knot_vector(i) = Eigen::Vector3d(0.01 * i, -0.02, 0.005 * i);
  std::vector<double> g = {0.1, 9.8, 0.2}, q = Quaternion(1.3, {1, 2, -1}), t = {0.03, -0.05, 0.01}, d = {0.0031};
  std::vector<double> M = {1.01, 0.002, 0.99, -0.003, 0.001, 1.02}, r_y = {0.001, 0.02, -0.003}, r_z = {0.0, 0.004, 0.015};
  PoseSpline pose;
  pose.spline = s.pose;
  pose.R_ref = kRef;
  CalibrationVariables vars;
  vars.pose = &pose;
  vars.gravity_target = g.data();
  vars.mount.q_i_b = q.data();
  vars.mount.t_i_b = t.data();
  vars.mount.time_offset = d.data();
  vars.mount.time_offset_center_s = 0.003;
  vars.timeshift_padding_s = 0.02;
  vars.imu_prefix = "imu1.";
  EstimatorGraph graph;
  ASSERT_TRUE(AddMountedImuFactor(
      vars, 120'000'000, &bias,
      std::make_unique<ceres::AutoDiffCostFunction<IntrinsicAccelerometerModelStage, 3, 9, 3, 6, 3, 3>>(
          new IntrinsicAccelerometerModelStage({0.2, 9.6, -0.4}, 0.02)),
      true, {{M.data(), 6}, {r_y.data(), 3}, {r_z.data(), 3}}, "imu1.accelerometer", 0.02, &graph));
  ASSERT_EQ(graph.factors().size(), 1u);
  const Factor& f = graph.factors()[0];
  EXPECT_EQ(f.kind, "imu1.accelerometer");
  std::vector<std::vector<double>> params;
  for (size_t b = 0; b < f.blocks.size(); ++b)
    params.emplace_back(f.blocks[b], f.blocks[b] + f.cost->parameter_block_sizes()[b]);
  ExpectJacobiansMatchNumeric(*f.cost, params, 1e-5);
}

std::unique_ptr<SplineFactor> MakeCornerFactor(TestSplines* s, double* q, double* t, double* d, bool compress) {
  auto cam = std::make_shared<PinholeCamera>(std::vector<double>{458, 457, 367, 248}, "radtan",
                                             std::vector<double>{-0.28, 0.07, 2e-4, 2e-5}, 752, 480);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < 12; ++i) {
    pts.emplace_back(0.03 * (i % 4), 0.04 * (i / 4), 0.0);
    uv.emplace_back(300 + 20 * (i % 4), 200 + 25 * (i / 4));
  }
  SplineFactorSpec spec;
  spec.terms = {{&s->pose, 120'000'000, {0}, true}};
  spec.static_blocks = {{q, 4}, {t, 3}};
  spec.time_offset = d;
  spec.offset_center_s = 0.0;
  spec.offset_padding_s = 0.025;
  spec.compress = compress;
  spec.inner.reset(CornerReprojectionError::Create(cam, pts, uv, 0.5, Eigen::Matrix3d::Identity()));
  return SplineFactor::Create(std::move(spec));
}

TEST(SplineFactor, ShiftedCornerFactorJacobianMatchesNumericIncludingTimeOffset) {
  TestSplines s;
  std::vector<double> q = Quaternion(0.05, {0, 0, 1}), t = {0.01, 0.02, -0.01};
  double d = 0.0043;
  auto f = MakeCornerFactor(&s, q.data(), t.data(), &d, false);
  ASSERT_TRUE(f);
  // 6-d pose knots: 5 padded segments + order 6 = 11 knots; then q, t and the offset.
  EXPECT_EQ(f->parameter_block_sizes().size(), 11u + 3u);
  ExpectJacobiansMatchNumeric(*f, Params(*f), 1e-5);
}

TEST(SplineFactor, CompressionKeepsCostGradientAndGaussNewtonMatrix) {
  TestSplines s;
  std::vector<double> q = Quaternion(0.05, {0, 0, 1}), t = {0.01, 0.02, -0.01};
  double d = -0.0071;
  auto full = MakeCornerFactor(&s, q.data(), t.data(), &d, false);
  auto comp = MakeCornerFactor(&s, q.data(), t.data(), &d, true);
  ASSERT_TRUE(full && comp);
  ASSERT_TRUE(comp->compressed());
  EXPECT_EQ(comp->num_residuals(), 6 + 4 + 3 + 1);
  const auto params = Params(*full);
  std::vector<double> rf, rc;
  const auto Jf = testing::AnalyticJacobians(*full, params, &rf);
  const auto Jc = testing::AnalyticJacobians(*comp, params, &rc);
  const Eigen::Map<Eigen::VectorXd> vf(rf.data(), rf.size()), vc(rc.data(), rc.size());
  EXPECT_NEAR(vf.squaredNorm(), vc.squaredNorm(), 1e-9 * vf.squaredNorm());
  // Stack the block Jacobians and compare J^T r and J^T J.
  auto stack = [](const std::vector<testing::RowMajor>& J) {
    int cols = 0;
    for (const auto& b : J) cols += static_cast<int>(b.cols());
    Eigen::MatrixXd S(J[0].rows(), cols);
    int c = 0;
    for (const auto& b : J) {
      S.middleCols(c, b.cols()) = b;
      c += static_cast<int>(b.cols());
    }
    return S;
  };
  const Eigen::MatrixXd Sf = stack(Jf), Sc = stack(Jc);
  EXPECT_LE((Sf.transpose() * vf - Sc.transpose() * vc).norm(), 1e-8 * (Sf.transpose() * vf).norm());
  const Eigen::MatrixXd Hf = Sf.transpose() * Sf, Hc = Sc.transpose() * Sc;
  EXPECT_LE((Hf - Hc).norm(), 1e-9 * Hf.norm());
  // Raw residuals are the uncompressed ones.
  std::vector<double> raw(comp->num_raw_residuals());
  std::vector<const double*> ptr;
  for (auto& p : params) ptr.push_back(p.data());
  ASSERT_TRUE(comp->EvaluateRaw(ptr.data(), raw.data()));
  for (size_t i = 0; i < raw.size(); ++i) EXPECT_NEAR(raw[i], rf[i], 1e-12);
}

TEST(SplineFactor, OffsetOutsideThePaddingFailsToEvaluate) {
  TestSplines s;
  std::vector<double> q = Quaternion(0.05, {0, 0, 1}), t = {0.01, 0.02, -0.01};
  double d = 0.0;
  auto f = MakeCornerFactor(&s, q.data(), t.data(), &d, true);
  auto params = Params(*f);
  params.back()[0] = 0.06;  // beyond +-0.025 s
  std::vector<const double*> ptr;
  for (auto& p : params) ptr.push_back(p.data());
  std::vector<double> r(f->num_residuals());
  EXPECT_FALSE(f->Evaluate(ptr.data(), r.data(), nullptr));
}

TEST(SplineFactor, DriftShiftsByItsCoefficientAndItsJacobianMatchesNumeric) {
  TestSplines s;
  std::vector<double> q = Quaternion(0.05, {0, 0, 1}), t = {0.01, 0.02, -0.01};
  double d = 0.0021, drift = 4e-4;
  auto plain = MakeCornerFactor(&s, q.data(), t.data(), &d, false);
  SplineFactorSpec spec;
  {
    // The same corner factor with a drift block: its shift is d + drift * 7.5 s.
    auto cam = std::make_shared<PinholeCamera>(std::vector<double>{458, 457, 367, 248}, "none", std::vector<double>{},
                                               752, 480);
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Vector2d> uv;
    for (int i = 0; i < 6; ++i) {
      pts.emplace_back(0.05 * (i % 3), 0.04 * (i / 3), 0.0);
      uv.emplace_back(300 + 20 * (i % 3), 200 + 25 * (i / 3));
    }
    spec.terms = {{&s.pose, 120'000'000, {0}, true}};
    spec.static_blocks = {{q.data(), 4}, {t.data(), 3}};
    spec.time_offset = &d;
    spec.offset_padding_s = 0.025;
    spec.time_drift = &drift;
    spec.drift_dt_s = 7.5;
    spec.compress = false;
    spec.inner.reset(CornerReprojectionError::Create(cam, pts, uv, 0.5, Eigen::Matrix3d::Identity()));
  }
  auto f = SplineFactor::Create(std::move(spec));
  ASSERT_TRUE(f && plain);
  EXPECT_EQ(f->parameter_block_sizes().size(), plain->parameter_block_sizes().size() + 1);
  ExpectJacobiansMatchNumeric(*f, Params(*f), 1e-5);
  // Evaluated with drift r, the factor equals the one without drift at offset d + r dt; the
  // Jacobian with respect to r is dt times that with respect to d.
  auto params = Params(*f);
  std::vector<double> r, r0;
  const auto J = testing::AnalyticJacobians(*f, params, &r);
  params.pop_back();
  params.back()[0] = d + drift * 7.5;
  drift = 0;
  std::vector<double> r_ref(f->num_residuals());
  {
    auto p2 = Params(*f);
    p2.back()[0] = 0.0;
    p2[p2.size() - 2][0] = params.back()[0];
    std::vector<const double*> ptr;
    for (auto& p : p2) ptr.push_back(p.data());
    ASSERT_TRUE(f->Evaluate(ptr.data(), r_ref.data(), nullptr));
  }
  for (size_t i = 0; i < r.size(); ++i) EXPECT_NEAR(r[i], r_ref[i], 1e-9);
  const size_t nb = J.size();
  EXPECT_LE((J[nb - 1] - 7.5 * J[nb - 2]).norm(), 1e-9 * J[nb - 1].norm());
}

// Two poses of one spline, as the direct error's poses over an exposure: a smooth function of both.
struct TwoPosesError {
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int i = 0; i < 6; ++i) r[i] = a[i] - 2.0 * b[i] + a[i] * b[(i + 1) % 6];
    return true;
  }
};

// Exposure time: terms at t + d - t_e/2 and t + d + t_e/2 (fractions -1/2, 1/2). The Jacobian with
// respect to t_e matches central differences; the factor equals the same inner cost on terms placed
// at those times by hand; and the padding lets t_e grow to exposure_max_s, no further.
TEST(SplineFactor, ExposureSpreadsTheTermsAndItsJacobianMatchesNumeric) {
  TestSplines s;
  double d = 0.0013, te = 0.004;
  auto make = [&](double f0, double f1, int64_t t0, int64_t t1, double* exposure) {
    SplineFactorSpec spec;
    spec.terms = {{&s.pose, t0, {0}, true}, {&s.pose, t1, {0}, true}};
    spec.terms[0].exposure_fraction = f0;
    spec.terms[1].exposure_fraction = f1;
    spec.time_offset = &d;
    spec.offset_padding_s = 0.01;
    spec.exposure_time = exposure;
    spec.exposure_max_s = 0.02;
    spec.compress = false;
    spec.inner.reset(new ceres::AutoDiffCostFunction<TwoPosesError, 6, 6, 6>(new TwoPosesError));
    return SplineFactor::Create(std::move(spec));
  };
  auto f = make(-0.5, 0.5, 120'000'000, 120'000'000, &te);
  ASSERT_TRUE(f);
  // Both terms read the one spline: its knots are blocks once (Ceres refuses a block twice).
  const std::set<double*> unique(f->blocks().begin(), f->blocks().end());
  EXPECT_EQ(unique.size(), f->blocks().size());
  ExpectJacobiansMatchNumeric(*f, Params(*f), 1e-5);
  // By hand: the terms at t -+ t_e/2, no exposure block.
  auto by_hand = make(0, 0, 120'000'000 - 2'000'000, 120'000'000 + 2'000'000, nullptr);
  ASSERT_TRUE(by_hand);
  std::vector<double> r, r_hand;
  testing::AnalyticJacobians(*f, Params(*f), &r);
  testing::AnalyticJacobians(*by_hand, Params(*by_hand), &r_hand);
  ASSERT_EQ(r.size(), r_hand.size());
  for (size_t i = 0; i < r.size(); ++i) EXPECT_NEAR(r[i], r_hand[i], 1e-12);
  // Its rows with respect to t_e are not zero: the exposure is observable through the spread.
  const auto J = testing::AnalyticJacobians(*f, Params(*f));
  EXPECT_GT(J.back().norm(), 1e-3);
  // With d near the edge of its padding (0.01 around 0), t_e = exposure_max_s still evaluates;
  // t_e = 0.05 s puts the second term 25 ms later, past the knots the factor holds.
  auto params = Params(*f);
  params[params.size() - 2][0] = 0.0099;
  std::vector<const double*> ptr;
  for (auto& p : params) ptr.push_back(p.data());
  std::vector<double> out(f->num_residuals());
  params.back()[0] = 0.02;
  EXPECT_TRUE(f->Evaluate(ptr.data(), out.data(), nullptr));
  params.back()[0] = 0.05;
  EXPECT_FALSE(f->Evaluate(ptr.data(), out.data(), nullptr));
}

std::shared_ptr<PinholeCamera> TestCamera(const std::string& distortion) {
  return std::make_shared<PinholeCamera>(
      std::vector<double>{458, 457, 367, 248}, distortion,
      distortion == "none" ? std::vector<double>{} : std::vector<double>{-0.28, 0.07, 2e-4, 2e-5}, 752, 480);
}

TEST(PinholeCamera, ProjectionWithParametersMatchesProjectAndItsJacobianMatchesNumeric) {
  for (const std::string dist : {"radtan", "equidistant", "none"}) {
    const auto cam = TestCamera(dist);
    const Eigen::Vector3d p(0.12, -0.08, 0.9);
    Eigen::Vector2d uv, uv_ref;
    Eigen::Matrix<double, 2, 3> J_p, J_p_ref;
    const int n = 4 + static_cast<int>(cam->distortion().size());
    std::vector<double> J(2 * n);
    ASSERT_TRUE(cam->Project(p, &uv_ref, &J_p_ref));
    ASSERT_TRUE(cam->ProjectWithParameters(p, cam->intrinsics().data(), cam->distortion().data(), &uv, &J_p, J.data()));
    EXPECT_LE((uv - uv_ref).norm(), 1e-12) << dist;
    EXPECT_LE((J_p - J_p_ref).norm(), 1e-9) << dist;
    // Central differences over the intrinsics and coefficients.
    std::vector<double> f = cam->intrinsics(), k = cam->distortion();
    for (int c = 0; c < n; ++c) {
      double& x = c < 4 ? f[c] : k[c - 4];
      const double h = c < 4 ? 1e-4 : 1e-7, x0 = x;
      Eigen::Vector2d up, um;
      x = x0 + h;
      ASSERT_TRUE(cam->ProjectWithParameters(p, f.data(), k.data(), &up));
      x = x0 - h;
      ASSERT_TRUE(cam->ProjectWithParameters(p, f.data(), k.data(), &um));
      x = x0;
      const Eigen::Vector2d num = (up - um) / (2 * h);
      for (int r = 0; r < 2; ++r) EXPECT_NEAR(J[r * n + c], num[r], 1e-5 * std::max(1.0, std::abs(num[r]))) << dist << " " << c;
    }
  }
}

// A corner factor of CameraEffectsCornerError on the test spline.
template <int kDist>
std::unique_ptr<SplineFactor> MakeEffectsFactor(TestSplines* s, std::vector<std::vector<double>>* blocks,
                                                const std::vector<Eigen::Vector3d>& pts,
                                                const std::vector<Eigen::Vector2d>& uv, bool compress = false) {
  const auto cam = TestCamera(kDist ? "radtan" : "none");
  auto& b = *blocks;  // q, t, scale, line delay, intrinsics, distortion, offset
  SplineFactorSpec spec;
  spec.terms = {{&s->pose, 120'000'000, {0, 1, 2, 3}, true}};
  spec.static_blocks = {{b[0].data(), 4}, {b[1].data(), 3}, {b[2].data(), 1}, {b[3].data(), 1}, {b[4].data(), 4}};
  if (kDist) spec.static_blocks.push_back({b[5].data(), kDist});
  spec.time_offset = b[6].data();
  spec.offset_padding_s = 0.025;
  spec.compress = compress;
  spec.inner.reset(CameraEffectsCornerError::Create(cam, pts, uv, 0.5, Eigen::Matrix3d::Identity()));
  return SplineFactor::Create(std::move(spec));
}

void TestCorners(std::vector<Eigen::Vector3d>* pts, std::vector<Eigen::Vector2d>* uv) {
  for (int i = 0; i < 9; ++i) {
    pts->emplace_back(0.05 * (i % 3), 0.04 * (i / 3), 0.0);
    uv->emplace_back(100 + 250 * (i % 3), 30 + 200 * (i / 3));  // rows 30 to 430
  }
}

TEST(CameraEffectsCornerError, JacobianMatchesNumeric) {
  std::mt19937 rng(11);
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  TestCorners(&pts, &uv);
  const auto cam = TestCamera("radtan");
  // The inner functor alone, at a state with large rates, and through the spline factor.
  {
    std::unique_ptr<ceres::CostFunction> cost(CameraEffectsCornerError::Create(cam, pts, uv, 0.5, Eigen::Matrix3d::Identity()));
    std::vector<double> x = Random(24, &rng, 0.3);
    x[0] = x[1] = x[2] = 0;  // R_ref Exp(phi) with phi small: the board in front of the camera
    x[3] = x[4] = 0;
    x[5] = 0.0;
    ExpectJacobiansMatchNumeric(*cost, {x, Quaternion(0.2, {1, 2, 3}), {0.01, -0.02, 0.9}, {1.012}, {3e-5},
                                        {460, 455, 370, 250}, {-0.27, 0.06, 3e-4, -1e-4}},
                                1e-5);
  }
  TestSplines s;
  for (double ld : {0.0, 4e-5}) {
    std::vector<std::vector<double>> b = {Quaternion(0.05, {0, 0, 1}), {0.01, 0.02, -0.01}, {0.99}, {ld},
                                          {458, 457, 367, 248}, {-0.28, 0.07, 2e-4, 2e-5}, {0.003}};
    // The test spline changes within its 10 ms knot interval like no real motion: steps of
    // 1e-6 s/row (0.2 ms over the rows) leave a central-difference error of 2 % in d/d line_delay,
    // steps of 1e-8 one of 1e-6.
    auto f = MakeEffectsFactor<4>(&s, &b, pts, uv);
    ASSERT_TRUE(f);
    ExpectJacobiansMatchNumeric(*f, Params(*f), 1e-5, 1e-8);
    auto f0 = MakeEffectsFactor<0>(&s, &b, pts, uv);
    ASSERT_TRUE(f0);
    ExpectJacobiansMatchNumeric(*f0, Params(*f0), 1e-5, 1e-8);
  }
}

TEST(CameraEffectsCornerError, NeutralValuesGiveTheCornerReprojectionError) {
  TestSplines s;
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  TestCorners(&pts, &uv);
  std::vector<std::vector<double>> b = {Quaternion(0.05, {0, 0, 1}), {0.01, 0.02, -0.01}, {1.0}, {0.0},
                                        {458, 457, 367, 248}, {-0.28, 0.07, 2e-4, 2e-5}, {0.003}};
  auto f = MakeEffectsFactor<4>(&s, &b, pts, uv);
  SplineFactorSpec spec;
  spec.terms = {{&s.pose, 120'000'000, {0}, true}};
  spec.static_blocks = {{b[0].data(), 4}, {b[1].data(), 3}};
  spec.time_offset = b[6].data();
  spec.offset_padding_s = 0.025;
  spec.compress = false;
  spec.inner.reset(CornerReprojectionError::Create(TestCamera("radtan"), pts, uv, 0.5, Eigen::Matrix3d::Identity()));
  auto g = SplineFactor::Create(std::move(spec));
  ASSERT_TRUE(f && g);
  std::vector<double> rf(f->num_residuals()), rg(g->num_residuals());
  auto pf = Params(*f), pg = Params(*g);
  std::vector<const double*> xf, xg;
  for (auto& p : pf) xf.push_back(p.data());
  for (auto& p : pg) xg.push_back(p.data());
  ASSERT_TRUE(f->Evaluate(xf.data(), rf.data(), nullptr));
  ASSERT_TRUE(g->Evaluate(xg.data(), rg.data(), nullptr));
  for (size_t i = 0; i < rf.size(); ++i) EXPECT_NEAR(rf[i], rg[i], 1e-9);
}

TEST(CameraEffectsCornerError, RollingShutterEvaluatesEachCornerAtItsRowTime) {
  // Each corner's residual equals a global-shutter corner factor's at t + d + line_delay (v - h/2),
  // and the target scale multiplies the target points: an independent evaluation of the spline at
  // each row's time, against the functor's Taylor expansion about the frame time.
  TestSplines s;
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  TestCorners(&pts, &uv);
  // 40 us over the rows: the corners move by about a pixel on the test spline, whose violent motion
  // (knots 10 ms apart, random) would make the Taylor expansion's truncation visible at longer
  // readouts; a realistic motion is tested end to end against the simulator, which solves each
  // corner's row time exactly.
  const double ld = 2e-7, scale = 1.013;
  std::vector<std::vector<double>> b = {Quaternion(0.05, {0, 0, 1}), {0.01, 0.02, -0.01}, {scale}, {ld},
                                        {458, 457, 367, 248}, {-0.28, 0.07, 2e-4, 2e-5}, {0.003}};
  auto f = MakeEffectsFactor<4>(&s, &b, pts, uv);
  ASSERT_TRUE(f);
  std::vector<double> rf(f->num_residuals());
  auto pf = Params(*f);
  std::vector<const double*> xf;
  for (auto& p : pf) xf.push_back(p.data());
  ASSERT_TRUE(f->Evaluate(xf.data(), rf.data(), nullptr));
  for (size_t m = 0; m < pts.size(); ++m) {
    double d = b[6][0] + ld * (uv[m].y() - 240.0);
    SplineFactorSpec spec;
    spec.terms = {{&s.pose, 120'000'000, {0}, true}};
    spec.static_blocks = {{b[0].data(), 4}, {b[1].data(), 3}};
    spec.time_offset = &d;
    spec.offset_padding_s = 0.025;
    spec.inner.reset(CornerReprojectionError::Create(TestCamera("radtan"), {scale * pts[m]}, {uv[m]}, 0.5, Eigen::Matrix3d::Identity()));
    auto g = SplineFactor::Create(std::move(spec));
    ASSERT_TRUE(g);
    auto pg = Params(*g);
    std::vector<const double*> xg;
    for (auto& p : pg) xg.push_back(p.data());
    double rg[2];
    ASSERT_TRUE(g->Evaluate(xg.data(), rg, nullptr));
    EXPECT_NEAR(rf[2 * m], rg[0], 1e-6) << m;
    EXPECT_NEAR(rf[2 * m + 1], rg[1], 1e-6) << m;
  }
}

TEST(SplineFactor, RefusesTermsOutsideTheSpline) {
  TestSplines s;
  SplineFactorSpec spec;
  UniformBSpline bias(4, 3, 0, 50'000'000, 8);
  spec.terms = {{&s.pose, s.pose.end_ns() + 1, {0, 1}, false, {kPhiComponents, kPhiComponents}}, {&bias, 0, {0}, false}};
  spec.inner.reset(GyroscopeError::Create({0, 0, 0}, 1));
  EXPECT_EQ(SplineFactor::Create(std::move(spec)), nullptr);
}

}  // namespace
}  // namespace vical

namespace vical {
namespace {

// The camera calibration's corner factor: its Jacobians against numeric differentiation, and its
// residuals against projecting T_cn_c0 T_c0_target p through the camera model directly.
TEST(TargetViewCornerError, JacobianMatchesNumericAndResidualsMatchTheDirectProjection) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> uv;
  TestCorners(&pts, &uv);
  const std::vector<double> q_v = Quaternion(0.3, {1, -2, 0.5}), t_v = {-0.05, -0.04, 0.8};
  const std::vector<double> q_n = Quaternion(0.02, {0, 1, 0}), t_n = {-0.11, 0.001, -0.002};
  for (const std::string dist : {"radtan", "none"}) {
    const auto cam = TestCamera(dist);
    const std::vector<double> f = {460, 455, 370, 250}, k = {-0.27, 0.06, 3e-4, -1e-4};
    for (bool relative : {false, true}) {
      SCOPED_TRACE(dist + (relative ? ", camera 1" : ", camera 0"));
      TargetViewCornerError cost(cam, relative, pts, uv, 0.5);
      std::vector<std::vector<double>> blocks = {q_v, t_v};
      if (relative) blocks.insert(blocks.end(), {q_n, t_n});
      blocks.push_back(f);
      if (dist != "none") blocks.push_back(k);
      ExpectJacobiansMatchNumeric(cost, blocks, 1e-5);

      std::vector<const double*> x;
      for (auto& b : blocks) x.push_back(b.data());
      std::vector<double> r(cost.num_residuals());
      ASSERT_TRUE(cost.Evaluate(x.data(), r.data(), nullptr));
      auto pose = [](const std::vector<double>& q, const std::vector<double>& t) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
        T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
        return T;
      };
      const Eigen::Isometry3d T = (relative ? pose(q_n, t_n) : Eigen::Isometry3d::Identity()) * pose(q_v, t_v);
      const auto model = cam->WithParameters(f, dist == "none" ? std::vector<double>{} : k);
      for (size_t m = 0; m < pts.size(); ++m) {
        Eigen::Vector2d p;
        ASSERT_TRUE(model->Project(T * pts[m], &p));
        EXPECT_NEAR(r[2 * m], (p.x() - uv[m].x()) / 0.5, 1e-9);
        EXPECT_NEAR(r[2 * m + 1], (p.y() - uv[m].y()) / 0.5, 1e-9);
      }
    }
  }
}

TEST(TargetViewCornerError, APointBehindTheCameraFailsTheEvaluation) {
  const auto cam = TestCamera("radtan");
  TargetViewCornerError cost(cam, false, {{0, 0, 0}}, {{300, 200}}, 1.0);
  std::vector<std::vector<double>> blocks = {Quaternion(0, {1, 0, 0}), {0, 0, -1}, {458, 457, 367, 248},
                                             {-0.28, 0.07, 2e-4, 2e-5}};
  std::vector<const double*> x;
  for (auto& b : blocks) x.push_back(b.data());
  double r[2];
  EXPECT_FALSE(cost.Evaluate(x.data(), r, nullptr));
}

}  // namespace
}  // namespace vical
