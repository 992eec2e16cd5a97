#pragma once
// Process memory figures from /proc/self/status (Linux), in MiB; 0 where unavailable.
namespace vical {
double PeakResidentMiB();     // VmHWM: the high-water mark of the resident set
double CurrentResidentMiB();  // VmRSS
// Resets the high-water mark to the current resident set (Linux /proc/self/clear_refs); false
// where that is not possible. Lets one process measure the peak of several runs in turn.
bool ResetPeakResident();
// Process-wide allocation policy for the executables (main() calls it; libraries never do): blocks
// of 1 MiB and more are mapped from and returned to the system on free (glibc's mallopt; its
// default raises that threshold to the largest block freed, up to 32 MiB, after which the
// information matrices and factors of one fit are carved from the heap and their pages stay
// resident through the next: EuRoC's peak 312 -> 276 MiB). False where unsupported.
bool ReturnLargeBlocksToTheSystem();
}  // namespace vical
