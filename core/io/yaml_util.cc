#include "core/io/yaml_util.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/util/error.h"

namespace vical {
namespace {

std::string KeysOf(const YAML::Node& map) {
  std::ostringstream os;
  bool first = true;
  if (map.IsMap()) {
    for (const auto& kv : map) {
      os << (first ? "" : ", ") << (kv.first.IsScalar() ? kv.first.Scalar() : std::string("(not a name)"));
      first = false;
    }
  }
  return first ? "none" : os.str();
}

std::string Join(const std::vector<std::string>& v) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  return os.str();
}

}  // namespace

YamlDoc LoadYamlFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) VICAL_THROW(path << ": cannot open file");
  try {
    return {path, YAML::Load(in)};
  } catch (const YAML::ParserException& e) {
    VICAL_THROW(path << ":" << e.mark.line + 1 << ": YAML syntax error: " << e.msg);
  }
}

std::string Where(const YamlDoc& doc, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.is_null()) return doc.path;
  return doc.path + ":" + std::to_string(m.line + 1);
}

YAML::Node Require(const YamlDoc& doc, const YAML::Node& map, const std::string& key,
                   const std::string& context) {
  if (!map.IsMap())
    VICAL_THROW(Where(doc, map) << ": " << context << " must be a map with key '" << key << "'");
  YAML::Node n = map[key];
  if (!n.IsDefined() || n.IsNull())
    VICAL_THROW(Where(doc, map) << ": " << context << " is missing key '" << key
                                << "' (present keys: " << KeysOf(map) << ")");
  return n;
}

double ReadDouble(const YamlDoc& doc, const YAML::Node& node, const std::string& what) {
  try {
    return node.as<double>();
  } catch (const YAML::Exception&) {
    VICAL_THROW(Where(doc, node) << ": '" << what << "' must be a number");
  }
}

int ReadInt(const YamlDoc& doc, const YAML::Node& node, const std::string& what) {
  try {
    return node.as<int>();
  } catch (const YAML::Exception&) {
    VICAL_THROW(Where(doc, node) << ": '" << what << "' must be an integer");
  }
}

namespace {

// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points above U+10FFFF).
bool IsUtf8(const std::string& s) {
  size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int n = 0;
    unsigned cp = 0;
    if (c < 0x80) n = 0, cp = c;
    else if (c >= 0xc2 && c <= 0xdf) n = 1, cp = c & 0x1f;
    else if (c >= 0xe0 && c <= 0xef) n = 2, cp = c & 0x0f;
    else if (c >= 0xf0 && c <= 0xf4) n = 3, cp = c & 0x07;
    else return false;
    if (n > 0 && i + static_cast<size_t>(n) >= s.size()) return false;  // a truncated sequence
    for (int k = 1; k <= n; ++k) {
      const unsigned char d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3f);
    }
    if ((n == 2 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) || (n == 3 && (cp < 0x10000 || cp > 0x10ffff)))
      return false;
    i += n + 1;
  }
  return true;
}

}  // namespace

std::string ReadString(const YamlDoc& doc, const YAML::Node& node, const std::string& what) {
  if (!node.IsScalar()) VICAL_THROW(Where(doc, node) << ": '" << what << "' must be a string");
  std::string text = node.as<std::string>();
  // YAML is UTF-8 text; other bytes could not be written back (vical profile check, the outputs).
  if (!IsUtf8(text)) VICAL_THROW(Where(doc, node) << ": '" << what << "' is not valid UTF-8 text");
  return text;
}

bool ReadBool(const YamlDoc& doc, const YAML::Node& node, const std::string& what) {
  try {
    return node.as<bool>();
  } catch (const YAML::Exception&) {
    VICAL_THROW(Where(doc, node) << ": '" << what << "' must be true or false");
  }
}

std::vector<double> ReadDoubles(const YamlDoc& doc, const YAML::Node& node, const std::string& what,
                                int expected_size) {
  if (!node.IsSequence()) VICAL_THROW(Where(doc, node) << ": '" << what << "' must be a list");
  std::vector<double> v;
  for (const auto& x : node) v.push_back(ReadDouble(doc, x, what));
  if (expected_size >= 0 && static_cast<int>(v.size()) != expected_size)
    VICAL_THROW(Where(doc, node) << ": '" << what << "' needs " << expected_size << " values, got "
                                 << v.size());
  return v;
}

std::pair<int, int> ReadResolution(const YamlDoc& doc, const YAML::Node& node, const std::string& what) {
  const std::vector<double> res = ReadDoubles(doc, node, what, 2);
  for (const double v : res)
    if (!(v >= 1 && v <= 65536 && v == std::floor(v)))
      VICAL_THROW(Where(doc, node) << ": '" << what << "' must be two whole numbers of pixels from 1 to 65536, got " << v);
  return {static_cast<int>(res[0]), static_cast<int>(res[1])};
}

std::string KeyOf(const YamlDoc& doc, const YAML::Node& key) {
  if (!key.IsScalar()) VICAL_THROW(Where(doc, key) << ": a key must be a plain name, not a list or map");
  return key.Scalar();
}

void RejectUnknownKeys(const YamlDoc& doc, const YAML::Node& map,
                       const std::vector<std::string>& known, const std::string& context) {
  if (!map.IsMap()) VICAL_THROW(Where(doc, map) << ": " << context << " must be a map");
  for (const auto& kv : map) {
    const std::string key = KeyOf(doc, kv.first);
    if (std::find(known.begin(), known.end(), key) == known.end())
      VICAL_THROW(Where(doc, kv.first) << ": unknown key '" << key << "' in " << context
                                       << " (valid keys: " << Join(known) << ")");
  }
}

}  // namespace vical
