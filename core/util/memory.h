#pragma once
// Process memory figures from /proc/self/status (Linux), in MiB; 0 where unavailable.
namespace vical {
double PeakResidentMiB();     // VmHWM: the high-water mark of the resident set
double CurrentResidentMiB();  // VmRSS
// Resets the high-water mark to the current resident set (Linux /proc/self/clear_refs); false
// where that is not possible. Lets one process measure the peak of several runs in turn.
bool ResetPeakResident();
}  // namespace vical
