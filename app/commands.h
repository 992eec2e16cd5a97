#pragma once
#include <map>
#include <string>
#include <vector>

namespace vical {

// Parsed "--key value" and "--flag" options; positional arguments in `positional`.
struct Args {
  std::map<std::string, std::string> options;
  std::vector<std::string> positional;
  bool Has(const std::string& k) const { return options.count(k) > 0; }
  std::string Get(const std::string& k, const std::string& fallback = "") const;
  // The option's value as a number (the fallback where it is absent); throws vical::Error naming
  // the option and the text where the whole value is not one.
  double GetDouble(const std::string& k, double fallback) const;
  int GetInt(const std::string& k, int fallback) const;
};
// `text` as a number; throws vical::Error naming `what` where the whole text is not one.
double ParseDouble(const std::string& text, const std::string& what);
int ParseInt(const std::string& text, const std::string& what);
// `flags` are options without a value. Unknown options are errors listing the valid ones.
Args ParseArgs(const std::vector<std::string>& args, const std::vector<std::string>& with_value,
               const std::vector<std::string>& flags, const std::string& command);

// Exit codes: 0 success, 1 an error (bad input, named), 2 bad usage, 3 a calibration that ran but
// failed its checks (results.json says "valid": false and why), 130 stopped on request (main, on
// vical::Stopped: nothing written).
constexpr int kExitCalibrationFailed = 3;

// A stop request for the running command (Ctrl-C: main's SIGINT handler; a test's thread): the
// command's run stops at its next checkpoint with vical::Stopped and writes no results.
// Async-signal-safe.
void RequestStop();
bool StopRequested();
void ClearStopRequest();

int CmdCalibrate(const std::vector<std::string>& args);
int CmdSimulate(const std::vector<std::string>& args);
int CmdStudy(const std::vector<std::string>& args);
int CmdCompare(const std::vector<std::string>& args);
int CmdDiscover(const std::vector<std::string>& args);
int CmdPlugins(const std::vector<std::string>& args);
int CmdDetect(const std::vector<std::string>& args);
int CmdConvert(const std::vector<std::string>& args);
// LCM commands (app/lcm_commands.cc, built with VICAL_LCM).
int CmdIngest(const std::vector<std::string>& args);
int CmdPublish(const std::vector<std::string>& args);
int CmdLogInfo(const std::vector<std::string>& args);

struct Profile;
class PluginRegistry;
// The profile (--profile, then --data, --source) and the registry with built-ins and the plugin
// path (--plugin-path); shared by the commands.
Profile SetUpRun(const Args& a, PluginRegistry* registry);
int CmdProfile(const std::vector<std::string>& args);

}  // namespace vical
