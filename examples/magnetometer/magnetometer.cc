// The magnetometer sensor plugin: a 3-axis magnetometer on the rig (the 9-axis devices of the 2017
// paper carry one), modelled by magnetometer_error.h on vical's pose spline. Built out of tree
// against the installed vical (find_package(vical), target vical::plugin_sdk) and loaded from the
// plugin path; docs/sensor-plugins.md walks through this file.
#include <Eigen/Geometry>
#include <cmath>
#include <memory>

#include "core/estimator/sensor_model.h"
#include "core/estimator/spline_factor.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/registry.h"
#include "core/util/error.h"
#include "magnetometer_error.h"

namespace vical_magnetometer {

using vical::EffectInfo;
using vical::EstimatorGraph;
using vical::SensorConfig;

class Magnetometer final : public vical::SensorModel {
 public:
  std::string name() const override { return "magnetometer"; }

  std::vector<std::string> fields() const override { return {"m_x [uT]", "m_y [uT]", "m_z [uT]"}; }

  std::vector<EffectInfo> DescribeEffects() const override {
    return {{"mag-hard-iron", "hard-iron offset b_m [uT], 3 values", "b_m = 0",
             "a constant field in the magnetometer's axes: its residuals follow the orientation"},
            {"mag-soft-iron", "soft-iron matrix S_m, symmetric with trace 3, 5 values", "S_m = I",
             "the measured field's magnitude varies with the orientation (an ellipsoid, not a sphere)"},
            {"mag-alignment", "rotation R_mag_imu of the magnetometer's axes from the IMU's, 3 values", "R_mag_imu = I",
             "residuals proportional to the field, rotating with the motion"}};
  }

