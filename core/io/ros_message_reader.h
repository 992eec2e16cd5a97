#pragma once
// Reads the fields of one serialised ROS1 message, in order, as a sensor plugin decodes its bag
// topic (SensorModel::DecodeRosMessage). No ROS headers: the ROS1 wire format is little-endian
// fixed-size numbers, strings as a uint32 length and their bytes, variable arrays as a uint32
// count and their items, fixed arrays as their items only (wiki.ros.org/msg, "Serialization").
// Every read checks the bytes left and throws vical::Error naming the message (`what`) and the
// byte offset where it ran short.
#include <cstdint>
#include <cstring>
#include <string>

#include "core/util/error.h"

namespace vical {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "RosMessageReader copies little-endian wire bytes as they are");

class RosMessageReader {
 public:
  RosMessageReader(const uint8_t* data, size_t size, std::string what) : data_(data), size_(size), what_(std::move(what)) {}

  double Float64() { return Read<double>("a float64"); }
  float Float32() { return Read<float>("a float32"); }
  int64_t Int64() { return Read<int64_t>("an int64"); }
  int32_t Int32() { return Read<int32_t>("an int32"); }
  uint32_t Uint32() { return Read<uint32_t>("a uint32"); }
  uint8_t Uint8() { return Read<uint8_t>("a uint8"); }
  std::string String() {
    const uint32_t n = Uint32();
    Need(n, "a string's bytes");
    std::string s(reinterpret_cast<const char*>(data_ + at_), n);
    at_ += n;
    return s;
  }
  void Skip(size_t bytes) {
    Need(bytes, "skipped bytes");
    at_ += bytes;
  }
  // std_msgs/Header (uint32 seq, time stamp, string frame_id), which every stamped message starts
  // with: returns the stamp [ns].
  int64_t HeaderStampNs() {
    Uint32();  // seq
    const uint32_t sec = Uint32(), nsec = Uint32();
    String();  // frame_id
    return static_cast<int64_t>(sec) * 1000000000 + nsec;
  }
  size_t offset() const { return at_; }
  size_t remaining() const { return size_ - at_; }
  const std::string& what() const { return what_; }

 private:
  void Need(size_t n, const char* item) const {
    if (n > size_ - at_)
      VICAL_THROW(what_ << ": the message ends at byte " << size_ << ", " << item << " at byte " << at_ << " needs " << n
                        << " (not the message type declared?)");
  }
  template <typename T>
  T Read(const char* item) {
    Need(sizeof(T), item);
    T v;
    std::memcpy(&v, data_ + at_, sizeof(T));  // the wire is little-endian, as the machines vical runs on
    at_ += sizeof(T);
    return v;
  }

  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
  std::string what_;
};

}  // namespace vical
