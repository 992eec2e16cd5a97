#include "core/pipeline/discovery.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <sstream>

#include "core/pipeline/extended_model.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/model_space.h"
#include "core/pipeline/rig.h"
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

// The `unexplained` finding of a candidate refused by its checks.
UnexplainedFinding RefusalFinding(const std::string& sensor, const std::string& effect, const std::string& evidence,
                                  const std::string& reason, double log10_p) {
  return {sensor,
          "the " + sensor + " residuals have structure along " + effect + evidence + ", but " + effect +
              " is not its cause: " + reason,
          log10_p};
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

// Score tests of `candidates` against the current fit. If the extended model's information matrix
// is singular (some candidates not identifiable together), each candidate is tested on its own
// extension.
std::vector<ScoreTestResult> TestCandidates(const Dataset& dataset, const FittedCalibration& fit,
                                            const std::string& extended_model, const std::set<std::string>& current_imu,
                                            const std::vector<std::string>& candidates, const PluginRegistry& registry,
                                            ExtendedModel* cache, std::vector<std::string>* notes) {
  const RunCallbacks quiet;  // the starting fit already gave this data's warnings
  const std::set<std::string> camera_effects = CameraErrorEffects(registry, fit.profile);
  const std::set<std::string> sensor_effects = SensorPluginEffects(registry);
  auto build = [&](const std::vector<std::string>& effects) {
    std::set<std::string> imu = current_imu;
    OtherEffects other = OtherEffectsOf(fit.profile);
    for (const auto& e : effects) AddEffect(e, camera_effects, &imu, &other, sensor_effects);
    return BuildCalibration(dataset, ProfileWith(fit.profile, extended_model, other, imu, registry, /*most_general=*/true),
                            registry, quiet, &fit);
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
    // The camera error's effects a score test can see (an effect held away from its neutral value
    // in the extended model would move every other candidate's linearisation point).
    const std::set<std::string> testable = ScoreTestableCameraEffects(registry, fit.profile);
    for (const auto& e : testable)
      if (std::find(all.begin(), all.end(), e) == all.end()) all.push_back(e);
    for (const auto& [name, effects] : OtherEffectsOf(fit.profile).further_imus)
      for (const auto& e : ModelEffects(registry, ModelWith(registry, effects, /*fewest=*/false)))
        if (std::find(all.begin(), all.end(), name + "." + e) == all.end()) all.push_back(name + "." + e);
    for (const auto& e : FurtherCameraEffects(dataset, fit.rig, RigClocks(dataset, fit.rig, fit.profile), testable))
      if (std::find(all.begin(), all.end(), e) == all.end()) all.push_back(e);
    for (const EffectInfo& e : SensorStreamEffects(dataset, registry))
      if (std::find(all.begin(), all.end(), e.name) == all.end()) all.push_back(e.name);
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

// One discovery, in the phases Discover() runs in order:
//   1. KnowTheEffects      every effect a registered plugin can add, and the candidates asked for
//   2. FitStartingModel    the profile's model (with the noise levels the data show, if asked)
//   3. Step, repeated      score tests of the candidates at the current model; the most significant
//                          one refitted and checked, accepted as a cause or refused (the next tried)
//   4. CertifyCauses       every cause the same effect in every part of the recording, together
//   5. ConvergeFinalModel  iterated to the profile's tolerance, exact covariance
//   6. TestWhatRemains     the final model's time offset and extrinsics tested for constancy
//   7. NoiseAtFinalModel   the noise levels re-estimated once the causes are modelled
class DiscoveryRun {
 public:
  DiscoveryRun(const Dataset& dataset, const Profile& profile, const PluginRegistry& registry,
               const DiscoveryOptions& options, const RunCallbacks& cb)
      : dataset_(dataset), profile_(profile), registry_(registry), options_(options), cb_(cb),
        t0_(std::chrono::steady_clock::now()) {
    // Warnings are passed on once each: refits of the same data repeat the data's warnings.
    fit_cb_.warn = [this](const std::string& w) {
      if (warned_.insert(w).second && cb_.warn) cb_.warn(w);
    };
    fit_cb_.stop = cb.stop;
    fit_cb_.iteration = cb.iteration;
  }
  DiscoveryRun(const DiscoveryRun&) = delete;
  DiscoveryRun& operator=(const DiscoveryRun&) = delete;

  void KnowTheEffects() {
    out_.effect_info[kTimeOffset] = TimeOffsetInfo();
    std::map<std::string, EffectInfo> imu_effects;
    for (const std::string& m : registry_.Names(PluginKind::kImuModel))
      for (const EffectInfo& e : registry_.CreateImuModel(m)->DescribeEffects()) out_.effect_info[e.name] = imu_effects[e.name] = e;
    for (const EffectInfo& e : registry_.CreateCameraError(profile_.model.camera_error)->DescribeEffects())
      out_.effect_info[e.name] = e;
    // A rig's further cameras' and IMUs' effects, named for them.
    if (profile_.data.cameras.size() > 1 || (profile_.data.cameras.size() == 1 && profile_.data.cameras[0] == "all")) {
      std::vector<std::string> further;
      if (profile_.data.cameras[0] == "all")
        for (size_t k = 1; k < dataset_.cameras.size(); ++k) further.push_back(dataset_.cameras[k].name);
      else
        further.assign(profile_.data.cameras.begin() + 1, profile_.data.cameras.end());
      for (const EffectInfo& info : registry_.CreateCameraError(profile_.model.camera_error)->DescribeEffects())
        for (const std::string& camera : further) {
          EffectInfo e = info;
          e.name = camera + "." + info.name;
          e.parameters = info.parameters + " of " + camera;
          out_.effect_info[e.name] = e;
        }
    }
    for (size_t i = 1; i < profile_.data.imus.size(); ++i)
      for (const auto& [name, info] : imu_effects) {
        EffectInfo e = info;
        e.name = profile_.data.imus[i] + "." + name;
        e.parameters = info.parameters + " of " + profile_.data.imus[i];
        out_.effect_info[e.name] = e;
      }
    for (const EffectInfo& e : SensorStreamEffects(dataset_, registry_)) out_.effect_info[e.name] = e;
    std::vector<std::string> untestable;
    ScoreTestableCameraEffects(registry_, profile_, &untestable);
    if (cb_.warn)
      for (const std::string& why : untestable) cb_.warn("discovery leaves out " + why);
    for (const auto& c : options_.candidates)
      if (!out_.effect_info.count(c)) {
        std::string known;
        for (const auto& [name, info] : out_.effect_info) known += (known.empty() ? "" : ", ") + name;
        VICAL_THROW("discovery: unknown candidate effect '" << c << "' (known: " << known << ")");
      }
  }

  void FitStartingModel() {
    Progress(0.0, "fitting the starting model");
    // The starting fit's covariance is deferred: the extended model of the first score tests is
    // linearised at the same estimate, so conditioning its covariance gives the starting model's
    // covariance exactly, without a second factorisation.
    fit_ = BuildCalibration(dataset_, profile_, registry_, fit_cb_);
    covariance_pending_ = true;
    if (profile_.estimation.estimate_noise) {
      // Every statistic and sigma rests on the sensors' weights: the starting model is weighted with
      // the noise levels the data show (as `calibrate` does), and every later model inherits them.
      OptimiseCalibration(dataset_, fit_.get(), fit_cb_);
      fit_ = FitWithEstimatedNoise(dataset_, std::move(fit_), registry_, fit_cb_, profile_);
      noise_levels_ = out_.start_noise_levels = fit_->report.noise_levels;
      covariance_pending_ = false;
    } else {
      OptimiseCalibration(dataset_, fit_.get(), fit_cb_, nullptr, /*defer_covariance=*/true);
    }
    start_profile_ = fit_->profile;  // effects resolved between IMU model and camera error
    out_.start_fit_wall_s = Since(t0_);
  }

  // One step at the current model; false once discovery has decided to stop (the step recorded).
  bool Step(int step) {
    ThrowIfStopped(cb_.stop, "at discovery step " + std::to_string(step + 1));
    DiscoveryStep st;
    auto t_stage = std::chrono::steady_clock::now();
    st.analysis = AnalyzeResiduals(*fit_->problem, dataset_.imu);
    st.wall_s["analysis"] = Since(t_stage);
    const std::set<std::string> current_imu(fit_->profile.model.imu_effects.begin(), fit_->profile.model.imu_effects.end());
    const std::string extended = ModelWith(registry_, current_imu, /*fewest=*/false);
    const std::vector<std::string> candidates = CandidatesAt(current_imu, extended);
    if (candidates.empty()) {
      EnsureCovariance();
      st.model = Snapshot(fit_->report);
      st.decision = "no effect left to test: the model has every effect the registered plugins provide";
      return Record(std::move(st), false);
    }
    Progress(static_cast<double>(step) / options_.max_steps,
             "step " + std::to_string(step + 1) + ": testing " + std::to_string(candidates.size()) + " candidates");
    std::vector<std::string> notes;
    t_stage = std::chrono::steady_clock::now();
    st.candidates = TestCandidates(dataset_, *fit_, extended.empty() ? fit_->profile.model.imu_model : extended,
                                   current_imu, candidates, registry_, &extended_, &notes);
    st.wall_s["score tests"] = Since(t_stage);
    EnsureCovariance();
    st.model = Snapshot(fit_->report);
    std::sort(st.candidates.begin(), st.candidates.end(), [](const ScoreTestResult& a, const ScoreTestResult& b) {
      return a.log10_p != b.log10_p ? a.log10_p < b.log10_p : a.statistic / a.dof > b.statistic / b.dof;
    });
    const std::vector<const ScoreTestResult*> significant = Significant(st);
    std::ostringstream why;
    for (const auto& n : notes) why << n << "; ";
    if (significant.empty()) {
      ExplainNoneSignificant(st, &why);
      st.decision = why.str();
      return Record(std::move(st), false);
    }
    std::unique_ptr<FittedCalibration> next;
    const ScoreTestResult* chosen = TryInTurn(significant, current_imu, extended, step, &st, &next);
    for (const auto& r : st.refused_candidates)
      why << "refused " << r.effect << " (significant, but not its cause: " << r.reason << "); ";
    if (!chosen) {
      // The significant candidates tried only absorb something else: none of the above.
      why << "no candidate tried is the cause: the residuals have structure that no candidate explains";
      RecordRefusedAsUnexplained(st);
      st.decision = why.str();
      return Record(std::move(st), false);
    }
    st.accepted = chosen->effect;
    why << "accepted " << chosen->effect << ": statistic " << chosen->statistic << " on " << chosen->dof
        << " dof, adjusted p = 10^" << chosen->log10_p_adjusted << ", predicted gain " << chosen->predicted_gain;
    NameAmbiguousCandidates(*chosen, significant, &st, &why);
    st.decision = why.str();
    st.has_gain = true;
    st.delta_cost = st.after.cost - st.model.cost;
    st.delta_bic = st.after.bic - st.model.bic;
    out_.causes.push_back(st.accepted);
    out_.cause_statistic[st.accepted] = chosen->statistic;
    Record(std::move(st), true);
    fit_ = std::move(next);
    return true;
  }

  // Certifies the causes at the model that has all of them: each must be the same effect in every
  // part of the recording (effect_checks.h), with the others free. Those that are not are refused
  // (each an `unexplained` finding: their sensors' residuals have structure that they do not
  // explain) and the model is refitted without them, their parameters back at neutral; at most
  // three rounds.
  void CertifyCauses() {
    ThrowIfStopped(cb_.stop, "before certifying the causes");
    if (out_.causes.empty()) return;
    if (!extended_.HasInformation()) {
      out_.certification = "not certified: the extended model's information is not available";
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    EstimatorGraph& eg = extended_.problem->problem->graph();
    const std::set<std::string> camera_effects = CameraErrorEffects(registry_, start_profile_);
    for (int round = 0; round < 3; ++round) {
      const EstimatorGraph& g = fit_->problem->graph();
      SyncExtended(g, &extended_);
      const std::vector<std::string> held = HeldVariables(eg, g);
      std::vector<std::string> keep, refused;
      std::vector<ConsistencySubject> subjects;
      for (const std::string& cause : out_.causes) {
        const auto vars = CandidateVariables(*extended_.problem, {cause}).front().variables;
        subjects.push_back({cause, vars, out_.cause_statistic[cause], PartitionsFor(eg, vars)});
      }
      auto all_checks = CheckConsistencyOfEach(eg, *extended_.cov.factor, held, subjects, kPartitions, Features(*fit_),
                                               options_.alpha, 4, fit_->profile.solver.num_threads,
                                               options_.max_relative_inconsistency);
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
        out_.cause_checks[cause] = std::move(checks);
        if (why.empty()) {
          keep.push_back(cause);
          continue;
        }
        refused.push_back(cause);
        out_.refused.push_back({cause, why});
        out_.unexplained.push_back(RefusalFinding(SensorsOf(eg, vars), cause, "", why, evidence));
      }
      if (refused.empty()) break;
      // Refit without the refused ones, their parameters back at neutral.
      out_.causes = keep;
      std::set<std::string> imu;
      OtherEffects other = OtherEffectsOf(start_profile_);
      for (const auto& e : start_profile_.model.imu_effects) imu.insert(e);
      for (const auto& e : keep) AddEffect(e, camera_effects, &imu, &other, SensorPluginEffects(registry_));
      const std::string model = ModelWith(registry_, imu, /*fewest=*/true);
      VICAL_CHECK(!model.empty());
      auto next =
          BuildCalibration(dataset_, ProfileWith(start_profile_, model, other, imu, registry_), registry_, fit_cb_, fit_.get());
      for (const CandidateEffect& e : CandidateVariables(*extended_.problem, refused))
        for (const std::string& name : e.variables) {
          const Variable* v = next->problem->graph().Find(name);  // its data are the model's to write
          const auto it = extended_.neutral.find(name);
          if (v && it != extended_.neutral.end()) std::copy(it->second.begin(), it->second.end(), v->data);
        }
      const bool fixed = RefitOnExtended(dataset_, &extended_, next.get(), options_.refit_function_tolerance, false, fit_cb_);
      if (!fixed) OptimiseCalibration(dataset_, next.get(), fit_cb_, &extended_.cov);
      fit_ = std::move(next);
    }
    out_.certification_wall_s = Since(t0);
  }

  // The final model, iterated to convergence with the profile's solver settings, exact covariance;
  // the last steps' "after" models are that one.
  void ConvergeFinalModel() {
    if (fit_->covariance_exact && fit_->profile.solver.function_tolerance == profile_.solver.function_tolerance) return;
    fit_->profile.solver = profile_.solver;
    Progress(0.95, "converging the final model");
    const auto t_final = std::chrono::steady_clock::now();
    // With the noise levels estimated at the final model next, its exact factorisation is kept
    // for their traces (NoiseAtFinalModel) instead of being made again there.
    const bool keep = profile_.estimation.estimate_noise && !out_.causes.empty();
    const bool fixed =
        RefitOnExtended(dataset_, &extended_, fit_.get(), profile_.solver.function_tolerance, true, fit_cb_, keep);
    if (!fixed) OptimiseCalibration(dataset_, fit_.get(), fit_cb_);
    out_.final_fit_method = fixed ? "fixed-information Gauss-Newton, certified with the exact information"
                                  : "Levenberg-Marquardt";
    out_.final_fit_wall_s = Since(t_final);
    const ModelSnapshot exact = Snapshot(fit_->report);
    auto set_after = [&](DiscoveryStep& st) {
      st.after = exact;
      st.delta_cost = st.after.cost - st.model.cost;
      st.delta_bic = st.after.bic - st.model.bic;
    };
    if (out_.steps.empty()) return;
    DiscoveryStep& last = out_.steps.back();
    if (!out_.refused.empty()) {
      // The certification refitted without the refused causes: the steps keep their own models.
    } else if (last.has_gain) {
      set_after(last);  // stopped at max_steps
    } else {
      last.model = exact;
      if (out_.steps.size() >= 2 && out_.steps[out_.steps.size() - 2].has_gain) set_after(out_.steps[out_.steps.size() - 2]);
    }
  }

  // What the final model leaves: its own time offset and extrinsics tested for constancy.
  void TestWhatRemains() {
    if (!extended_.HasInformation()) return;
    const auto t_checks = std::chrono::steady_clock::now();
    EstimatorGraph& eg = extended_.problem->problem->graph();
    SyncExtended(fit_->problem->graph(), &extended_);
    for (auto& f : FindUnexplainedStructure(eg, *extended_.cov.factor, HeldVariables(eg, fit_->problem->graph()),
                                            Features(*fit_), options_.alpha, &out_.structure_checks,
                                            fit_->profile.solver.num_threads))
      out_.unexplained.push_back(std::move(f));
    out_.structure_checks_wall_s = Since(t_checks);
  }

  // The levels at the final model: an effect the starting model lacked showed up as noise of its
  // sensor there, so the causes' sigmas come from the levels that remain once they are modelled
  // (the steps' statistics keep the starting levels they were computed with).
  void NoiseAtFinalModel() {
    if (!profile_.estimation.estimate_noise || out_.causes.empty()) return;
    Progress(0.97, "noise levels at the final model");
    const auto t_noise = std::chrono::steady_clock::now();
    fit_ = FitWithEstimatedNoise(dataset_, std::move(fit_), registry_, fit_cb_, profile_);
    noise_levels_ = fit_->report.noise_levels;
    out_.final_noise_wall_s = Since(t_noise);
  }

  DiscoveryResult Finish() {
    out_.final_report = fit_->report;
    out_.final_report.noise_levels = noise_levels_;
    out_.final_report.noise_levels_used = !noise_levels_.empty();
    out_.final_analysis = out_.steps.empty() ? AnalyzeResiduals(*fit_->problem, dataset_.imu) : out_.steps.back().analysis;
    // The final report's plots from its own estimate: the last step's analysis was made before the
    // noise levels were estimated again at the final model (NoiseAtFinalModel), with the older
    // sigmas, and would not match final/results.json.
    out_.final_report.plots = CalibrationPlots(dataset_, *fit_);
    out_.final_report.camera_findings = CameraErrorFindingsOf(dataset_, *fit_);
    out_.wall_s = Since(t0_);
    Progress(1.0, "done");
    return std::move(out_);
  }

 private:
  static double Since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  void Progress(double f, const std::string& msg) const {
    if (cb_.progress) cb_.progress({"discover", f, msg});
  }
  // Records the step and passes it to the caller; returns `go_on`.
  bool Record(DiscoveryStep st, bool go_on) {
    out_.steps.push_back(std::move(st));
    if (cb_.discovery_step) cb_.discovery_step(out_.steps.back());
    return go_on;
  }

  void EnsureCovariance() {
    if (!covariance_pending_) return;
    covariance_pending_ = false;
    const auto t0 = std::chrono::steady_clock::now();
    CovarianceResult cov;
    if (extended_.cov.ok) cov = ConditionalCovariance(extended_.cov, fit_->problem->graph());
    if (!cov.ok) cov = ComputeCovariance(fit_->problem->graph());
    fit_->report.stage_wall_s["covariance"] = Since(t0);
    SetCovariance(dataset_, fit_.get(), std::move(cov), true, fit_cb_);
  }

  // What the partitions split on, per factor of the extended graph: computed once, from the first
  // model checked (the trajectory, image rows and distances move by far less between the models
  // than the halves' medians care about).
  const FactorFeatures& Features(const FittedCalibration& at) {
    if (!features_)
      features_ = ComputeFactorFeatures(dataset_, at.camera_index, *at.problem, extended_.problem->problem->graph());
    return *features_;
  }

  // The effects the current model lacks and a registered plugin offers (as far as the options'
  // candidates allow): the time offset, the extended IMU model's, the camera error's.
  std::vector<std::string> CandidatesAt(const std::set<std::string>& current_imu, const std::string& extended) const {
    std::vector<std::string> candidates;
    if (!fit_->profile.model.time_offset) candidates.push_back(kTimeOffset);
    if (!extended.empty())
      for (const std::string& e : ModelEffects(registry_, extended))
        if (!current_imu.count(e)) candidates.push_back(e);
    const OtherEffects current_other = OtherEffectsOf(fit_->profile);
    const std::set<std::string> camera_effects = ScoreTestableCameraEffects(registry_, fit_->profile);
    for (const std::string& e : camera_effects)
      if (!current_other.camera.count(e)) candidates.push_back(e);
    // A rig's further cameras' own effects ("cam1.<effect>").
    for (const std::string& e :
         FurtherCameraEffects(dataset_, fit_->rig, RigClocks(dataset_, fit_->rig, fit_->profile), camera_effects))
      if (!current_other.camera.count(e)) candidates.push_back(e);
    // The sensor plugins' streams' effects ("mag-soft-iron", "mag1.mag-soft-iron").
    for (const EffectInfo& e : SensorStreamEffects(dataset_, registry_))
      if (!current_other.sensor.count(e.name)) candidates.push_back(e.name);
    // A rig's further IMUs: the effects of the most general IMU model each lacks ("imu1.<effect>").
    for (const auto& [name, effects] : current_other.further_imus)
      for (const std::string& e : ModelEffects(registry_, ModelWith(registry_, effects, /*fewest=*/false)))
        if (!effects.count(e)) candidates.push_back(name + "." + e);
    if (!options_.candidates.empty())
      candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                      [&](const std::string& e) {
                                        return std::find(options_.candidates.begin(), options_.candidates.end(), e) ==
                                               options_.candidates.end();
                                      }),
                       candidates.end());
    return candidates;
  }

  // The candidates significant at alpha (Holm-adjusted), predicting at least the practical gain and
  // not refused before, most significant first.
  std::vector<const ScoreTestResult*> Significant(const DiscoveryStep& st) const {
    const double log10_alpha = std::log10(options_.alpha);
    const double min_gain = options_.min_relative_gain * st.model.cost;
    std::vector<const ScoreTestResult*> significant;
    for (const auto& c : st.candidates)
      if (c.log10_p_adjusted <= log10_alpha && c.predicted_gain >= min_gain && !excluded_.count(c.effect))
        significant.push_back(&c);
    return significant;
  }

  void ExplainNoneSignificant(const DiscoveryStep& st, std::ostringstream* why) const {
    if (st.candidates.empty()) {
      *why << "no candidate could be tested";
      return;
    }
    const double log10_alpha = std::log10(options_.alpha);
    const double min_gain = options_.min_relative_gain * st.model.cost;
    const auto& b = st.candidates.front();
    if (b.log10_p_adjusted > log10_alpha)
      *why << "no candidate is significant: the strongest, " << b.effect << ", has adjusted p = 10^"
           << b.log10_p_adjusted << " > " << options_.alpha;
    else if (excluded_.count(b.effect))
      *why << "the significant candidates were refused at earlier steps";
    else
      *why << "the significant candidates predict a gain below the practical minimum (" << min_gain << " = "
           << options_.min_relative_gain << " x cost): " << b.effect << " predicts " << b.predicted_gain;
  }

  // The most significant candidate must be the same effect in every part of the recording (tested
  // before its refit), then be refitted and deliver its predicted gain and improve the BIC
  // (effect_checks.h); if it does not, the next one is tried (at most options.max_tries_per_step), and a refused candidate is not
  // tried again. Returns the accepted one (its refit in *next, st->after and st->acceptance set),
  // or nullptr.
  const ScoreTestResult* TryInTurn(const std::vector<const ScoreTestResult*>& significant,
                                   const std::set<std::string>& current_imu, const std::string& extended, int step,
                                   DiscoveryStep* st, std::unique_ptr<FittedCalibration>* next) {
    const CovarianceResult* cov_from =
        extended_.problem && extended_.cov.ok && extended_.imu_model == extended ? &extended_.cov : nullptr;
    const std::set<std::string> camera_effects = CameraErrorEffects(registry_, fit_->profile);
    const OtherEffects current_other = OtherEffectsOf(fit_->profile);
    for (size_t k = 0; k < significant.size() && static_cast<int>(k) < options_.max_tries_per_step; ++k) {
      const ScoreTestResult* c = significant[k];
      std::set<std::string> imu = current_imu;
      OtherEffects other = current_other;
      AddEffect(c->effect, camera_effects, &imu, &other, SensorPluginEffects(registry_));
      const std::string model = ModelWith(registry_, imu, /*fewest=*/true);
      VICAL_CHECK(!model.empty());
      // Intermediate refits stop at options.refit_function_tolerance; the final model is iterated to
      // the profile's tolerance (ConvergeFinalModel). The refit's sigmas come from the extended
      // model's covariance (conditioned on the candidates still held neutral).
      Profile refit_profile = ProfileWith(fit_->profile, model, other, imu, registry_);
      refit_profile.solver.function_tolerance =
          std::max(profile_.solver.function_tolerance, options_.refit_function_tolerance);
      auto trial = BuildCalibration(dataset_, refit_profile, registry_, fit_cb_, fit_.get());

      // Constancy first, at the current estimate with the candidate free at neutral: the efficient
      // score of the parts' differences takes out the candidate's own gradient (SplitScoreTests),
      // so it is the refit's test up to the nonlinearity of one fixed-information step, and a
      // candidate that is not one effect is refused without its refit.
      auto t_stage = std::chrono::steady_clock::now();
      std::vector<ConsistencyCheck> consistency;
      if (extended_.HasInformation()) {
        EstimatorGraph& eg = extended_.problem->problem->graph();
        SyncExtended(trial->problem->graph(), &extended_);
        // The other candidates stay neutral: freeing them here, far from their optimum, made the
        // test read the extended model's fixed information against the current Jacobians (on EuRoC
        // every effect then looked inconsistent). A second real effect not yet modelled biases the
        // parts by a small fraction of the tested effect (0.04-0.08 for two effects at once), which
        // the relative criterion allows; the certification at the final model has all causes fitted.
        const std::vector<std::string> held = HeldVariables(eg, trial->problem->graph());
        const auto vars = CandidateVariables(*extended_.problem, {c->effect}).front().variables;
        consistency = CheckConsistency(eg, *extended_.cov.factor, held, c->effect, vars, PartitionsFor(eg, vars),
                                       Features(*trial), options_.alpha, 4, trial->profile.solver.num_threads,
                                       c->statistic, options_.max_relative_inconsistency);
      }
      st->wall_s["checks"] += Since(t_stage);
      const std::string inconsistent = InconsistencyReason(consistency);
      if (!inconsistent.empty()) {
        st->prechecks[c->effect] = std::move(consistency);
        st->refused_candidates.push_back({c->effect, inconsistent});
        excluded_.insert(c->effect);
        continue;
      }

      Progress((step + 0.5) / options_.max_steps, "step " + std::to_string(step + 1) + ": refitting with " + c->effect);
      t_stage = std::chrono::steady_clock::now();
      // The refit iterates on the extended model's graph with its factorised information (a few
      // evaluations of the factors); Levenberg-Marquardt takes over where that does not apply.
      const bool fixed = cov_from && RefitOnExtended(dataset_, &extended_, trial.get(),
                                                     refit_profile.solver.function_tolerance, false, fit_cb_);
      if (!fixed) OptimiseCalibration(dataset_, trial.get(), fit_cb_, cov_from);
      st->wall_s["refit"] += Since(t_stage);
      st->refit_iterations = trial->report.solver.iterations;
      st->refit_method = fixed ? "fixed-information Gauss-Newton" : "Levenberg-Marquardt";
      const ModelSnapshot after = Snapshot(trial->report);
      AcceptanceCheck acceptance =
          CheckAcceptance(c->effect, c->predicted_gain, after.cost - st->model.cost, after.bic - st->model.bic, consistency);
      st->prechecks[c->effect] = acceptance.consistency;
      if (acceptance.passed) {
        *next = std::move(trial);
        st->acceptance = std::move(acceptance);
        st->after = after;
        return c;
      }
      st->refused_candidates.push_back({c->effect, acceptance.reason});
      excluded_.insert(c->effect);
    }
    return nullptr;
  }

  // Each candidate refused at this step is an `unexplained` finding: its sensors' residuals have
  // structure along it that it does not explain.
  void RecordRefusedAsUnexplained(const DiscoveryStep& st) {
    for (const auto& r : st.refused_candidates) {
      const auto it = std::find_if(st.candidates.begin(), st.candidates.end(),
                                   [&](const ScoreTestResult& c) { return c.effect == r.effect; });
      out_.unexplained.push_back(RefusalFinding(
          SensorsOf(extended_.problem->problem->graph(),
                    CandidateVariables(*extended_.problem, {r.effect}).front().variables),
          r.effect,
          " (statistic " + std::to_string(static_cast<long>(it->statistic)) + " on " + std::to_string(it->dof) +
              " dof)",
          r.reason, it->log10_p_adjusted));
    }
  }

  // Candidates whose signature this data cannot tell apart from the accepted one's are named, with
  // how far their statistics are apart, rather than passed over silently.
  void NameAmbiguousCandidates(const ScoreTestResult& chosen, const std::vector<const ScoreTestResult*>& significant,
                               DiscoveryStep* st, std::ostringstream* why) const {
    if (!extended_.cov.ok) return;
    const auto mine = CandidateVariables(*extended_.problem, {chosen.effect}).front().variables;
    for (const ScoreTestResult* o : significant) {
      if (o == &chosen) continue;
      const auto theirs = CandidateVariables(*extended_.problem, {o->effect}).front().variables;
      const double overlap = SignatureOverlap(extended_.cov, mine, theirs);
      if (overlap < options_.ambiguous_overlap) continue;
      st->ambiguous.push_back({o->effect, overlap, o->statistic});
      char b[256];
      std::snprintf(b, sizeof b,
                    "; %s leaves nearly the same signature (canonical correlation %.3f): its statistic %.1f on %d dof "
                    "against %.1f on %d, log10 p %.1f against %.1f",
                    o->effect.c_str(), overlap, o->statistic, o->dof, chosen.statistic, chosen.dof, o->log10_p,
                    chosen.log10_p);
      *why << b;
    }
  }

  const Dataset& dataset_;
  const Profile& profile_;
  const PluginRegistry& registry_;
  const DiscoveryOptions& options_;
  const RunCallbacks& cb_;
  const std::chrono::steady_clock::time_point t0_;
  RunCallbacks fit_cb_;  // for the fits: warnings once each, the caller's stop and iterations
  std::set<std::string> warned_;
  DiscoveryResult out_;
  std::unique_ptr<FittedCalibration> fit_;  // the current model
  bool covariance_pending_ = false;
  std::vector<CalibrationReport::NoiseLevel> noise_levels_;
  Profile start_profile_;
  ExtendedModel extended_;
  std::set<std::string> excluded_;  // candidates refused at a step: not tried again
  std::optional<FactorFeatures> features_;
};

}  // namespace

DiscoveryResult Discover(const Dataset& dataset, const Profile& profile, const PluginRegistry& registry,
                         const DiscoveryOptions& options, const RunCallbacks& cb) {
  options.Check();
  const ScopedStopCheck stop_scope(cb.stop);
  DiscoveryRun run(dataset, profile, registry, options, cb);
  run.KnowTheEffects();
  run.FitStartingModel();
  for (int step = 0; step < options.max_steps && run.Step(step); ++step) {
  }
  run.CertifyCauses();
  run.ConvergeFinalModel();
  run.TestWhatRemains();
  run.NoiseAtFinalModel();
  return run.Finish();
}

}  // namespace vical
