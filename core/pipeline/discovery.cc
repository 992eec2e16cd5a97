#include "core/pipeline/discovery.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <set>
#include <sstream>

#include "core/io/json_writer.h"
#include "core/io/svg_plot.h"
#include "core/solver/fixed_information.h"
#include "core/util/error.h"

namespace vical {

void DiscoveryOptions::Check() const {
  if (!(alpha > 0 && alpha < 1)) VICAL_THROW("discovery.alpha must be in (0, 1), got " << alpha);
  if (!(min_relative_gain >= 0)) VICAL_THROW("discovery.min_relative_gain must be >= 0, got " << min_relative_gain);
  if (max_steps < 1) VICAL_THROW("discovery.max_steps must be at least 1, got " << max_steps);
  if (!(refit_function_tolerance > 0)) VICAL_THROW("discovery.refit_function_tolerance must be positive");
  if (!(max_relative_inconsistency > 0)) VICAL_THROW("discovery.max_relative_inconsistency must be positive");
  if (max_tries_per_step < 1) VICAL_THROW("discovery.max_tries_per_step must be at least 1");
  if (!(ambiguous_overlap > 0 && ambiguous_overlap <= 1))
    VICAL_THROW("discovery.ambiguous_overlap must be in (0, 1], got " << ambiguous_overlap);
}

namespace {

const char* kTimeOffset = "time-offset";

EffectInfo TimeOffsetInfo() {
  return {kTimeOffset, "time offset timeshift_cam_imu between the camera and IMU clocks (1)",
          "the profile's init.timeshift_cam_imu (0 unless given)",
          "IMU residuals proportional to the time derivative of the motion: the camera poses are early or late"};
}

ModelSnapshot Snapshot(const CalibrationReport& r) {
  ModelSnapshot s;
  s.imu_model = r.imu_model;
  s.camera_error = r.camera_error;
  s.effects = r.effects;
  s.cost = r.solver.final_cost;
  s.num_parameters = r.solver.num_parameters;
  for (const auto& [kind, st] : r.residuals)
    s.num_measurements += st.components;
  s.bic = 2.0 * s.cost + s.num_parameters * std::log(static_cast<double>(std::max(1L, s.num_measurements)));
  s.residuals = r.residuals;
  s.T_cam_imu = r.T_cam_imu;
  s.timeshift_cam_imu_s = r.timeshift_cam_imu_s;
  s.sigma_translation_m = r.sigma_translation_m;
  s.sigma_rotation_rad = r.sigma_rotation_rad;
  s.sigma_timeshift_s = r.sigma_timeshift_s;
  return s;
}

std::set<std::string> ModelEffects(const PluginRegistry& registry, const std::string& model) {
  const auto e = registry.CreateImuModel(model)->effects();
  return {e.begin(), e.end()};
}

bool Contains(const std::set<std::string>& a, const std::set<std::string>& b) {
  return std::includes(a.begin(), a.end(), b.begin(), b.end());
}

// The registered IMU model with the fewest (fewest = true) or most effects that has all of `need`;
// ties go to the first name. Empty if none has them.
std::string ModelWith(const PluginRegistry& registry, const std::set<std::string>& need, bool fewest) {
  std::string best;
  size_t best_n = 0;
  for (const std::string& m : registry.Names(PluginKind::kImuModel)) {
    const auto e = ModelEffects(registry, m);
    if (!Contains(e, need)) continue;
    if (best.empty() || (fewest ? e.size() < best_n : e.size() > best_n)) best = m, best_n = e.size();
  }
  return best;
}

// The effects a model estimates beyond the IMU model's: the time offset and the camera error's.
struct OtherEffects {
  bool time_offset = false;
  std::set<std::string> camera;
};

OtherEffects OtherEffectsOf(const Profile& p) {
  return {p.model.time_offset, {p.model.camera_effects.begin(), p.model.camera_effects.end()}};
}

std::set<std::string> CameraErrorEffects(const PluginRegistry& registry, const Profile& p) {
  const auto e = registry.CreateCameraError(p.model.camera_error)->effects();
  return {e.begin(), e.end()};
}

// Adds `effect` to the model's effects: the time offset, the camera error's (`camera_effects`) or
// the IMU model's.
void AddEffect(const std::string& effect, const std::set<std::string>& camera_effects, std::set<std::string>* imu,
               OtherEffects* other) {
  if (effect == kTimeOffset) other->time_offset = true;
  else if (camera_effects.count(effect)) other->camera.insert(effect);
  else imu->insert(effect);
}

// The `unexplained` finding of a candidate refused by its checks.
UnexplainedFinding RefusalFinding(const std::string& sensor, const std::string& effect, const std::string& evidence,
                                  const std::string& reason, double log10_p) {
  return {sensor,
          "the " + sensor + " residuals have structure along " + effect + evidence + ", but " + effect +
              " is not its cause: " + reason,
          log10_p};
}

Profile ProfileWith(const Profile& base, const std::string& imu_model, const OtherEffects& other,
                    const std::set<std::string>& imu_effects) {
  Profile p = base;
  p.model.imu_model = imu_model;
  p.model.time_offset = other.time_offset;
  p.estimation.estimate_timeshift = other.time_offset;
  p.model.imu_effects.assign(imu_effects.begin(), imu_effects.end());
  p.model.camera_effects.assign(other.camera.begin(), other.camera.end());
  return p;
}

// The extended model (every candidate free) at the current fit. Its information matrix is
// factorised once, at the first step; later steps copy the current estimate into it and evaluate
// only the gradient. The score test needs the information at a consistent estimate, and the fits
// of successive steps differ by far less than the information's own scale of variation.
struct ExtendedModel {
  std::string imu_model;
  std::unique_ptr<FittedCalibration> problem;  // never optimised; candidates stay neutral
  CovarianceResult cov;
  std::map<std::string, std::vector<double>> neutral;  // every calibration variable as first built
};

// Puts `model`'s estimate into the extended graph, the variables `model` does not estimate at their
// neutral values (a refused candidate's refit or its checks leave them elsewhere).
void SyncExtended(const EstimatorGraph& model, ExtendedModel* ext) {
  EstimatorGraph& eg = ext->problem->problem->graph();
  CopyEstimate(model, &eg);
  for (Variable& v : eg.mutable_variables()) {
    const auto it = ext->neutral.find(v.name);
    if (it == ext->neutral.end()) continue;
    const Variable* m = model.Find(v.name);
    if (m && model.IsFree(*m)) continue;
    std::copy(it->second.begin(), it->second.end(), v.data);
  }
}

std::vector<CandidateEffect> CandidateVariables(const FittedCalibration& ext, const std::vector<std::string>& effects) {
  std::vector<CandidateEffect> cands;
  for (const auto& e : effects) {
    CandidateEffect c;
    c.effect = e;
    for (const Variable& v : ext.problem->graph().variables())
      if (v.calibration && (e == kTimeOffset ? v.name == "timeshift_cam_imu" : v.group == e)) c.variables.push_back(v.name);
    VICAL_CHECK_MSG(!c.variables.empty(), "effect '" << e << "' has no variables in the extended model");
    cands.push_back(std::move(c));
  }
  return cands;
}

// The sensors whose factors use the variables: "accelerometer", "gyroscope", "camera", joined.
std::string SensorsOf(const EstimatorGraph& graph, const std::vector<std::string>& variables) {
  std::set<const double*> blocks;
  for (const auto& v : variables)
    if (const Variable* var = graph.Find(v)) blocks.insert(var->data);
  std::set<std::string> sensors;
  for (const Factor& f : graph.factors()) {
    if (f.measurement_dim == 0) continue;
    for (const double* b : f.blocks)
      if (blocks.count(b)) {
        sensors.insert(f.kind == "reprojection" ? "camera" : f.kind);
        break;
      }
  }
  std::string out;
  for (const auto& s : sensors) out += (out.empty() ? "" : " and ") + s;
  return out.empty() ? "unknown" : out;
}

// The extended graph's free variables that `model` does not estimate.
std::vector<std::string> HeldVariables(const EstimatorGraph& extended, const EstimatorGraph& model) {
  std::vector<std::string> held;
  for (const Variable& v : extended.variables()) {
    if (!extended.IsFree(v)) continue;
    const Variable* m = model.Find(v.name);
    if (!m || !model.IsFree(*m)) held.push_back(v.name);
  }
  return held;
}

// Refits `next` (built warm from the current fit) on the extended model's graph, the effects `next`
// lacks held neutral, with the extended model's kept factorisation as the preconditioner
// (SolveWithFixedInformation); copies the estimate into `next` and completes its report, with the
// covariance conditioned from the extended model's or, with `exact`, computed at the estimate.
// False where this does not apply or did not converge; `next` then holds its warm start or a
// partial result, for Levenberg-Marquardt to finish.
bool RefitOnExtended(const Dataset& dataset, ExtendedModel* ext, FittedCalibration* next, double tolerance, bool exact,
                     const RunCallbacks& cb) {
  if (!ext->problem || !ext->cov.ok || !ext->cov.factor) return false;
  EstimatorGraph& eg = ext->problem->problem->graph();
  const EstimatorGraph& ng = next->problem->graph();
  for (const Variable& v : ng.variables()) {
    if (!ng.IsFree(v)) continue;
    const Variable* e = eg.Find(v.name);
    if (!e || e->size != v.size || !eg.IsFree(*e)) return false;
  }
  // Start where `next` starts (the current fit; its new effects neutral). The held variables were
  // never free in a refit, so the extended graph still holds them at their neutral values.
  SyncExtended(ng, ext);
  const std::vector<std::string> held = HeldVariables(eg, ng);
  auto options = FixedInformationOptions::From(next->profile.solver);
  options.function_tolerance = tolerance;
  options.iteration = cb.iteration;
  options.stop = cb.stop;
  const auto t0 = std::chrono::steady_clock::now();
  const SolverSummary summary = SolveWithFixedInformation(&eg, *ext->cov.factor, held, options);
  next->report.stage_wall_s["optimise"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CopyEstimate(eg, &next->problem->graph());
  if (!summary.converged) return false;
  return CompleteFit(dataset, next, cb, summary, exact ? nullptr : &ext->cov);
}

// Score tests of `candidates` at the current fit, already copied into the extended graph.
std::vector<ScoreTestResult> ScoreTestsAtFit(const ExtendedModel& ext, const EstimatorGraph& fit_graph,
                                             const std::vector<std::string>& candidates) {
  const EstimatorGraph& eg = ext.problem->problem->graph();
  return ScoreTests(ext.cov, FactorGradient(*ext.cov.factor, eg), CandidateVariables(*ext.problem, candidates),
                    HeldVariables(eg, fit_graph));
}

// Score tests of `candidates` against the current fit. If the extended model's information matrix
// is singular (some candidates not identifiable together), each candidate is tested on its own
// extension.
std::vector<ScoreTestResult> TestCandidates(const Dataset& dataset, const FittedCalibration& fit,
                                            const std::string& extended_model, const std::set<std::string>& current_imu,
                                            const std::vector<std::string>& candidates, const PluginRegistry& registry,
                                            ExtendedModel* cache, std::vector<std::string>* notes) {
  const RunCallbacks quiet;  // the starting fit already gave this data's warnings
  const std::set<std::string> camera_effects = CameraErrorEffects(registry, fit.profile);
  auto build = [&](const std::vector<std::string>& effects) {
    std::set<std::string> imu = current_imu;
    OtherEffects other = OtherEffectsOf(fit.profile);
    for (const auto& e : effects) AddEffect(e, camera_effects, &imu, &other);
    return BuildCalibration(dataset, ProfileWith(fit.profile, extended_model, other, imu), registry, quiet, &fit);
  };
  if (cache->problem && cache->imu_model == extended_model && cache->cov.ok) {
    // The last refit ran on this graph and kept its final linearisation, at this estimate.
    SyncExtended(fit.problem->graph(), cache);
    return ScoreTestsAtFit(*cache, fit.problem->graph(), candidates);
  }
  if (!cache->problem) {
    // All effects of the extended model and the time offset free.
    std::vector<std::string> all = candidates;
    for (const auto& e : ModelEffects(registry, extended_model))
      if (std::find(all.begin(), all.end(), e) == all.end()) all.push_back(e);
    for (const auto& e : camera_effects)
      if (std::find(all.begin(), all.end(), e) == all.end()) all.push_back(e);
    if (std::find(all.begin(), all.end(), kTimeOffset) == all.end()) all.push_back(kTimeOffset);
    cache->imu_model = extended_model;
    cache->problem = build(all);
    for (const Variable& v : cache->problem->problem->graph().variables())
      if (v.calibration) cache->neutral[v.name].assign(v.data, v.data + v.size);
    cache->cov = ComputeCovariance(cache->problem->problem->graph(), /*keep_factor=*/true);
    if (cache->cov.ok) return ScoreTestsAtFit(*cache, fit.problem->graph(), candidates);
  }
  notes->push_back("the extended model with every candidate free is not identifiable from this data; "
                   "each candidate was tested on its own");
  std::vector<ScoreTestResult> results;
  for (const auto& e : candidates) {
    auto ext = build({e});
    const CovarianceResult cov = ComputeCovariance(ext->problem->graph());
    if (cov.ok) results.push_back(ScoreTests(cov, CandidateVariables(*ext, {e})).front());
    else notes->push_back("candidate '" + e + "' is not identifiable from this data and was not tested");
  }
  AdjustHolm(&results);
  return results;
}

const std::vector<std::string> kPartitions = {"time", "acceleration", "rotation", "image row", "distance"};

// The partitions an effect is tested over: all of them where camera factors use its parameters;
// for an effect the IMU factors alone see, those that change the IMU's own excitation (time,
// acceleration, rotation). Where the target is in the image says nothing about an IMU effect but
// much about the camera model: on EuRoC, whose camchain leaves 40 % of the corner residual
// systematic over the image, the image-row halves moved every IMU effect (the axis displacement by
// 1.7 of itself) once the corners were weighted with their real 0.4 px noise.
std::vector<std::string> PartitionsFor(const EstimatorGraph& graph, const std::vector<std::string>& variables) {
  const std::string sensors = SensorsOf(graph, variables);
  if (sensors.find("camera") != std::string::npos) return kPartitions;
  return {"time", "acceleration", "rotation"};
}

// How much two candidates' signatures overlap: the largest canonical correlation of their
// parameters in the extended model's joint covariance (1: the data cannot tell them apart).
double SignatureOverlap(const CovarianceResult& cov, const std::vector<std::string>& a, const std::vector<std::string>& b) {
  auto indices = [&](const std::vector<std::string>& vars) {
    std::vector<int> idx;
    for (const auto& v : vars) {
      const auto o = cov.offsets.find(v);
      if (o == cov.offsets.end()) continue;
      for (int i = 0; i < cov.tangent_sizes.at(v); ++i) idx.push_back(o->second + i);
    }
    return idx;
  };
  const std::vector<int> ia = indices(a), ib = indices(b);
  if (ia.empty() || ib.empty()) return 0;
  auto block = [&](const std::vector<int>& r, const std::vector<int>& c) {
    Eigen::MatrixXd M(r.size(), c.size());
    for (size_t i = 0; i < r.size(); ++i)
      for (size_t j = 0; j < c.size(); ++j) M(i, j) = cov.joint(r[i], c[j]);
    return M;
  };
  const Eigen::MatrixXd Caa = block(ia, ia), Cbb = block(ib, ib), Cab = block(ia, ib);
  const Eigen::LLT<Eigen::MatrixXd> La(Caa), Lb(Cbb);
  if (La.info() != Eigen::Success || Lb.info() != Eigen::Success) return 0;
  // Singular values of La^-1 Cab Lb^-T are the canonical correlations.
  const Eigen::MatrixXd X = La.matrixL().solve(Lb.matrixL().solve(Cab.transpose()).transpose());
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(X);
  return std::min(1.0, svd.singularValues()(0));
}

// Certifies the causes at the model that has all of them: each must be the same effect in every part
// of the recording (effect_checks.h), with the others free. Those that are not are refused (each an
// `unexplained` finding: their sensors' residuals have structure that they do not explain) and the
// model is refitted without them, their parameters back at neutral; at most three rounds.
void CertifyCauses(const Dataset& dataset, const Profile& start_profile, const PluginRegistry& registry,
                   const DiscoveryOptions& options, const RunCallbacks& cb, ExtendedModel* ext,
                   const std::function<const FactorFeatures&(const FittedCalibration&)>& features,
                   std::unique_ptr<FittedCalibration>* fit, DiscoveryResult* out) {
  if (out->causes.empty()) return;
  if (!ext->problem || !ext->cov.ok || !ext->cov.factor) {
    out->certification = "not certified: the extended model's information is not available";
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  EstimatorGraph& eg = ext->problem->problem->graph();
  const std::set<std::string> camera_effects = CameraErrorEffects(registry, start_profile);
  for (int round = 0; round < 3; ++round) {
    const EstimatorGraph& g = (*fit)->problem->graph();
    SyncExtended(g, ext);
    const std::vector<std::string> held = HeldVariables(eg, g);
    std::vector<std::string> keep, refused;
    std::vector<ConsistencySubject> subjects;
    for (const std::string& cause : out->causes) {
      const auto vars = CandidateVariables(*ext->problem, {cause}).front().variables;
      subjects.push_back({cause, vars, out->cause_statistic[cause], PartitionsFor(eg, vars)});
    }
    auto all_checks = CheckConsistencyOfEach(eg, *ext->cov.factor, held, subjects, kPartitions, features(**fit), options.alpha,
                                             4, (*fit)->profile.solver.num_threads, options.max_relative_inconsistency);
    for (size_t ci = 0; ci < subjects.size(); ++ci) {
      const std::string& cause = subjects[ci].name;
      const auto& vars = subjects[ci].variables;
      auto& checks = all_checks[ci];
      std::string why;
      double evidence = 0;
      for (const auto& c : checks)
        if (!c.consistent) {
          why += (why.empty() ? "" : "; ") + c.description;
          evidence = std::min(evidence, c.log10_p_adjusted);
        }
      out->cause_checks[cause] = std::move(checks);
      if (why.empty()) {
        keep.push_back(cause);
        continue;
      }
      refused.push_back(cause);
      out->refused.push_back({cause, why});
      out->unexplained.push_back(RefusalFinding(SensorsOf(eg, vars), cause, "", why, evidence));
    }
    if (refused.empty()) break;
    // Refit without the refused ones, their parameters back at neutral.
    out->causes = keep;
    std::set<std::string> imu;
    OtherEffects other = OtherEffectsOf(start_profile);
    for (const auto& e : start_profile.model.imu_effects) imu.insert(e);
    for (const auto& e : keep) AddEffect(e, camera_effects, &imu, &other);
    const std::string model = ModelWith(registry, imu, /*fewest=*/true);
    VICAL_CHECK(!model.empty());
    auto next = BuildCalibration(dataset, ProfileWith(start_profile, model, other, imu), registry, cb, fit->get());
    for (const CandidateEffect& e : CandidateVariables(*ext->problem, refused))
      for (const std::string& name : e.variables) {
        const Variable* v = next->problem->graph().Find(name);  // its data are the model's to write
        const auto it = ext->neutral.find(name);
        if (v && it != ext->neutral.end()) std::copy(it->second.begin(), it->second.end(), v->data);
      }
    const bool fixed = RefitOnExtended(dataset, ext, next.get(), options.refit_function_tolerance, false, cb);
    if (!fixed) OptimiseCalibration(dataset, next.get(), cb, &ext->cov);
    *fit = std::move(next);
  }
  out->certification_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

DiscoveryResult Discover(const Dataset& dataset, const Profile& profile, const PluginRegistry& registry,
                         const DiscoveryOptions& options, const RunCallbacks& cb) {
  options.Check();
  const ScopedStopCheck stop_scope(cb.stop);
  const auto t0 = std::chrono::steady_clock::now();
  DiscoveryResult out;
  out.effect_info[kTimeOffset] = TimeOffsetInfo();
  for (const std::string& m : registry.Names(PluginKind::kImuModel))
    for (const EffectInfo& e : registry.CreateImuModel(m)->DescribeEffects()) out.effect_info[e.name] = e;
  for (const EffectInfo& e : registry.CreateCameraError(profile.model.camera_error)->DescribeEffects())
    out.effect_info[e.name] = e;
  for (const auto& c : options.candidates)
    if (!out.effect_info.count(c)) {
      std::string known;
      for (const auto& [name, info] : out.effect_info) known += (known.empty() ? "" : ", ") + name;
      VICAL_THROW("discovery: unknown candidate effect '" << c << "' (known: " << known << ")");
    }

  auto progress = [&](double f, const std::string& msg) {
    if (cb.progress) cb.progress({"discover", f, msg});
  };
  // Warnings are passed on once each: refits of the same data repeat the data's warnings.
  std::set<std::string> warned;
  RunCallbacks fit_cb;
  fit_cb.warn = [&](const std::string& w) {
    if (warned.insert(w).second && cb.warn) cb.warn(w);
  };
  fit_cb.stop = cb.stop;
  fit_cb.iteration = cb.iteration;
  // Each step to the caller once decided (the last one pushed).
  auto step_done = [&]() {
    if (cb.discovery_step) cb.discovery_step(out.steps.back());
  };
  progress(0.0, "fitting the starting model");
  ExtendedModel extended_cache;
  // The starting fit's covariance is deferred: the extended model of the first score tests is
  // linearised at the same estimate, so conditioning its covariance gives the starting model's
  // covariance exactly, without a second factorisation.
  std::unique_ptr<FittedCalibration> fit = BuildCalibration(dataset, profile, registry, fit_cb);
  bool covariance_pending = true;
  std::vector<CalibrationReport::NoiseLevel> noise_levels;
  if (profile.estimation.estimate_noise) {
    // Every statistic and sigma rests on the sensors' weights: the starting model is weighted with
    // the noise levels the data show (as `calibrate` does), and every later model inherits them.
    OptimiseCalibration(dataset, fit.get(), fit_cb);
    fit = FitWithEstimatedNoise(dataset, std::move(fit), registry, fit_cb, profile);
    noise_levels = out.start_noise_levels = fit->report.noise_levels;
    covariance_pending = false;
  } else {
    OptimiseCalibration(dataset, fit.get(), fit_cb, nullptr, /*defer_covariance=*/true);
  }
  const Profile start_profile = fit->profile;  // effects resolved between IMU model and camera error
  out.start_fit_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto ensure_covariance = [&]() {
    if (!covariance_pending) return;
    covariance_pending = false;
    const auto t0 = std::chrono::steady_clock::now();
    CovarianceResult cov;
    if (extended_cache.cov.ok) cov = ConditionalCovariance(extended_cache.cov, fit->problem->graph());
    if (!cov.ok) cov = ComputeCovariance(fit->problem->graph());
    fit->report.stage_wall_s["covariance"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    SetCovariance(dataset, fit.get(), std::move(cov), true, fit_cb);
  };

  std::set<std::string> excluded;  // candidates refused at a step: not tried again
  // What the partitions split on, per factor of the extended graph: computed once, from the first
  // model checked (the trajectory, image rows and distances move by far less between the models
  // than the halves' medians care about).
  std::optional<FactorFeatures> cached_features;
  auto features = [&](const FittedCalibration& at) -> const FactorFeatures& {
    if (!cached_features)
      cached_features = ComputeFactorFeatures(dataset, at.camera_index, *at.problem,
                                              extended_cache.problem->problem->graph());
    return *cached_features;
  };
  for (int step = 0; step < options.max_steps; ++step) {
    ThrowIfStopped(cb.stop, "at discovery step " + std::to_string(step + 1));
    DiscoveryStep st;
    auto since = [](std::chrono::steady_clock::time_point t) {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    };
    auto t_stage = std::chrono::steady_clock::now();
    st.analysis = AnalyzeResiduals(*fit->problem, dataset.imu);
    st.wall_s["analysis"] = since(t_stage);
    const std::set<std::string> current_imu(fit->profile.model.imu_effects.begin(), fit->profile.model.imu_effects.end());
    const std::string extended = ModelWith(registry, current_imu, /*fewest=*/false);
    std::vector<std::string> candidates;
    if (!fit->profile.model.time_offset) candidates.push_back(kTimeOffset);
    if (!extended.empty())
      for (const std::string& e : ModelEffects(registry, extended))
        if (!current_imu.count(e)) candidates.push_back(e);
    const OtherEffects current_other = OtherEffectsOf(fit->profile);
    for (const std::string& e : CameraErrorEffects(registry, fit->profile))
      if (!current_other.camera.count(e)) candidates.push_back(e);
    if (!options.candidates.empty())
      candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                      [&](const std::string& e) {
                                        return std::find(options.candidates.begin(), options.candidates.end(), e) ==
                                               options.candidates.end();
                                      }),
                       candidates.end());
    if (candidates.empty()) {
      ensure_covariance();
      st.model = Snapshot(fit->report);
      st.decision = "no effect left to test: the model has every effect the registered plugins provide";
      out.steps.push_back(std::move(st));
      step_done();
      break;
    }
    progress(static_cast<double>(step) / options.max_steps,
             "step " + std::to_string(step + 1) + ": testing " + std::to_string(candidates.size()) + " candidates");
    std::vector<std::string> notes;
    t_stage = std::chrono::steady_clock::now();
    st.candidates = TestCandidates(dataset, *fit, extended.empty() ? fit->profile.model.imu_model : extended,
                                   current_imu, candidates, registry, &extended_cache, &notes);
    st.wall_s["score tests"] = since(t_stage);
    ensure_covariance();
    st.model = Snapshot(fit->report);
    std::sort(st.candidates.begin(), st.candidates.end(), [](const ScoreTestResult& a, const ScoreTestResult& b) {
      return a.log10_p != b.log10_p ? a.log10_p < b.log10_p : a.statistic / a.dof > b.statistic / b.dof;
    });
    const double log10_alpha = std::log10(options.alpha);
    const double min_gain = options.min_relative_gain * st.model.cost;
    std::vector<const ScoreTestResult*> significant;
    for (const auto& c : st.candidates)
      if (c.log10_p_adjusted <= log10_alpha && c.predicted_gain >= min_gain && !excluded.count(c.effect))
        significant.push_back(&c);
    std::ostringstream why;
    for (const auto& n : notes) why << n << "; ";
    if (significant.empty()) {
      if (st.candidates.empty()) {
        why << "no candidate could be tested";
      } else {
        const auto& b = st.candidates.front();
        if (b.log10_p_adjusted > log10_alpha)
          why << "no candidate is significant: the strongest, " << b.effect << ", has adjusted p = 10^"
              << b.log10_p_adjusted << " > " << options.alpha;
        else if (excluded.count(b.effect))
          why << "the significant candidates were refused at earlier steps";
        else
          why << "the significant candidates predict a gain below the practical minimum (" << min_gain
              << " = " << options.min_relative_gain << " x cost): " << b.effect << " predicts " << b.predicted_gain;
      }
      st.decision = why.str();
      out.steps.push_back(std::move(st));
      step_done();
      break;
    }

    // The most significant candidate is refitted and must then deliver its predicted gain, improve
    // the BIC and be the same effect in every part of the recording (effect_checks.h); if it is
    // not, the next one is tried (at most
    // options.max_tries_per_step), and a refused candidate is not tried again.
    const CovarianceResult* cov_from =
        extended_cache.problem && extended_cache.cov.ok && extended_cache.imu_model == extended ? &extended_cache.cov : nullptr;
    std::unique_ptr<FittedCalibration> next;
    const ScoreTestResult* chosen = nullptr;
    const std::set<std::string> camera_effects = CameraErrorEffects(registry, fit->profile);
    for (size_t k = 0; k < significant.size() && static_cast<int>(k) < options.max_tries_per_step; ++k) {
      const ScoreTestResult* c = significant[k];
      std::set<std::string> imu = current_imu;
      OtherEffects other = current_other;
      AddEffect(c->effect, camera_effects, &imu, &other);
      const std::string model = ModelWith(registry, imu, /*fewest=*/true);
      VICAL_CHECK(!model.empty());
      progress((step + 0.5) / options.max_steps, "step " + std::to_string(step + 1) + ": refitting with " + c->effect);
      t_stage = std::chrono::steady_clock::now();
      // Intermediate refits stop at options.refit_function_tolerance; the final model is iterated to
      // the profile's tolerance below. The refit's sigmas come from the extended model's covariance
      // (conditioned on the candidates still held neutral).
      Profile refit_profile = ProfileWith(fit->profile, model, other, imu);
      refit_profile.solver.function_tolerance =
          std::max(profile.solver.function_tolerance, options.refit_function_tolerance);
      auto trial = BuildCalibration(dataset, refit_profile, registry, fit_cb, fit.get());
      // The refit iterates on the extended model's graph with its factorised information (a few
      // evaluations of the factors); Ceres' Levenberg-Marquardt takes over where that does not apply.
      const bool fixed = cov_from && RefitOnExtended(dataset, &extended_cache, trial.get(),
                                                     refit_profile.solver.function_tolerance, false, fit_cb);
      if (!fixed) OptimiseCalibration(dataset, trial.get(), fit_cb, cov_from);
      st.wall_s["refit"] += since(t_stage);
      st.refit_iterations = trial->report.solver.iterations;
      st.refit_method = fixed ? "fixed-information Gauss-Newton" : "Levenberg-Marquardt";
      const ModelSnapshot after = Snapshot(trial->report);

      t_stage = std::chrono::steady_clock::now();
      std::vector<ConsistencyCheck> consistency;
      if (extended_cache.problem && extended_cache.cov.ok && extended_cache.cov.factor) {
        EstimatorGraph& eg = extended_cache.problem->problem->graph();
        SyncExtended(trial->problem->graph(), &extended_cache);
        // The other candidates stay neutral: freeing them here, far from their optimum, made the
        // test read the extended model's fixed information against the current Jacobians (on EuRoC
        // every effect then looked inconsistent). A second real effect not yet modelled biases the
        // parts by a small fraction of the tested effect (0.04-0.08 for two effects at once), which
        // the relative criterion allows; the certification at the final model has all causes fitted.
        const std::vector<std::string> held = HeldVariables(eg, trial->problem->graph());
        const auto vars = CandidateVariables(*extended_cache.problem, {c->effect}).front().variables;
        consistency = CheckConsistency(eg, *extended_cache.cov.factor, held, c->effect, vars, PartitionsFor(eg, vars),
                                       features(*trial), options.alpha, 4, trial->profile.solver.num_threads,
                                       c->statistic, options.max_relative_inconsistency);
      }
      AcceptanceCheck acceptance =
          CheckAcceptance(c->effect, c->predicted_gain, after.cost - st.model.cost, after.bic - st.model.bic, consistency);
      st.wall_s["checks"] += since(t_stage);
      st.prechecks[c->effect] = acceptance.consistency;
      if (acceptance.passed) {
        chosen = c;
        next = std::move(trial);
        st.acceptance = std::move(acceptance);
        st.after = after;
        break;
      }
      st.refused_candidates.push_back({c->effect, acceptance.reason});
      excluded.insert(c->effect);
    }
    for (const auto& r : st.refused_candidates)
      why << "refused " << r.effect << " (significant, but not its cause: " << r.reason << "); ";
    if (!chosen) {
      // The significant candidates tried only absorb something else: none of the above.
      why << "no candidate tried is the cause: the residuals have structure that no candidate explains";
      for (const auto& r : st.refused_candidates) {
        const auto it = std::find_if(st.candidates.begin(), st.candidates.end(),
                                     [&](const ScoreTestResult& c) { return c.effect == r.effect; });
        out.unexplained.push_back(RefusalFinding(
            SensorsOf(extended_cache.problem->problem->graph(),
                      CandidateVariables(*extended_cache.problem, {r.effect}).front().variables),
            r.effect,
            " (statistic " + std::to_string(static_cast<long>(it->statistic)) + " on " + std::to_string(it->dof) +
                " dof)",
            r.reason, it->log10_p_adjusted));
      }
      st.decision = why.str();
      out.steps.push_back(std::move(st));
      step_done();
      break;
    }
    st.accepted = chosen->effect;
    why << "accepted " << chosen->effect << ": statistic " << chosen->statistic << " on " << chosen->dof
        << " dof, adjusted p = 10^" << chosen->log10_p_adjusted << ", predicted gain " << chosen->predicted_gain;
    // Candidates whose signature this data cannot tell apart from the accepted one's are named,
    // with how far their statistics are apart, rather than passed over silently.
    if (extended_cache.cov.ok) {
      const auto mine = CandidateVariables(*extended_cache.problem, {chosen->effect}).front().variables;
      for (const ScoreTestResult* o : significant) {
        if (o == chosen) continue;
        const auto theirs = CandidateVariables(*extended_cache.problem, {o->effect}).front().variables;
        const double overlap = SignatureOverlap(extended_cache.cov, mine, theirs);
        if (overlap < options.ambiguous_overlap) continue;
        st.ambiguous.push_back({o->effect, overlap, o->statistic});
        char b[256];
        std::snprintf(b, sizeof b,
                      "; %s leaves nearly the same signature (canonical correlation %.3f): its statistic %.1f on %d dof "
                      "against %.1f on %d, log10 p %.1f against %.1f",
                      o->effect.c_str(), overlap, o->statistic, o->dof, chosen->statistic, chosen->dof, o->log10_p,
                      chosen->log10_p);
        why << b;
      }
    }
    st.decision = why.str();
    st.has_gain = true;
    st.delta_cost = st.after.cost - st.model.cost;
    st.delta_bic = st.after.bic - st.model.bic;
    out.causes.push_back(st.accepted);
    out.cause_statistic[st.accepted] = chosen->statistic;
    out.steps.push_back(std::move(st));
    step_done();
    fit = std::move(next);
  }
  ThrowIfStopped(cb.stop, "before certifying the causes");
  CertifyCauses(dataset, start_profile, registry, options, fit_cb, &extended_cache, features, &fit, &out);
  if (!fit->covariance_exact || fit->profile.solver.function_tolerance != profile.solver.function_tolerance) {
    // The final model: iterated to convergence with the profile's solver settings, exact covariance.
    fit->profile.solver = profile.solver;
    progress(0.95, "converging the final model");
    const auto t_final = std::chrono::steady_clock::now();
    const bool fixed = RefitOnExtended(dataset, &extended_cache, fit.get(), profile.solver.function_tolerance, true, fit_cb);
    if (!fixed) OptimiseCalibration(dataset, fit.get(), fit_cb);
    out.final_fit_method = fixed ? "fixed-information Gauss-Newton, certified with the exact information"
                                 : "Levenberg-Marquardt";
    out.final_fit_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_final).count();
    const ModelSnapshot exact = Snapshot(fit->report);
    auto set_after = [&](DiscoveryStep& st) {
      st.after = exact;
      st.delta_cost = st.after.cost - st.model.cost;
      st.delta_bic = st.after.bic - st.model.bic;
    };
    if (!out.steps.empty()) {
      DiscoveryStep& last = out.steps.back();
      if (!out.refused.empty()) {
        // The certification refitted without the refused causes: the steps keep their own models.
      } else if (last.has_gain) {
        set_after(last);  // stopped at max_steps
      } else {
        last.model = exact;
        if (out.steps.size() >= 2 && out.steps[out.steps.size() - 2].has_gain) set_after(out.steps[out.steps.size() - 2]);
      }
    }
  }
  // What the final model leaves: its own time offset and extrinsics tested for constancy.
  if (extended_cache.problem && extended_cache.cov.ok && extended_cache.cov.factor) {
    const auto t_checks = std::chrono::steady_clock::now();
    EstimatorGraph& eg = extended_cache.problem->problem->graph();
    SyncExtended(fit->problem->graph(), &extended_cache);
    for (auto& f : FindUnexplainedStructure(eg, *extended_cache.cov.factor, HeldVariables(eg, fit->problem->graph()),
                                            features(*fit), options.alpha, &out.structure_checks,
                                            fit->profile.solver.num_threads))
      out.unexplained.push_back(std::move(f));
    out.structure_checks_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_checks).count();
  }
  if (profile.estimation.estimate_noise && !out.causes.empty()) {
    // The levels at the final model: an effect the starting model lacked showed up as noise of its
    // sensor there, so the causes' sigmas come from the levels that remain once they are modelled
    // (the steps' statistics keep the starting levels they were computed with).
    progress(0.97, "noise levels at the final model");
    const auto t_noise = std::chrono::steady_clock::now();
    fit = FitWithEstimatedNoise(dataset, std::move(fit), registry, fit_cb, profile);
    noise_levels = fit->report.noise_levels;
    out.final_noise_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_noise).count();
  }
  out.final_report = fit->report;
  out.final_report.noise_levels = noise_levels;
  out.final_report.noise_levels_used = !noise_levels.empty();
  out.final_analysis = out.steps.empty() ? AnalyzeResiduals(*fit->problem, dataset.imu) : out.steps.back().analysis;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress(1.0, "done");
  return out;
}

namespace {

void WriteFindings(JsonWriter& w, const std::vector<ResidualFinding>& findings) {
  w.BeginArray();
  for (const auto& f : findings) {
    w.BeginObject();
    w.Key("cause").Value(f.cause);
    w.Key("sensor").Value(f.sensor);
    w.Key("detail").Value(f.detail);
    w.EndObject();
  }
  w.EndArray();
}

void WriteSigma(JsonWriter& w, const ModelSnapshot& s) {
  w.BeginObject();
  w.Key("T_cam_imu_translation_m").Value(Eigen::MatrixXd(s.sigma_translation_m));
  w.Key("T_cam_imu_rotation_rad").Value(Eigen::MatrixXd(s.sigma_rotation_rad));
  w.Key("timeshift_cam_imu_s").Value(s.sigma_timeshift_s);
  w.EndObject();
}

void WriteConsistencyChecks(JsonWriter& w, const std::vector<ConsistencyCheck>& checks) {
  w.BeginArray();
  for (const ConsistencyCheck& c : checks) {
    w.BeginObject();
    w.Key("subject").Value(c.subject);
    w.Key("partition").Value(c.partition);
    w.Key("parts").Value(c.parts);
    w.Key("variables").Value(c.variables);
    w.Key("tested").Value(c.split.ok);
    if (c.split.ok) {
      w.Key("statistic").Value(c.split.statistic);
      w.Key("dof").Value(c.split.dof);
      w.Key("log10_p_value").Value(c.log10_p);
      w.Key("log10_p_adjusted").Value(c.log10_p_adjusted);
      w.Key("difference").BeginArray();
      for (const auto& d : c.split.difference) w.Value(Eigen::MatrixXd(d));
      w.EndArray();
      w.Key("difference_sigma").BeginArray();
      for (const auto& d : c.split.sigma) w.Value(Eigen::MatrixXd(d));
      w.EndArray();
    } else {
      w.Key("message").Value(c.split.message);
    }
    w.Key("consistent").Value(c.consistent);
    w.Key("description").Value(c.description);
    w.EndObject();
  }
  w.EndArray();
}

void WriteModel(JsonWriter& w, const ModelSnapshot& s) {
  w.BeginObject();
  w.Key("imu_model").Value(s.imu_model);
  w.Key("camera_error").Value(s.camera_error);
  w.Key("effects").Value(s.effects);
  w.EndObject();
}

}  // namespace

void WriteDiscoveryJson(const DiscoveryResult& r, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("steps").BeginArray();
  for (const DiscoveryStep& st : r.steps) {
    w.BeginObject();
    w.Key("model");
    WriteModel(w, st.model);
    w.Key("cost").Value(st.model.cost);
    w.Key("bic").Value(st.model.bic);
    w.Key("num_parameters").Value(st.model.num_parameters);
    w.Key("residuals");
    WriteResidualsJson(w, st.model.residuals);
    w.Key("T_cam_imu").Value(Eigen::MatrixXd(st.model.T_cam_imu.Matrix()));
    w.Key("timeshift_cam_imu").Value(st.model.timeshift_cam_imu_s);
    w.Key("sigma");
    WriteSigma(w, st.model);
    w.Key("candidates").BeginArray();
    for (const ScoreTestResult& c : st.candidates) {
      w.BeginObject();
      w.Key("effect").Value(c.effect);
      w.Key("statistic").Value(c.statistic);
      w.Key("dof").Value(c.dof);
      w.Key("p_value").Value(std::pow(10.0, c.log10_p));
      w.Key("log10_p_value").Value(c.log10_p);
      w.Key("log10_p_adjusted").Value(c.log10_p_adjusted);
      w.Key("predicted_gain").Value(c.predicted_gain);
      w.Key("predicted_step").BeginObject();
      for (const auto& [v, d] : c.predicted_step) w.Key(v).Value(Eigen::MatrixXd(d));
      w.EndObject();
      w.Key("predicted_step_sigma").BeginObject();
      for (const auto& [v, d] : c.step_sigma) w.Key(v).Value(Eigen::MatrixXd(d));
      w.EndObject();
      w.EndObject();
    }
    w.EndArray();
    w.Key("accepted");
    if (st.accepted.empty()) w.Null();
    else w.Value(st.accepted);
    w.Key("decision").Value(st.decision);
    w.Key("ambiguous_with").BeginArray();
    for (const auto& a : st.ambiguous) {
      w.BeginObject();
      w.Key("effect").Value(a.effect);
      w.Key("canonical_correlation").Value(a.overlap);
      w.Key("statistic").Value(a.statistic);
      w.EndObject();
    }
    w.EndArray();
    w.Key("refused_candidates").BeginArray();
    for (const auto& x : st.refused_candidates) {
      w.BeginObject();
      w.Key("effect").Value(x.effect);
      w.Key("reason").Value(x.reason);
      w.EndObject();
    }
    w.EndArray();
    w.Key("consistency_checks").BeginObject();
    for (const auto& [effect, checks] : st.prechecks) {
      w.Key(effect);
      WriteConsistencyChecks(w, checks);
    }
    w.EndObject();
    if (st.has_gain) {
      w.Key("acceptance_checks").BeginObject();
      w.Key("passed").Value(st.acceptance.passed);
      w.Key("predicted_gain").Value(st.acceptance.predicted_gain);
      w.Key("measured_gain").Value(st.acceptance.measured_gain);
      w.Key("gain_agrees").Value(st.acceptance.gain_agrees);
      w.Key("bic_improves").Value(st.acceptance.bic_improves);
      w.Key("consistency");
      WriteConsistencyChecks(w, st.acceptance.consistency);
      w.Key("reason").Value(st.acceptance.reason);
      w.EndObject();
    }
    w.Key("residual_analysis");
    WriteResidualAnalysisJson(w, st.analysis);
    if (st.has_gain) {
      w.Key("measured_gain").BeginObject();
      w.Key("delta_cost").Value(st.delta_cost);
      w.Key("delta_bic").Value(st.delta_bic);
      w.Key("rms_before");
      WriteResidualsJson(w, st.model.residuals);
      w.Key("rms_after");
      WriteResidualsJson(w, st.after.residuals);
      w.Key("sigma_before");
      WriteSigma(w, st.model);
      w.Key("sigma_after");
      WriteSigma(w, st.after);
      w.EndObject();
    }
    w.Key("wall_s").BeginObject();
    for (const auto& [stage, t] : st.wall_s) w.Key(stage).Value(t);
    w.EndObject();
    w.EndObject();
  }
  w.EndArray();
  w.Key("causes").Value(r.causes);
  w.Key("unexplained").BeginArray();
  for (const UnexplainedFinding& u : r.unexplained) {
    w.BeginObject();
    w.Key("sensor").Value(u.sensor);
    w.Key("signature").Value(u.signature);
    w.Key("log10_p_value").Value(u.log10_p);
    w.EndObject();
  }
  w.EndArray();
  w.Key("structure_checks");
  WriteConsistencyChecks(w, r.structure_checks);
  w.Key("cause_checks").BeginObject();
  for (const auto& [effect, checks] : r.cause_checks) {
    w.Key(effect);
    WriteConsistencyChecks(w, checks);
  }
  w.EndObject();
  w.Key("refused").BeginArray();
  for (const auto& x : r.refused) {
    w.BeginObject();
    w.Key("effect").Value(x.effect);
    w.Key("reason").Value(x.reason);
    w.EndObject();
  }
  w.EndArray();
  if (!r.certification.empty()) w.Key("certification").Value(r.certification);
  w.Key("other_findings");
  WriteFindings(w, r.final_analysis.findings);
  w.Key("wall_s").Value(r.wall_s);
  w.Key("start_fit_wall_s").Value(r.start_fit_wall_s);
  w.Key("final_fit_wall_s").Value(r.final_fit_wall_s);
  w.Key("final_noise_wall_s").Value(r.final_noise_wall_s);
  // The levels the steps were weighted with; the final model's are in final.noise_levels.
  w.Key("start_noise_levels").BeginObject();
  for (const auto& n : r.start_noise_levels) {
    w.Key(n.kind).BeginObject();
    w.Key("estimated").Value(n.estimated);
    w.Key("assumed").Value(n.assumed);
    w.Key("unit").Value(n.unit);
    w.EndObject();
  }
  w.EndObject();
  w.Key("final");
  WriteResultsJsonObject(w, r.final_report);
  w.EndObject();
  w.WriteFile(path);
}

namespace {

double Rms(const ModelSnapshot& s, const char* kind) {
  const auto it = s.residuals.find(kind);
  return it == s.residuals.end() ? NAN : it->second.rms;
}

std::string Number3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

std::string Percent(double before, double after) {
  char b[64];
  std::snprintf(b, sizeof b, "%+.1f %%", 100.0 * (after - before) / before);
  return b;
}

}  // namespace

std::string FormatDiscoverySummary(const DiscoveryResult& r) {
  std::ostringstream os;
  char buf[512];
  os << "vical model discovery\n";
  if (r.causes.empty() && r.unexplained.empty()) {
    os << "The starting model explains the data: no candidate effect is significant.\n";
  } else if (r.causes.empty()) {
    os << "No cause found, and the data are not explained: see \"Unexplained\" below.\n";
  } else {
    os << "Causes found, in order:";
    for (size_t i = 0; i < r.causes.size(); ++i) os << (i ? ", " : " ") << r.causes[i];
    os << "\n";
  }
  for (size_t i = 0; i < r.steps.size(); ++i) {
    const DiscoveryStep& st = r.steps[i];
    os << "\nStep " << i + 1 << ": model " << st.model.imu_model << " [";
    for (size_t k = 0; k < st.model.effects.size(); ++k) os << (k ? ", " : "") << st.model.effects[k];
    std::snprintf(buf, sizeof buf, "], cost %.1f, BIC %.1f\n", st.model.cost, st.model.bic);
    os << buf;
    std::snprintf(buf, sizeof buf, "  %-26s %10s %4s %12s %12s %14s\n", "candidate", "statistic", "dof", "log10 p",
                  "log10 p adj", "pred. gain");
    os << buf;
    for (const auto& c : st.candidates) {
      std::snprintf(buf, sizeof buf, "  %-26s %10.1f %4d %12.2f %12.2f %14.1f%s\n", c.effect.c_str(), c.statistic, c.dof,
                    c.log10_p, c.log10_p_adjusted, c.predicted_gain, c.effect == st.accepted ? "  <- accepted" : "");
      os << buf;
    }
    os << "  " << st.decision << "\n";
    os << "  time:";
    for (const auto& [stage, t] : st.wall_s) {
      std::snprintf(buf, sizeof buf, " %s %.1f s", stage.c_str(), t);
      os << buf;
    }
    if (st.has_gain) os << " (" << st.refit_iterations << " iterations, " << st.refit_method << ")";
    os << "\n";
    if (st.has_gain) {
      os << "  checks: predicted gain " << Number3(st.acceptance.predicted_gain) << ", measured "
         << Number3(st.acceptance.measured_gain) << (st.acceptance.gain_agrees ? " (agree)" : " (DISAGREE)") << ", BIC "
         << (st.acceptance.bic_improves ? "improves" : "WORSE") << "\n";
      for (const ConsistencyCheck& c : st.acceptance.consistency)
        os << "    " << (c.consistent ? "consistent   " : "INCONSISTENT ") << c.partition << ": " << c.description << "\n";
    }
    if (st.has_gain) {
      const auto it = r.effect_info.find(st.accepted);
      for (const char* sensor : {"gyroscope", "accelerometer"}) {
        const std::string c = DescribeCorrelations(st.analysis, sensor);
        if (!c.empty()) os << "  Evidence: " << c << "\n";
      }
      if (it != r.effect_info.end())
        os << "  Diagnosis: " << st.accepted << " (" << it->second.signature << "); modelling "
           << it->second.parameters << "\n";
      std::snprintf(buf, sizeof buf, "  measured gain: cost %.1f -> %.1f (%.1f), BIC %.1f -> %.1f\n", st.model.cost,
                    st.after.cost, st.delta_cost, st.model.bic, st.after.bic);
      os << buf;
      for (const char* kind : {"reprojection", "gyroscope", "accelerometer"}) {
        const double b = Rms(st.model, kind), a = Rms(st.after, kind);
        std::snprintf(buf, sizeof buf, "    %-13s RMS %.6g -> %.6g (%s)\n", kind, b, a, Percent(b, a).c_str());
        os << buf;
      }
      std::snprintf(buf, sizeof buf, "    translation sigma [mm] %.3f %.3f %.3f -> %.3f %.3f %.3f\n",
                    1e3 * st.model.sigma_translation_m.x(), 1e3 * st.model.sigma_translation_m.y(),
                    1e3 * st.model.sigma_translation_m.z(), 1e3 * st.after.sigma_translation_m.x(),
                    1e3 * st.after.sigma_translation_m.y(), 1e3 * st.after.sigma_translation_m.z());
      os << buf;
    }
  }
  if (!r.cause_checks.empty()) {
    os << "\nCertification: every accepted effect fitted on parts of the recording, the others free\n";
    for (const auto& [effect, checks] : r.cause_checks) {
      const bool ok = std::all_of(checks.begin(), checks.end(), [](const ConsistencyCheck& c) { return c.consistent; });
      os << "  " << effect << ": " << (ok ? "the same in every part" : "NOT the same in every part: refused") << "\n";
      for (const ConsistencyCheck& c : checks)
        os << "    " << (c.consistent ? "consistent   " : "INCONSISTENT ") << c.partition << ": " << c.description << "\n";
    }
  }
  if (!r.certification.empty()) os << "\n" << r.certification << "\n";
  if (!r.start_noise_levels.empty()) {
    os << "\nNoise levels from the data (estimated over assumed), at the starting model (the steps' weights)";
    os << (r.final_noise_wall_s > 0 ? " and at the final model (its sigmas):\n" : ":\n");
    for (const auto& n : r.start_noise_levels) {
      std::snprintf(buf, sizeof buf, "  %-13s %.3f", n.kind.c_str(), n.estimated / n.assumed);
      os << buf;
      for (const auto& f : r.final_report.noise_levels)
        if (f.kind == n.kind && r.final_noise_wall_s > 0) {
          std::snprintf(buf, sizeof buf, " -> %.3f", f.estimated / f.assumed);
          os << buf;
        }
      os << "\n";
    }
  }
  if (!r.unexplained.empty()) {
    os << "\nUnexplained (structure no accepted effect explains):\n";
    for (const auto& u : r.unexplained) os << "  " << u.sensor << ": " << u.signature << "\n";
  }
  if (!r.final_analysis.findings.empty()) {
    os << "\nOther findings (not model extensions), final model:\n";
    for (const auto& f : r.final_analysis.findings) os << "  " << f.cause << " (" << f.sensor << "): " << f.detail << "\n";
  }
  std::snprintf(buf, sizeof buf,
                "\nwall time %.1f s (starting fit %.1f s, certifying the causes %.1f s, structure checks %.1f s, "
                "converging the final model %.1f s%s%s, its noise levels %.1f s)\n",
                r.wall_s, r.start_fit_wall_s, r.certification_wall_s, r.structure_checks_wall_s, r.final_fit_wall_s,
                r.final_fit_method.empty() ? "" : ", ", r.final_fit_method.c_str(), r.final_noise_wall_s);
  os << buf;
  return os.str();
}

void WriteResidualAnalysisJson(JsonWriter& w, const ResidualAnalysis& a) {
  w.BeginObject();
  w.Key("axes").BeginArray();
  for (const AxisResiduals& ax : a.axes) {
    w.BeginObject();
    w.Key("sensor").Value(ax.sensor);
    w.Key("axis").Value(ax.axis);
    w.Key("n").Value(static_cast<long long>(ax.n));
    w.Key("rms").Value(ax.rms);
    w.Key("normalized_rms").Value(ax.normalized_rms);
    w.Key("outliers").Value(static_cast<long long>(ax.outliers));
    if (ax.ljung_box_lags > 0) {
      w.Key("lag1_autocorrelation").Value(ax.lag1_autocorrelation);
      w.Key("ljung_box").Value(ax.ljung_box);
      w.Key("ljung_box_lags").Value(ax.ljung_box_lags);
      w.Key("ljung_box_log10_p").Value(ax.ljung_box_log10_p);
    }
    if (!ax.spectrum.empty()) {
      w.Key("high_band_power").Value(ax.high_band_power);
      w.Key("spectrum").BeginArray();
      for (const auto& b : ax.spectrum) {
        w.BeginObject();
        w.Key("f_lo_hz").Value(b.f_lo_hz);
        w.Key("f_hi_hz").Value(b.f_hi_hz);
        w.Key("power").Value(b.power);
        w.EndObject();
      }
      w.EndArray();
    }
    if (!ax.correlations.empty()) {
      w.Key("correlations").BeginArray();
      for (const auto& c : ax.correlations) {
        w.BeginObject();
        w.Key("signal").Value(c.signal);
        w.Key("regressors").Value(c.regressors);
        w.Key("r2").Value(c.r2);
        w.Key("log10_p").Value(c.log10_p);
        w.EndObject();
      }
      w.EndArray();
    }
    w.EndObject();
  }
  w.EndArray();
  w.Key("findings");
  WriteFindings(w, a.findings);
  w.EndObject();
}

std::string DescribeCorrelations(const ResidualAnalysis& a, const std::string& sensor) {
  // A signal counts when it explains at least 1 % of an axis' residual variance with p < 1e-6.
  std::map<std::string, std::vector<std::pair<std::string, double>>> hits;  // signal -> (axis, r2)
  for (const AxisResiduals& ax : a.axes) {
    if (ax.sensor != sensor) continue;
    for (const auto& c : ax.correlations)
      if (c.r2 >= 0.01 && c.log10_p < -6) hits[c.signal].push_back({ax.axis, c.r2});
  }
  if (hits.empty()) return "";
  // Strongest signals first.
  std::vector<std::pair<double, std::string>> order;
  for (const auto& [signal, axes] : hits) {
    double best = 0;
    for (const auto& [axis, r2] : axes) best = std::max(best, r2);
    order.push_back({best, signal});
  }
  std::sort(order.rbegin(), order.rend());
  std::ostringstream os;
  os << "the " << sensor << " residual correlates with ";
  for (size_t i = 0; i < order.size() && i < 3; ++i) {
    const auto& axes = hits[order[i].second];
    os << (i ? "; with " : "") << order[i].second << " on the ";
    for (size_t k = 0; k < axes.size(); ++k) os << (k ? (k + 1 == axes.size() ? " and " : ", ") : "") << axes[k].first;
    os << (axes.size() > 1 ? " axes" : " axis") << " (R^2";
    for (const auto& [axis, r2] : axes) os << " " << Number3(r2);
    os << ")";
  }
  return os.str();
}

void WriteResidualPlots(const ResidualAnalysis& a, const std::string& dir, const std::string& prefix) {
  const char* colors[3] = {"#d62728", "#2ca02c", "#1f77b4"};
  const char* axes[3] = {"x", "y", "z"};
  for (const auto& s : a.series) {
    const std::string base = dir + "/" + prefix + "-" + s.sensor;
    const std::string unit = s.sensor == "gyroscope" ? "rad/s" : "m/s^2";
    // Whitened residuals over time.
    std::vector<PlotSeries> res(3);
    for (int k = 0; k < 3; ++k) {
      res[k].label = axes[k];
      res[k].color = colors[k];
      res[k].x = s.t_s;
      for (const auto& r : s.whitened) res[k].y.push_back(r[k]);
    }
    WriteSvgPlot(base + "-residuals.svg", res, {s.sensor + " residuals (whitened) over time", "time [s]", "residual / sigma"});
    // Predicted versus measured, first 10 s.
    std::vector<PlotSeries> pm;
    for (int k = 0; k < 3; ++k) {
      PlotSeries m, p;
      m.label = std::string("measured ") + axes[k];
      p.label = std::string("predicted ") + axes[k];
      m.color = colors[k];
      p.color = "#000000";
      for (size_t i = 0; i < s.t_s.size() && s.t_s[i] <= 10.0; ++i) {
        m.x.push_back(s.t_s[i]);
        p.x.push_back(s.t_s[i]);
        m.y.push_back(s.measured[i][k]);
        p.y.push_back(s.predicted[i][k]);
      }
      pm.push_back(m);
      pm.push_back(p);
    }
    WriteSvgPlot(base + "-predicted-vs-measured.svg", pm,
                 {s.sensor + ": the model's prediction and the measurement (first 10 s)", "time [s]", unit, false, false,
                  900, 360});
    // Histogram of whitened residuals against the unit Gaussian.
    std::vector<double> z;
    for (const auto& r : s.whitened)
      for (int k = 0; k < 3; ++k) z.push_back(r[k]);
    const int bins = 60;
    const double lo = -5, hi = 5, width = (hi - lo) / bins;
    PlotSeries h, gauss;
    h.label = "residuals";
    h.steps = true;
    gauss.label = "unit Gaussian";
    gauss.color = "#000000";
    std::vector<double> count(bins, 0.0);
    for (double v : z) {
      const int b = static_cast<int>(std::floor((v - lo) / width));
      if (b >= 0 && b < bins) count[b] += 1;
    }
    for (int b = 0; b < bins; ++b) {
      const double x = lo + (b + 0.5) * width;
      h.x.push_back(x);
      h.y.push_back(count[b] / (z.size() * width));
      gauss.x.push_back(x);
      gauss.y.push_back(std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI));
    }
    WriteSvgPlot(base + "-histogram.svg", {h, gauss}, {s.sensor + " whitened residuals: histogram and unit Gaussian", "residual / sigma", "density"});
  }
  // Spectra per IMU sensor.
  for (const char* sensor : {"gyroscope", "accelerometer"}) {
    std::vector<PlotSeries> sp;
    for (const AxisResiduals& ax : a.axes) {
      if (ax.sensor != sensor || ax.spectrum.empty()) continue;
      PlotSeries p;
      p.label = ax.axis;
      p.color = colors[ax.axis == "x" ? 0 : ax.axis == "y" ? 1 : 2];
      for (const auto& b : ax.spectrum) {
        p.x.push_back(std::sqrt(b.f_lo_hz * b.f_hi_hz));
        p.y.push_back(b.power);
      }
      sp.push_back(p);
    }
    if (sp.empty()) continue;
    PlotSeries one;
    one.label = "white, unit variance";
    one.color = "#000000";
    one.x = {sp[0].x.front(), sp[0].x.back()};
    one.y = {1.0, 1.0};
    sp.push_back(one);
    WriteSvgPlot(dir + "/" + prefix + "-" + sensor + "-spectrum.svg", sp,
                 {std::string(sensor) + " residual spectrum (whitened)", "frequency [Hz]", "power", true, true});
  }
}

}  // namespace vical
