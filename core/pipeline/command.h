#pragma once
// A command of the `vical` executable as the plugin registry holds it: its options (each with its
// help), an example, and what it runs on the parsed arguments. The built-in commands (app/) and
// plugins' commands (convert, ingest, ...) are declared alike, so `vical --help`, `vical CMD
// --help`, completion, dispatch and `vical plugins` all read one table. Parsing itself
// (core/cli/args.h) is above this layer.
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace vical {

class PluginRegistry;

// An option ("--out") or, for a name without the leading "--", a positional argument ("FILE").
struct CommandOption {
  std::string name;
  std::string value;  // its value's placeholder ("DIR", "N"); empty: a flag without a value
  std::string help;   // one line
  bool required = false;
};

// A command line after parsing: "--key" -> value ("1" for a flag), positional arguments in order.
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
// "a,b,,c" -> {a, b, c}.
std::vector<std::string> SplitList(const std::string& list);

struct Command {
  std::string name;
  std::string description;              // one line
  std::vector<CommandOption> options;   // besides --help and --plugin-path, which every command has
  std::string example;                  // a complete command line ("vical calibrate --data ...")
  bool detection_outputs = false;       // also takes the registered detection outputs' options (detect)
  // Runs it on the parsed arguments with the run's registry (built-ins, the plugins of
  // VICAL_PLUGIN_PATH and --plugin-path). Returns the exit code (core/cli/command_line.h); throws
  // vical::Error on bad input and vical::Stopped when stopped.
  std::function<int(const Args& args, PluginRegistry& registry)> run;
};

}  // namespace vical
