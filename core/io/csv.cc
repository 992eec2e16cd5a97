#include "core/io/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "core/util/error.h"

namespace vical {

void ReadCsv(const std::string& path, const std::function<void(const CsvRow&)>& on_row) {
  std::ifstream in(path);
  if (!in) VICAL_THROW(path << ": cannot open file");
  std::string line;
  CsvRow row;
  while (std::getline(in, line)) {
    ++row.line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    row.fields.clear();
    size_t start = 0;
    while (true) {
      const size_t comma = line.find(',', start);
      std::string f = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      const size_t a = f.find_first_not_of(" \t"), b = f.find_last_not_of(" \t");
      row.fields.push_back(a == std::string::npos ? "" : f.substr(a, b - a + 1));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    on_row(row);
  }
}

void CsvRequireFields(const std::string& path, const CsvRow& row, int n, const char* layout) {
  if (static_cast<int>(row.fields.size()) < n)
    VICAL_THROW(path << ":" << row.line << ": expected " << n << " fields (" << layout << "), got "
                     << row.fields.size() << " (truncated row?)");
}

double CsvDouble(const std::string& path, const CsvRow& row, int index, const char* name) {
  const std::string& s = row.fields.at(index);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
    VICAL_THROW(path << ":" << row.line << ": field " << index + 1 << " ('" << name
                     << "') is not a number: '" << s << "'");
  if (!std::isfinite(v))
    VICAL_THROW(path << ":" << row.line << ": field " << index + 1 << " ('" << name
                     << "') is not finite: '" << s << "'");
  return v;
}

long long CsvInt64(const std::string& path, const CsvRow& row, int index, const char* name) {
  const std::string& s = row.fields.at(index);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
    VICAL_THROW(path << ":" << row.line << ": field " << index + 1 << " ('" << name
                     << "') is not an integer: '" << s << "'");
  return v;
}

}  // namespace vical
