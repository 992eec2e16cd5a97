// vical's image codec (libpng, libjpeg-turbo, PGM/PPM, Motion-JPEG AVI) against an independent
// second path: OpenCV's imgcodecs decodes what vical encodes and encodes what vical decodes, and
// OpenCV's videoio reads the AVI files vical writes.
#include "core/io/image_codec.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

cv::Mat Random(int rows, int cols, int type, unsigned seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, m.depth() == CV_16U ? 65536 : 256);
  return m;
}

double MaxDifference(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), b.type());
  if (a.size() != b.size() || a.type() != b.type()) return 1e9;
  return cv::norm(a, b, cv::NORM_INF);
}

TEST(ImageCodec, PngRoundTripsEveryLayoutAndOpenCvReadsItTheSame) {
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_8UC4, CV_16UC3}) {
    const cv::Mat image = Random(37, 53, type, 1 + type);
    const std::vector<uint8_t> png = EncodePng(image);
    std::string problem;
    const cv::Mat mine = DecodeImageBytes(png, ImageMode::kUnchanged, &problem);
    EXPECT_TRUE(problem.empty()) << problem;
    EXPECT_EQ(MaxDifference(mine, image), 0) << "type " << type;
    EXPECT_EQ(MaxDifference(cv::imdecode(png, cv::IMREAD_UNCHANGED), image), 0) << "type " << type;
    // And what OpenCV writes, vical reads.
    std::vector<uint8_t> theirs;
    ASSERT_TRUE(cv::imencode(".png", image, theirs));
    EXPECT_EQ(MaxDifference(DecodeImageBytes(theirs, ImageMode::kUnchanged, &problem), image), 0) << "type " << type;
  }
}

TEST(ImageCodec, OneBitPngIsExpandedAsOpenCvExpandsIt) {
  cv::Mat bits = Random(20, 30, CV_8UC1, 5) > 127;  // 0 or 255
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", bits, png, {cv::IMWRITE_PNG_BILEVEL, 1}));
  std::string problem;
  EXPECT_EQ(MaxDifference(DecodeImageBytes(png, ImageMode::kUnchanged, &problem), cv::imdecode(png, cv::IMREAD_UNCHANGED)), 0);
}

TEST(ImageCodec, JpegDecodesAsOpenCvDecodesAndEncodesFaithfully) {
  // A smooth image (JPEG's case), grey and colour.
  cv::Mat grey(96, 128, CV_8UC1);
  for (int r = 0; r < grey.rows; ++r)
    for (int c = 0; c < grey.cols; ++c) grey.at<uint8_t>(r, c) = static_cast<uint8_t>(128 + 100 * std::sin(0.1 * c) * std::cos(0.07 * r));
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{grey, 255 - grey, grey / 2}, colour);
  for (const cv::Mat& image : {grey, colour}) {
    std::vector<uint8_t> theirs;
    ASSERT_TRUE(cv::imencode(".jpg", image, theirs));
    std::string problem;
    // The same libjpeg-turbo decodes underneath: identical pixels (1 of slack for another IDCT).
    EXPECT_LE(MaxDifference(DecodeImageBytes(theirs, ImageMode::kUnchanged, &problem), cv::imdecode(theirs, cv::IMREAD_UNCHANGED)), 1);
    const std::vector<uint8_t> mine = EncodeJpeg(image, 95);
    const cv::Mat back = cv::imdecode(mine, cv::IMREAD_UNCHANGED);
    // Quality 95 on a smooth image: the error of JPEG's quantisation, a few grey levels at most.
    EXPECT_GT(cv::PSNR(back, image), 40.0);
  }
}

TEST(ImageCodec, PgmAndPpmAreReadAsOpenCvReadsThem) {
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3}) {
    const cv::Mat image = Random(11, 17, type, 9 + type);
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(cv::imencode(image.channels() == 1 ? ".pgm" : ".ppm", image, bytes));
    std::string problem;
    EXPECT_EQ(MaxDifference(DecodeImageBytes(bytes, ImageMode::kUnchanged, &problem), image), 0) << problem;
  }
}

