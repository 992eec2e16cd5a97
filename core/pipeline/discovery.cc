#include "core/pipeline/discovery.h"

#include "core/pipeline/extended_model.h"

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

}  // namespace vical
