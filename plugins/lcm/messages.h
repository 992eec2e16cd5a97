#pragma once
// The vical_lcm messages as vical's measurements: one conversion each, shared by the live ingest,
// the lcm-log source and the publisher. Include only where LCM is linked.
#include "core/data/dataset.h"
#include "plugins/data_sources/image_stream.h"
#include "vical_lcm/corners_t.hpp"
#include "vical_lcm/image_t.hpp"
#include "vical_lcm/imu_t.hpp"

namespace vical {

inline ImuSample ToImuSample(const vical_lcm::imu_t& m) {
  ImuSample s;
  s.t_ns = m.t_ns;
  s.gyro = {m.angular_velocity[0], m.angular_velocity[1], m.angular_velocity[2]};
  s.accel = {m.specific_force[0], m.specific_force[1], m.specific_force[2]};
  return s;
}

inline CameraFrame ToCameraFrame(const vical_lcm::corners_t& m) {
  CameraFrame f;
  f.t_ns = m.t_ns;
  for (int k = 0; k < m.count; ++k) f.corners.push_back({m.point_id[k], Eigen::Vector2d(m.u[k], m.v[k])});
  return f;
}

// Moves the pixels (or the compressed file's bytes) out of `m`.
inline EncodedImage ToEncodedImage(vical_lcm::image_t&& m, std::string label) {
  EncodedImage e;
  e.t_ns = m.t_ns;
  e.label = std::move(label);
  if (m.encoding != "png" && m.encoding != "jpeg") {
    e.raw_encoding = m.encoding;
    e.width = m.width;
    e.height = m.height;
    e.step = static_cast<size_t>(std::max(0, m.row_stride));
  }
  e.bytes = std::move(m.data);
  return e;
}

}  // namespace vical
