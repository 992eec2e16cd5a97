#pragma once
// The calibration controller: the named stages of a run (load, check, initialise, build,
// optimise, covariance, report) with progress callbacks. The headless runner calls it directly;
// a UI runs it in a worker thread.
#include "core/data/dataset.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"
#include "core/pipeline/report.h"
#include "core/util/progress.h"

namespace vical {

struct RunCallbacks {
  ProgressCallback progress;
  WarningCallback warn;
};

// Loads the profile's dataset with its data source plugin.
Dataset LoadDataset(const Profile& profile, const PluginRegistry& registry, const RunCallbacks& cb);

// Creates the profile's IMU model with its estimated effects; throws naming the profile for an
// effect the model does not have.
std::unique_ptr<ImuModel> CreateImuModel(const Profile& profile, const PluginRegistry& registry);

// Calibrates a loaded dataset as the profile says.
CalibrationReport CalibrateDataset(const Dataset& dataset, const Profile& profile,
                                   const PluginRegistry& registry, const RunCallbacks& cb);

}  // namespace vical