  void Configure(const SensorConfig& c) override {
    const double density = c.Number("noise_density"), rate = c.Number("update_rate");
    if (!(density > 0)) VICAL_THROW(c.Where("noise_density") << ": noise_density must be positive [uT/sqrt(Hz)]");
    if (!(rate > 0)) VICAL_THROW(c.Where("update_rate") << ": update_rate must be positive [Hz]");
    sigma_ = density * std::sqrt(rate);  // continuous-time density, as Kalibr's imu.yaml
    const auto b = c.NumbersOr("hard_iron", {0, 0, 0});
    hard_iron_ = Eigen::Vector3d(b[0], b[1], b[2]);
    soft_iron_ = Eigen::Matrix3d::Identity();
    if (c.Has("soft_iron")) {
      const auto v = c.Numbers("soft_iron", 9);
      soft_iron_ = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
      if ((soft_iron_ - soft_iron_.transpose()).norm() > 1e-9 || std::abs(soft_iron_.trace() - 3) > 1e-9)
        VICAL_THROW(c.Where("soft_iron") << ": soft_iron must be symmetric with trace 3 (the magnetometer's gain is "
                                            "carried by |B_target|)");
    }
    R_mag_imu_ = Eigen::Matrix3d::Identity();
    if (c.Has("R_mag_imu")) {
      const auto v = c.Numbers("R_mag_imu", 9);
      R_mag_imu_ = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
      if ((R_mag_imu_ * R_mag_imu_.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R_mag_imu_.determinant() < 0)
        VICAL_THROW(c.Where("R_mag_imu") << ": R_mag_imu must be a rotation matrix (rows of 3)");
    }
    has_field_ = c.Has("B_target");
    if (has_field_) {
      const auto v = c.Numbers("B_target", 3);
      B_target_ = Eigen::Vector3d(v[0], v[1], v[2]);
    }
  }

  std::vector<double> NoiseSigma() const override { return {sigma_, sigma_, sigma_}; }

  int AddFactors(const vical::SensorStream& stream, const vical::SensorVariables& vars, EstimatorGraph* graph) override {
    if (!has_field_) B_target_ = FieldFromData(stream, vars);
    const Eigen::Matrix<double, 5, 1> s = SoftIronParameters();
    const Eigen::Quaterniond q(R_mag_imu_);
    const std::string& ep = vars.effect_prefix;
    // Each effect's variables in its group, held at the configured values unless it is estimated.
    double* B = graph->AddCalibrationVariable(vars.prefix + "B_target", vars.prefix + "earth_field", 3,
                                              vical::ManifoldKind::kEuclidean, "uT", B_target_.data());
    double* b = graph->AddCalibrationVariable(vars.prefix + "hard_iron", ep + "mag-hard-iron", 3,
                                              vical::ManifoldKind::kEuclidean, "uT", hard_iron_.data(),
                                              Estimated("mag-hard-iron"));
    double* si = graph->AddCalibrationVariable(vars.prefix + "soft_iron", ep + "mag-soft-iron", 5,
                                               vical::ManifoldKind::kEuclidean, "1", s.data(), Estimated("mag-soft-iron"));
    double* qm = graph->AddCalibrationVariable(vars.prefix + "R_mag_imu", ep + "mag-alignment", 4,
                                               vical::ManifoldKind::kRotation, "rad", q.normalized().coeffs().data(),
                                               Estimated("mag-alignment"));
    int used = 0;
    for (const vical::SensorSample& x : stream.samples) {
      vical::SplineFactorSpec spec;
      spec.terms = {{&vars.pose->spline, x.t_ns, {0}, /*shifted=*/true, {vical::kPhiComponents}}};
      spec.static_blocks = {{B, 3}, {b, 3}, {si, 5}, {qm, 4}};
      spec.time_offset = vars.time_offset;
      spec.offset_center_s = vars.time_offset_center_s;
      spec.offset_padding_s = vars.time_offset_padding_s;
      spec.inner.reset(MagnetometerError::Create(Eigen::Vector3d(x.values[0], x.values[1], x.values[2]), sigma_,
                                                 vars.pose->R_ref));
      used += vical::AddSplineFactor(std::move(spec), vars.prefix + "magnetometer", 1, 3, sigma_, graph);
    }
    return used;
  }

  std::vector<double> Predict(const vical::SensorKinematics& k) const override {
    // The factor's own function, at phi = 0 about R_ref = R_target_imu.
    const double phi[3] = {0, 0, 0};
    const Eigen::Matrix<double, 5, 1> s = SoftIronParameters();
    const Eigen::Quaterniond q(R_mag_imu_);
    const Eigen::Vector3d m =
        PredictField<double>(k.T_target_imu.R, phi, B_target_.data(), hard_iron_.data(), s.data(), q.coeffs().data());
    return {m.x(), m.y(), m.z()};
  }

  std::map<std::string, std::vector<double>> ConfiguredValues() const override {
    const Eigen::Quaterniond q = Eigen::Quaterniond(R_mag_imu_).normalized();
    const Eigen::Matrix<double, 5, 1> s = SoftIronParameters();
    std::map<std::string, std::vector<double>> v = {
        {"hard_iron", {hard_iron_.x(), hard_iron_.y(), hard_iron_.z()}},
        {"soft_iron", {s.data(), s.data() + 5}},
        {"R_mag_imu", {q.x(), q.y(), q.z(), q.w()}}};
    if (has_field_) v["B_target"] = {B_target_.x(), B_target_.y(), B_target_.z()};
    return v;
  }

  // In a bag, the stream is a topic of sensor_msgs/MagneticField: after the header, the field
  // (geometry_msgs/Vector3, in tesla) and its covariance (float64[9], not used: the noise is the
  // configured one).
  std::vector<std::string> RosMessageTypes() const override { return {"sensor_msgs/MagneticField"}; }

  std::vector<double> DecodeRosMessage(const std::string&, vical::RosMessageReader* body) const override {
    const double x = body->Float64(), y = body->Float64(), z = body->Float64();
    return {x * 1e6, y * 1e6, z * 1e6};  // T -> uT
  }

 private:
  // S_m's five parameters in the variable's order (magnetometer_error.h).
  Eigen::Matrix<double, 5, 1> SoftIronParameters() const {
    return {soft_iron_(0, 0), soft_iron_(1, 1), soft_iron_(0, 1), soft_iron_(0, 2), soft_iron_(1, 2)};
  }

  // The field in the target frame from the samples, with the configured hard iron, soft iron and
  // alignment: the mean of R_target_imu(t + d) R_mag_imu^T S^-1 (m - b) over the samples on the spline.
  Eigen::Vector3d FieldFromData(const vical::SensorStream& stream, const vical::SensorVariables& vars) const {
    const vical::UniformBSpline& spline = vars.pose->spline;
    const Eigen::Matrix3d S_inv = soft_iron_.inverse();
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (const vical::SensorSample& x : stream.samples) {
      const double t = vars.pose->RelativeSeconds(x.t_ns) + vars.time_offset_center_s;
      int segment = 0;
      double u = 0;
      if (!spline.Locate(t, &segment, &u)) continue;
      const Eigen::Vector3d m(x.values[0], x.values[1], x.values[2]);
      sum += vars.pose->T_target_imu(t).R * R_mag_imu_.transpose() * S_inv * (m - hard_iron_);
      ++n;
    }
    if (n == 0) VICAL_THROW(stream.config.path << ": no sample of '" << stream.name << "' lies on the IMU's trajectory");
    return sum / n;
  }

  double sigma_ = 1;
  Eigen::Vector3d hard_iron_ = Eigen::Vector3d::Zero(), B_target_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron_ = Eigen::Matrix3d::Identity(), R_mag_imu_ = Eigen::Matrix3d::Identity();
  bool has_field_ = false;
};

std::unique_ptr<vical::SensorModel> CreateMagnetometer() { return std::make_unique<Magnetometer>(); }

}  // namespace vical_magnetometer

extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version) {
  if (api_version != vical::kPluginApiVersion) return 1;  // built for another vical: register nothing
  registry->AddSensor("magnetometer",
                      "3-axis magnetometer: the earth's field in the target frame, hard and soft iron, its "
                      "alignment to the IMU and its clock",
                      "mag", vical_magnetometer::CreateMagnetometer);
  return 0;
}
