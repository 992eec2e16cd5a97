// The magnetometer plugin's tests: its functor's Jacobians against central differences, the
// simulator's prediction (SensorModel::Predict) against the factor's function, and the
// configuration's refusals.
#include <gtest/gtest.h>

#include <random>

#include "core/estimator/sensor_model.h"
#include "core/util/error.h"
#include "magnetometer_error.h"

namespace vical_magnetometer {
std::unique_ptr<vical::SensorModel> CreateMagnetometer();
namespace {

// A configuration as a sensor.yaml would give it.
vical::SensorConfig Config(std::vector<std::pair<std::string, std::vector<double>>> values) {
  vical::SensorConfig c;
  c.path = "sensor.yaml";
  int line = 1;
  for (auto& [k, v] : values) c.values[k] = {v, "", false, line++};
  return c;
}

TEST(Magnetometer, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Matrix3d R_ref = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  std::unique_ptr<ceres::CostFunction> f(MagnetometerError::Create(Eigen::Vector3d(20, -5, 40), 0.3, R_ref));
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.3, 1, -0.2).normalized()));
  // phi, B_target, b_m, s, q_mag_imu
  std::vector<std::vector<double>> x = {{0.2, -0.1, 0.3}, {18, 3, -42}, {1.5, -0.7, 2.0}, {1.02, 0.97, 0.01, -0.02, 0.015}, {}};
  x[4] = {q.x(), q.y(), q.z(), q.w()};
  for (auto& block : x)
    for (double& v : block) v += 0.01 * u(rng);  // away from any special point
  std::vector<const double*> p;
  for (auto& block : x) p.push_back(block.data());
  std::vector<std::vector<double>> J(x.size());
  std::vector<double*> jp;
  for (size_t b = 0; b < x.size(); ++b) {
    J[b].resize(3 * x[b].size());
    jp.push_back(J[b].data());
  }
  double r[3];
  ASSERT_TRUE(f->Evaluate(p.data(), r, jp.data()));
  for (size_t b = 0; b < x.size(); ++b)
    for (size_t k = 0; k < x[b].size(); ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[b][k]));
      const double keep = x[b][k];
      double rp[3], rm[3];
      x[b][k] = keep + h;
      ASSERT_TRUE(f->Evaluate(p.data(), rp, nullptr));
      x[b][k] = keep - h;
      ASSERT_TRUE(f->Evaluate(p.data(), rm, nullptr));
      x[b][k] = keep;
      for (int i = 0; i < 3; ++i) {
        const double numeric = (rp[i] - rm[i]) / (2 * h);
        // Central differences: error O(h^2 f''') plus rounding |r| eps / h, far below 1e-5 here.
        EXPECT_NEAR(J[b][i * x[b].size() + k], numeric, 1e-5 * std::max(1.0, std::abs(numeric)))
            << "block " << b << " coordinate " << k << " residual " << i;
      }
    }
}

