#pragma once
// Discovery's extended model: one graph with every candidate effect, its candidates held neutral
// while nested models are refitted on it (core/pipeline/discovery.cc). The helpers that name its
// variables, shared by discovery and the tests.
#include <string>
#include <vector>

#include "core/diagnostics/score_statistics.h"
#include "core/estimator/graph.h"
#include "core/pipeline/controller.h"

namespace vical {

// Each effect's calibration variables in the extended model `ext` (an effect's variables are those
// of its group; "time-offset" is timeshift_cam_imu). Every effect must have some.
std::vector<CandidateEffect> CandidateVariables(const FittedCalibration& ext, const std::vector<std::string>& effects);

// The extended graph's free variables that `model` does not estimate (what a refit of `model` on
// the extended graph holds).
std::vector<std::string> HeldVariables(const EstimatorGraph& extended, const EstimatorGraph& model);

}  // namespace vical
