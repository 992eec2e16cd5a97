#include "core/cli/args.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <map>
#include <memory>
#include <sstream>

#include "core/util/error.h"

namespace vical {

const std::vector<CommandOption>& CommonOptions() {
  static const std::vector<CommandOption> common = {
      {"--plugin-path", "DIRS", "':'-separated folders whose lib*.so plugins are loaded (also VICAL_PLUGIN_PATH)"},
      {"--help", "", "this help"}};
  return common;
}

std::vector<CommandOption> OptionsOf(const Command& command, const PluginRegistry& registry) {
  std::vector<CommandOption> all = command.options;
  if (command.detection_outputs)
    for (const auto& [name, output] : registry.DetectionOutputs())
      all.insert(all.end(), output.options.begin(), output.options.end());
  all.insert(all.end(), CommonOptions().begin(), CommonOptions().end());
  return all;
}

namespace {

bool IsOption(const CommandOption& o) { return o.name.rfind("--", 0) == 0; }

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string ClosestMatch(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = SIZE_MAX;
  for (const auto& c : candidates) {
    // A prefix ("--overl" for "--overlays") counts as one edit.
    const size_t d = c.size() > word.size() && c.compare(0, word.size(), word) == 0 && word.size() >= 4
                         ? 1
                         : EditDistance(word, c);
    if (d < best_d) best = c, best_d = d;
  }
  // A typo: at most two edits, and fewer than a third of the word.
  return best_d <= 2 && best_d * 3 <= word.size() + 2 ? best : "";
}

Args ParseCommandLine(const std::string& command, const std::vector<CommandOption>& options,
                      const std::vector<std::string>& argv) {
  std::vector<std::string> names;
  for (const auto& o : options)
    if (IsOption(o)) names.push_back(o.name);
  // Unknown options before CLI11 sees them: the message names the valid ones and the likely one.
  for (const std::string& a : argv) {
    if (a.rfind("--", 0) != 0 || a == "--") continue;
    const std::string name = a.substr(0, a.find('='));
    if (std::find(names.begin(), names.end(), name) != names.end()) continue;
    std::string valid;
    for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n;
    const std::string close = ClosestMatch(name, names);
    VICAL_THROW("unknown option '" << name << "' for '" << command << "' (valid: " << valid << ")"
                                   << (close.empty() ? "" : "; did you mean " + close + "?"));
  }
  CLI::App app("", "vical " + command);
  app.set_help_flag();  // --help is answered before parsing
  app.allow_extras(false);
  std::map<std::string, std::string> values;
  std::vector<std::pair<const CommandOption*, CLI::Option*>> added;
  for (const auto& o : options) {
    if (o.name == "--help") continue;
    CLI::Option* opt = nullptr;
    if (IsOption(o) && o.value.empty()) {
      opt = app.add_flag(o.name, o.help);
    } else {
      opt = app.add_option(o.name, values[o.name], o.help);
      opt->type_name(o.value.empty() ? o.name : o.value);
      opt->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    }
    if (o.required) opt->required();
    added.emplace_back(&o, opt);
  }
  std::vector<const char*> c_argv = {"vical"};
  for (const auto& a : argv) c_argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(c_argv.size()), c_argv.data());
  } catch (const CLI::ParseError& e) {
    VICAL_THROW(command << ": " << e.what() << " (vical " << command << " --help: its options)");
  }
  Args out;
  for (const auto& [o, opt] : added) {
    if (opt->count() == 0) continue;
    if (!IsOption(*o)) out.positional.push_back(values[o->name]);
    else out.options[o->name] = o->value.empty() ? "1" : values[o->name];
  }
  return out;
}

std::string UsageLine(const std::vector<CommandOption>& options) {
  std::string line;
  for (const auto& o : options) {
    if (o.name == "--help" || o.name == "--plugin-path") continue;
    const std::string text = IsOption(o) ? o.name + (o.value.empty() ? "" : " " + o.value) : o.name;
    line += (line.empty() ? "" : " ") + (o.required ? text : "[" + text + "]");
  }
  return line;
}

std::string CommandHelp(const Command& command, const std::vector<CommandOption>& options) {
  std::ostringstream os;
  os << "usage: vical " << command.name << " " << UsageLine(options) << "\n\n" << command.description << "\n\n";
  size_t width = 0;
  auto label = [](const CommandOption& o) {
    return (o.name == "--help" ? "-h, " : "") + o.name + (o.value.empty() ? "" : " " + o.value);
  };
  for (const auto& o : options) width = std::max(width, label(o).size());
  const bool positionals = std::any_of(options.begin(), options.end(), [](const auto& o) { return !IsOption(o); });
  if (positionals) {
    os << "arguments:\n";
    for (const auto& o : options)
      if (!IsOption(o))
        os << "  " << label(o) << std::string(width + 2 - label(o).size(), ' ') << o.help << "\n";
    os << "\n";
  }
  os << "options:\n";
  for (const auto& o : options)
    if (IsOption(o))
      os << "  " << label(o) << std::string(width + 2 - label(o).size(), ' ') << o.help
         << (o.required ? " (required)" : "") << "\n";
  if (!command.example.empty()) os << "\nexample:\n  " << command.example << "\n";
  return os.str();
}

}  // namespace vical
