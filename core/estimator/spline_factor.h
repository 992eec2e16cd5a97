#pragma once
// SplineFactor: a ceres::CostFunction over spline knots, built from an "inner" cost function that
// sees only the evaluated spline quantities (values and derivatives at one time) and any static
// parameter blocks. Because the splines are linear in their knots, the Jacobian with respect to
// knot c_{i+j} is the inner Jacobian with respect to derivative m times the weight B_j^(m)(u),
// summed over m — the chain rule is done once here, for every measurement model.
//
// Time offsets (2013 paper, eqs. 2-5): a term marked `shifted` is evaluated at t + d, where d is
// the time-offset parameter block (seconds); its Jacobian with respect to d is the inner
// Jacobian times the next time derivative of the evaluated quantities. Shifted terms depend on
// the knots of every segment that t + d can reach within +-padding around the offset's initial
// value (2013 paper, section IV), so the sparsity pattern stays fixed while d changes; the solver
// bounds d to that interval.
//
// Clock drift (effect "time-drift"): with a drift block r, shifted terms are evaluated at
// t + d + r * drift_dt_s, drift_dt_s being the measurement's camera time since the first camera
// timestamp; the Jacobian with respect to r is drift_dt_s times that with respect to d. The total
// shift must stay inside the padded interval (the evaluation fails outside it, and the drift's
// bounds keep it inside).
//
// Exposure time (the direct camera error, 2017 paper eq. 21): with an exposure block t_e, shifted
// term j is evaluated at t + d + f_j t_e, f_j its `exposure_fraction` (the poses over an exposure
// centred on the stamp: f in [-1/2, 1/2]); the Jacobian with respect to t_e is sum_j f_j times
// term j's part of that with respect to d. The padded interval covers t_e in [0, exposure_max_s].
//
// Residual compression: a factor with many residual rows R (all corners of a frame) but few inner
// columns C (the evaluated states and static blocks) is reported to Ceres as C+1 rows. With the
// thin QR decomposition [J_states J_static] = Q R_c of the inner Jacobian, the rows are
// Q^T r (Jacobian R_c times the knot weights) and one row |(I - Q Q^T) r| with a zero Jacobian.
// This is exact for Levenberg-Marquardt: the cost 1/2|r|^2, the gradient J^T r, the Gauss-Newton
// matrix J^T J and the model |r + J dx|^2 are unchanged, because J dx lies in range(Q). For a
// per-block robust loss the same holds (it sees only |r|^2 and J^T r). It divides the Jacobian
// memory and the cost of forming J^T J by about R/C. EvaluateRaw() gives the uncompressed
// residuals for diagnostics.
//
// Parameter blocks of the resulting cost function, in order:
//   [knots of term 0's spline] [knots of the next term's spline, if another] ... [static blocks]
//   [time offset, if any term is shifted] [time drift, if given] [exposure time, if given]
// Terms of one spline (the poses over an exposure) share its knots: one run of blocks from the
// first knot any of them can reach to the last (Ceres takes a parameter block once per residual).
// Inner cost function parameter blocks, in order:
//   [state of term 0] [state of term 1] ... [static blocks]
// where the state of a term is its spline's derivatives `derivatives[0], derivatives[1], ...`,
// each `dim` values, concatenated — or, where `components[q]` is given, only those components of
// derivative q (e.g. a gyroscope needs phi and phi_dot of the [phi; p] pose spline, not p and p_dot),
// which keeps the inner cost's jets small.
#include <ceres/cost_function.h>

#include <memory>
#include <string>
#include <vector>

#include "core/spline/uniform_bspline.h"

