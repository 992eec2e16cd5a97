#include "core/util/progress.h"

#include "core/util/error.h"

namespace vical {

void ThrowIfStopped(const StopCheck& stop, const std::string& where) {
  if (stop && stop()) throw Stopped(where);
}

namespace {
thread_local StopCheck current_stop_check;
}  // namespace

ScopedStopCheck::ScopedStopCheck(const StopCheck& stop) : previous_(current_stop_check) {
  if (stop) current_stop_check = stop;
}
ScopedStopCheck::~ScopedStopCheck() { current_stop_check = std::move(previous_); }
StopCheck CurrentStopCheck() { return current_stop_check; }
void ThrowIfStopRequested(const std::string& where) { ThrowIfStopped(current_stop_check, where); }

}  // namespace vical
