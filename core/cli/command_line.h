#pragma once
// What every command of the `vical` executable shares, wherever it is registered (app/'s built-in
// commands, a plugin's): the profile a command line describes, the stop request of Ctrl-C, the
// callbacks that show a run on the terminal, and the exit codes.
#include <string>

#include "core/cli/args.h"
#include "core/cli/progress_printer.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"

namespace vical {

// Exit codes: 0 success, 1 an error (bad input, named), 2 bad usage, 3 a calibration that ran but
// failed its checks (results.json says "valid": false and why), 4 a batch whose datasets ran but
// some failed (app/batch_command.h), 130 stopped on request (main, on vical::Stopped: nothing
// written).
constexpr int kExitCalibrationFailed = 3;
constexpr int kExitStopped = 130;  // as a shell reports a command ended by SIGINT

// A stop request for the running command (Ctrl-C: main's SIGINT handler; a test's thread): the
// command's run stops at its next checkpoint with vical::Stopped and writes no results.
// Async-signal-safe.
void RequestStop();
bool StopRequested();
void ClearStopRequest();

// The profile of a command line: --profile, then --data and --source (without --source, the
// source follows from what --data is: a .bag, an .lcmlog, an ASL or a Kalibr folder), and --cameras
// (a rig: data.cameras). The plugins
// of the profile's plugins.path are loaded into `registry`.
Profile ProfileForRun(const Args& a, PluginRegistry* registry);

// A run shown by `printer`, stopped by RequestStop().
RunCallbacks PrinterCallbacks(ProgressPrinter* printer);

// Detections cached in <--out>/detections (or the profile's data.detection_cache); --redetect.
LoadOptions LoadOptionsFor(const Args& a);

}  // namespace vical
