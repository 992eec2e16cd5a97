#pragma once
// The detection cache: the corners detected in a camera's images, kept in <dir>/ as
//   corners.csv      #timestamp [ns],point_id,u [px],v [px]   (the ASL format of ../shared/formats.md)
//   frames.csv       #timestamp [ns],status                    every frame: target | none | skipped
//   detection.yaml   what the detections were made from (the key), the counts and the problems
// A later run whose key is the same (same images, target and detector) reads it instead of
// detecting. detection.yaml is written last, so an interrupted write leaves no valid cache.
#include <string>
#include <vector>

#include "core/data/dataset.h"

namespace vical {

// What detections depend on; two runs with the same key get the same detections.
struct DetectionKey {
  std::string images;    // the recording: listing or bag file with its size and modification time
  std::string target;    // Target::Describe()
  std::string detector;  // TargetDetector::Describe()
  std::string window;    // time window, if any
  bool operator==(const DetectionKey& o) const {
    return images == o.images && target == o.target && detector == o.detector && window == o.window;
  }
};

// "path size mtime" of a file, for keys.
std::string FileSignature(const std::string& path);

// Reads the cache in `dir` into *frames and *stats if it exists and was made with `key`; returns
// false otherwise (with *why saying what differed, empty when there is no cache).
bool ReadDetectionCache(const std::string& dir, const DetectionKey& key, std::vector<CameraFrame>* frames,
                        DetectionStats* stats, std::string* why);
void WriteDetectionCache(const std::string& dir, const DetectionKey& key, const std::vector<CameraFrame>& frames,
                         const DetectionStats& stats);

}  // namespace vical
