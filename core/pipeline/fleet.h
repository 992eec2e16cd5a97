#pragma once
// The fleet table (`vical merge O`, run by `vical batch` at its end when not sharded): every
// dataset folder a batch wrote into O (O/<name>/status.json and results.json; for discover
// final/results.json and discovery.json's causes; for compare the results of the model with the
// lowest BIC), merged into one table, ../shared/formats.md "Batches":
//   fleet.json  {"rigs": [{name, path, status, error, results, causes, flags}],
//                "fleet": {"<parameter>": {median, spread}}, "shared_causes": [...]}
//   fleet.csv   one row per rig: status, every parameter's components with sigmas, flags;
//   report.html the fleet page.
// Per parameter component (every estimated parameter but gravity_target, which describes the
// recording, not the rig) the fleet's median and spread (1.4826 x the median absolute deviation
// over the rigs that ran: a few off rigs do not move it); a rig is flagged with the parameter
// named where its value lies off the median by more than 4 times what the spread and its own sigma
// together explain, sqrt(spread^2 + sigma^2). Rotations are compared as rotation vectors about the
// fleet's median rotation, each axis with its sigma. Causes discovery found in more than half of
// the rigs that ran are the product's (`shared_causes`), not a rig's.
//
// The merged table is a function of the folders only: the rigs in name order, results.json
// without its run-dependent fields (timings, memory, wall times, the output folder), so the merge
// of a sharded batch equals that of the unsharded one exactly.
#include <string>

namespace vical {

struct FleetOptions {
  double flag_sigmas = 4.0;  // |x - median| / sqrt(spread^2 + sigma^2) above this flags the rig
  void Check() const;
};

struct FleetSummary {
  int rigs = 0, ok = 0, failed = 0, flagged = 0;
  std::string text;  // what `vical merge` prints
};

// Merges the dataset folders of `dir` into dir/fleet.json, dir/fleet.csv and report.html (each written
// atomically). Throws vical::Error naming the file for a status.json or results.json it cannot
// read, and when `dir` holds no dataset folder.
FleetSummary MergeFleet(const std::string& dir, const FleetOptions& options = {});

}  // namespace vical
