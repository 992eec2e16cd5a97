#pragma once
// The vical_lcm messages as vical's measurements: one conversion each, shared by the live ingest,
// the lcm-log source and the publisher. Include only where LCM is linked.
#include <cmath>
#include <limits>
#include <string>

#include "core/data/dataset.h"
#include "core/sensors/target.h"
#include "plugins/data_sources/image_stream.h"
#include "vical_lcm/corners_t.hpp"
#include "vical_lcm/image_t.hpp"
#include "vical_lcm/imu_t.hpp"
#include "vical_lcm/sensor_t.hpp"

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

// The decoders lcm-gen generates trust the lengths inside a message: a negative or oversized array
// or string length makes them throw std::length_error, allocate what the message does not hold, or
// read past it. These check every length against the bytes present first and return false for a
// message that does not decode as the type (found by fuzz/harnesses/lcm_harnesses.cc).
namespace lcm_detail {
inline int32_t Int32At(const uint8_t* p) {
  return static_cast<int32_t>((uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]));
}
template <typename Message>
bool GeneratedDecode(const void* data, size_t size, Message* m) {
  if (size > static_cast<size_t>(std::numeric_limits<int>::max())) return false;
  try {
    return m->decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace lcm_detail

// A sample with a value that is not finite is malformed: one NaN would reach every factor of its
// spline segment.
inline bool DecodeImuMessage(const void* data, size_t size, vical_lcm::imu_t* m) {
  if (!lcm_detail::GeneratedDecode(data, size, m)) return false;  // fixed size: no length to check
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(m->angular_velocity[i]) || !std::isfinite(m->specific_force[i])) return false;
  return true;
}

inline bool DecodeCornersMessage(const void* data, size_t size, vical_lcm::corners_t* m) {
  const auto* p = static_cast<const uint8_t*>(data);
  constexpr size_t kCountAt = 8 + 8 + 8;  // fingerprint, t_ns, seq
  if (size < kCountAt + 4) return false;
  const int32_t count = lcm_detail::Int32At(p + kCountAt);
  if (count < 0 || static_cast<size_t>(count) * (4 + 8 + 8) != size - kCountAt - 4) return false;
  return lcm_detail::GeneratedDecode(data, size, m);
}

// A sensor plugin's sample: `fields` values, every one finite.
inline bool DecodeSensorSampleMessage(const void* data, size_t size, size_t fields, vical_lcm::sensor_t* m) {
  const auto* p = static_cast<const uint8_t*>(data);
  constexpr size_t kCountAt = 8 + 8 + 8;  // fingerprint, t_ns, seq
  if (size < kCountAt + 4) return false;
  const int32_t count = lcm_detail::Int32At(p + kCountAt);
  if (count < 0 || static_cast<size_t>(count) != fields || static_cast<size_t>(count) * 8 != size - kCountAt - 4) return false;
  if (!lcm_detail::GeneratedDecode(data, size, m)) return false;
  for (double v : m->values)
    if (!std::isfinite(v)) return false;
  return true;
}

inline SensorSample ToSensorSample(const vical_lcm::sensor_t& m) { return {m.t_ns, m.values}; }

inline bool DecodeImageMessage(const void* data, size_t size, vical_lcm::image_t* m) {
  const auto* p = static_cast<const uint8_t*>(data);
  constexpr size_t kEncodingAt = 8 + 8 + 8 + 4 + 4;  // fingerprint, t_ns, seq, width, height
  if (size < kEncodingAt + 4 + 1 + 8) return false;  // the shortest: a 1-byte encoding, stride, size
  const int32_t encoding_len = lcm_detail::Int32At(p + kEncodingAt);  // with its terminating NUL
  if (encoding_len < 1 || static_cast<size_t>(encoding_len) > size - kEncodingAt - 4 - 8) return false;
  const size_t stride_at = kEncodingAt + 4 + static_cast<size_t>(encoding_len);
  const int32_t data_size = lcm_detail::Int32At(p + stride_at + 4);
  if (data_size < 0 || static_cast<size_t>(data_size) != size - stride_at - 8) return false;
  return lcm_detail::GeneratedDecode(data, size, m);
}

// A message received on a sensor's channel, decoded as live ingest and the lcm-log source decode
// it: on the IMU's channel an imu_t; on a camera's channel a corners_t, else an image_t (tried in
// that order, as both may be published there). kMalformed: none of them decodes, or a corners_t
// holds a corner that is not a point of `target` at a finite position (the ASL reader refuses such
// a row with its line).
struct SensorMessage {
  enum class Kind { kMalformed, kImu, kCorners, kImage, kSensorSample };  // kSensorSample: a sensor_t (not decoded here)
  Kind kind = Kind::kMalformed;
  int64_t t_ns = 0, seq = 0;
  ImuSample imu;         // kImu
  CameraFrame corners;   // kCorners
  EncodedImage image;    // kImage, labelled with `label`
};

inline SensorMessage DecodeSensorMessage(const void* data, size_t size, bool imu_channel, const Target& target,
                                         const std::string& label) {
  SensorMessage out;
  if (imu_channel) {
    vical_lcm::imu_t m{};
    if (!DecodeImuMessage(data, size, &m)) return out;
    out.kind = SensorMessage::Kind::kImu;
    out.t_ns = m.t_ns, out.seq = m.seq, out.imu = ToImuSample(m);
    return out;
  }
  vical_lcm::corners_t corners{};
  if (DecodeCornersMessage(data, size, &corners)) {
    out.corners = ToCameraFrame(corners);
    for (const CornerObservation& c : out.corners.corners)
      if (!target.HasPoint(c.point_id) || !c.uv.allFinite()) return SensorMessage{};
    out.kind = SensorMessage::Kind::kCorners;
    out.t_ns = corners.t_ns, out.seq = corners.seq;
    return out;
  }
  vical_lcm::image_t image{};
  if (DecodeImageMessage(data, size, &image)) {
    out.kind = SensorMessage::Kind::kImage;
    out.t_ns = image.t_ns, out.seq = image.seq, out.image = ToEncodedImage(std::move(image), label);
  }
  return out;
}

}  // namespace vical
