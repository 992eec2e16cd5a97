#include "core/pipeline/json_reader.h"

#include <fstream>
#include <sstream>

namespace vical {

nlohmann::json ParseJsonFile(const std::string& path, const std::string& what) {
  using json = nlohmann::json;
  std::ifstream in(path, std::ios::binary);
  if (!in) VICAL_THROW(path << ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  // The parser reports each value's depth to the callback.
  const auto limit_depth = [&](int depth, json::parse_event_t, json&) {
    if (depth > 64) VICAL_THROW(path << ": nested deeper than 64 levels; not a " << what);
    return true;
  };
  try {
    return json::parse(text.str(), limit_depth);
  } catch (const json::parse_error& e) {
    VICAL_THROW(path << ": not valid JSON (byte " << e.byte << "): " << e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    VICAL_THROW(path << ": not valid JSON: " << e.what());
  }
}

}  // namespace vical
