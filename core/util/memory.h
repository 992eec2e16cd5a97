#pragma once
// Process memory figures from /proc/self/status (Linux), in MiB; 0 where unavailable.
namespace vical {
double PeakResidentMiB();  // VmHWM: the high-water mark of the resident set
}  // namespace vical
