#include "core/io/image_codec.h"

// libjpeg's header needs size_t and FILE declared before it.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include <jpeglib.h>
#include <png.h>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical {
namespace {

// ---------------------------------------------------------------------------------------------
// Conversions to the asked mode.

cv::Mat ToMode(cv::Mat m, ImageMode mode) {
  if (mode == ImageMode::kUnchanged || m.empty()) return m;
  if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
  const int c = m.channels();
  if (mode == ImageMode::kGrey8 && c != 1) {
    cv::Mat grey(m.rows, m.cols, CV_8UC1);
    for (int r = 0; r < m.rows; ++r) {
      const uint8_t* s = m.ptr<uint8_t>(r);
      uint8_t* d = grey.ptr<uint8_t>(r);
      for (int x = 0; x < m.cols; ++x, s += c)  // B, G, R: 0.114, 0.587, 0.299 in 14-bit fixed point
        d[x] = static_cast<uint8_t>((s[0] * 1868 + s[1] * 9617 + s[2] * 4899 + (1 << 13)) >> 14);
    }
    return grey;
  }
  if (mode == ImageMode::kColour8 && c != 3) {
    cv::Mat bgr(m.rows, m.cols, CV_8UC3);
    for (int r = 0; r < m.rows; ++r) {
      const uint8_t* s = m.ptr<uint8_t>(r);
      uint8_t* d = bgr.ptr<uint8_t>(r);
      for (int x = 0; x < m.cols; ++x, s += c, d += 3) {
        d[0] = s[0];
        d[1] = s[c == 1 ? 0 : 1];
        d[2] = s[c == 1 ? 0 : 2];
      }
    }
    return bgr;
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// PNG. libpng reports errors through png_error, which returns to the setjmp of the call.

struct PngSource {
  const uint8_t* data;
  size_t size, at;
};

void PngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > src->size - src->at) png_error(png, "truncated data");
  std::memcpy(out, src->data + src->at, n);
  src->at += n;
}

void PngError(png_structp png, png_const_charp message) {
  auto* problem = static_cast<std::string*>(png_get_error_ptr(png));
  *problem = message;
  png_longjmp(png, 1);
}
void PngWarning(png_structp, png_const_charp) {}

// Images larger than this are refused before their pixels are allocated: 134 Mpixel (128 MiB
// per 8-bit channel), far beyond any calibration camera; a header claiming more is damaged or
// hostile (a 344-byte JPEG claimed 65474 x 38672, 7.6 GB in colour).
constexpr uint64_t kMaxPixels = uint64_t{1} << 27;

cv::Mat DecodePng(const uint8_t* data, size_t size, std::string* problem) {
  std::string error;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, PngError, PngWarning);
  if (!png) return *problem = "out of memory", cv::Mat();
  png_infop info = png_create_info_struct(png);
  PngSource src{data, size, 0};
  // Objects changed after setjmp live on the heap: a longjmp leaves locals changed after it
  // indeterminate, not what they point to.
  const auto image = std::make_unique<cv::Mat>();
  const auto rows = std::make_unique<std::vector<png_bytep>>();
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    *problem = "PNG cannot be decoded (" + error + ")";
    return cv::Mat();
  }
  if (!info) png_error(png, "out of memory");
  png_set_read_fn(png, &src, PngRead);
  png_set_user_limits(png, 1 << 16, 1 << 16);
  png_read_info(png, info);
  const int colour = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (colour == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_strip_alpha(png);  // grey stays grey
  if (depth == 16) png_set_swap(png);  // PNG stores big-endian samples
  png_set_bgr(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const int out_depth = png_get_bit_depth(png, info);
  const png_uint_32 width = png_get_image_width(png, info), height = png_get_image_height(png, info);
  if (channels != 1 && channels != 3 && channels != 4) png_error(png, "unsupported channel layout");
  if (static_cast<uint64_t>(width) * height > kMaxPixels) png_error(png, "too many pixels (more than 2^27)");
  image->create(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(out_depth == 16 ? CV_16U : CV_8U, channels));
  rows->resize(height);
  for (png_uint_32 r = 0; r < height; ++r) (*rows)[r] = image->ptr<png_byte>(static_cast<int>(r));
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return *image;
}

void PngWrite(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
void PngFlush(png_structp) {}

// ---------------------------------------------------------------------------------------------
// JPEG. libjpeg's default error handler exits the process: this one returns to the setjmp.

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
// Warnings (corrupt data, premature end of the data: libjpeg then fills the rest with grey) are
// kept: a decode with one is refused.
void JpegOutputMessage(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
}

cv::Mat DecodeJpeg(const uint8_t* data, size_t size, std::string* problem) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegErrorExit;
  err.mgr.output_message = JpegOutputMessage;
  err.message[0] = '\0';
  const auto image = std::make_unique<cv::Mat>();  // on the heap: see DecodePng
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    *problem = std::string("JPEG cannot be decoded (") + err.message + ")";
    return cv::Mat();
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, const_cast<unsigned char*>(data), static_cast<unsigned long>(size));
  jpeg_read_header(&cinfo, TRUE);
  // Before decompressing: a progressive image's coefficients are allocated for the whole image.
  if (static_cast<uint64_t>(cinfo.image_width) * cinfo.image_height > kMaxPixels) {
    std::snprintf(err.message, sizeof err.message, "%u x %u pixels is too large", cinfo.image_width, cinfo.image_height);
    std::longjmp(err.jump, 1);
  }
  const bool grey = cinfo.num_components == 1;
  cinfo.out_color_space = grey ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  if (cinfo.output_width > (1u << 16) || cinfo.output_height > (1u << 16)) {
    std::snprintf(err.message, sizeof err.message, "%u x %u pixels is too large", cinfo.output_width, cinfo.output_height);
    std::longjmp(err.jump, 1);
  }
  image->create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width), grey ? CV_8UC1 : CV_8UC3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = image->ptr<JSAMPLE>(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  const long warnings = err.mgr.num_warnings;
  jpeg_destroy_decompress(&cinfo);
  if (warnings > 0) {
    *problem = std::string("JPEG is corrupt or truncated (") + err.message + ")";
    return cv::Mat();
  }
  return *image;
}

