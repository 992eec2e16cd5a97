#include "core/cli/command_line.h"

#include <algorithm>
#include <atomic>
#include <filesystem>

#include "core/pipeline/plugin_abi.h"
#include "core/util/error.h"

namespace vical {

namespace {
std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "RequestStop must be async-signal-safe");
}  // namespace

void RequestStop() { g_stop_requested.store(true); }
bool StopRequested() { return g_stop_requested.load(); }
void ClearStopRequest() { g_stop_requested.store(false); }

Profile ProfileForRun(const Args& a, PluginRegistry* registry) {
  Profile profile;
  if (a.Has("--profile")) profile = LoadProfile(a.Get("--profile"));
  if (a.Has("--data")) profile.data.path = a.Get("--data");
  if (a.Has("--source")) {
    profile.data.source = a.Get("--source");
  } else if (a.Has("--data")) {
    // Data given on the command line: the source follows from what it is.
    const std::filesystem::path d(profile.data.path);
    if (d.extension() == ".bag") profile.data.source = "rosbag";
    else if (d.extension() == ".lcmlog") profile.data.source = "lcm-log";
    else if (std::filesystem::exists(d / "mav0")) profile.data.source = "asl";
    else if (std::filesystem::exists(d / "imu0.csv")) profile.data.source = "kalibr-folder";
  }
  if (a.Has("--cameras")) {
    // A rig: "cam0,cam1" or "all".
    profile.data.cameras.clear();
    std::string list = a.Get("--cameras");
    for (size_t from = 0; from <= list.size();) {
      const size_t comma = std::min(list.find(',', from), list.size());
      profile.data.cameras.push_back(list.substr(from, comma - from));
      from = comma + 1;
    }
    try {
      profile.data.Check();
    } catch (const Error& e) {
      VICAL_THROW("--cameras: " << e.what());
    }
    if (profile.data.cameras.front() != "all") profile.data.camera = profile.data.cameras.front();
  }
  for (const auto& dir : profile.plugin_path) LoadPluginPath(dir, registry);
  return profile;
}

RunCallbacks PrinterCallbacks(ProgressPrinter* printer) {
  RunCallbacks cb;
  cb.stop = [] { return StopRequested(); };
  cb.progress = [printer](const ProgressEvent& e) { (*printer)(e); };
  cb.warn = [printer](const std::string& w) { printer->Warn(w); };
  return cb;
}

LoadOptions LoadOptionsFor(const Args& a) {
  LoadOptions o;
  o.output_dir = a.Get("--out", "");
  o.redetect = a.Has("--redetect");
  return o;
}

}  // namespace vical
