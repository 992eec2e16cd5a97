#include "core/estimator/graph.h"

#include <algorithm>

#include <unordered_set>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

double* EstimatorGraph::Allocate(int size, double fill) {
  storage_.emplace_back(static_cast<size_t>(size), fill);
  return storage_.back().data();
}

double* EstimatorGraph::AddCalibrationVariable(const std::string& name, const std::string& group, int size,
                                               ManifoldKind manifold, const std::string& unit, const double* init,
                                               bool estimated) {
  double* data = Allocate(size);
  std::copy(init, init + size, data);
  AddCalibrationVariableAt(name, group, data, size, manifold, unit);
  if (!estimated) config_.fixed_groups.insert(group);
  return data;
}

double* EstimatorGraph::FindOrAddCalibrationVariable(const std::string& name, const std::string& group,
                                                     const std::vector<double>& init, const std::string& unit,
                                                     bool estimated) {
  if (const Variable* v = Find(name)) {
    VICAL_CHECK(v->size == static_cast<int>(init.size()));
    return v->data;
  }
  return AddCalibrationVariable(name, group, static_cast<int>(init.size()), ManifoldKind::kEuclidean, unit, init.data(),
                                estimated);
}

Variable& EstimatorGraph::AddCalibrationVariableAt(const std::string& name, const std::string& group, double* data,
                                                   int size, ManifoldKind manifold, const std::string& unit) {
  Variable v;
  v.name = name;
  v.group = group;
  v.data = data;
  v.size = size;
  v.manifold = manifold;
  v.calibration = true;
  v.unit = unit;
  return variables_[AddVariable(std::move(v))];
}

int EstimatorGraph::AddVariable(Variable v) {
  VICAL_CHECK(v.data && v.size > 0);
  VICAL_CHECK_MSG(by_name_.count(v.name) == 0, "duplicate variable " << v.name);
  VICAL_CHECK_MSG(!v.calibration || !v.unit.empty(),
                  "calibration variable " << v.name << " has no unit: the plugin that creates it sets Variable::unit");
  const int index = static_cast<int>(variables_.size());
  by_name_[v.name] = index;
  variables_.push_back(std::move(v));
  return index;
}

void EstimatorGraph::AddSplineVariables(const std::string& group, UniformBSpline* spline) {
  for (int i = 0; i < spline->num_knots(); ++i) {
    Variable v;
    v.name = group + "[" + std::to_string(i) + "]";
    v.group = group;
    v.data = spline->knot(i);
    v.size = spline->dim();
    v.order_key = NsToSeconds(spline->t0_ns()) + (i - 0.5 * (spline->order() - 1)) * spline->dt_s();
    AddVariable(std::move(v));
  }
}

const Variable* EstimatorGraph::Find(const std::string& name) const {
  const auto it = by_name_.find(name);
  return it == by_name_.end() ? nullptr : &variables_[it->second];
}

int EstimatorGraph::HoldUnused(const std::string& group) {
  std::unordered_set<const double*> used;
  for (const Factor& f : factors_) used.insert(f.blocks.begin(), f.blocks.end());
  int held = 0;
  for (Variable& v : variables_)
    if (v.group == group && !used.count(v.data)) {
      v.held = true;
      ++held;
    }
  return held;
}

}  // namespace vical
