#pragma once
// Shows ProgressEvents on a terminal as a progress bar per stage, or as plain lines when stderr is
// not a terminal (logs, CI).
#include <string>

#include "core/util/progress.h"

namespace vical {

class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet = false);
  void operator()(const ProgressEvent& e);
  void Warn(const std::string& w);

 private:
  bool tty_, quiet_;
  std::string current_stage_;
  int last_percent_ = -1;
};

}  // namespace vical
