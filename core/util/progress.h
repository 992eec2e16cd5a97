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

}  // namespace vical
