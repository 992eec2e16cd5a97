#pragma once
// What model discovery (core/pipeline/discovery.h) may do: its significance level, its stopping
// rules and its candidates; the profile's `discovery:` section (core/pipeline/profile.h).
#include <string>
#include <vector>

namespace vical {

struct DiscoveryOptions {
  double alpha = 0.01;              // family-wise false-acceptance rate per step (Holm)
  double min_relative_gain = 1e-4;  // predicted cost decrease / current cost below which an effect
                                    // is significant but not worth modelling
  int max_steps = 8;
  // Relative cost change at which the refit after accepting an effect stops (the profile's solver
  // tolerance applies to the final model). The score tests of the next step need the refit's
  // gradient near zero: a single Gauss-Newton step is not enough where the effect is large (it
  // left 16 % of the gain of a 1 cm lever arm), 1e-6 of the cost is.
  double refit_function_tolerance = 1e-6;
  std::vector<std::string> candidates;  // restrict the tested effects to these (empty: all)
  // A cause whose parameters differ between parts of the recording (significantly, and by more
  // than this relative to its own size; effect_checks.h) is refused.
  double max_relative_inconsistency = 0.5;
  // Significant candidates refitted per step until one passes the checks; if none does, discovery
  // stops with `unexplained` findings.
  int max_tries_per_step = 3;
  double ambiguous_overlap = 0.9;  // signatures this alike are reported as hard to tell apart
  void Check() const;
};

}  // namespace vical
