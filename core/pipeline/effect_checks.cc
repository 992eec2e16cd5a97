#include "core/pipeline/effect_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include "core/diagnostics/statistics.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

FactorFeatures ComputeFactorFeatures(const Dataset& dataset, int camera_index, const CalibrationProblem& fit,
                                     const EstimatorGraph& graph) {
  const size_t n = graph.factors().size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  FactorFeatures out;
  out.time_s.assign(n, nan);
  out.acceleration.assign(n, nan);
  out.rotation.assign(n, nan);
  out.image_row.assign(n, nan);
  out.distance.assign(n, nan);
  out.measurement.assign(n, 0);
  const PoseSpline& pose = fit.pose();
  const double d = fit.timeshift_cam_imu_s();
  const Pose T_cam_imu = fit.T_cam_imu();
  const double span_s = NsToSeconds(pose.spline.end_ns() - pose.spline.t0_ns());
  auto rel = [&](int64_t t_imu_ns) { return std::clamp(pose.RelativeSeconds(t_imu_ns), 0.0, span_s * (1 - 1e-9)); };

  // Per frame with corners: its IMU time, the target's mean row and its distance.
  const CameraStream& cam = dataset.cameras.at(camera_index);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < dataset.target->num_points(); ++i) centre += dataset.target->Point(i);
  centre /= std::max(1, dataset.target->num_points());
  struct FrameInfo {
    int64_t t_cam_ns, t_imu_ns;
    double row, distance;
  };
  std::vector<FrameInfo> frames;
  for (const CameraFrame& f : cam.frames) {
    if (f.corners.empty()) continue;
    double row = 0;
    for (const auto& c : f.corners) row += c.uv.y();
    row /= f.corners.size();
    const int64_t t_imu = f.t_ns + SecondsToNs(d);
    const Pose T_cam_target = T_cam_imu * pose.T_target_imu(rel(t_imu)).Inverse();
    frames.push_back({f.t_ns, t_imu, row, (T_cam_target * centre).norm()});
  }
  std::map<int64_t, size_t> frame_at_cam_time;
  for (size_t i = 0; i < frames.size(); ++i) frame_at_cam_time[frames[i].t_cam_ns] = i;
  auto nearest_frame = [&](int64_t t_imu_ns) -> const FrameInfo* {
    if (frames.empty()) return nullptr;
    const auto it = std::lower_bound(frames.begin(), frames.end(), t_imu_ns,
                                     [](const FrameInfo& f, int64_t t) { return f.t_imu_ns < t; });
    if (it == frames.end()) return &frames.back();
    if (it == frames.begin()) return &*it;
    return (t_imu_ns - std::prev(it)->t_imu_ns < it->t_imu_ns - t_imu_ns) ? &*std::prev(it) : &*it;
  };

  int64_t t_first = std::numeric_limits<int64_t>::max();
  for (const Factor& f : graph.factors())
    if (f.measurement_dim > 0) t_first = std::min(t_first, f.t_ns);
  for (size_t i = 0; i < n; ++i) {
    const Factor& f = graph.factors()[i];
    if (f.measurement_dim == 0) continue;
    out.measurement[i] = 1;
    // Camera factors carry their frame's camera time; IMU factors their sample's IMU time.
    const auto fr = frame_at_cam_time.find(f.t_ns);
    const bool camera_factor = f.kind == "reprojection" && fr != frame_at_cam_time.end();
    const int64_t t_imu = camera_factor ? frames[fr->second].t_imu_ns : f.t_ns;
    out.time_s[i] = NsToSeconds(f.t_ns - t_first);
    const double t = rel(t_imu);
    out.acceleration[i] = pose.accel_target(t).norm();
    out.rotation[i] = pose.omega_imu(t).norm();
    const FrameInfo* info = camera_factor ? &frames[fr->second] : nearest_frame(t_imu);
    if (info) {
      out.image_row[i] = info->row;
      out.distance[i] = info->distance;
    }
  }
  return out;
}