TEST(ImageCodec, ModesConvertAsOpenCvDoes) {
  const cv::Mat bgr = Random(25, 31, CV_8UC3, 3);
  std::string problem;
  const cv::Mat grey = DecodeImageBytes(EncodePng(bgr), ImageMode::kGrey8, &problem);
  cv::Mat want;
  cv::cvtColor(bgr, want, cv::COLOR_BGR2GRAY);
  EXPECT_LE(MaxDifference(grey, want), 1);  // the same weights, rounding apart
  const cv::Mat g16 = Random(8, 9, CV_16UC1, 4);
  cv::Mat g8;
  g16.convertTo(g8, CV_8U, 1.0 / 257.0);
  EXPECT_EQ(MaxDifference(DecodeImageBytes(EncodePng(g16), ImageMode::kGrey8, &problem), g8), 0);
  cv::Mat g8_bgr;
  cv::cvtColor(g8, g8_bgr, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(MaxDifference(DecodeImageBytes(EncodePng(g16), ImageMode::kColour8, &problem), g8_bgr), 0);
}

TEST(ImageCodec, BadBytesGiveAReasonAndNoImage) {
  const cv::Mat image = Random(40, 40, CV_8UC1, 7);
  std::vector<uint8_t> png = EncodePng(image), jpeg = EncodeJpeg(image);
  std::string problem;
  for (size_t keep : {size_t{8}, size_t{40}, png.size() / 2}) {
    EXPECT_TRUE(DecodeImageBytes(png.data(), keep, ImageMode::kUnchanged, &problem).empty());
    EXPECT_NE(problem.find("PNG"), std::string::npos) << problem;
  }
  std::vector<uint8_t> flipped = png;
  flipped[png.size() / 2] ^= 0x5A;  // a CRC or zlib error
  EXPECT_TRUE(DecodeImageBytes(flipped, ImageMode::kUnchanged, &problem).empty());
  EXPECT_FALSE(problem.empty());
  // Cut inside the entropy-coded data, libjpeg only warns and fills the rest with grey: refused.
  EXPECT_TRUE(DecodeImageBytes(jpeg.data(), jpeg.size() / 2, ImageMode::kUnchanged, &problem).empty());
  EXPECT_NE(problem.find("JPEG is corrupt or truncated"), std::string::npos) << problem;
  EXPECT_TRUE(DecodeImageBytes(jpeg.data(), 100, ImageMode::kUnchanged, &problem).empty());
  EXPECT_NE(problem.find("JPEG"), std::string::npos) << problem;
  EXPECT_TRUE(DecodeImageBytes(jpeg.data(), 3, ImageMode::kUnchanged, &problem).empty());
  EXPECT_NE(problem.find("JPEG"), std::string::npos) << problem;
  const std::vector<uint8_t> text = {'h', 'e', 'l', 'l', 'o'};
  EXPECT_TRUE(DecodeImageBytes(text, ImageMode::kUnchanged, &problem).empty());
  EXPECT_NE(problem.find("not a PNG, JPEG"), std::string::npos) << problem;
  const std::vector<uint8_t> pgm = {'P', '5', ' ', '4', ' ', '4', ' ', '2', '5', '5', '\n', 1, 2};
  EXPECT_TRUE(DecodeImageBytes(pgm, ImageMode::kUnchanged, &problem).empty());
  EXPECT_NE(problem.find("truncated"), std::string::npos) << problem;
}

// A header claiming more pixels than any camera has is refused before they are allocated (the
// fuzz regression: a 344-byte JPEG claiming 65474 x 38672; a PNG claiming 60000 x 60000).
TEST(ImageCodec, HugeClaimedSizesAreRefusedBeforeAllocating) {
  std::ifstream in(std::string(VICAL_SOURCE_DIR) + "/fuzz/regressions/image_decode/jpeg-claiming-2.5-gigapixels.jpg",
                   std::ios::binary);
  const std::vector<uint8_t> jpeg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(jpeg.size(), 344u);
  std::string problem;
  EXPECT_TRUE(DecodeImageBytes(jpeg.data(), jpeg.size(), ImageMode::kGrey8, &problem).empty());
  EXPECT_NE(problem.find("38672 x 65474 pixels is too large"), std::string::npos) << problem;
  // A PNG whose header says 60000 x 60000 (the rest of a valid 1 x 1 file).
  std::vector<uint8_t> png = EncodePng(cv::Mat(1, 1, CV_8UC1, cv::Scalar(7)));
  for (int i = 0; i < 2; ++i) {  // IHDR's width and height at bytes 16 and 20, big-endian
    png[16 + 4 * i] = 0, png[17 + 4 * i] = 0, png[18 + 4 * i] = 0xEA, png[19 + 4 * i] = 0x60;
  }
  problem.clear();
  EXPECT_TRUE(DecodeImageBytes(png.data(), png.size(), ImageMode::kGrey8, &problem).empty());
  EXPECT_FALSE(problem.empty());
}

TEST(ImageCodec, FilesAreWrittenByExtensionAndErrorsNameThem) {
  testing::TempDir tmp;
  const cv::Mat image = Random(12, 14, CV_8UC3, 2);
  const std::string png = (tmp.path() / "a.png").string(), jpg = (tmp.path() / "b.JPG").string();
  WriteImageFile(png, image);
  WriteImageFile(jpg, image);
  EXPECT_EQ(MaxDifference(ReadImageFileOrThrow(png), image), 0);
  EXPECT_EQ(ReadImageFileOrThrow(jpg).size(), image.size());
  for (const auto& e : std::filesystem::directory_iterator(tmp.path())) EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  try {
    WriteImageFile((tmp.path() / "c.bmp").string(), image);
    ADD_FAILURE() << "a .bmp was written";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.bmp"), std::string::npos) << e.what();
  }
  try {
    ReadImageFileOrThrow((tmp.path() / "missing.png").string());
    ADD_FAILURE() << "a missing file was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png: cannot be read"), std::string::npos) << e.what();
  }
}

