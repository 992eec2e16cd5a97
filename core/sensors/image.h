#pragma once
// An image in memory as detectors receive it: grey or colour, 8 or 16 bits per channel, rows
// `stride` bytes apart. Not owned: the decoder or the message it came from keeps the pixels.
#include <cstddef>
#include <cstdint>

namespace vical {

struct ImageView {
  int width = 0, height = 0;
  int channels = 1;           // 1 grey, 3 colour (B, G, R), 4 colour with alpha
  int bytes_per_channel = 1;  // 1 or 2 (16-bit values in native byte order)
  size_t stride = 0;          // bytes from one row to the next
  const uint8_t* data = nullptr;
};

}  // namespace vical