namespace {

const std::vector<double>& FeatureOf(const FactorFeatures& f, const std::string& partition) {
  if (partition == "time" || partition == "time windows") return f.time_s;
  if (partition == "acceleration") return f.acceleration;
  if (partition == "rotation") return f.rotation;
  if (partition == "image row") return f.image_row;
  if (partition == "distance") return f.distance;
  VICAL_CHECK_MSG(false, "unknown partition '" << partition << "'");
  return f.time_s;
}

// The two sides of each partition, for people.
std::pair<const char*, const char*> PartNames(const std::string& partition) {
  if (partition == "time") return {"the first half of the recording", "the second"};
  if (partition == "acceleration") return {"the samples with low acceleration", "those with high acceleration"};
  if (partition == "rotation") return {"the samples with slow rotation", "those with fast rotation"};
  if (partition == "image row") return {"the frames with the target high in the image", "those with it low"};
  if (partition == "distance") return {"the frames with the target near", "those with it far"};
  return {"the first window", "the later ones"};
}

// Parts by quantiles of `feature` over the factors that use one of `blocks` (the others: -1).
std::vector<int> Partition(const EstimatorGraph& graph, const FactorFeatures& features, const std::vector<double>& feature,
                           const std::vector<const double*>& blocks, int parts) {
  const auto& factors = graph.factors();
  std::vector<int> part(factors.size(), -1);
  std::vector<double> values;
  std::vector<size_t> users;
  for (size_t i = 0; i < factors.size(); ++i) {
    if (!features.measurement[i] || !std::isfinite(feature[i])) continue;
    const bool uses = std::any_of(factors[i].blocks.begin(), factors[i].blocks.end(), [&](const double* p) {
      return std::find(blocks.begin(), blocks.end(), p) != blocks.end();
    });
    if (!uses) continue;
    users.push_back(i);
    values.push_back(feature[i]);
  }
  if (values.empty()) return part;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  for (size_t u = 0; u < users.size(); ++u) {
    // The part is the quantile band of the value.
    const size_t rank = std::lower_bound(sorted.begin(), sorted.end(), values[u]) - sorted.begin();
    part[users[u]] = std::min(parts - 1, static_cast<int>(rank * parts / sorted.size()));
  }
  return part;
}

std::string Number(double v, int digits = 3) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

}  // namespace

std::vector<ConsistencyCheck> CheckConsistency(const EstimatorGraph& graph, const InformationFactor& factor,
                                               const std::vector<std::string>& held, const std::string& subject,
                                               const std::vector<std::string>& variables,
                                               const std::vector<std::string>& partitions,
                                               const FactorFeatures& features, double alpha, int windows,
                                               int num_threads, double effect_statistic, double max_relative) {
  return CheckConsistencyOfEach(graph, factor, held, {{subject, variables, effect_statistic}}, partitions, features,
                                alpha, windows, num_threads, max_relative)
      .front();
}

