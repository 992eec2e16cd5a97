#pragma once
// A small CSV reader for the ASL/EuRoC text files: comment lines start with '#', fields are
// separated by commas. Every error names the file and the 1-based line.
#include <functional>
#include <string>
#include <vector>

namespace vical {

struct CsvRow {
  int line = 0;  // 1-based line number in the file
  std::vector<std::string> fields;
};

// Calls `on_row` for every data row. Throws vical::Error if the file cannot be opened.
void ReadCsv(const std::string& path, const std::function<void(const CsvRow&)>& on_row);

// Parses a field as a finite number / integer; throws "path:line: field N ('name') ...".
double CsvDouble(const std::string& path, const CsvRow& row, int index, const char* name);
long long CsvInt64(const std::string& path, const CsvRow& row, int index, const char* name);
// Throws unless the row has at least `n` fields.
void CsvRequireFields(const std::string& path, const CsvRow& row, int n, const char* layout);

}  // namespace vical
