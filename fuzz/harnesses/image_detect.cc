// Harness for image files: decoded as the ASL and Kalibr-folder sources decode them, then detected
// by the AprilGrid and the checkerboard detectors, each once alone and twice through its tracker
// (the second frame follows the first).
#include "fuzz/harness.h"
#include "fuzz/harnesses/checks.h"
#include "fuzz/harnesses/registry.h"
#include "core/io/kalibr_yaml.h"
#include "plugins/data_sources/image_stream.h"

namespace vical::fuzz {
namespace {

const char* const kCheckerboardYaml = R"(target_type: 'checkerboard'
targetCols: 9
targetRows: 6
colSpacingMeters: 0.025
rowSpacingMeters: 0.025
)";

}  // namespace

void ImageDetect(const uint8_t* data, size_t size) {
  static const TargetPtr checkerboard =
      FuzzRegistry().CreateTarget(ReadKalibrTarget(WriteScratch("fixed/checkerboard.yaml", kCheckerboardYaml)));
  EncodedImage image;
  image.path = WriteScratch("image", data, size);
  image.label = image.path;
  std::string problem;
  const cv::Mat decoded = DecodeImage(image, &problem);
  if (!problem.empty()) return;  // refused: fine
  for (const TargetPtr& target : {FuzzAprilgrid(), checkerboard}) {
    const auto detector = FuzzRegistry().CreateTargetDetector(target);
    const ImageDetection alone = DetectEncodedImage(image, *detector, decoded.cols, decoded.rows);
    CheckDetection(alone, *target, decoded.cols, decoded.rows);
    const auto tracker = detector->CreateTracker();
    if (!tracker) continue;
    for (int k = 0; k < 2; ++k) {
      image.t_ns = k * 50'000'000;
      CheckDetection(DetectEncodedImage(image, *detector, decoded.cols, decoded.rows, tracker.get()), *target,
                     decoded.cols, decoded.rows);
    }
  }
}

}  // namespace vical::fuzz
