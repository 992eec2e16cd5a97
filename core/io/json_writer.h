#pragma once
// A minimal streaming JSON writer (results.json, comparison.json, discovery.json, truth.json).
// Numbers are written with 17 significant digits; non-finite numbers become null.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace vical {

class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(const std::string& key);
  JsonWriter& Value(double v);
  JsonWriter& Value(int v) { return Value(static_cast<long long>(v)); }
  JsonWriter& Value(long long v);
  JsonWriter& Value(bool v);
  JsonWriter& Null();
  JsonWriter& Value(const std::string& v);
  JsonWriter& Value(const char* v) { return Value(std::string(v)); }
  JsonWriter& Value(const Eigen::MatrixXd& m);  // column vectors as flat arrays, else nested rows
  JsonWriter& Value(const std::vector<double>& v);
  JsonWriter& Value(const std::vector<double>& v, int significant_digits);  // on one line, shorter
  JsonWriter& Value(const std::vector<std::string>& v);
  const std::string& str() const { return out_; }
  void WriteFile(const std::string& path) const;

 private:
  void Separate();
  void Close(char bracket);
  void WriteString(const std::string& s);
  std::string out_;
  std::vector<bool> first_;  // per open container: nothing written yet
  bool after_key_ = false;
  int depth() const { return static_cast<int>(first_.size()); }
};

}  // namespace vical
