#pragma once
// Reading an LCM log (the event log format lcm-logger and `vical ingest` write: per event the sync
// word 0xEDA1DA01, event number, receive time [us], channel length, data length, channel, data;
// integers big-endian). Used instead of liblcm's reader, which allocates whatever lengths the file
// claims: a damaged log of a few kilobytes made it request 16 EiB (found by
// fuzz/harnesses/lcm_harnesses.cc). Like liblcm's reader it skips bytes that are not an event until
// the next sync word; unlike it, a sync word followed by impossible lengths is skipped the same way
// (liblcm takes it for an event and loses the events after it; tests/integration/lcm_test.cc).
// An event cut short by a killed writer ends the log. Memory is bounded by the largest message read.
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace vical {

struct LcmLogEvent {
  int64_t event_number = 0;
  int64_t timestamp_us = 0;  // receive time
  std::string channel;
  size_t size = 0;            // bytes of the message
  std::vector<uint8_t> data;  // the message, when not larger than the reader's max_data_bytes
  bool data_read = false;
};

class LcmLogReader {
 public:
  // Throws vical::Error naming the file when it cannot be opened.
  LcmLogReader(const std::string& path, size_t max_data_bytes);
  // The next event, or nullptr at the end. An event larger than max_data_bytes comes with its size
  // and channel but without its data (data_read false).
  const LcmLogEvent* Next();
  // Bytes skipped so far because they were not an event (damage; 0 for an intact log).
  uint64_t skipped_bytes() const { return skipped_; }

 private:
  std::ifstream in_;
  uint64_t file_size_ = 0, pos_ = 0, skipped_ = 0;
  size_t max_data_bytes_;
  LcmLogEvent event_;
};

}  // namespace vical
