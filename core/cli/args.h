#pragma once
// Command-line options of vical's commands, wherever a command is registered (app/, a plugin):
// "--key value" and "--flag" options, checked against the command's own lists, and numbers read
// whole with errors that name the option.
#include <map>
#include <string>
#include <vector>

namespace vical {

// Parsed "--key value" and "--flag" options; positional arguments in `positional`.
struct Args {
  std::map<std::string, std::string> options;  // flags map to "1"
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

// "a,b,,c" -> {a, b, c}.
std::vector<std::string> SplitList(const std::string& list);

}  // namespace vical