namespace vical {

struct SplineTerm {
  UniformBSpline* spline = nullptr;
  int64_t t_ns = 0;              // measurement time on the spline's (IMU) clock, before offset
  std::vector<int> derivatives;  // e.g. {0, 1}: value and first derivative
  bool shifted = false;          // evaluated at t + time offset
  std::vector<std::vector<int>> components;  // optional, per derivative: the components used
  double exposure_fraction = 0;  // shifted terms with an exposure block: at t + d + this * t_e
};

struct SplineFactorSpec {
  std::vector<SplineTerm> terms;
  std::vector<std::pair<double*, int>> static_blocks;  // (pointer, size) passed to the inner cost
  double* time_offset = nullptr;  // required if any term is shifted
  double offset_center_s = 0;     // initial value of the offset: centre of the padded interval
  double offset_padding_s = 0;    // half-width of the padded interval
  double* time_drift = nullptr;   // optional drift r [s/s] (only with a time offset)
  double drift_dt_s = 0;          // coefficient of r: camera time since the first camera stamp
  double* exposure_time = nullptr;  // optional exposure t_e [s] (only with a time offset)
  double exposure_max_s = 0;        // the largest t_e the padded interval must allow
  std::unique_ptr<ceres::CostFunction> inner;
  bool compress = true;  // compress when the inner cost has more rows than columns + 1
};

class SplineFactor final : public ceres::CostFunction {
 public:
  // Returns null if a term's (padded) time range is not inside its spline; callers drop such
  // measurements and report them.
  static std::unique_ptr<SplineFactor> Create(SplineFactorSpec spec);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // The parameter block pointers in the order of this cost function's parameter blocks (moved out
  // by AddSplineFactor into the graph's factor, which keeps them).
  const std::vector<double*>& blocks() const { return blocks_; }
  std::vector<double*> TakeBlocks() { return std::move(blocks_); }

  // The inner (uncompressed) residuals, num_raw_residuals() values.
  bool EvaluateRaw(double const* const* parameters, double* residuals) const;
  int num_raw_residuals() const { return inner_->num_residuals(); }
  const ceres::CostFunction& inner() const { return *inner_; }
  bool compressed() const { return compressed_; }

 private:
  struct Entry {
    int derivative, component;  // one state value: this component of this derivative
    bool operator==(const Entry& o) const { return derivative == o.derivative && component == o.component; }
  };
  // What a term reads from its spline, the same for every measurement of a kind: one shared copy
  // per distinct layout (Layout::Intern), so that a factor holds only its times and knot range
  // (a long recording has hundreds of thousands of IMU factors).
  struct Layout {
    bool shifted = false;
    std::vector<Entry> entries;  // the state: these components of these derivatives
    int max_derivative = 0;
    static const Layout* Intern(Layout layout);
  };
  struct Term {
    UniformBSpline* spline = nullptr;
    const Layout* layout = nullptr;
    double t_rel_s = 0;  // time relative to the spline's t0
    double exposure_fraction = 0;
    int first_segment = 0, num_knots = 0, first_block = 0;
    int state_size = 0;
  };
  SplineFactor() = default;
  // Evaluates the term states (and, for shifted terms, their rates) at the current parameters.
  bool EvaluateStates(double const* const* parameters, std::vector<std::vector<double>>* states,
                      std::vector<std::vector<double>>* rates, std::vector<std::vector<double>>* weights,
                      std::vector<int>* local_segment) const;
  // The inner cost's parameter pointers (states, then static blocks), written into `out`.
  void InnerParameters(double const* const* parameters, const std::vector<std::vector<double>>& states,
                       std::vector<const double*>* out) const;
  std::vector<Term> terms_;
  std::vector<std::pair<double*, int>> static_blocks_;
  int first_static_block_ = 0, offset_block_ = -1, drift_block_ = -1, exposure_block_ = -1;
  double drift_dt_s_ = 0;
  std::unique_ptr<ceres::CostFunction> inner_;
  std::vector<double*> blocks_;
  bool compressed_ = false;
  int inner_cols_ = 0;  // sum of inner parameter block sizes
};

class EstimatorGraph;

// Creates the SplineFactor of `spec` and adds it to the graph as a factor of `kind` with
// `num_measurements` measurements of `measurement_dim` components whitened by `sigma`.
// Returns false (adding nothing) if a term lies outside its spline.
bool AddSplineFactor(SplineFactorSpec spec, const std::string& kind, int num_measurements,
                     int measurement_dim, double sigma, EstimatorGraph* graph);

}  // namespace vical