// ---------------------------------------------------------------------------------------------
// Binary PGM (P5) and PPM (P6), 8 or 16 bits (big-endian samples, as the format defines).

cv::Mat DecodePnm(const uint8_t* data, size_t size, std::string* problem) {
  size_t at = 2;
  auto skip_space = [&] {
    while (at < size) {
      if (data[at] == '#')
        while (at < size && data[at] != '\n') ++at;
      else if (std::isspace(data[at]))
        ++at;
      else
        break;
    }
  };
  auto number = [&](long* v) {
    skip_space();
    *v = 0;
    const size_t start = at;
    while (at < size && std::isdigit(data[at]) && at - start < 6) *v = *v * 10 + (data[at++] - '0');
    return at > start;
  };
  long width = 0, height = 0, max_value = 0;
  if (!number(&width) || !number(&height) || !number(&max_value) || at >= size || width <= 0 || height <= 0 ||
      max_value <= 0 || max_value > 65535)
    return *problem = "PGM/PPM header is invalid", cv::Mat();
  ++at;  // the single whitespace before the samples
  const int channels = data[1] == '5' ? 1 : 3, bytes = max_value > 255 ? 2 : 1;
  const size_t need = static_cast<size_t>(width) * height * channels * bytes;
  if (size - at < need) return *problem = "PGM/PPM data is truncated", cv::Mat();
  cv::Mat out(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(bytes == 2 ? CV_16U : CV_8U, channels));
  const uint8_t* p = data + at;
  for (int r = 0; r < out.rows; ++r)
    for (int x = 0; x < out.cols; ++x)
      for (int c = 0; c < channels; ++c, p += bytes) {
        const int to = channels == 3 ? 2 - c : c;  // R, G, B stored; B, G, R kept
        if (bytes == 1) out.ptr<uint8_t>(r)[x * channels + to] = p[0];
        else out.ptr<uint16_t>(r)[x * channels + to] = static_cast<uint16_t>(p[0] << 8 | p[1]);
      }
  return out;
}

