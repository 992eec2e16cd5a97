#pragma once
// The `vical` executable's command table: its built-in commands (calibrate, simulate, study,
// compare, discover, detect, plugins, profile, completion) and the run of one command line. Plugins add
// commands of their own (PluginRegistry::AddCommand); usage, dispatch and `vical plugins` all read
// the one registry, so they cannot disagree.
#include <string>
#include <vector>

#include "core/cli/command_line.h"  // exit codes, RequestStop
#include "core/pipeline/registry.h"

namespace vical {

void RegisterAppCommands(PluginRegistry* registry);

struct StudyResult;
// study.json, study.txt, plots.json and report.html of a study into `dir` (`vical study --out`, and
// `vical merge` of a sharded study).
void WriteStudyOutputs(const StudyResult& result, const std::string& dir);

// The registry of a vical run: every plugin of this build, the built-in commands, and the plugins
// on VICAL_PLUGIN_PATH and in `plugin_path`.
void SetUpRegistry(PluginRegistry* registry, const std::vector<std::string>& plugin_path);

// `vical --help`: every command of `registry` with its options and a line saying what it does.
std::string Usage(const PluginRegistry& registry);
// `vical --version`: version, git commit, plugin API version and the optional parts built.
std::string VersionText();

// Runs one command line (the arguments after the program's name) on a registry set up for it
// (with the plugins of any --plugin-path in it). `--help`: the usage on stdout, 0; `CMD --help`:
// the command's options and example, 0; `--version`; `__complete CWORD WORDS...` (for the bash
// completion script): the words that may follow; no command or an unknown one: the usage on
// stderr (with the closest command), 2. Errors and stops propagate as exceptions (vical::Error,
// vical::Stopped) for the caller to report.
int RunCommandLine(const std::vector<std::string>& argv);

}  // namespace vical
