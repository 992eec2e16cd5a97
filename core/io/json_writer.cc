#include "core/util/atomic_file.h"
#include "core/io/json_writer.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/util/error.h"

namespace vical {

void JsonWriter::Separate() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ += ",";
    first_.back() = false;
    out_ += "\n" + std::string(2 * depth(), ' ');
  }
}

JsonWriter& JsonWriter::BeginObject() {
  Separate();
  out_ += "{";
  first_.push_back(true);
  return *this;
}
void JsonWriter::Close(char bracket) {
  VICAL_CHECK(!first_.empty());
  const bool empty = first_.back();
  first_.pop_back();
  if (!empty) out_ += "\n" + std::string(2 * depth(), ' ');
  out_ += bracket;
}
JsonWriter& JsonWriter::EndObject() {
  Close('}');
  return *this;
}
JsonWriter& JsonWriter::BeginArray() {
  Separate();
  out_ += "[";
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::EndArray() {
  Close(']');
  return *this;
}

JsonWriter& JsonWriter::Key(const std::string& key) {
  Separate();
  WriteString(key);
  out_ += ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::Value(double v) {
  Separate();
  if (!std::isfinite(v)) {
    out_ += "null";
    return *this;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  out_ += buf;
  return *this;
}
JsonWriter& JsonWriter::Value(const std::vector<double>& v, int significant_digits) {
  Separate();
  out_ += "[";
  char buf[40];
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out_ += ",";
    if (!std::isfinite(v[i])) {
      out_ += "null";
      continue;
    }
    std::snprintf(buf, sizeof buf, "%.*g", significant_digits, v[i]);
    out_ += buf;
  }
  out_ += "]";
  return *this;
}
JsonWriter& JsonWriter::Value(long long v) {
  Separate();
  out_ += std::to_string(v);
  return *this;
}
JsonWriter& JsonWriter::Value(bool v) {
  Separate();
  out_ += v ? "true" : "false";
  return *this;
}
JsonWriter& JsonWriter::Null() {
  Separate();
  out_ += "null";
  return *this;
}
JsonWriter& JsonWriter::Value(const std::string& s) {
  Separate();
  WriteString(s);
  return *this;
}

void JsonWriter::WriteString(const std::string& s) {
  out_ += '"';
  for (char c : s) {
    switch (c) {
      case '"': out_ += "\\\""; break;
      case '\\': out_ += "\\\\"; break;
      case '\n': out_ += "\\n"; break;
      case '\t': out_ += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out_ += buf;
        } else {
          out_ += c;
        }
    }
  }
  out_ += '"';
}

JsonWriter& JsonWriter::Value(const Eigen::MatrixXd& m) {
  if (m.cols() == 1) {
    BeginArray();
    for (int i = 0; i < m.rows(); ++i) Value(m(i, 0));
    return EndArray();
  }
  BeginArray();
  for (int r = 0; r < m.rows(); ++r) {
    BeginArray();
    for (int c = 0; c < m.cols(); ++c) Value(m(r, c));
    EndArray();
  }
  return EndArray();
}

JsonWriter& JsonWriter::Value(const std::vector<double>& v) {
  BeginArray();
  for (double x : v) Value(x);
  return EndArray();
}

JsonWriter& JsonWriter::Value(const std::vector<std::string>& v) {
  BeginArray();
  for (const auto& x : v) Value(x);
  return EndArray();
}

void JsonWriter::WriteFile(const std::string& path) const { WriteFileAtomically(path, out_ + "\n"); }

}  // namespace vical