std::vector<std::vector<ConsistencyCheck>> CheckConsistencyOfEach(
    const EstimatorGraph& graph, const InformationFactor& factor, const std::vector<std::string>& held,
    const std::vector<ConsistencySubject>& subjects, const std::vector<std::string>& partitions,
    const FactorFeatures& features, double alpha, int windows, int num_threads, double max_relative) {
  std::vector<std::vector<ConsistencyCheck>> all(subjects.size());
  std::vector<SplitTest> tests;
  for (size_t si = 0; si < subjects.size(); ++si) {
    std::vector<const double*> blocks;
    for (const std::string& v : subjects[si].variables) {
      const Variable* var = graph.Find(v);
      VICAL_CHECK_MSG(var, "no variable '" << v << "'");
      blocks.push_back(var->data);
    }
    for (const std::string& p : subjects[si].partitions.empty() ? partitions : subjects[si].partitions) {
      ConsistencyCheck c;
      c.subject = subjects[si].name;
      c.partition = p;
      c.parts = p == "time windows" ? windows : 2;
      c.variables = subjects[si].variables;
      all[si].push_back(c);
      tests.push_back({c.variables, Partition(graph, features, FeatureOf(features, p), blocks, c.parts), c.parts});
    }
  }
  const std::vector<SplitTestResult> results = SplitScoreTests(graph, factor, held, tests, num_threads);
  size_t next = 0;
  for (size_t si = 0; si < subjects.size(); ++si) {
    std::vector<ConsistencyCheck>& checks = all[si];
    const double effect_statistic = subjects[si].effect_statistic;
    std::vector<double> log10_p;
    for (size_t i = 0; i < checks.size(); ++i) {
      checks[i].split = results[next++];
      const SplitTestResult& r = checks[i].split;
      checks[i].log10_p = r.ok ? Log10ChiSquareSurvival(r.statistic, r.dof) : 0.0;
      log10_p.push_back(checks[i].log10_p);
    }
    const std::vector<double> adjusted = HolmAdjustLog10(log10_p);
    for (size_t i = 0; i < checks.size(); ++i) {
      ConsistencyCheck& c = checks[i];
      c.log10_p_adjusted = adjusted[i];
      c.consistent = !c.split.ok || c.log10_p_adjusted > std::log10(alpha);
      if (c.split.ok && effect_statistic > 0) {
        c.relative = 2 * std::sqrt(c.split.statistic / effect_statistic);
        if (c.relative <= max_relative) c.consistent = true;
      }
      std::ostringstream os;
      if (!c.split.ok) {
        os << c.partition << ": not tested (" << c.split.message << ")";
      } else {
        const auto [a, b] = PartNames(c.partition);
        // The largest difference relative to its sigma.
        double z_max = 0;
        int j_max = 0, i_max = 0;
        for (size_t j = 0; j < c.split.difference.size(); ++j)
          for (int i = 0; i < c.split.difference[j].size(); ++i) {
            const double z = std::abs(c.split.difference[j][i]) / std::max(1e-300, c.split.sigma[j][i]);
            if (z > z_max) z_max = z, j_max = static_cast<int>(j), i_max = i;
          }
        os << c.subject << " fitted on " << (c.parts == 2 ? b : "later windows") << " differs from " << a << " by " << Number(c.split.difference[j_max][i_max]) << " +- "
           << Number(c.split.sigma[j_max][i_max], 2) << " (coordinate " << i_max << (c.parts > 2 ? ", window " + std::to_string(j_max + 1) : "")
           << "; statistic " << Number(c.split.statistic, 4) << " on " << c.split.dof << " dof, adjusted p = 10^"
           << Number(c.log10_p_adjusted, 3);
        if (std::isfinite(c.relative)) os << ", relative difference " << Number(c.relative, 2);
        os << ")";
      }
      c.description = os.str();
    }
  }
  return all;
}

AcceptanceCheck CheckAcceptance(const std::string& effect, double predicted_gain, double delta_cost, double delta_bic,
                                std::vector<ConsistencyCheck> consistency) {
  AcceptanceCheck a;
  a.predicted_gain = predicted_gain;
  a.measured_gain = -delta_cost;
  // One Gauss-Newton step predicts the refit's gain to first order; a factor 2 either way means the
  // linearisation the score test rests on does not describe the data.
  a.gain_agrees = a.measured_gain >= 0.5 * predicted_gain && a.measured_gain <= 2.0 * predicted_gain;
  a.bic_improves = delta_bic < 0;
  a.consistency = std::move(consistency);
  std::ostringstream why;
  if (!a.gain_agrees)
    why << effect << " predicted a gain of " << Number(predicted_gain, 4) << " but its refit measured "
        << Number(a.measured_gain, 4) << "; ";
  if (!a.bic_improves) why << "modelling " << effect << " makes the BIC worse (" << Number(delta_bic, 4) << "); ";
  const std::string inconsistent = InconsistencyReason(a.consistency);
  if (!inconsistent.empty()) why << inconsistent << "; ";
  a.reason = why.str();
  if (!a.reason.empty()) a.reason.resize(a.reason.size() - 2);
  a.passed = a.reason.empty();
  return a;
}

std::string InconsistencyReason(const std::vector<ConsistencyCheck>& checks) {
  std::string why;
  for (const ConsistencyCheck& c : checks)
    if (!c.consistent) why += (why.empty() ? "" : "; ") + c.description;
  return why;
}