void PutU32(std::vector<uint8_t>* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void PutU16(std::vector<uint8_t>* b, uint16_t v) {
  b->push_back(static_cast<uint8_t>(v));
  b->push_back(static_cast<uint8_t>(v >> 8));
}
void PutFourCc(std::vector<uint8_t>* b, const char* f) { b->insert(b->end(), f, f + 4); }

}  // namespace

cv::Mat DecodeImageBytes(const uint8_t* data, size_t size, ImageMode mode, std::string* problem) {
  problem->clear();
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  cv::Mat m;
  if (size >= 8 && std::memcmp(data, kPng, 8) == 0) m = DecodePng(data, size, problem);
  else if (size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF) m = DecodeJpeg(data, size, problem);
  else if (size >= 3 && data[0] == 'P' && (data[1] == '5' || data[1] == '6')) m = DecodePnm(data, size, problem);
  else *problem = "not a PNG, JPEG or binary PGM/PPM image";
  return ToMode(std::move(m), mode);
}

cv::Mat ReadImageFile(const std::string& path, ImageMode mode, std::string* problem) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return *problem = "cannot be read", cv::Mat();
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return DecodeImageBytes(bytes, mode, problem);
}

cv::Mat ReadImageFileOrThrow(const std::string& path, ImageMode mode) {
  std::string problem;
  cv::Mat m = ReadImageFile(path, mode, &problem);
  if (m.empty()) VICAL_THROW(path << ": " << problem);
  return m;
}

std::vector<uint8_t> EncodePng(const cv::Mat& image) {
  const int c = image.channels();
  if (image.empty() || (image.depth() != CV_8U && image.depth() != CV_16U) || (c != 1 && c != 3 && c != 4))
    VICAL_THROW("PNG: only 8- or 16-bit grey, BGR or BGRA images can be encoded");
  std::vector<uint8_t> out;
  std::string error;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, PngError, PngWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    VICAL_THROW("PNG: out of memory");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    VICAL_THROW("PNG cannot be encoded (" << error << ")");
  }
  png_set_write_fn(png, &out, PngWrite, PngFlush);
  png_set_compression_level(png, 1);  // fast: overlays and rendered frames, not archives
  const int type = c == 1 ? PNG_COLOR_TYPE_GRAY : c == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, image.cols, image.rows, image.depth() == CV_16U ? 16 : 8, type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (c > 1) png_set_bgr(png);
  if (image.depth() == CV_16U) png_set_swap(png);
  for (int r = 0; r < image.rows; ++r) png_write_row(png, const_cast<png_bytep>(image.ptr<png_byte>(r)));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

