#pragma once
// Data source plugin interface: turns a recording (folder, bag, log) into a Dataset.
#include <functional>
#include <string>

#include "core/data/dataset.h"
#include "core/util/progress.h"

namespace vical {

struct DataSourceRequest {
  std::string path;  // folder or file
  WarningCallback warn;
};

class DataSource {
 public:
  virtual ~DataSource() = default;
  virtual std::string name() const = 0;
  virtual Dataset Load(const DataSourceRequest& request) const = 0;
};

}  // namespace vical
