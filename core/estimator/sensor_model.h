#pragma once
// The plugin interface of a new sensor (a magnetometer, a wheel encoder, a GNSS antenna): a
// measurement stream on the rig, modelled by factors on the shared pose spline with the sensor's
// own parameters. A sensor plugin declares its stream's per-sample layout, reads its configuration
// (noise, initial values) from the stream's YAML, adds its variables and one factor per sample,
// predicts noise-free measurements for the simulator with the same model, and offers effects to
// discovery, as IMU models and camera errors do (core/estimator/models.h).
//
// vical owns each stream's clock: t_imu = t_sensor + d, d the variable "<name>.time_offset" [s]
// (SensorVariables::time_offset, padded like the cameras' offsets, starting at the config's
// `time_offset` or 0). A plugin names its variables and factors with SensorVariables::prefix
// ("mag0."), gives them units, and puts each effect's variables in the group
// SensorVariables::effect_prefix + the effect's name (held at their neutral values unless the
// effect is estimated).
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/estimator/graph.h"
#include "core/estimator/models.h"
#include "core/estimator/pose_spline.h"
#include "core/geometry/pose.h"
#include "core/io/ros_message_reader.h"

namespace vical {

struct SensorVariables {
  PoseSpline* pose = nullptr;          // T_target_imu(t) of the reference IMU
  double* gravity_target = nullptr;    // g in the target frame (3)
  double* time_offset = nullptr;       // d [s]: t_imu = t_sensor + d
  double time_offset_center_s = 0;     // the initial d: centre of the padded interval
  double time_offset_padding_s = 0.03;
  std::string prefix;                  // "<stream name>.": of its variables and factor kinds
  // Of its effects' variable groups: "" for the first stream of its sensor type (the effect's own
  // name, "mag-soft-iron", as the profile and discovery name it), "<stream name>." for the others.
  std::string effect_prefix;
};

// The reference IMU's motion at one time (the simulator's truth, or the spline's estimate).
struct SensorKinematics {
  Pose T_target_imu;
  Eigen::Vector3d omega_imu = Eigen::Vector3d::Zero();      // [rad/s], IMU frame
  Eigen::Vector3d omega_dot_imu = Eigen::Vector3d::Zero();  // [rad/s^2], IMU frame
  Eigen::Vector3d v_target = Eigen::Vector3d::Zero();       // [m/s], target frame
  Eigen::Vector3d a_target = Eigen::Vector3d::Zero();       // [m/s^2], target frame
  Eigen::Vector3d g_target = Eigen::Vector3d::Zero();
};

class SensorModel {
 public:
  virtual ~SensorModel() = default;
  virtual std::string name() const = 0;  // the registered name, a stream's sensor_type
  // The stream's columns after the timestamp, with units ("m_x [uT]"): data.csv's layout.
  virtual std::vector<std::string> fields() const = 0;
  virtual std::vector<EffectInfo> DescribeEffects() const { return {}; }
  std::vector<std::string> effects() const;
  // Which of effects() are estimated; throws vical::Error for an effect the sensor does not have,
  // listing the ones it has.
  void SetEstimatedEffects(const std::vector<std::string>& effects);
  const std::vector<std::string>& estimated_effects() const { return estimated_; }
  bool Estimated(const std::string& effect) const;

  // Reads the stream's configuration: noise, the parameters' starting values (the truth, in the
  // simulator). Throws vical::Error naming the file and key of a missing or bad value.
  virtual void Configure(const SensorConfig& config) = 0;
  // The standard deviation of one sample's noise per field, as configured (the simulator's noise
  // and the factors' weights).
  virtual std::vector<double> NoiseSigma() const = 0;
  // Adds the sensor's variables and a factor per sample (AddSplineFactor with the pose spline
  // shifted by vars.time_offset). Samples whose padded time falls outside the spline are left
  // out. Returns the number of samples used.
  virtual int AddFactors(const SensorStream& stream, const SensorVariables& vars, EstimatorGraph* graph) = 0;
  // The noise-free measurement (one value per field) at the IMU's kinematics at t_sensor + d, from
  // the configured values: the same model as the factors.
  virtual std::vector<double> Predict(const SensorKinematics& k) const = 0;
  // The values of its variables that the configuration gives, by leaf name ("hard_iron"), in the
  // variables' own coordinates (a rotation as its quaternion x, y, z, w): configured with a
  // simulation's truth, what `vical study` compares the estimates "<name>.<leaf>" with.
  virtual std::map<std::string, std::vector<double>> ConfiguredValues() const { return {}; }

  // Data-source hooks. In an ASL folder a stream is mav0/<name>/data.csv in the layout of fields();
  // on an LCM channel a vical_lcm.sensor_t message per sample, its values in that order; both need
  // nothing of the plugin. A ROS1 bag's topic holds the plugin's own message type:
  // RosMessageTypes() lists the types it decodes ("sensor_msgs/MagneticField"; none: the sensor is
  // not read from bags), DecodeRosMessage one message's values (one per field) from its serialised
  // fields after the std_msgs/Header, which vical has read (its stamp is the sample's time). A
  // message that does not decode throws vical::Error (the reader's errors name the message).
  virtual std::vector<std::string> RosMessageTypes() const { return {}; }
  virtual std::vector<double> DecodeRosMessage(const std::string& type, RosMessageReader* body) const;

 protected:
  std::vector<std::string> estimated_;
};

// Adds one sensor stream to the graph: its time offset "<name>.time_offset" (starting at the
// config's `time_offset` or 0, bounded to +-padding_s around it), then the model's variables and
// factors. Checks what the plugin added: every variable named "<name>.<leaf>", every factor's
// parameter block a variable of the graph; throws vical::Error naming the sensor otherwise.
// Returns the samples used.
int AddSensorStream(SensorModel* model, const SensorStream& stream, PoseSpline* pose, double* gravity_target,
                    double padding_s, const std::string& effect_prefix, EstimatorGraph* graph);

}  // namespace vical