std::vector<uint8_t> EncodeJpeg(const cv::Mat& image, int jpeg_quality) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    VICAL_THROW("JPEG: only 8-bit grey or BGR images can be encoded");
  jpeg_compress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegErrorExit;
  err.mgr.output_message = JpegOutputMessage;
  struct Destination {
    unsigned char* buffer = nullptr;
    unsigned long size = 0;
  };
  const auto dest = std::make_unique<Destination>();  // on the heap: see DecodePng
  if (setjmp(err.jump)) {
    jpeg_destroy_compress(&cinfo);
    std::free(dest->buffer);
    VICAL_THROW("JPEG cannot be encoded (" << err.message << ")");
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &dest->buffer, &dest->size);
  cinfo.image_width = static_cast<JDIMENSION>(image.cols);
  cinfo.image_height = static_cast<JDIMENSION>(image.rows);
  cinfo.input_components = image.channels();
  cinfo.in_color_space = image.channels() == 1 ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, std::clamp(jpeg_quality, 1, 100), TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(image.ptr<JSAMPLE>(static_cast<int>(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  std::vector<uint8_t> out(dest->buffer, dest->buffer + dest->size);
  jpeg_destroy_compress(&cinfo);
  std::free(dest->buffer);
  return out;
}

void WriteImageFile(const std::string& path, const cv::Mat& image) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  std::vector<uint8_t> bytes;
  if (ext == ".png") bytes = EncodePng(image);
  else if (ext == ".jpg" || ext == ".jpeg") bytes = EncodeJpeg(image);
  else VICAL_THROW(path << ": images are written as .png or .jpg");
  WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

// ---------------------------------------------------------------------------------------------
// AVI (RIFF): 'hdrl' with the main header and one video stream ('vids', 'MJPG'), the 'movi'
// list of '00dc' chunks (one JPEG each), then the 'idx1' index. The header is written first with
// zero counts and patched by Close().

namespace {
constexpr uint32_t kRiffSize = 4, kTotalFrames = 48, kStreamLength = 140, kMoviSize = 216, kFirstChunk = 224;
}

MjpegAviWriter::MjpegAviWriter(std::string path, double fps, int width, int height, int jpeg_quality)
    : path_(std::move(path)), tmp_(path_ + ".tmp"), width_(width), height_(height), quality_(jpeg_quality) {
  if (!(fps > 0) || width <= 0 || height <= 0) VICAL_THROW(path_ << ": a video needs a positive rate and size");
  std::vector<uint8_t> h;
  PutFourCc(&h, "RIFF");
  PutU32(&h, 0);  // patched
  PutFourCc(&h, "AVI ");
  PutFourCc(&h, "LIST");
  PutU32(&h, 192);
  PutFourCc(&h, "hdrl");
  PutFourCc(&h, "avih");
  PutU32(&h, 56);
  PutU32(&h, static_cast<uint32_t>(std::lround(1e6 / fps)));  // microseconds per frame
  PutU32(&h, 0);                                             // max bytes per second
  PutU32(&h, 0);                                             // padding granularity
  PutU32(&h, 0x10);                                          // AVIF_HASINDEX
  PutU32(&h, 0);                                             // total frames (patched)
  PutU32(&h, 0);                                             // initial frames
  PutU32(&h, 1);                                             // streams
  PutU32(&h, static_cast<uint32_t>(width) * height * 3);     // suggested buffer size
  PutU32(&h, static_cast<uint32_t>(width));
  PutU32(&h, static_cast<uint32_t>(height));
  for (int i = 0; i < 4; ++i) PutU32(&h, 0);
  PutFourCc(&h, "LIST");
  PutU32(&h, 116);
  PutFourCc(&h, "strl");
  PutFourCc(&h, "strh");
  PutU32(&h, 56);
  PutFourCc(&h, "vids");
  PutFourCc(&h, "MJPG");
  PutU32(&h, 0);     // flags
  PutU16(&h, 0);     // priority
  PutU16(&h, 0);     // language
  PutU32(&h, 0);     // initial frames
  PutU32(&h, 1000);  // scale: rate / scale = frames per second
  PutU32(&h, static_cast<uint32_t>(std::lround(fps * 1000)));
  PutU32(&h, 0);  // start
  PutU32(&h, 0);  // length in frames (patched)
  PutU32(&h, static_cast<uint32_t>(width) * height * 3);
  PutU32(&h, 0xFFFFFFFFu);  // quality: default
  PutU32(&h, 0);            // sample size: varies
  PutU16(&h, 0);
  PutU16(&h, 0);
  PutU16(&h, static_cast<uint16_t>(width));
  PutU16(&h, static_cast<uint16_t>(height));
  PutFourCc(&h, "strf");
  PutU32(&h, 40);  // BITMAPINFOHEADER
  PutU32(&h, 40);
  PutU32(&h, static_cast<uint32_t>(width));
  PutU32(&h, static_cast<uint32_t>(height));
  PutU16(&h, 1);   // planes
  PutU16(&h, 24);  // bits per pixel
  PutFourCc(&h, "MJPG");
  PutU32(&h, static_cast<uint32_t>(width) * height * 3);
  for (int i = 0; i < 4; ++i) PutU32(&h, 0);
  PutFourCc(&h, "LIST");
  PutU32(&h, 0);  // patched
  PutFourCc(&h, "movi");
  VICAL_CHECK(h.size() == kFirstChunk);
  out_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!out_) VICAL_THROW(path_ << ": cannot be written");
  out_.write(reinterpret_cast<const char*>(h.data()), static_cast<std::streamsize>(h.size()));
}

MjpegAviWriter::~MjpegAviWriter() {
  if (closed_) return;
  out_.close();
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void MjpegAviWriter::Write(const cv::Mat& frame) {
  VICAL_CHECK_MSG(!closed_, path_ << ": a frame after Close()");
  if (frame.cols != width_ || frame.rows != height_)
    VICAL_THROW(path_ << ": frame " << sizes_.size() << " is " << frame.cols << " x " << frame.rows << ", the video "
                      << width_ << " x " << height_);
  const std::vector<uint8_t> jpeg = EncodeJpeg(frame.channels() == 3 ? frame : ToMode(frame, ImageMode::kColour8), quality_);
  std::vector<uint8_t> chunk;
  PutFourCc(&chunk, "00dc");
  PutU32(&chunk, static_cast<uint32_t>(jpeg.size()));
  chunk.insert(chunk.end(), jpeg.begin(), jpeg.end());
  if (chunk.size() % 2) chunk.push_back(0);  // RIFF chunks are word-aligned
  offsets_.push_back(movi_bytes_);
  sizes_.push_back(static_cast<uint32_t>(jpeg.size()));
  movi_bytes_ += static_cast<uint32_t>(chunk.size());
  out_.write(reinterpret_cast<const char*>(chunk.data()), static_cast<std::streamsize>(chunk.size()));
  if (!out_) VICAL_THROW(path_ << ": cannot be written (disk full?)");
}

void MjpegAviWriter::Close() {
  if (closed_) return;
  std::vector<uint8_t> idx;
  PutFourCc(&idx, "idx1");
  PutU32(&idx, static_cast<uint32_t>(16 * sizes_.size()));
  for (size_t i = 0; i < sizes_.size(); ++i) {
    PutFourCc(&idx, "00dc");
    PutU32(&idx, 0x10);  // AVIIF_KEYFRAME
    PutU32(&idx, offsets_[i]);
    PutU32(&idx, sizes_[i]);
  }
  out_.write(reinterpret_cast<const char*>(idx.data()), static_cast<std::streamsize>(idx.size()));
  auto patch = [&](uint32_t at, uint32_t value) {
    std::vector<uint8_t> b;
    PutU32(&b, value);
    out_.seekp(at);
    out_.write(reinterpret_cast<const char*>(b.data()), 4);
  };
  const uint32_t frames = static_cast<uint32_t>(sizes_.size());
  patch(kRiffSize, kFirstChunk - 8 - 4 + movi_bytes_ + static_cast<uint32_t>(idx.size()));
  patch(kTotalFrames, frames);
  patch(kStreamLength, frames);
  patch(kMoviSize, movi_bytes_);
  out_.close();
  if (!out_) VICAL_THROW(path_ << ": cannot be written (disk full?)");
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) VICAL_THROW(path_ << ": cannot be written (" << ec.message() << ")");
  closed_ = true;
}

}  // namespace vical
