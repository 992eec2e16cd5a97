#include "plugins/detectors/detection_outputs.h"

#include <algorithm>
#include <filesystem>

#include "core/pipeline/command.h"
#include "core/diagnostics/coverage.h"
#include "core/util/error.h"
#include "plugins/detectors/image_output.h"

namespace vical {
namespace {

namespace fs = std::filesystem;

// <out>/<camera>_coverage.png for every camera: where on the image the corners fell.
class CoverageMapOutput : public DetectionOutput {
 public:
  explicit CoverageMapOutput(fs::path out) : out_(std::move(out)) {}
  bool WantsImages() const override { return false; }
  void OnImage(const std::string&, size_t, int64_t, const ImageView&, const TargetDetection&) override {}
  std::string Finish(const Dataset& dataset, const std::vector<CameraCoverage>& coverage,
                     const WarningCallback&) override {
    fs::create_directories(out_);
    for (size_t i = 0; i < dataset.cameras.size() && i < coverage.size(); ++i)
      WriteCoverageHeatMap((out_ / (dataset.cameras[i].name + "_coverage.png")).string(), coverage[i]);
    return "<camera>_coverage.png";
  }

 private:
  fs::path out_;
};

// <out>/overlays/<camera>/<t_ns>.png for every `every`-th image of each camera and, with `video`,
// <out>/overlays/<camera>.avi of them in time order.
class OverlayOutput : public DetectionOutput {
 public:
  OverlayOutput(fs::path out, int every, bool video) : out_(std::move(out)), every_(every), video_(video) {}
  void OnImage(const std::string& camera, size_t index, int64_t t_ns, const ImageView& image,
               const TargetDetection& detection) override {
    if (index % every_ != 0) return;
    const fs::path dir = out_ / "overlays" / camera;
    std::error_code ec;
    fs::create_directories(dir, ec);  // from several threads: one of them creates it
    WriteDetectionOverlay((dir / (std::to_string(t_ns) + ".png")).string(), image, detection);
  }
  std::string Finish(const Dataset& dataset, const std::vector<CameraCoverage>&, const WarningCallback& warn) override {
    if (!video_) return "overlays/<camera>/";
    for (const CameraStream& cam : dataset.cameras) {
      std::vector<fs::path> files;
      const fs::path dir = out_ / "overlays" / cam.name;
      if (fs::is_directory(dir))
        for (const auto& e : fs::directory_iterator(dir))
          if (e.path().extension() == ".png") files.push_back(e.path());
      // Overlays are named by their timestamps in ns: in time order.
      std::sort(files.begin(), files.end(), [](const fs::path& x, const fs::path& y) {
        return std::stoll(x.stem().string()) < std::stoll(y.stem().string());
      });
      std::vector<std::string> names;
      for (const auto& f : files) names.push_back(f.string());
      const std::string video = (out_ / "overlays" / (cam.name + ".avi")).string();
      const std::string problem = WriteVideo(video, names, 20.0);
      if (!problem.empty() && warn) warn(video + ": the overlay video was not written (" + problem + ")");
    }
    return "overlays/<camera>/ with overlays/<camera>.avi";
  }

 private:
  fs::path out_;
  int every_;
  bool video_;
};

}  // namespace

void RegisterDetectionOutputs(PluginRegistry* r) {
  DetectionOutputPlugin coverage;
  coverage.create = [](const std::map<std::string, std::string>&, const std::string& out) {
    return std::make_unique<CoverageMapOutput>(out);
  };
  r->AddDetectionOutput("coverage-map", "each camera's corner coverage as a heat map, <camera>_coverage.png",
                        std::move(coverage));
  DetectionOutputPlugin overlays;
  overlays.options = {{"--overlays", "N", "draw the detection on every N-th image of each camera (0: none)"},
                      {"--video", "", "also join the overlays into overlays/<camera>.avi (every image unless --overlays)"}};
  overlays.create = [](const std::map<std::string, std::string>& options,
                       const std::string& out) -> std::unique_ptr<DetectionOutput> {
    const bool video = options.count("--video") > 0;
    // --video alone draws every image.
    const int every = options.count("--overlays") ? ParseInt(options.at("--overlays"), "--overlays") : (video ? 1 : 0);
    if (every < 0) VICAL_THROW("--overlays needs a number >= 0 (0: no overlays), got " << every);
    if (every == 0) {
      if (video) VICAL_THROW("--video needs overlays: --overlays 0 asks for none");
      return nullptr;
    }
    return std::make_unique<OverlayOutput>(out, every, video);
  };
  r->AddDetectionOutput("overlays",
                        "every N-th image with its detected corners and ids drawn, overlays/<camera>/<t_ns>.png; "
                        "with --video also overlays/<camera>.avi",
                        std::move(overlays));
}

}  // namespace vical
