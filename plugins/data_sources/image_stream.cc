#include "plugins/data_sources/image_stream.h"
#include "plugins/data_sources/pixel_capture.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "core/io/image_codec.h"
#include "core/util/error.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/detectors/grey_image.h"

namespace vical {
namespace fs = std::filesystem;

cv::Mat DecodeImage(const EncodedImage& image, std::string* problem) {
  problem->clear();
  if (!image.problem.empty()) {
    *problem = image.problem;
    return {};
  }
  if (!image.path.empty()) {
    if (!fs::exists(image.path)) {
      *problem = "missing";
      return {};
    }
    return ReadImageFile(image.path, ImageMode::kUnchanged, problem);
  }
  if (image.raw_encoding.empty()) {
    cv::Mat m = DecodeImageBytes(image.bytes, ImageMode::kUnchanged, problem);
    if (m.empty()) *problem = "compressed image cannot be decoded: " + *problem;
    return m;
  }
  int type = -1, bytes_per_pixel = 0;
  const std::string& e = image.raw_encoding;
  if (e == "mono8" || e == "8UC1") type = CV_8UC1, bytes_per_pixel = 1;
  else if (e == "mono16" || e == "16UC1") type = CV_16UC1, bytes_per_pixel = 2;
  else if (e == "rgb8" || e == "bgr8" || e == "8UC3") type = CV_8UC3, bytes_per_pixel = 3;
  if (type < 0) {
    *problem = "encoding '" + e + "' is not supported (mono8, mono16, rgb8, bgr8)";
    return {};
  }
  const size_t row_bytes = static_cast<size_t>(image.width) * bytes_per_pixel;
  if (image.width <= 0 || image.height <= 0 || image.step < row_bytes ||
      image.bytes.size() < image.step * static_cast<size_t>(image.height)) {
    *problem = "raw image of " + std::to_string(image.width) + "x" + std::to_string(image.height) + " " + e +
               " with step " + std::to_string(image.step) + " does not fit its " + std::to_string(image.bytes.size()) +
               " bytes";
    return {};
  }
  // The rows stay in the message's buffer; the copy below is the only one.
  const cv::Mat view(image.height, image.width, type, const_cast<uint8_t*>(image.bytes.data()), image.step);
  cv::Mat out;
  if (e == "rgb8") {
    cv::cvtColor(view, out, cv::COLOR_RGB2BGR);
  } else {
    out = view.clone();
    if (bytes_per_pixel == 2 && image.big_endian)
      for (int r = 0; r < out.rows; ++r) {
        uint16_t* p = out.ptr<uint16_t>(r);
        for (int c = 0; c < out.cols; ++c) p[c] = static_cast<uint16_t>((p[c] >> 8) | (p[c] << 8));
      }
  }
  return out;
}

ImageDetection DetectEncodedImage(const EncodedImage& image, const TargetDetector& detector, int width, int height,
                                  DetectionTracker* tracker) {
  ImageDetection r;
  r.frame.t_ns = image.t_ns;
  try {
    r.image = DecodeImage(image, &r.problem);
    if (r.problem.empty() && (r.image.cols != width || r.image.rows != height))
      r.problem = std::to_string(r.image.cols) + "x" + std::to_string(r.image.rows) + ", the camchain says " +
                  std::to_string(width) + "x" + std::to_string(height);
    if (r.problem.empty()) {
      r.detection = tracker ? tracker->Next(ViewOf(r.image), image.t_ns) : detector.Detect(ViewOf(r.image));
      if (r.detection.accepted)
        for (size_t k = 0; k < r.detection.ids.size(); ++k) r.frame.corners.push_back({r.detection.ids[k], r.detection.uv[k]});
    }
  } catch (const std::exception& e) {
    r.problem = e.what();
  }
  return r;
}

StreamDetection DetectImageStream(const ImageProducer& next, const TargetDetector& detector,
                                  const StreamDetectionOptions& options) {
  struct Done {
    size_t index;
    CameraFrame frame;
  };
  std::vector<Done> done;
  std::vector<std::pair<size_t, std::string>> problems;
  StreamDetection out;
  std::mutex source_mutex, result_mutex;
  size_t taken = 0;
  bool finished = false;
  std::exception_ptr failure;
  std::atomic<size_t> completed{0};
  const auto t_start = std::chrono::steady_clock::now();
  // A worker takes a run of consecutive images under the source lock, then detects them in order,
  // following the target through the run where the detector can.
  const size_t run_length = static_cast<size_t>(std::max(1, options.run_length));
  auto work = [&] {
    std::vector<EncodedImage> run;
    while (true) {
      size_t first;
      {
        std::lock_guard<std::mutex> lock(source_mutex);
        if (finished) return;
        run.clear();
        try {
          while (run.size() < run_length) {
            run.emplace_back();
            if (!next(&run.back())) {
              run.pop_back();
              finished = true;
              break;
            }
          }
        } catch (...) {
          // The source failed (a listing or bag that cannot be read on): stop every worker and
          // rethrow it after they have joined.
          finished = true;
          failure = std::current_exception();
          return;
        }
        first = taken;
        taken += run.size();
      }
      if (run.empty()) return;
      const std::unique_ptr<DetectionTracker> tracker = detector.CreateTracker();
      for (size_t k = 0; k < run.size(); ++k) {
        if (options.stop && options.stop()) {
          std::lock_guard<std::mutex> lock(source_mutex);
          finished = true;  // the other workers stop at their next run
          if (!failure) failure = std::make_exception_ptr(Stopped("during the detection pass of " + options.camera));
          return;
        }
        const EncodedImage& image = run[k];
        const size_t index = first + k;
        ImageDetection r = DetectEncodedImage(image, detector, options.width, options.height, tracker.get());
        if (r.problem.empty() && options.pixel_capture.enabled && r.detection.accepted) {
          try {
            cv::Mat grey = r.image;
            if (grey.channels() == 3) cv::cvtColor(r.image, grey, cv::COLOR_BGR2GRAY);
            r.frame.pixels = CapturePixels(grey, r.frame, options.pixel_capture, &r.saturated_pixels);
          } catch (const std::exception& e) {
            r.problem = e.what();
          }
        }
        if (r.problem.empty() && options.on_image) {
          try {
            options.on_image(options.camera, index, image.t_ns, ViewOf(r.image), r.detection);
          } catch (const std::exception& e) {
            r.problem = e.what();
          }
        }
        {
          std::lock_guard<std::mutex> lock(result_mutex);
          if (!r.problem.empty()) {
            problems.emplace_back(index, image.label + ": " + r.problem);
          } else {
            const TargetDetection& det = r.detection;
            out.max_foreign_id = std::max(out.max_foreign_id, det.max_foreign_id);
            out.layout_mismatches += det.layout_mismatch ? 1 : 0;
            out.frames_with_foreign_ids += det.max_foreign_id >= 0 ? 1 : 0;
            out.stats.with_target += det.accepted ? 1 : 0;
            out.stats.tracked += det.accepted && det.tracked ? 1 : 0;
            out.stats.pixels_selected += static_cast<long>(r.frame.pixels.size()) + r.saturated_pixels;
            out.stats.pixels_saturated += r.saturated_pixels;
            out.stats.frames_saturated += r.saturated_pixels > 0 ? 1 : 0;
          }
          done.push_back({index, std::move(r.frame)});
        }
        const size_t n = ++completed;
        if (options.progress && (n % 20 == 0))
          options.progress({"detect", options.expected_images ? std::min(1.0, double(n) / options.expected_images) : 0.0,
                            options.camera + ": " + std::to_string(n) + " images"});
      }
    }
  };
  const int threads = options.threads > 0 ? options.threads
                                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  std::sort(done.begin(), done.end(), [](const Done& a, const Done& b) { return a.index < b.index; });
  std::sort(problems.begin(), problems.end());
  out.frames.reserve(done.size());
  for (auto& d : done) out.frames.push_back(std::move(d.frame));
  out.stats.images = static_cast<int>(out.frames.size());
  out.stats.skipped = static_cast<int>(problems.size());
  out.stats.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  for (auto& p : problems) out.stats.problems.push_back(std::move(p.second));
  if (options.progress) options.progress({"detect", 1.0, options.camera + ": " + std::to_string(out.stats.images) + " images"});
  return out;
}

void WarnAboutDetection(const StreamDetection& d, const Target& target, const std::string& source,
                        const WarningCallback& warn) {
  if (!warn) return;
  const auto& problems = d.stats.problems;
  for (size_t k = 0; k < problems.size() && k < 5; ++k) warn(problems[k] + " (frame skipped)");
  if (!problems.empty())
    warn(std::to_string(problems.size()) + " of " + std::to_string(d.stats.images) + " images of " + source +
         " could not be used; those frames have no detections");
  const int decoded = d.stats.images - d.stats.skipped;
  if (d.frames_with_foreign_ids >= std::max(3, decoded / 5))
    warn(source + ": " + std::to_string(d.frames_with_foreign_ids) + " images show tag ids up to " +
         std::to_string(d.max_foreign_id) + ", outside the target YAML's " +
         target.Describe() + ": the board has more tags than the YAML says (tagRows/tagCols wrong?)");
  if (d.layout_mismatches > 0 && 2 * d.layout_mismatches >= d.stats.with_target + d.layout_mismatches)
    warn(source + ": in " + std::to_string(d.layout_mismatches) + " frames the tags do not lie where the target " +
         "YAML's " + target.Describe() + " puts them: its tagRows/tagCols do not match the board");
  if (decoded > 0 && d.stats.with_target == 0)
    warn(source + ": the target (" + target.Describe() + ") was found in none of the " + std::to_string(decoded) +
         " images; check the target YAML against the board (a checkerboard's rows and cols count inner corners)");
  // A wrong tag size or square size cannot be seen in the images: it scales the target, and the
  // images of a scaled board at a scaled distance are the same.
}

std::vector<CameraFrame> DetectCameraImages(const DataSourceRequest& request, const std::string& camera,
                                            const DetectionKey& key, const ImageProducer& next,
                                            size_t expected_images, const TargetDetector& detector,
                                            const Target& target, int width, int height,
                                            const std::string& source_label, DetectionStats* stats) {
  const std::string cache = request.detection_cache_dir.empty()
                                ? std::string()
                                : (fs::path(request.detection_cache_dir) / camera).string();
  std::vector<CameraFrame> frames;
  // The cache holds corners only: a pass that keeps pixels reads the images again.
  if (!cache.empty() && !request.redetect && !request.on_image && !request.pixel_capture.enabled) {
    std::string why;
    if (ReadDetectionCache(cache, key, &frames, stats, &why)) {
      if (request.progress)
        request.progress({"detect", 1.0, camera + ": " + std::to_string(frames.size()) + " frames from the cache " + cache});
      if (request.warn && stats->skipped > 0)
        request.warn(camera + ": " + std::to_string(stats->skipped) + " of " + std::to_string(stats->images) +
                     " images could not be used when the cache " + cache + " was made (see its detection.yaml)");
      return frames;
    }
    if (!why.empty() && request.warn) request.warn(cache + ": not used, " + why + "; detecting again");
  }
  StreamDetectionOptions options;
  options.camera = camera;
  options.width = width;
  options.height = height;
  options.expected_images = expected_images;
  options.on_image = request.on_image;
  options.pixel_capture = request.pixel_capture;
  if (options.pixel_capture.enabled) options.pixel_capture.Check();
  options.progress = request.progress;
  options.stop = request.stop;
  StreamDetection d = DetectImageStream(next, detector, options);
  WarnAboutDetection(d, target, source_label, request.warn);
  d.stats.cache_dir = cache;
  if (!cache.empty()) WriteDetectionCache(cache, key, d.frames, d.stats);
  *stats = d.stats;
  return std::move(d.frames);
}

}  // namespace vical
