#pragma once
// Parsing of vical's command lines with CLI11, from the options each command declares
// (core/pipeline/command.h): unknown options are named with the valid ones and the likely one
// meant, values and required options are checked, numbers are read whole later by Args::GetDouble
// and GetInt with errors that name the option. Also the usage line and `vical CMD --help`.
#include <string>
#include <vector>

#include "core/pipeline/command.h"
#include "core/pipeline/registry.h"

namespace vical {

// What every command takes besides its own options: --plugin-path DIRS (read before dispatch, so
// that a plugin's command is found) and -h/--help (answered before parsing).
const std::vector<CommandOption>& CommonOptions();

// Every option `command` takes in `registry`: its own, the registered detection outputs' where it
// takes them, then the common ones.
std::vector<CommandOption> OptionsOf(const Command& command, const PluginRegistry& registry);

// Parses `argv` (the arguments after the command's name) against `options`. Throws vical::Error
// naming the command for an unknown option (with the valid ones, and the closest as "did you
// mean"), a missing value, a missing required option or argument, or an unexpected argument.
Args ParseCommandLine(const std::string& command, const std::vector<CommandOption>& options,
                      const std::vector<std::string>& argv);

// "--data DIR --out DIR [--profile FILE] [--quiet]": required ones bare, the others in brackets.
std::string UsageLine(const std::vector<CommandOption>& options);
// `vical CMD --help`: usage, what it does, every option with its help, the example.
std::string CommandHelp(const Command& command, const std::vector<CommandOption>& options);

// The candidate `word` most likely meant (a prefix of it, or within a small edit distance), or ""
// where none is close.
std::string ClosestMatch(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace vical
