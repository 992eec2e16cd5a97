#pragma once
// Progress reporting through callbacks, so that run logic stays independent of how progress is
// shown (terminal progress bar, plain log lines, Qt signals).
#include <functional>
#include <string>

namespace vical {

struct ProgressEvent {
  std::string stage;     // e.g. "load", "initialise", "optimise"
  double fraction = 0;   // 0..1 within the stage
  std::string message;   // optional detail ("iteration 4, cost 1.2e5")
};

using ProgressCallback = std::function<void(const ProgressEvent&)>;

// A warning a user should read (weak excitation, dropped frames, ...).
using WarningCallback = std::function<void(const std::string&)>;

// A cooperative stop: true once the user asked the run to stop (the workbench's Stop button, Ctrl-C
// in the terminal). Read from the run's own threads at its checkpoints (between stages, in every
// solver iteration, between images of the detection pass, at each discovery step), which then
// throw vical::Stopped: the run unwinds and writes nothing. Must be safe to call from any thread.
using StopCheck = std::function<bool()>;

// One solver iteration as it happens, for a live view of the cost.
struct IterationEvent {
  std::string solver;  // "levenberg-marquardt", "fixed-information"
  int iteration = 0;
  double cost = 0;     // 1/2 |r|^2 of the whitened problem after the iteration
};
using IterationCallback = std::function<void(const IterationEvent&)>;

// Throws vical::Stopped naming `where` if `stop` says so.
void ThrowIfStopped(const StopCheck& stop, const std::string& where);

// The stop check of the run on this thread, for the long computations deep below a run's entry
// points that take no callbacks (the covariance's accumulation and factorisation, the noise
// traces, the constancy tests): a run's entry point (FitCalibration, Discover, LoadDataset) sets it
// for its scope; nested scopes without a check keep the outer one.
class ScopedStopCheck {
 public:
  explicit ScopedStopCheck(const StopCheck& stop);
  ~ScopedStopCheck();
  ScopedStopCheck(const ScopedStopCheck&) = delete;
  ScopedStopCheck& operator=(const ScopedStopCheck&) = delete;

 private:
  StopCheck previous_;
};
// This thread's current check (empty outside a run); safe to call from the run's worker threads.
StopCheck CurrentStopCheck();
// ThrowIfStopped with this thread's current check.
void ThrowIfStopRequested(const std::string& where);

}  // namespace vical
