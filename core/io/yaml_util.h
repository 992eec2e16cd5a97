#pragma once
// Helpers for reading YAML files with errors that name the file, line and key.
#include <yaml-cpp/yaml.h>

#include <string>
#include <utility>
#include <vector>

namespace vical {

// A YAML node with the file it came from, for messages "file:line: ...".
struct YamlDoc {
  std::string path;
  YAML::Node root;
};

// Loads a YAML file; throws vical::Error naming the file (and line for syntax errors).
YamlDoc LoadYamlFile(const std::string& path);

// "path:line" of a node (1-based line), or just the path if the node has no mark.
std::string Where(const YamlDoc& doc, const YAML::Node& node);

// Reads a required key of a map node; throws naming the file, the line of the map, the key,
// and the keys that are present.
YAML::Node Require(const YamlDoc& doc, const YAML::Node& map, const std::string& key,
                   const std::string& context);

double ReadDouble(const YamlDoc& doc, const YAML::Node& node, const std::string& what);
int ReadInt(const YamlDoc& doc, const YAML::Node& node, const std::string& what);
std::string ReadString(const YamlDoc& doc, const YAML::Node& node, const std::string& what);
bool ReadBool(const YamlDoc& doc, const YAML::Node& node, const std::string& what);
std::vector<double> ReadDoubles(const YamlDoc& doc, const YAML::Node& node, const std::string& what,
                                int expected_size = -1);

// An image size [width, height] in whole pixels from 1 to 65536 (the bound keeps width * height
// and the image buffers far from overflow); throws naming file, line and `what`.
std::pair<int, int> ReadResolution(const YamlDoc& doc, const YAML::Node& node, const std::string& what);
// A map key as a name; throws naming the file and line when the key is not a plain scalar (YAML
// allows lists and maps as keys: "? [a, b]: 1").
std::string KeyOf(const YamlDoc& doc, const YAML::Node& key);
// Throws if `map` has a key not in `known`, naming the key, file, line and the valid keys.
void RejectUnknownKeys(const YamlDoc& doc, const YAML::Node& map,
                       const std::vector<std::string>& known, const std::string& context);

}  // namespace vical
