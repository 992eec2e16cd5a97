#pragma once
// Writes a Dataset as the ASL dataset folder of ../shared/formats.md (Kalibr YAML files,
// mav0/imu0/data.csv, mav0/camN/data.csv and corners.csv).
#include <string>

#include "core/data/dataset.h"
#include "core/io/kalibr_yaml.h"

namespace vical {

void WriteAslDataset(const Dataset& dataset, const std::vector<KalibrCamera>& cameras,
                     const KalibrImu& imu, const KalibrTarget& target, const std::string& dir);
void WriteKalibrTarget(const std::string& path, const KalibrTarget& target);
void WriteKalibrImuConfig(const std::string& path, const KalibrImu& imu);

}  // namespace vical