std::vector<UnexplainedFinding> FindUnexplainedStructure(const EstimatorGraph& graph, const InformationFactor& factor,
                                                         const std::vector<std::string>& held,
                                                         const FactorFeatures& features, double alpha,
                                                         std::vector<ConsistencyCheck>* checks_out, int num_threads) {
  std::vector<ConsistencyCheck> checks;
  auto add = [&](const std::string& subject, const std::vector<std::string>& variables,
                 const std::vector<std::string>& partitions) {
    for (const std::string& v : variables) {
      const Variable* var = graph.Find(v);
      if (!var || !graph.IsFree(*var) || std::find(held.begin(), held.end(), v) != held.end()) return;
    }
    for (auto& c : CheckConsistency(graph, factor, held, subject, variables, partitions, features, 1.0, 4, num_threads))
      checks.push_back(std::move(c));
  };
  add("time-offset", {"timeshift_cam_imu"}, {"time windows", "image row"});
  add("T_cam_imu", {"T_cam_imu.translation", "T_cam_imu.rotation"}, {"distance", "acceleration"});
  // One family: Holm over every check.
  std::vector<double> log10_p;
  for (const auto& c : checks) log10_p.push_back(c.log10_p);
  const std::vector<double> adjusted = HolmAdjustLog10(log10_p);
  std::vector<UnexplainedFinding> out;
  for (size_t i = 0; i < checks.size(); ++i) {
    ConsistencyCheck& c = checks[i];
    c.log10_p_adjusted = adjusted[i];
    c.consistent = !c.split.ok || c.log10_p_adjusted > std::log10(alpha);
    if (c.consistent) continue;
    UnexplainedFinding f;
    f.log10_p = c.log10_p_adjusted;
    std::ostringstream os;
    if (c.subject == "time-offset" && c.partition == "time windows") {
      // The per-window offsets (window 0 as reference) and their weighted linear trend over the
      // windows' centres: a drift of the clocks' rates if the trend explains them.
      const int k = c.parts;
      Eigen::VectorXd y = Eigen::VectorXd::Zero(k), w = Eigen::VectorXd::Ones(k), x(k);
      for (int j = 0; j < k; ++j) x[j] = (j + 0.5) / k;
      double s0 = 1e300;
      for (int j = 1; j < k; ++j) {
        y[j] = c.split.difference[j - 1][0];
        w[j] = 1.0 / std::pow(c.split.sigma[j - 1][0], 2);
        s0 = std::min(s0, c.split.sigma[j - 1][0]);
      }
      w[0] = 1.0 / (s0 * s0);  // the reference window: about as well determined as the others
      const double sw = w.sum(), mx = w.dot(x) / sw, my = w.dot(y) / sw;
      const double slope = (w.array() * (x.array() - mx) * (y.array() - my)).sum() /
                           (w.array() * (x.array() - mx).square()).sum();
      // Does the trend explain the windows? chi-square of what is left about it, k - 2 dof.
      double left = 0;
      for (int j = 0; j < k; ++j) left += w[j] * std::pow(y[j] - my - slope * (x[j] - mx), 2);
      const bool linear = Log10ChiSquareSurvival(left, k - 2) > std::log10(alpha);
      f.sensor = "camera clock";
      os << "the time offset fitted per window (" << k << " windows) is not constant:";
      for (int j = 1; j < k; ++j) os << " " << Number(1e3 * y[j], 3) << " ms";
      os << " against the first window; ";
      if (linear)
        os << "it drifts linearly by " << Number(1e3 * slope, 3)
           << " ms over the recording (the camera clock runs at another rate than the IMU's)";
      else
        os << "no linear trend explains it (the best one, " << Number(1e3 * slope, 3)
           << " ms over the recording, leaves chi-square " << Number(left, 3) << " on " << k - 2
           << " dof): the clocks' offset jumps or the time offset absorbs another effect";
    } else if (c.subject == "time-offset" && c.partition == "image row") {
      f.sensor = "camera";
      os << "the time offset of the frames with the target low in the image differs from those with it high by "
         << Number(1e3 * c.split.difference[0][0], 3) << " +- " << Number(1e3 * c.split.sigma[0][0], 2)
         << " ms: the image rows are not exposed at the same time (a rolling shutter)";
    } else {
      f.sensor = c.partition == "acceleration" ? "accelerometer" : "camera";
      os << "the camera-IMU transform is not the same for " << PartNames(c.partition).first << " and "
         << PartNames(c.partition).second << ": " << c.description
         << (c.partition == "distance" ? " (the camera's scale: focal lengths, or the target's size)"
                                       : " (the motion's acceleration is seen at another scale by the IMU than by the "
                                         "camera: the target's size?)");
    }
    f.signature = os.str();
    out.push_back(std::move(f));
  }
  if (checks_out) *checks_out = std::move(checks);
  return out;
}

}  // namespace vical
