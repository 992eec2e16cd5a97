#include "plugins/lcm/log_reader.h"

#include "core/util/error.h"

namespace vical {
namespace {

constexpr uint32_t kSync = 0xEDA1DA01;
constexpr size_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;
constexpr uint32_t kMaxChannelBytes = 1024;  // LCM channel names are short (lcm-gen's limit is 63)

uint64_t BigEndian(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

LcmLogReader::LcmLogReader(const std::string& path, size_t max_data_bytes)
    : in_(path, std::ios::binary), max_data_bytes_(max_data_bytes) {
  if (!in_) VICAL_THROW(path << ": cannot be opened as an LCM log");
  in_.seekg(0, std::ios::end);
  file_size_ = static_cast<uint64_t>(in_.tellg());
  in_.seekg(0);
}

const LcmLogEvent* LcmLogReader::Next() {
  unsigned char h[kHeaderBytes];
  while (pos_ + kHeaderBytes <= file_size_) {
    in_.seekg(static_cast<std::streamoff>(pos_));
    if (!in_.read(reinterpret_cast<char*>(h), kHeaderBytes)) return nullptr;
    const uint32_t sync = static_cast<uint32_t>(BigEndian(h, 4));
    const uint32_t channel_len = static_cast<uint32_t>(BigEndian(h + 20, 4));
    const int32_t data_len = static_cast<int32_t>(BigEndian(h + 24, 4));
    const uint64_t body_at = pos_ + kHeaderBytes;
    if (sync != kSync || channel_len == 0 || channel_len > kMaxChannelBytes || data_len < 0) {
      ++pos_, ++skipped_;  // not an event here: look for the next sync word
      continue;
    }
    const uint64_t end = body_at + channel_len + static_cast<uint64_t>(data_len);
    if (end > file_size_) return nullptr;  // the last event, cut short
    event_.event_number = static_cast<int64_t>(BigEndian(h + 4, 8));
    event_.timestamp_us = static_cast<int64_t>(BigEndian(h + 12, 8));
    event_.channel.resize(channel_len);
    if (!in_.read(event_.channel.data(), channel_len)) return nullptr;
    event_.size = static_cast<size_t>(data_len);
    event_.data_read = event_.size <= max_data_bytes_;
    event_.data.clear();
    if (event_.data_read) {
      event_.data.resize(event_.size);
      if (!in_.read(reinterpret_cast<char*>(event_.data.data()), static_cast<std::streamsize>(event_.size)))
        return nullptr;
    }
    pos_ = end;
    return &event_;
  }
  return nullptr;
}

}  // namespace vical
