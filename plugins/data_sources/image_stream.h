#pragma once
// The streaming detection pass shared by the image data sources: a source hands over its images one
// at a time (a file to read, compressed bytes, or raw pixel rows from a bag message); workers on all
// cores decode and detect them and keep only the corners, so memory stays bounded by the number of
// images in flight (one per worker), whatever the recording's length.
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/data/data_source.h"

namespace vical {

struct EncodedImage {
  int64_t t_ns = 0;
  std::string label;           // the file, or "topic, message N": for messages
  std::string path;            // file to decode (PNG, JPEG, ...); empty when `bytes` hold the image
  std::vector<uint8_t> bytes;  // a compressed image (raw_encoding empty) or raw pixel rows
  std::string raw_encoding;    // ROS sensor_msgs/Image encodings: mono8, mono16, rgb8, bgr8
  int width = 0, height = 0;   // of raw pixel rows
  size_t step = 0;             // bytes per raw row
  bool big_endian = false;     // of raw 16-bit pixels
  std::string problem;         // set by the source when it already knows the frame is unusable
};

// Decodes `image`; on failure returns an empty Mat and says why in *problem.
cv::Mat DecodeImage(const EncodedImage& image, std::string* problem);

// One image through decoding, the size check against the camchain and the detector: what every
// detection pass (the streaming pass, live ingest) does per image.
struct ImageDetection {
  cv::Mat image;              // decoded (empty when `problem` is set)
  TargetDetection detection;  // what the detector said
  CameraFrame frame;          // the image's time with the accepted corners
  std::string problem;        // why the image could not be used (empty: it was detected)
  long saturated_pixels = 0;  // pixel capture: selected pixels left out as saturated
};
// With `tracker` the image is the next one of its sequence and the tracker follows the target.
ImageDetection DetectEncodedImage(const EncodedImage& image, const TargetDetector& detector, int width, int height,
                                  DetectionTracker* tracker = nullptr);

// Fills *next with the next image and returns true, or returns false at the end. Called by one
// worker at a time.
using ImageProducer = std::function<bool(EncodedImage* next)>;

struct StreamDetectionOptions {
  std::string camera = "cam0";
  int width = 0, height = 0;  // image size the camchain gives; other sizes are skipped
  int threads = 0;            // 0: all cores
  // Workers take this many consecutive images at a time and, where the detector has a tracker,
  // follow the target through them (the first of each run is detected in full). 1: every image on
  // its own.
  int run_length = 16;
  size_t expected_images = 0; // for the progress fraction (0: unknown)
  ImageCallback on_image;
  PixelCaptureOptions pixel_capture;  // the direct error's pixels of frames with the target
  ProgressCallback progress;
  StopCheck stop;  // read before every image; once true the pass ends with vical::Stopped
};

struct StreamDetection {
  std::vector<CameraFrame> frames;  // every image in stream order, with corners where accepted
  DetectionStats stats;             // (with tracked: of the accepted frames, those a tracker followed)
  // What the detector said, over all frames: for naming a target YAML that does not match the board.
  int max_foreign_id = -1, layout_mismatches = 0;
  int frames_with_foreign_ids = 0;  // a single one can be a misread tag; a board with more tags shows them often
};

StreamDetection DetectImageStream(const ImageProducer& next, const TargetDetector& detector,
                                  const StreamDetectionOptions& options);

// Warnings about a detection pass: skipped images (the first few named, then the count) and
// evidence that the target YAML does not describe the board in the images. `source` names the
// listing or topic.
void WarnAboutDetection(const StreamDetection& detection, const Target& target, const std::string& source,
                        const WarningCallback& warn);

struct DetectionKey;

// One camera's detections as the image sources get them: from the request's detection cache when
// it was made with `key`, otherwise by DetectImageStream over `next` (then cached). Warnings go to
// request.warn; *stats says how the corners were obtained. With request.on_image set the images are
// always detected (the callback needs them).
std::vector<CameraFrame> DetectCameraImages(const DataSourceRequest& request, const std::string& camera,
                                            const DetectionKey& key, const ImageProducer& next,
                                            size_t expected_images, const TargetDetector& detector,
                                            const Target& target, int width, int height,
                                            const std::string& source_label, DetectionStats* stats);

}  // namespace vical
