#pragma once
// Batches over many recordings (`vical batch`, ../shared/formats.md "Batches"): the manifest, its
// datasets in a deterministic order, and their split into disjoint shards for a cluster engine's
// job array (Slurm's --array, Kubernetes' Indexed Jobs). Running them is the command's (app/): each
// dataset in its own `vical` process, so that one that fails or crashes is recorded and the batch
// goes on.
#include <string>
#include <vector>

namespace vical {

struct BatchDataset {
  std::string name;     // output folder under the batch's --out; unique in the manifest
  std::string path;     // the recording (folder, bag or log), resolved against the manifest's folder
  std::string profile;  // its profile (empty: the manifest's, else the defaults)
  std::string where;    // manifest file and line of its entry, for messages
};

struct BatchManifest {
  std::string path;
  int schema_version = 1;
  std::string run = "calibrate";  // calibrate | compare | discover
  std::string profile;            // default profile of every dataset (empty: the defaults)
  // In the manifest's order, each glob expanded to its matches in sorted order. An entry whose
  // path does not exist (and is not a glob) is kept: running it fails, and that is recorded.
  std::vector<BatchDataset> datasets;
};

// Loads a manifest; throws vical::Error naming the file, line and key for bad YAML, an unknown
// key or `run`, a glob that matches nothing and names that repeat.
BatchManifest LoadBatchManifest(const std::string& path);

// A shard "i/N" of a batch (0 <= i < N): dataset k belongs to shard k mod N.
struct BatchShard {
  int index = 0, count = 1;
  static BatchShard Parse(const std::string& text);  // throws naming the text
  bool Contains(size_t k) const { return static_cast<int>(k % static_cast<size_t>(count)) == index; }
  std::string Label() const;  // "" for the whole batch, else "shard-i-of-N"
};

}  // namespace vical