TEST(MjpegAviWriter, OpenCvReadsEveryFrameBack) {
  testing::TempDir tmp;
  const std::string path = (tmp.path() / "v.avi").string();
  std::vector<cv::Mat> frames;
  {
    MjpegAviWriter video(path, 20.0, 64, 48);
    for (int k = 0; k < 7; ++k) {
      cv::Mat f(48, 64, CV_8UC3, cv::Scalar(30 * k, 200 - 20 * k, 100));
      cv::rectangle(f, {4 * k, 5}, {4 * k + 20, 30}, cv::Scalar(255, 255, 255), cv::FILLED);
      frames.push_back(f);
      video.Write(f);
    }
    EXPECT_FALSE(std::filesystem::exists(path));  // not before Close()
    EXPECT_THROW(video.Write(cv::Mat(10, 10, CV_8UC3)), Error);
    video.Close();
  }
  // OpenCV's own AVI reader (its frames decoded by imgcodecs, not by FFmpeg's colour conversion).
  cv::VideoCapture in(path, cv::CAP_OPENCV_MJPEG);
  if (!in.isOpened()) GTEST_SKIP() << "this OpenCV has no AVI reader to check the file with";
  EXPECT_EQ(static_cast<int>(in.get(cv::CAP_PROP_FRAME_COUNT)), 7);
  EXPECT_NEAR(in.get(cv::CAP_PROP_FPS), 20.0, 1e-6);
  for (int k = 0; k < 7; ++k) {
    cv::Mat f;
    ASSERT_TRUE(in.read(f)) << "frame " << k;
    // The file carries each frame's JPEG (quality 90) as is: the reader decodes what the encoder
    // made (1 of slack for another decoder's IDCT).
    EXPECT_LE(MaxDifference(f, cv::imdecode(EncodeJpeg(frames[k], 90), cv::IMREAD_COLOR)), 1) << "frame " << k;
  }
  cv::Mat extra;
  EXPECT_FALSE(in.read(extra));
  // FFmpeg (what players use) reads every frame too, its own decoder's colours apart.
  cv::VideoCapture ffmpeg(path, cv::CAP_FFMPEG);
  if (ffmpeg.isOpened()) {
    int n = 0;
    for (cv::Mat f; ffmpeg.read(f); ++n) EXPECT_EQ(f.size(), frames[0].size());
    EXPECT_EQ(n, 7);
  }
  // A writer destroyed without Close() leaves nothing.
  const std::string half = (tmp.path() / "half.avi").string();
  {
    MjpegAviWriter video(half, 10.0, 64, 48);
    video.Write(frames[0]);
  }
  EXPECT_FALSE(std::filesystem::exists(half));
  EXPECT_FALSE(std::filesystem::exists(half + ".tmp"));
}

}  // namespace
}  // namespace vical
