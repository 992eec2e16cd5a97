#pragma once
// The estimator graph: named variables (parameter blocks with their manifold), factors contributed
// by plugins, and a fix/free configuration. It speaks variable names, factors and manifolds; only
// core/solver turns it into a Ceres problem.
#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/spline/uniform_bspline.h"

namespace vical {

enum class ManifoldKind { kEuclidean, kRotation, kFixedNorm };

struct Variable {
  std::string name;   // unique: "T_cam_imu.rotation", "pose.rotation[12]"
  std::string group;  // what the fix/free configuration and reports refer to: "T_cam_imu.rotation",
                      // "pose_spline", "gyro_bias_spline", ...
  double* data = nullptr;
  int size = 0;
  ManifoldKind manifold = ManifoldKind::kEuclidean;
  int tangent_size() const { return manifold == ManifoldKind::kEuclidean ? size : size - 1; }
  bool calibration = false;  // a calibration parameter: reported with its sigma
  std::string unit;          // of a calibration parameter, set by the plugin that creates it
  // Elimination order for sparse factorisations: spline knots by the centre of their support
  // (seconds), everything else last. Ordering by time keeps the information matrix banded.
  double order_key = std::numeric_limits<double>::infinity();
  // A scalar's admissible interval (the time offset's padding). Not a Ceres bound: factors fail
  // to evaluate outside it; the controller warns when the estimate ends at an edge.
  bool has_bounds = false;
  double lower = 0, upper = 0;
  // Held at its value because no factor uses it (a spline knot whose support lies inside data the
  // screening excluded); not estimated, whatever the fix/free configuration says.
  bool held = false;
  // The factors use the squares of its entries (W = w^2: the direct error's kernel weights,
  // positive by construction). Gauss-Newton's J^T J leaves out the curvature the square adds,
  // 2 dC/dW per entry, which is all the curvature there is where w is near 0 (there J = 2 w dr/dW
  // vanishes): the normal equations add its size (normal_equations.h).
  bool squared = false;
  // How reports show a calibration parameter when not as stored (the direct error's PSF: its
  // square-root weights as the kernel they make): maps the value and its sigmas in place. Null: as
  // stored.
  std::function<void(Eigen::VectorXd* value, Eigen::VectorXd* sigma)> reported_as;
};

struct Factor {
  std::string kind;  // "reprojection", "gyroscope", "accelerometer", "gyro_bias_walk", ...
  std::shared_ptr<ceres::CostFunction> cost;
  std::vector<double*> blocks;  // parameter blocks in the order of `cost`
  int num_measurements = 1;     // corners in a frame, 1 for an IMU sample, 0 for priors
  int measurement_dim = 0;      // residual components per measurement (2 corner, 3 IMU)
  double sigma = 1.0;           // physical units per whitened residual unit (px, rad/s, m/s^2)
  int64_t t_ns = 0;             // measurement time (IMU clock, before any offset); 0 for priors
  std::shared_ptr<ceres::LossFunction> loss;  // null: plain least squares
};

// Which variable groups are held constant.
struct FixFreeConfig {
  std::set<std::string> fixed_groups;
  bool IsFixed(const std::string& group) const { return fixed_groups.count(group) > 0; }
};

class EstimatorGraph {
 public:
  // Parameter storage owned by the graph (stable addresses).
  double* Allocate(int size, double fill = 0.0);
  // Registers a variable; returns its index. Names must be unique.
  int AddVariable(Variable v);
  // A calibration parameter (reported with its sigma) on storage the caller holds (or Allocate
  // gave): `size` values at `data`, registered as variable `name` of `group` with its unit. Returns
  // the variable (valid until the next variable is added), e.g. to give it bounds.
  Variable& AddCalibrationVariableAt(const std::string& name, const std::string& group, double* data, int size,
                                     ManifoldKind manifold, const std::string& unit);
  // The same on new storage for `size` values copied from `init`; the group is held
  // (fixed_groups) unless `estimated`. Returns the storage.
  double* AddCalibrationVariable(const std::string& name, const std::string& group, int size, ManifoldKind manifold,
                                 const std::string& unit, const double* init, bool estimated = true);
  // A plugin's Euclidean calibration variable shared between cameras or sensors: the storage of
  // the one of that name already registered (by an earlier camera of the rig: the target's scale,
  // a clock's drift; its size must be init's), else AddCalibrationVariable's.
  double* FindOrAddCalibrationVariable(const std::string& name, const std::string& group, const std::vector<double>& init,
                                       const std::string& unit, bool estimated);
  // Registers every knot of a spline as a variable of `group` (name "group[i]").
  void AddSplineVariables(const std::string& group, UniformBSpline* spline);
  void AddFactor(Factor f) { factors_.push_back(std::move(f)); }

  const std::vector<Variable>& variables() const { return variables_; }
  std::vector<Variable>& mutable_variables() { return variables_; }
  const std::vector<Factor>& factors() const { return factors_; }
  const Variable* Find(const std::string& name) const;

  FixFreeConfig& config() { return config_; }
  const FixFreeConfig& config() const { return config_; }
  bool IsFree(const Variable& v) const { return !v.held && !config_.IsFixed(v.group); }
  // Marks the variables of `group` that no factor uses as held (Variable::held); returns how many.
  int HoldUnused(const std::string& group);

 private:
  std::deque<std::vector<double>> storage_;
  std::vector<Variable> variables_;
  std::map<std::string, int> by_name_;
  std::vector<Factor> factors_;
  FixFreeConfig config_;
};

}  // namespace vical
