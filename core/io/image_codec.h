#pragma once
// Image files and encoded image bytes: PNG (libpng) and JPEG (libjpeg-turbo) read and written,
// and binary PGM/PPM read, as cv::Mat. vical's own codec layer rather than OpenCV's imgcodecs,
// whose link (GDAL, FFmpeg and GStreamer behind imgcodecs and videoio: 270 shared libraries) cost
// every `vical` command 0.2 s and 60 MB before it did anything.
//
// Pixels as OpenCV keeps them: 8- or 16-bit grey (CV_8UC1, CV_16UC1), colour in B, G, R order
// (CV_8UC3 / CV_16UC3, with alpha CV_8UC4 / CV_16UC4). A palette or a bit depth below 8 is
// expanded to 8 bits. Errors never abort: a decode returns an empty Mat with the reason, a write
// throws vical::Error naming the file.
#include <opencv2/core.hpp>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace vical {

enum class ImageMode {
  kUnchanged,  // as stored
  kGrey8,      // 8-bit grey (colour by the ITU-R 601 luma weights, 16 bits scaled by 1/257)
  kColour8,    // 8-bit B, G, R
};

// The decoded image, or an empty Mat with `problem` set (format not recognised, corrupt or
// truncated data).
cv::Mat DecodeImageBytes(const uint8_t* data, size_t size, ImageMode mode, std::string* problem);
inline cv::Mat DecodeImageBytes(const std::vector<uint8_t>& bytes, ImageMode mode, std::string* problem) {
  return DecodeImageBytes(bytes.data(), bytes.size(), mode, problem);
}
// A file; `problem` also says when it cannot be read.
cv::Mat ReadImageFile(const std::string& path, ImageMode mode, std::string* problem);
// ReadImageFile that throws vical::Error naming the file.
cv::Mat ReadImageFileOrThrow(const std::string& path, ImageMode mode = ImageMode::kUnchanged);

// PNG (lossless; grey, BGR or BGRA, 8 or 16 bits) or JPEG (8-bit grey or BGR, `jpeg_quality`
// 1..100). Throws vical::Error for a Mat these cannot hold.
std::vector<uint8_t> EncodePng(const cv::Mat& image);
std::vector<uint8_t> EncodeJpeg(const cv::Mat& image, int jpeg_quality = 95);
// By the file's extension: .png, or .jpg / .jpeg; written atomically (core/util/atomic_file.h).
void WriteImageFile(const std::string& path, const cv::Mat& image);

// An AVI file of JPEG frames (Motion JPEG, the 'MJPG' codec every player reads), frames of one
// size, 8-bit BGR or grey, streamed to a temporary file; Close() writes the index and the frame
// count and renames it into place (a writer destroyed without Close() leaves no file).
class MjpegAviWriter {
 public:
  MjpegAviWriter(std::string path, double fps, int width, int height, int jpeg_quality = 90);
  ~MjpegAviWriter();
  MjpegAviWriter(const MjpegAviWriter&) = delete;
  MjpegAviWriter& operator=(const MjpegAviWriter&) = delete;
  void Write(const cv::Mat& frame);  // throws if its size differs from the writer's
  void Close();
  int frames() const { return static_cast<int>(sizes_.size()); }

 private:
  std::string path_, tmp_;
  int width_, height_, quality_;
  std::ofstream out_;
  std::vector<uint32_t> offsets_, sizes_;  // per frame: its chunk's offset from 'movi', its JPEG size
  uint32_t movi_bytes_ = 4;               // the 'movi' list's size so far ('movi' itself)
  bool closed_ = false;
};

}  // namespace vical
