#include "core/pipeline/detection_run.h"

#include <filesystem>

#include "core/io/json_writer.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"

namespace vical {

std::vector<CameraCoverage> WriteCoverageOutputs(const Dataset& dataset, const std::string& out_dir, std::string* text) {
  const std::filesystem::path out(out_dir);
  std::filesystem::create_directories(out);
  JsonWriter w;
  w.BeginObject();
  w.Key("dataset").Value(dataset.source);
  w.Key("target").Value(dataset.target->Describe());
  w.Key("cameras").BeginArray();
  std::vector<CameraCoverage> coverages;
  std::vector<PlotSection> plots;
  for (const CameraStream& cam : dataset.cameras) {
    const CameraCoverage& coverage = coverages.emplace_back(AnalyzeCoverage(cam, *dataset.target));
    WriteCoverageJson(w, coverage);
    *text += FormatCoverage(coverage);
    if (cam.detection)
      *text += "  " + std::to_string(cam.detection->skipped) + " of " + std::to_string(cam.detection->images) +
               " images unusable; detections cached in " + cam.detection->cache_dir + "\n";
    plots.push_back({"Camera " + coverage.camera, "", CoveragePlots(coverage)});
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile((out / "coverage.json").string());
  WriteFileAtomically((out / "coverage.txt").string(), *text);
  WritePlotsJson(plots, (out / "plots.json").string());
  return coverages;
}

DetectionRunResult RunDetection(const Profile& profile, const PluginRegistry& registry, const RunCallbacks& cb,
                                const std::string& out_dir, const std::map<std::string, std::string>& output_options) {
  std::vector<std::unique_ptr<DetectionOutput>> active;
  for (const auto& [name, output] : registry.DetectionOutputs())
    if (auto o = output.create(output_options, out_dir)) active.push_back(std::move(o));
  LoadOptions load;
  load.output_dir = out_dir;
  load.redetect = true;
  bool sees_images = false;  // outputs that only write at the end need no images
  for (const auto& o : active) sees_images = sees_images || o->WantsImages();
  if (sees_images)
    load.on_image = [&](const std::string& camera, size_t index, int64_t t_ns, const ImageView& image,
                        const TargetDetection& detection) {
      for (const auto& o : active) o->OnImage(camera, index, t_ns, image, detection);
    };
  const Dataset dataset = LoadDataset(profile, registry, cb, load);
  DetectionRunResult r;
  const std::vector<CameraCoverage> coverages = WriteCoverageOutputs(dataset, out_dir, &r.summary);  // also for the outputs
  WriteHtmlReport(out_dir);
  for (const auto& o : active) r.outputs += ", " + o->Finish(dataset, coverages, cb.warn);
  return r;
}

}  // namespace vical
