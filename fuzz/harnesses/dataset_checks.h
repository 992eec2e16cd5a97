#pragma once
// What a data source's Dataset must satisfy whatever the recording: IMU samples strictly increasing
// in time and finite, frames of each camera strictly increasing in time, their corners points of
// the target at finite positions.
#include <set>
#include <string>

#include "core/data/data_source.h"
#include "core/data/dataset.h"
#include "fuzz/harness.h"
#include "fuzz/harnesses/registry.h"

namespace vical::fuzz {

inline void CheckSourceInvariants(const Dataset& d) {
  const auto& imu = d.imu.samples;
  for (size_t k = 0; k < imu.size(); ++k) {
    if (k > 0 && imu[k].t_ns <= imu[k - 1].t_ns) Defect("a source's IMU samples are not strictly increasing in time");
    if (!imu[k].gyro.allFinite() || !imu[k].accel.allFinite()) Defect("a source's IMU sample is not finite");
  }
  for (const CameraStream& cam : d.cameras)
    for (size_t k = 0; k < cam.frames.size(); ++k) {
      if (k > 0 && cam.frames[k].t_ns <= cam.frames[k - 1].t_ns)
        Defect("a source's frames of " + cam.name + " are not strictly increasing in time");
      for (const CornerObservation& c : cam.frames[k].corners)
        if (!d.target->HasPoint(c.point_id) || !c.uv.allFinite())
          Defect("a source's corner is not a point of the target or not finite");
    }
}

// One recording through a data source: `data` as the file `file_name` in a folder with valid
// Kalibr files beside it, loaded by the registry's source `source`; refused cleanly or loaded with
// the invariants above.
inline void LoadThroughSource(const std::string& source_name, const std::string& file_name, const uint8_t* data,
                              size_t size) {
  const std::string folder = "source-" + source_name;
  static std::set<std::string> written;
  if (written.insert(folder).second) WriteKalibrFiles(folder);
  DataSourceRequest request;
  request.path = WriteScratch(folder + "/" + file_name, data, size);
  request.warn = [](const std::string&) {};
  const auto source = FuzzRegistry().CreateDataSource(source_name);
  Dataset d;
  if (!ExpectCleanError([&] { d = source->Load(request); }, {request.path})) return;
  CheckSourceInvariants(d);
}

}  // namespace vical::fuzz
