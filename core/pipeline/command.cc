#include "core/pipeline/command.h"

#include <climits>
#include <sstream>

#include "core/util/error.h"

namespace vical {

std::string Args::Get(const std::string& k, const std::string& fallback) const {
  const auto it = options.find(k);
  return it == options.end() ? fallback : it->second;
}

namespace {
// `text` as read whole by `read` (stod or stol, which report the characters they used), else an
// error naming `what` and the text.
template <typename T, typename Read>
T ReadWhole(const std::string& text, const std::string& what, const char* expected, Read read) {
  size_t used = 0;
  T v{};
  try {
    v = read(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) VICAL_THROW(what << ": expected " << expected << ", got '" << text << "'");
  return v;
}
}  // namespace

double ParseDouble(const std::string& text, const std::string& what) {
  return ReadWhole<double>(text, what, "a number", [](const std::string& t, size_t* used) { return std::stod(t, used); });
}

int ParseInt(const std::string& text, const std::string& what) {
  const long v =
      ReadWhole<long>(text, what, "a whole number", [](const std::string& t, size_t* used) { return std::stol(t, used); });
  if (v < INT_MIN || v > INT_MAX) VICAL_THROW(what << ": expected a whole number, got '" << text << "'");
  return static_cast<int>(v);
}

double Args::GetDouble(const std::string& k, double fallback) const {
  return Has(k) ? ParseDouble(Get(k), k) : fallback;
}
int Args::GetInt(const std::string& k, int fallback) const { return Has(k) ? ParseInt(Get(k), k) : fallback; }

std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string e;
  while (std::getline(ss, e, ','))
    if (!e.empty()) out.push_back(e);
  return out;
}

}  // namespace vical