TEST(Magnetometer, PredictIsTheFactorsFunction) {
  auto model = CreateMagnetometer();
  model->Configure(Config({{"noise_density", {0.05}},
                           {"update_rate", {100}},
                           {"B_target", {21.0, -3.5, 43.0}},
                           {"hard_iron", {4.0, -2.0, 7.5}},
                           {"soft_iron", {1.05, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 0.98}}}));
  const Eigen::Matrix3d R_ref = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  const Eigen::Vector3d phi(0.3, -0.2, 0.1);
  vical::SensorKinematics k;
  k.T_target_imu.R = R_ref * vical::ExpSO3<double>(phi);
  const std::vector<double> m = model->Predict(k);
  ASSERT_EQ(m.size(), 3u);
  // The factor at the same state, with that prediction as the measurement, has zero residual.
  std::unique_ptr<ceres::CostFunction> f(MagnetometerError::Create(Eigen::Vector3d(m[0], m[1], m[2]), 0.5, R_ref));
  const double B[3] = {21.0, -3.5, 43.0}, b[3] = {4.0, -2.0, 7.5}, s[5] = {1.05, 0.97, 0.02, -0.01, 0.03};
  const double q[4] = {0, 0, 0, 1};
  const double* p[5] = {phi.data(), B, b, s, q};
  double r[3];
  ASSERT_TRUE(f->Evaluate(p, r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  EXPECT_EQ(model->NoiseSigma(), std::vector<double>(3, 0.5));  // 0.05 uT/sqrt(Hz) at 100 Hz
}

// The simulator's samples against the model written out a second way, in plain Eigen from the
// configured matrices (not through PredictField): m = S R_mag_imu R_target_imu^T B + b.
TEST(Magnetometer, PredictIsTheWrittenModel) {
  auto model = CreateMagnetometer();
  model->Configure(Config({{"noise_density", {0.05}},
                           {"update_rate", {100}},
                           {"B_target", {21.8, 42.7, -3.1}},
                           {"hard_iron", {12.0, -7.5, 20.0}},
                           {"soft_iron", {1.06, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 0.99}},
                           {"R_mag_imu", {0, 1, 0, 1, 0, 0, 0, 0, -1}}}));
  Eigen::Matrix3d S, R_mag_imu;
  S << 1.06, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 0.99;
  R_mag_imu << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  for (int k = 0; k < 5; ++k) {
    vical::SensorKinematics kin;
    kin.T_target_imu.R = Eigen::AngleAxisd(0.4 * k + 0.1, Eigen::Vector3d(1, k, 2 - k).normalized()).toRotationMatrix();
    const Eigen::Vector3d expected =
        S * R_mag_imu * kin.T_target_imu.R.transpose() * Eigen::Vector3d(21.8, 42.7, -3.1) + Eigen::Vector3d(12.0, -7.5, 20.0);
    const std::vector<double> m = model->Predict(kin);
    // The same products in another order, in double: they agree to rounding (|m| ~ 50 uT, eps 2e-16).
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(m[i], expected[i], 1e-10) << "pose " << k << " axis " << i;
  }
}

TEST(Magnetometer, BadConfigurationsNameTheFileAndKey) {
  auto model = CreateMagnetometer();
  auto message = [&](const vical::SensorConfig& c) {
    try {
      model->Configure(c);
    } catch (const vical::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(Config({{"update_rate", {100}}})).find("sensor.yaml: no key 'noise_density'"), std::string::npos);
  const std::string asymmetric =
      message(Config({{"noise_density", {0.05}}, {"update_rate", {100}}, {"soft_iron", {1, 0.1, 0, 0, 1, 0, 0, 0, 1}}}));
  EXPECT_NE(asymmetric.find("sensor.yaml:3: soft_iron must be symmetric with trace 3"), std::string::npos) << asymmetric;
  const std::string short_list = message(Config({{"noise_density", {0.05}}, {"update_rate", {100}}, {"hard_iron", {1, 2}}}));
  EXPECT_NE(short_list.find("hard_iron: expected 3 numbers, got 2"), std::string::npos) << short_list;
}

// A sensor_msgs/MagneticField as ROS1 serialises it: header (seq, stamp, frame_id), the field in
// tesla, its covariance; little-endian, strings with a uint32 length.
std::vector<uint8_t> MagneticFieldMessage(uint32_t sec, uint32_t nsec, const std::string& frame, const double field[3]) {
  std::vector<uint8_t> out;
  auto put = [&](const void* p, size_t n) { out.insert(out.end(), static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + n); };
  const uint32_t seq = 7, len = static_cast<uint32_t>(frame.size());
  put(&seq, 4), put(&sec, 4), put(&nsec, 4), put(&len, 4), put(frame.data(), frame.size());
  put(field, 24);
  const double covariance[9] = {};
  put(covariance, sizeof covariance);
  return out;
}

TEST(Magnetometer, DecodesMagneticFieldMessagesInMicrotesla) {
  auto model = CreateMagnetometer();
  ASSERT_EQ(model->RosMessageTypes(), std::vector<std::string>{"sensor_msgs/MagneticField"});
  const double field[3] = {21.5e-6, -3.25e-6, 43e-6};
  const auto bytes = MagneticFieldMessage(1403715273, 262142976, "mag0", field);
  vical::RosMessageReader reader(bytes.data(), bytes.size(), "test.bag: topic /mag0, message 1");
  EXPECT_EQ(reader.HeaderStampNs(), 1403715273262142976LL);
  const std::vector<double> v = model->DecodeRosMessage("sensor_msgs/MagneticField", &reader);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_NEAR(v[0], 21.5, 1e-12);
  EXPECT_NEAR(v[1], -3.25, 1e-12);
  EXPECT_NEAR(v[2], 43, 1e-12);
  // Cut inside the field: the reader names the message and where it ran short.
  vical::RosMessageReader cut(bytes.data(), 4 + 8 + 4 + 4 + 12, "test.bag: topic /mag0, message 2");
  cut.HeaderStampNs();
  try {
    model->DecodeRosMessage("sensor_msgs/MagneticField", &cut);
    ADD_FAILURE() << "a cut message decoded";
  } catch (const vical::Error& e) {
    EXPECT_NE(std::string(e.what()).find("test.bag: topic /mag0, message 2: the message ends at byte 32, a float64 at byte 28 needs 8"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace vical_magnetometer
