#include "core/cli/progress_printer.h"

#include <unistd.h>

#include <cstdio>

namespace vical {

ProgressPrinter::ProgressPrinter(bool quiet) : tty_(isatty(fileno(stderr))), quiet_(quiet) {}

void ProgressPrinter::operator()(const ProgressEvent& e) {
  if (quiet_) return;
  const int percent = static_cast<int>(e.fraction * 100.0 + 0.5);
  if (tty_) {
    const int width = 30, filled = percent * width / 100;
    std::string bar(filled, '#');
    bar += std::string(width - filled, '.');
    std::fprintf(stderr, "\r%-11s [%s] %3d%% %-40s", e.stage.c_str(), bar.c_str(), percent,
                 e.message.substr(0, 40).c_str());
    if (e.fraction >= 1.0) std::fprintf(stderr, "\n");
    std::fflush(stderr);
    return;
  }
  // Plain lines: stage start, stage end, and messages at most every 10 %.
  if (e.stage != current_stage_) {
    current_stage_ = e.stage;
    last_percent_ = -1;
  }
  if (percent == last_percent_ || (percent < 100 && percent > 0 && percent / 10 == last_percent_ / 10)) return;
  last_percent_ = percent;
  std::fprintf(stderr, "[%s] %3d%% %s\n", e.stage.c_str(), percent, e.message.c_str());
}

void ProgressPrinter::Warn(const std::string& w) {
  if (tty_) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "warning: %s\n", w.c_str());
}

}  // namespace vical
