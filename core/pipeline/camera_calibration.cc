#include "core/pipeline/camera_calibration.h"

#include <ceres/loss_function.h>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>

#include "core/diagnostics/pose_statistics.h"
#include "core/diagnostics/statistics.h"
#include "core/estimator/functors/target_view_corner_error.h"
#include "core/estimator/graph.h"
#include "core/estimator/initializer.h"
#include "core/geometry/so3.h"
#include "core/io/json_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical {

void CameraCalibrationOptions::Check() const {
  if (min_corners < 4) VICAL_THROW("camera calibration: min_corners must be at least 4 (PnP), got " << min_corners);
  if (!(sync_tolerance_s >= 0)) VICAL_THROW("camera calibration: sync_tolerance_s must not be negative");
  if (!(max_init_rms_px > 0)) VICAL_THROW("camera calibration: max_init_rms_px must be positive");
  if (!(outlier_p >= 0 && outlier_p < 1)) VICAL_THROW("camera calibration: outlier_p must lie in [0, 1), got " << outlier_p);
  if (!(initial_sigma_px > 0)) VICAL_THROW("camera calibration: initial_sigma_px must be positive");
  solver.Check();
}

namespace {

using Clock = std::chrono::steady_clock;

// The plane-to-image homography of one frame (DLT with Hartley's normalisation), image
// coordinates taken about (cu, cv). False where the corners do not determine it.
bool FrameHomography(const Target& target, const CameraFrame& frame, double cu, double cv, Eigen::Matrix3d* H) {
  const int n = static_cast<int>(frame.corners.size());
  if (n < 4) return false;
  Eigen::MatrixXd X(2, n), U(2, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = target.Point(frame.corners[i].point_id);
    X.col(i) = p.head<2>();
    U.col(i) = frame.corners[i].uv - Eigen::Vector2d(cu, cv);
  }
  auto normaliser = [](const Eigen::MatrixXd& P) {
    const Eigen::Vector2d mean = P.rowwise().mean();
    const double spread = (P.colwise() - mean).colwise().norm().mean();
    Eigen::Matrix3d N = Eigen::Matrix3d::Identity();
    if (!(spread > 0)) return N;
    const double s = std::sqrt(2.0) / spread;
    N << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
    return N;
  };
  const Eigen::Matrix3d Nx = normaliser(X), Nu = normaliser(U);
  Eigen::MatrixXd A(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x = Nx * X.col(i).homogeneous();
    const Eigen::Vector3d u = Nu * U.col(i).homogeneous();
    A.row(2 * i) << x.transpose(), Eigen::RowVector3d::Zero(), -u.x() * x.transpose();
    A.row(2 * i + 1) << Eigen::RowVector3d::Zero(), x.transpose(), -u.y() * x.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  *H = Nu.inverse() * Hn * Nx;
  return H->allFinite() && std::abs(H->determinant()) > 0;
}

// 1 / f^2 from one homography by Zhang's two orthogonality constraints, the image of the absolute
// conic being diag(a, a, 1) with a = 1 / f^2 (square pixels, principal point at the origin):
//   h1' W h2 = 0 and h1' W h1 = h2' W h2, each linear in a; least squares over both.
double InverseSquaredFocal(const Eigen::Matrix3d& H) {
  const Eigen::Vector3d h1 = H.col(0), h2 = H.col(1);
  const double A1 = h1.x() * h2.x() + h1.y() * h2.y(), B1 = h1.z() * h2.z();
  const double A2 = h1.x() * h1.x() + h1.y() * h1.y() - h2.x() * h2.x() - h2.y() * h2.y();
  const double B2 = h1.z() * h1.z() - h2.z() * h2.z();
  const double den = A1 * A1 + A2 * A2;
  if (!(den > 0)) return std::numeric_limits<double>::quiet_NaN();
  return -(A1 * B1 + A2 * B2) / den;
}

std::vector<double> ToVector(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }

// A view of the rig: the frame of each camera in it (-1: none).
struct RigView {
  int64_t t_ns = 0;
  std::vector<int> frame;
};

// One corner's residual after a solve.
struct CornerResidual {
  int camera = 0, frame = 0, corner = 0;  // corner: index in the frame's corners
  Eigen::Vector2d e = Eigen::Vector2d::Zero();  // predicted - detected [px]
};

// The state of a rig problem: view poses (T_cref_target), camera models and transforms to the
// reference camera, and which corners are rejected.
struct RigState {
  std::vector<int> cameras;  // dataset camera indices; cameras[0] is the reference
  std::vector<RigView> views;
  std::vector<std::optional<Pose>> T_ref_target;  // per view
  std::vector<CameraModelPtr> models;             // per rig camera
  std::vector<Pose> T_cn_ref;                     // per rig camera ([0] identity)
  std::vector<double> sigma_px;                   // per rig camera
  std::vector<std::set<std::pair<int, int>>> rejected;  // per rig camera: (frame, corner)
};

struct SolveResult {
  SolverSummary summary;
  CovarianceResult covariance;
};

// The corners of camera c's frame `fi` that are in the fit: those not rejected, where at least 3
// are left (empty otherwise: the frame gives that camera no factor).
std::vector<int> CornersInFit(const RigState& state, size_t c, int fi, size_t corners) {
  std::vector<int> kept;
  for (size_t m = 0; m < corners; ++m)
    if (!state.rejected[c].count({fi, static_cast<int>(m)})) kept.push_back(static_cast<int>(m));
  if (kept.size() < 3) kept.clear();
  return kept;
}

std::string IntrinsicsName(const std::string& camera) { return camera + ".intrinsics"; }
std::string DistortionName(const std::string& camera) { return camera + ".distortion_coeffs"; }
std::string RelativeName(const std::string& camera, const std::string& ref) { return "T_" + camera + "_" + ref; }

// Builds the least-squares problem of `state`, solves it and writes the estimate back.
SolveResult SolveRig(const Dataset& dataset, RigState* state, bool robust, bool covariance,
                     const CameraCalibrationOptions& options, const ProgressCallback& progress) {
  const Target& target = *dataset.target;
  const size_t nc = state->cameras.size();
  EstimatorGraph graph;
  // Storage: view poses, then per camera its parameters.
  std::vector<std::vector<double>> q_view(state->views.size()), t_view(state->views.size());
  std::vector<std::vector<double>> intr(nc), dist(nc), q_rel(nc), t_rel(nc);
  const std::string& ref_name = dataset.cameras[state->cameras[0]].name;
  auto add = [&](const std::string& name, const std::string& group, std::vector<double>* data, ManifoldKind m,
                 bool calibration, const std::string& unit, double order) {
    Variable v;
    v.name = name;
    v.group = group;
    v.data = data->data();
    v.size = static_cast<int>(data->size());
    v.manifold = m;
    v.calibration = calibration;
    v.unit = unit;
    v.order_key = order;
    graph.AddVariable(v);
  };
  const int64_t t0 = state->views.empty() ? 0 : state->views.front().t_ns;
  for (size_t v = 0; v < state->views.size(); ++v) {
    if (!state->T_ref_target[v]) continue;
    q_view[v] = ToVector(Eigen::Quaterniond(state->T_ref_target[v]->R));
    t_view[v] = {state->T_ref_target[v]->t.x(), state->T_ref_target[v]->t.y(), state->T_ref_target[v]->t.z()};
    const double order = 1e-9 * static_cast<double>(state->views[v].t_ns - t0);
    add("T_" + ref_name + "_target.rotation[" + std::to_string(v) + "]", "view_poses", &q_view[v],
        ManifoldKind::kRotation, false, "rad", order);
    add("T_" + ref_name + "_target.translation[" + std::to_string(v) + "]", "view_poses", &t_view[v],
        ManifoldKind::kEuclidean, false, "m", order);
  }
  for (size_t c = 0; c < nc; ++c) {
    const std::string& name = dataset.cameras[state->cameras[c]].name;
    intr[c] = state->models[c]->intrinsics();
    dist[c] = state->models[c]->distortion();
    add(IntrinsicsName(name), IntrinsicsName(name), &intr[c], ManifoldKind::kEuclidean, true, "px",
        std::numeric_limits<double>::infinity());
    if (!dist[c].empty())
      add(DistortionName(name), DistortionName(name), &dist[c], ManifoldKind::kEuclidean, true, "1",
          std::numeric_limits<double>::infinity());
    if (c > 0) {
      q_rel[c] = ToVector(Eigen::Quaterniond(state->T_cn_ref[c].R));
      t_rel[c] = {state->T_cn_ref[c].t.x(), state->T_cn_ref[c].t.y(), state->T_cn_ref[c].t.z()};
      const std::string rel = RelativeName(name, ref_name);
      add(rel + ".rotation", rel + ".rotation", &q_rel[c], ManifoldKind::kRotation, true, "rad",
          std::numeric_limits<double>::infinity());
      add(rel + ".translation", rel + ".translation", &t_rel[c], ManifoldKind::kEuclidean, true, "m",
          std::numeric_limits<double>::infinity());
    }
  }
  // One factor per camera and view, with the corners in the fit.
  for (size_t v = 0; v < state->views.size(); ++v) {
    if (!state->T_ref_target[v]) continue;
    for (size_t c = 0; c < nc; ++c) {
      const int fi = state->views[v].frame[c];
      if (fi < 0) continue;
      const CameraFrame& frame = dataset.cameras[state->cameras[c]].frames[fi];
      const std::vector<int> kept = CornersInFit(*state, c, fi, frame.corners.size());
      if (kept.empty()) continue;
      std::vector<Eigen::Vector3d> p;
      std::vector<Eigen::Vector2d> uv;
      for (int m : kept) {
        p.push_back(target.Point(frame.corners[m].point_id));
        uv.push_back(frame.corners[m].uv);
      }
      Factor f;
      f.kind = "reprojection";
      f.cost = std::make_shared<TargetViewCornerError>(state->models[c], c > 0, p, uv, state->sigma_px[c]);
      f.blocks = {q_view[v].data(), t_view[v].data()};
      if (c > 0) f.blocks.insert(f.blocks.end(), {q_rel[c].data(), t_rel[c].data()});
      f.blocks.push_back(intr[c].data());
      if (!dist[c].empty()) f.blocks.push_back(dist[c].data());
      f.num_measurements = static_cast<int>(p.size());
      f.measurement_dim = 2;
      f.sigma = state->sigma_px[c];
      f.t_ns = state->views[v].t_ns;
      if (robust) f.loss = std::make_shared<ceres::CauchyLoss>(3.0);
      graph.AddFactor(std::move(f));
    }
  }
  SolveResult out;
  out.summary = Solve(&graph, options.solver, progress, {}, covariance ? &out.covariance : nullptr);
  // The estimate back into the state.
  auto pose_of = [](const std::vector<double>& q, const std::vector<double>& t) {
    return Pose(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix(),
                Eigen::Vector3d(t[0], t[1], t[2]));
  };
  for (size_t v = 0; v < state->views.size(); ++v)
    if (state->T_ref_target[v]) state->T_ref_target[v] = pose_of(q_view[v], t_view[v]);
  for (size_t c = 0; c < nc; ++c) {
    state->models[c] = state->models[c]->WithParameters(intr[c], dist[c]);
    if (c > 0) state->T_cn_ref[c] = pose_of(q_rel[c], t_rel[c]);
  }
  return out;
}

// Every corner's residual at the state's estimate, the rejected ones included (a corner that does
// not project gets an infinite error).
std::vector<CornerResidual> AllResiduals(const Dataset& dataset, const RigState& state) {
  std::vector<CornerResidual> out;
  const double inf = std::numeric_limits<double>::infinity();
  for (size_t v = 0; v < state.views.size(); ++v) {
    if (!state.T_ref_target[v]) continue;
    for (size_t c = 0; c < state.cameras.size(); ++c) {
      const int fi = state.views[v].frame[c];
      if (fi < 0) continue;
      const CameraFrame& frame = dataset.cameras[state.cameras[c]].frames[fi];
      const Pose T_cam_target = state.T_cn_ref[c] * *state.T_ref_target[v];
      for (size_t m = 0; m < frame.corners.size(); ++m) {
        Eigen::Vector2d uv;
        const bool ok = state.models[c]->Project(T_cam_target * dataset.target->Point(frame.corners[m].point_id), &uv);
        out.push_back({static_cast<int>(c), fi, static_cast<int>(m), ok ? Eigen::Vector2d(uv - frame.corners[m].uv)
                                                                        : Eigen::Vector2d(inf, inf)});
      }
    }
  }
  return out;
}

// The residuals of the corners in the fit (CornersInFit), at the state's estimate.
std::vector<CornerResidual> FitResiduals(const Dataset& dataset, const RigState& state) {
  std::vector<CornerResidual> out;
  std::pair<int, int> frame(-1, -1);  // (camera, frame) of `kept`: AllResiduals lists a frame's corners together
  std::vector<int> kept;
  for (const CornerResidual& r : AllResiduals(dataset, state)) {
    if (frame != std::make_pair(r.camera, r.frame)) {
      frame = {r.camera, r.frame};
      kept = CornersInFit(state, r.camera, r.frame, dataset.cameras[state.cameras[r.camera]].frames[r.frame].corners.size());
    }
    if (std::binary_search(kept.begin(), kept.end(), r.corner)) out.push_back(r);
  }
  return out;
}

// The frames of a camera with enough corners.
std::vector<int> UsableFrames(const CameraStream& cam, int min_corners) {
  std::vector<int> out;
  for (size_t i = 0; i < cam.frames.size(); ++i)
    if (static_cast<int>(cam.frames[i].corners.size()) >= min_corners) out.push_back(static_cast<int>(i));
  return out;
}

// Frames spread evenly over `usable`, at most n.
std::vector<int> Spread(const std::vector<int>& usable, size_t n) {
  std::vector<int> pick;
  const size_t step = std::max<size_t>(1, (usable.size() + n - 1) / n);
  for (size_t i = 0; i < usable.size() && pick.size() < n; i += step) pick.push_back(usable[i]);
  return pick;
}

// Zhang's focal length from the homographies of up to 40 frames (the median over the frames); 0
// where no frame gives a plausible one (0.05 to 20 image widths).
double HomographyFocal(const CameraStream& cam, const Target& target, const std::vector<int>& usable) {
  const double cu = 0.5 * cam.model->width(), cv = 0.5 * cam.model->height();
  std::vector<double> focal;
  for (int fi : Spread(usable, 40)) {
    Eigen::Matrix3d H;
    if (!FrameHomography(target, cam.frames[fi], cu, cv, &H)) continue;
    const double a = InverseSquaredFocal(H);
    const double f = a > 0 ? 1.0 / std::sqrt(a) : 0.0;
    if (f > 0.05 * cam.model->width() && f < 20.0 * cam.model->width()) focal.push_back(f);
  }
  return focal.empty() ? 0.0 : Median(focal);
}

// Per-frame PnP poses T_target_cam of one camera with `model` (empty where PnP fails or fits worse
// than max_rms_px).
std::vector<std::optional<Pose>> FramePoses(const CameraStream& cam, const CameraModel& model, const Target& target,
                                            const std::vector<int>& frames, double max_rms_px) {
  std::vector<std::optional<Pose>> out(cam.frames.size());
  for (int fi : frames) {
    Pose T;
    double rms = 0;
    if (EstimateFramePose(model, target, cam.frames[fi], max_rms_px, &T, &rms)) out[fi] = T;
  }
  return out;
}

// The camera alone on `frames` (its frames are its views), from `model`, robustly fitted: the
// views posed by PnP, or none if fewer than 3 could be.
std::optional<RigState> MonoFit(const Dataset& dataset, int camera, CameraModelPtr model, const std::vector<int>& frames,
                                const CameraCalibrationOptions& options) {
  const CameraStream& cam = dataset.cameras[camera];
  RigState mono;
  mono.cameras = {camera};
  const auto poses = FramePoses(cam, *model, *dataset.target, frames,
                                0.1 * std::max(cam.model->width(), cam.model->height()));
  for (int fi : frames) {
    if (!poses[fi]) continue;
    mono.views.push_back({cam.frames[fi].t_ns, {fi}});
    mono.T_ref_target.push_back(poses[fi]->Inverse());
  }
  if (mono.views.size() < 3) return std::nullopt;
  mono.models = {std::move(model)};
  mono.T_cn_ref = {Pose()};
  mono.sigma_px = {options.initial_sigma_px};
  mono.rejected.resize(1);
  SolveRig(dataset, &mono, /*robust=*/true, /*covariance=*/false, options, {});
  return mono;
}

// The starting model of one camera. The focal length is what a camera calibration must find
// first: Zhang's homography estimate ignores the distortion and can be far off (a strongly
// distorted lens seen in one corner of the image), so the robust fit of the camera alone on up to
// 30 frames is started from it and from focal lengths of 0.35 to 1.7 image widths (fields of view
// of about 110 to 33 degrees), and the start whose fit leaves the smallest median error wins; the
// fit from there on all frames is the camera's starting model.
CameraModelPtr InitialModel(const Dataset& dataset, int camera, const std::vector<int>& usable,
                            const CameraCalibrationOptions& options, double* focal_px, CameraModelPtr* alternative,
                            double* rms, double* alternative_rms) {
  const CameraStream& cam = dataset.cameras[camera];
  const Target& target = *dataset.target;
  std::vector<double> starts;
  if (const double f = HomographyFocal(cam, target, usable); f > 0) starts.push_back(f);
  for (double w : {0.35, 0.6, 1.0, 1.7}) starts.push_back(w * cam.model->width());
  const std::vector<int> subset = Spread(usable, 30);
  // The fit's RMS error over `fit`'s frames without their worst 5 % (gross detection errors), the
  // frames PnP could not pose counting as failures.
  auto score_of = [&](const RigState& fit, size_t frames) {
    std::vector<double> errors;
    for (const auto& r : AllResiduals(dataset, fit)) errors.push_back(r.e.squaredNorm());
    std::sort(errors.begin(), errors.end());
    errors.resize(errors.size() - errors.size() / 20);
    double sum = 0;
    for (double e : errors) sum += e;
    const double lost = 1.0 - static_cast<double>(fit.views.size()) / frames;
    return std::sqrt(sum / std::max<size_t>(errors.size(), 1)) * (1.0 + 10.0 * lost);
  };
  struct Candidate {
    double score, focal;
    CameraModelPtr model;
  };
  std::vector<Candidate> candidates;
  for (double f : starts)
    for (int shape = 0; shape < cam.model->InitialShapes(); ++shape) {
      std::vector<double> intrinsics, distortion;
      if (!cam.model->InitialParameters(f, shape, &intrinsics, &distortion))
        VICAL_THROW("camera '" << cam.name << "': camera model '" << cam.model->name()
                               << "' gives no starting parameters (CameraModel::InitialParameters), so it cannot be "
                                  "calibrated from target views");
      const auto fit = MonoFit(dataset, camera, cam.model->WithParameters(intrinsics, distortion), subset, options);
      if (fit) candidates.push_back({score_of(*fit, subset.size()), f, fit->models[0]});
    }
  if (candidates.empty())
    VICAL_THROW("camera '" << cam.name << "': the target's pose could not be found in 3 of " << subset.size()
                           << " frames with the starting models of " << cam.model->name() << " (focal lengths of 0.35 "
                           << "to 1.7 image widths): check the camchain's camera model and resolution");
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
  // The best start, and the best one that ended elsewhere (its focal length 2 % or more away) if it
  // fits the subset nearly as well: a wide fisheye's shape parameters and focal length have
  // near-equivalent minima along a curved valley that 30 frames cannot tell apart, so both are
  // fitted on all frames and the better is kept.
  std::vector<const Candidate*> finalists = {&candidates[0]};
  const auto focal_of = [](const CameraModel& m) { return m.intrinsics()[m.intrinsics().size() - 4]; };
  for (size_t k = 1; k < candidates.size(); ++k)
    if (std::abs(focal_of(*candidates[k].model) / focal_of(*candidates[0].model) - 1) > 0.02) {
      if (candidates[k].score < 1.5 * candidates[0].score) finalists.push_back(&candidates[k]);
      break;
    }
  std::vector<Candidate> fitted;  // the finalists fitted on all frames, scored there
  for (const Candidate* c : finalists)
    if (const auto fit = MonoFit(dataset, camera, c->model, usable, options))
      fitted.push_back({score_of(*fit, usable.size()), c->focal, fit->models[0]});
  if (fitted.empty()) {
    *focal_px = candidates[0].focal;
    return candidates[0].model;
  }
  std::sort(fitted.begin(), fitted.end(), [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
  *focal_px = fitted[0].focal;
  *rms = fitted[0].score;
  // Two minima that fit all frames within 1 %: the views do not determine the lens (reported).
  if (fitted.size() > 1 && fitted[1].score < 1.01 * fitted[0].score) {
    *alternative = fitted[1].model;
    *alternative_rms = fitted[1].score;
  }
  return fitted[0].model;
}

// Groups the usable frames of the rig's cameras into views by time.
std::vector<RigView> GroupViews(const Dataset& d, const std::vector<int>& cameras,
                                const std::vector<std::vector<int>>& usable, int64_t tolerance_ns) {
  struct Item {
    int64_t t;
    int camera, frame;
  };
  std::vector<Item> items;
  for (size_t c = 0; c < cameras.size(); ++c)
    for (int fi : usable[c]) items.push_back({d.cameras[cameras[c]].frames[fi].t_ns, static_cast<int>(c), fi});
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t < b.t || (a.t == b.t && a.camera < b.camera); });
  std::vector<RigView> views;
  for (const Item& it : items) {
    if (views.empty() || it.t - views.back().t_ns > tolerance_ns || views.back().frame[it.camera] >= 0) {
      RigView v;
      v.t_ns = it.t;
      v.frame.assign(cameras.size(), -1);
      views.push_back(v);
    }
    views.back().frame[it.camera] = it.frame;
  }
  return views;
}

// The corner noise per camera from the residuals of the corners used, corrected for the
// parameters the fit took: sigma^2 = sum |e|^2 / (2 N) * 2N_all / (2N_all - P).
void EstimateSigmas(const std::vector<CornerResidual>& residuals, int num_parameters, RigState* state) {
  const size_t nc = state->cameras.size();
  std::vector<double> sq(nc, 0.0);
  std::vector<long> n(nc, 0);
  for (const auto& r : residuals) sq[r.camera] += r.e.squaredNorm(), ++n[r.camera];
  long total = 0;
  for (long x : n) total += 2 * x;
  const double dof = total > num_parameters ? static_cast<double>(total) / static_cast<double>(total - num_parameters) : 1.0;
  for (size_t c = 0; c < nc; ++c)
    if (n[c] > 0) state->sigma_px[c] = std::sqrt(sq[c] / (2.0 * n[c]) * dof);
}

// Each camera's robust noise scale at the current estimate: 1.4826 times the median absolute
// residual component of all its corners (the standard deviation for Gaussian noise, unmoved by a
// few gross errors).
std::vector<double> RobustSigmas(const std::vector<CornerResidual>& all, size_t nc) {
  std::vector<std::vector<double>> components(nc);
  for (const auto& r : all)
    if (std::isfinite(r.e.x())) components[r.camera].push_back(std::abs(r.e.x())), components[r.camera].push_back(std::abs(r.e.y()));
  std::vector<double> out(nc, 0.0);
  for (size_t c = 0; c < nc; ++c) out[c] = components[c].empty() ? 0.0 : 1.4826 * Median(components[c]);
  return out;
}

// The outliers at the current estimate: corners whose |e|^2 exceeds the chi-square(2) quantile
// 1 - p, -2 ln(p) sigma^2, with `sigma` each camera's fixed robust scale.
std::vector<std::set<std::pair<int, int>>> FindOutliers(const std::vector<CornerResidual>& all, double p,
                                                        const std::vector<double>& sigma) {
  std::vector<std::set<std::pair<int, int>>> out(sigma.size());
  if (p == 0) return out;  // no test: every corner is kept
  const double k2 = -2.0 * std::log(p);
  for (const auto& r : all)
    if (!(r.e.squaredNorm() <= k2 * sigma[r.camera] * sigma[r.camera])) out[r.camera].insert({r.frame, r.corner});
  return out;
}

// How far a pixel is from the image's nearest edge.
double EdgeDistance(const Eigen::Vector2d& uv, const CameraModel& m) {
  return std::min({uv.x(), uv.y(), m.width() - 1 - uv.x(), m.height() - 1 - uv.y()});
}

// The corners near the image's edges: within a tenth of its smaller side.
bool NearEdge(const Eigen::Vector2d& uv, const CameraModel& m) {
  return EdgeDistance(uv, m) < 0.1 * std::min(m.width(), m.height());
}

// Reprojection statistics of camera c from the residuals of the corners in the fit, and where its
// rejected corners lie.
void FillResidualStatistics(const std::vector<CornerResidual>& residuals, size_t c, const CameraStream& cam,
                            CalibratedCamera* out) {
  std::vector<double> norms;
  double su = 0, sv = 0, se = 0, si = 0;
  int inside = 0;
  for (const auto& r : residuals) {
    if (r.camera != static_cast<int>(c)) continue;
    su += r.e.x() * r.e.x(), sv += r.e.y() * r.e.y();
    norms.push_back(r.e.norm());
    if (NearEdge(cam.frames[r.frame].corners[r.corner].uv, *cam.model)) se += r.e.squaredNorm(), ++out->edge_corners;
    else si += r.e.squaredNorm(), ++inside;
  }
  out->corners_used = static_cast<int>(norms.size());
  if (out->edge_corners > 0) out->edge_rms_px = std::sqrt(se / out->edge_corners);
  if (inside > 0) out->interior_rms_px = std::sqrt(si / inside);
  for (const auto& r : out->rejected) out->edge_rejected += NearEdge(r.uv, *cam.model) ? 1 : 0;
  if (norms.empty()) return;
  const double n = static_cast<double>(norms.size());
  out->rms_u_px = std::sqrt(su / n), out->rms_v_px = std::sqrt(sv / n);
  out->rms_px = std::sqrt((su + sv) / n);
  out->median_px = Median(norms);
  out->max_px = *std::max_element(norms.begin(), norms.end());
}

// What the residuals of one calibrated camera suggest: a distortion model that misfits the image's
// edges, two minima that fit equally well (`start`: the starting model the alternative competed
// with), more rejected corners than detection errors explain.
std::vector<std::string> CameraHints(const CalibratedCamera& cal, const CameraModel& start, const CameraModel* alternative,
                                     double start_rms, double alternative_rms) {
  std::vector<std::string> hints;
  char b[700];
  const int rejected = static_cast<int>(cal.rejected.size());
  const int inside_rejected = rejected - cal.edge_rejected;
  const int inside = cal.corners_used - cal.edge_corners;
  const double edge_share = double(cal.edge_rejected) / std::max(1, cal.edge_rejected + cal.edge_corners);
  const double inside_share = double(inside_rejected) / std::max(1, inside_rejected + inside);
  if (cal.edge_rejected >= 10 && (cal.edge_rms_px > 2.0 * cal.interior_rms_px || edge_share > 5.0 * inside_share)) {
    const std::string& d = cal.model->distortion_name();
    std::snprintf(b, sizeof b,
                  "the corners near the image's edges fit worse than the others (%.1f %% of them rejected against "
                  "%.1f %% inside; RMS of the rest %.3f px against %.3f px): the %s distortion may not describe "
                  "this lens there; calibrate with another distortion model (e.g. %s) and compare",
                  100 * edge_share, 100 * inside_share, cal.edge_rms_px, cal.interior_rms_px, d.c_str(),
                  d == "equidistant" ? "radtan" : "equidistant");
    hints.push_back(b);
  }
  if (alternative) {
    std::string a, o;
    char x[32];
    for (double v : start.intrinsics()) std::snprintf(x, sizeof x, " %.4g", v), a += x;
    for (double v : alternative->intrinsics()) std::snprintf(x, sizeof x, " %.4g", v), o += x;
    std::snprintf(b, sizeof b,
                  "two different sets of intrinsics fit these views equally well (camera alone, RMS %.4f and "
                  "%.4f px without the worst 5 %%):%s and%s: the views do not determine the lens, and the sigmas, "
                  "which describe one minimum, understate the uncertainty; record views that reach the image's "
                  "corners and edges at short distance",
                  start_rms, alternative_rms, a.c_str(), o.c_str());
    hints.push_back(b);
  }
  if (rejected > 0.01 * (rejected + cal.corners_used)) {
    std::snprintf(b, sizeof b,
                  "%d corners (%.1f %%) were rejected as outliers, more than detection errors explain: look where "
                  "they are (rejected-corners.csv); a model that misfits part of the image rejects its corners there",
                  rejected, 100.0 * rejected / (rejected + cal.corners_used));
    hints.push_back(b);
  }
  return hints;
}

// The sigmas and covariances of camera c from the final solve's joint covariance: its intrinsics
// and distortion, and for c >= 1 T_cn_c0 and T_cn_cnm1 (propagated through the composition).
void FillCovariance(const CovarianceResult& cov, const Dataset& dataset, const RigState& state, size_t c,
                    CalibratedCamera* out) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::string& name = dataset.cameras[c].name;
  const size_t n_f = out->model->intrinsics().size(), n_k = out->model->distortion().size();
  out->intrinsics_sigma.assign(n_f, nan);
  out->distortion_sigma.assign(n_k, nan);
  out->covariance = Eigen::MatrixXd::Constant(n_f + n_k, n_f + n_k, nan);
  if (c > 0) {
    out->T_cn_c0 = state.T_cn_ref[c];
    out->T_cn_cnm1 = state.T_cn_ref[c] * state.T_cn_ref[c - 1].Inverse();
    out->covariance_T_cn_c0.setConstant(nan);
    out->covariance_T_cn_cnm1.setConstant(nan);
  }
  if (!cov.ok) return;
  auto block = [&](const std::vector<int>& index) {
    Eigen::MatrixXd C(index.size(), index.size());
    for (size_t i = 0; i < index.size(); ++i)
      for (size_t j = 0; j < index.size(); ++j) C(i, j) = cov.joint(index[i], index[j]);
    return C;
  };
  auto rows = [&](const std::string& variable, size_t n, std::vector<int>* index) {
    const int o = cov.offsets.at(variable);
    for (size_t i = 0; i < n; ++i) index->push_back(o + static_cast<int>(i));
  };
  std::vector<int> index;  // intrinsics then distortion
  rows(IntrinsicsName(name), n_f, &index);
  if (n_k > 0) rows(DistortionName(name), n_k, &index);
  out->covariance = block(index);
  for (size_t i = 0; i < n_f; ++i) out->intrinsics_sigma[i] = std::sqrt(out->covariance(i, i));
  for (size_t i = 0; i < n_k; ++i) out->distortion_sigma[i] = std::sqrt(out->covariance(n_f + i, n_f + i));
  if (c == 0) return;
  // [rotation, translation] of T_ck_c0 for k = c, then k = c - 1.
  auto transform_rows = [&](size_t k, std::vector<int>* index) {
    const std::string rel = RelativeName(dataset.cameras[k].name, dataset.cameras[0].name);
    rows(rel + ".rotation", 3, index);
    rows(rel + ".translation", 3, index);
  };
  std::vector<int> own;
  transform_rows(c, &own);
  out->covariance_T_cn_c0 = block(own);
  if (c == 1) {
    out->covariance_T_cn_cnm1 = out->covariance_T_cn_c0;
    return;
  }
  std::vector<int> both = own;
  transform_rows(c - 1, &both);
  out->covariance_T_cn_cnm1 = ComposedCovariance(state.T_cn_ref[c], state.T_cn_ref[c - 1], block(both));
}

}  // namespace

CameraCalibrationResult CalibrateCameras(const Dataset& dataset, const CameraCalibrationOptions& options,
                                         const ProgressCallback& progress, const WarningCallback& warn) {
  options.Check();
  const auto t_start = Clock::now();
  if (dataset.cameras.empty()) VICAL_THROW(dataset.source << ": no cameras to calibrate");
  if (!dataset.target) VICAL_THROW(dataset.source << ": no target");
  const Target& target = *dataset.target;
  const size_t nc = dataset.cameras.size();
  auto report = [&](const std::string& stage, double fraction, const std::string& message) {
    if (progress) progress({stage, fraction, message});
  };

  // 1. Each camera on its own: starting focal length, PnP, a robust fit of its intrinsics.
  std::vector<std::vector<int>> usable(nc);
  std::vector<CameraModelPtr> models(nc);
  std::vector<double> focal(nc, 0.0), start_rms(nc, 0.0), alternative_rms(nc, 0.0);
  std::vector<CameraModelPtr> alternative(nc);
  for (size_t c = 0; c < nc; ++c) {
    const CameraStream& cam = dataset.cameras[c];
    report("initialise", static_cast<double>(c) / nc, cam.name);
    usable[c] = UsableFrames(cam, options.min_corners);
    if (usable[c].empty())
      VICAL_THROW("camera '" << cam.name << "' never sees the target (no frame of its " << cam.frames.size()
                             << " has " << options.min_corners << " corners or more): it cannot be calibrated");
    if (usable[c].size() < 3)
      VICAL_THROW("camera '" << cam.name << "' sees the target in only " << usable[c].size()
                             << " frames (with " << options.min_corners
                             << " corners or more): a camera calibration needs views from several angles");
    models[c] = InitialModel(dataset, static_cast<int>(c), usable[c], options, &focal[c], &alternative[c],
                             &start_rms[c], &alternative_rms[c]);
  }
  report("initialise", 1.0, "");

  // 2. The rig: views, per-frame poses with each camera's model, transforms from shared views.
  RigState state;
  for (size_t c = 0; c < nc; ++c) state.cameras.push_back(static_cast<int>(c));
  state.views = GroupViews(dataset, state.cameras, usable, static_cast<int64_t>(options.sync_tolerance_s * 1e9));
  std::vector<std::vector<std::optional<Pose>>> frame_pose(nc);  // T_target_cam per frame
  for (size_t c = 0; c < nc; ++c)
    frame_pose[c] = FramePoses(dataset.cameras[c], *models[c], target, usable[c], options.max_init_rms_px);
  auto view_pose = [&](const RigView& v, size_t c) -> std::optional<Pose> {
    return v.frame[c] >= 0 ? frame_pose[c][v.frame[c]] : std::nullopt;
  };
  state.T_cn_ref.assign(nc, Pose());
  std::vector<bool> placed(nc, false);
  placed[0] = true;
  std::vector<int> shared(nc, 0);
  for (size_t round = 1; round < nc; ++round) {
    // The camera not yet placed that shares most views with the cameras placed.
    size_t best = 0;
    std::vector<Pose> best_candidates;
    for (size_t c = 1; c < nc; ++c) {
      if (placed[c]) continue;
      std::vector<Pose> candidates;
      for (const RigView& v : state.views) {
        const auto T_target_cn = view_pose(v, c);
        if (!T_target_cn) continue;
        for (size_t m = 0; m < nc; ++m) {
          if (!placed[m]) continue;
          const auto T_target_cm = view_pose(v, m);
          if (!T_target_cm) continue;
          candidates.push_back(T_target_cn->Inverse() * *T_target_cm * state.T_cn_ref[m]);  // T_cn_c0
          break;
        }
      }
      if (best == 0 || candidates.size() > best_candidates.size()) best = c, best_candidates = std::move(candidates);
    }
    if (best_candidates.empty()) {
      std::string names;
      for (size_t c = 1; c < nc; ++c)
        if (!placed[c]) names += (names.empty() ? "'" : ", '") + dataset.cameras[c].name + "'";
      VICAL_THROW("camera " << names << " never sees the target in the same view as camera '" << dataset.cameras[0].name
                            << "' or a camera that does: its transform to the others is undetermined (frames of "
                               "different cameras are one view when their stamps differ by at most "
                            << options.sync_tolerance_s << " s)");
    }
    state.T_cn_ref[best] = MedianPose(best_candidates);
    shared[best] = static_cast<int>(best_candidates.size());
    placed[best] = true;
  }
  state.T_ref_target.resize(state.views.size());
  for (size_t v = 0; v < state.views.size(); ++v)
    for (size_t c = 0; c < nc; ++c)
      if (const auto T_target_cn = view_pose(state.views[v], c)) {
        state.T_ref_target[v] = state.T_cn_ref[c].Inverse() * T_target_cn->Inverse();  // T_c0_target
        break;
      }
  state.models = models;
  state.sigma_px.assign(nc, options.initial_sigma_px);
  state.rejected.resize(nc);

  // 3. Robust solves from the start: one with the assumed noise, one with each camera's robust
  // noise scale found there. The outliers are the corners that this robust fit leaves beyond the
  // test's quantile at that scale; they are classified once. Rejecting again after the plain fit
  // would remove the model's misfit rather than detection errors: real corner errors have heavier
  // tails than a Gaussian (on euroc-cam-april the corners in the image's top-left corner fit
  // worse), and every such round rejects some more of them (measured there: 10 to 20 more per round
  // for 8 rounds, the noise estimate falling by a third).
  CameraCalibrationResult result;
  result.cameras.resize(nc);
  report("optimise", 0.0, "robust fit");
  SolveRig(dataset, &state, /*robust=*/true, /*covariance=*/false, options, progress);
  state.sigma_px = RobustSigmas(AllResiduals(dataset, state), nc);
  for (double& s : state.sigma_px) s = s > 0 ? s : options.initial_sigma_px;
  SolveRig(dataset, &state, /*robust=*/true, /*covariance=*/false, options, progress);
  const std::vector<CornerResidual> robust_residuals = AllResiduals(dataset, state);
  const std::vector<double> robust_sigma = RobustSigmas(robust_residuals, nc);
  state.rejected = FindOutliers(robust_residuals, options.outlier_p, robust_sigma);
  // Plain least squares without the outliers: once with the noise of the corners kept at the robust
  // fit, once more (warm, a few iterations) with the noise of the plain fit's own residuals, whose
  // covariance is the one reported.
  report("optimise", 0.5, "least squares");
  SolveResult solved = SolveRig(dataset, &state, /*robust=*/false, /*covariance=*/false, options, progress);
  EstimateSigmas(FitResiduals(dataset, state), solved.summary.num_parameters, &state);
  report("covariance", 0.0, "");
  solved = SolveRig(dataset, &state, /*robust=*/false, /*covariance=*/true, options, progress);
  const std::vector<CornerResidual> residuals = FitResiduals(dataset, state);
  EstimateSigmas(residuals, solved.summary.num_parameters, &state);
  result.solver = solved.summary;
  result.covariance_ok = solved.covariance.ok;
  result.covariance_message = solved.covariance.message;
  if (!solved.summary.converged && warn)
    warn("camera calibration: the solver ended with " + solved.summary.termination + " (" + solved.summary.message + ")");
  std::vector<std::vector<RejectedCorner>> rejected(nc);
  for (const auto& r : robust_residuals) {
    if (!state.rejected[r.camera].count({r.frame, r.corner})) continue;
    const CameraFrame& f = dataset.cameras[r.camera].frames[r.frame];
    rejected[r.camera].push_back({f.t_ns, f.corners[r.corner].point_id, f.corners[r.corner].uv, r.e.norm(),
                                  r.e.norm() / robust_sigma[r.camera]});
  }
  for (const auto& v : state.T_ref_target) result.views += v ? 1 : 0;

  for (size_t c = 0; c < nc; ++c) {
    CalibratedCamera& out = result.cameras[c];
    const CameraStream& cam = dataset.cameras[c];
    out.name = cam.name;
    out.model = state.models[c];
    out.initial_focal_px = focal[c];
    out.frames = static_cast<int>(cam.frames.size());
    out.sigma_px = state.sigma_px[c];
    out.rejected = std::move(rejected[c]);
    out.shared_views = shared[c];
    for (const RigView& v : state.views) out.frames_used += v.frame[c] >= 0 ? 1 : 0;
    for (size_t k = 0; k < nc; ++k) {
      bool shared_view = false;
      for (const RigView& v : state.views) shared_view = shared_view || (v.frame[c] >= 0 && v.frame[k] >= 0);
      if (k != c && shared_view) out.overlaps.push_back(static_cast<int>(k));
    }
    FillResidualStatistics(residuals, c, cam, &out);
    if (alternative[c]) {
      out.alternative_intrinsics = alternative[c]->intrinsics();
      out.alternative_distortion = alternative[c]->distortion();
    }
    out.hints = CameraHints(out, *models[c], alternative[c].get(), start_rms[c], alternative_rms[c]);
    if (warn)
      for (const auto& h : out.hints) warn(cam.name + ": " + h);
    FillCovariance(solved.covariance, dataset, state, c, &out);
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  report("covariance", 1.0, "");
  return result;
}

std::vector<KalibrCamera> CalibratedCamchain(const CameraCalibrationResult& result, const Dataset& dataset) {
  std::vector<KalibrCamera> out;
  for (size_t c = 0; c < result.cameras.size(); ++c) {
    const CalibratedCamera& cal = result.cameras[c];
    KalibrCamera k = KalibrCameraOf(cal.name, *cal.model);
    k.cam_overlaps = cal.overlaps;
    k.rostopic = c < dataset.cameras.size() ? dataset.cameras[c].rostopic : std::string();
    if (cal.T_cn_cnm1) k.T_cn_cnm1 = cal.T_cn_cnm1->Matrix();
    out.push_back(std::move(k));
  }
  return out;
}

namespace {

void WriteTransform(JsonWriter& w, const std::string& key, const Pose& T, const Eigen::Matrix<double, 6, 6>& C) {
  w.Key(key).Value(Eigen::MatrixXd(T.Matrix()));
  w.Key(key + "_sigma").BeginObject();
  std::vector<double> r(3), t(3);
  for (int i = 0; i < 3; ++i) r[i] = std::sqrt(C(i, i)), t[i] = std::sqrt(C(3 + i, 3 + i));
  w.Key("rotation_rad").Value(r).Key("translation_m").Value(t).EndObject();
}

std::string Fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

std::string WriteCameraCalibration(const CameraCalibrationResult& result, const Dataset& dataset, const std::string& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  WriteKalibrCamchain((fs::path(dir) / "camchain.yaml").string(), CalibratedCamchain(result, dataset));

  JsonWriter w;
  w.BeginObject();
  w.Key("command").Value("calibrate-cameras");
  w.Key("source").Value(dataset.source);
  w.Key("target").Value(dataset.target ? dataset.target->Describe() : std::string());
  w.Key("views").Value(result.views);
  w.Key("covariance_ok").Value(result.covariance_ok);
  if (!result.covariance_ok) w.Key("covariance_message").Value(result.covariance_message);
  w.Key("parameters").BeginArray();
  for (const auto& cal : result.cameras) {
    w.BeginObject().Key("name").Value(IntrinsicsName(cal.name)).Key("value").Value(cal.model->intrinsics());
    w.Key("sigma").Value(cal.intrinsics_sigma).EndObject();
    if (!cal.model->distortion().empty()) {
      w.BeginObject().Key("name").Value(DistortionName(cal.name)).Key("value").Value(cal.model->distortion());
      w.Key("sigma").Value(cal.distortion_sigma).EndObject();
    }
  }
  w.EndArray();
  w.Key("cameras").BeginObject();
  for (const auto& cal : result.cameras) {
    w.Key(cal.name).BeginObject();
    w.Key("camera_model").Value(cal.model->projection_name());
    w.Key("distortion_model").Value(cal.model->distortion_name());
    w.Key("resolution").Value(std::vector<double>{double(cal.model->width()), double(cal.model->height())});
    w.Key("intrinsics").Value(cal.model->intrinsics()).Key("intrinsics_sigma").Value(cal.intrinsics_sigma);
    w.Key("distortion_coeffs").Value(cal.model->distortion()).Key("distortion_coeffs_sigma").Value(cal.distortion_sigma);
    w.Key("covariance").Value(cal.covariance);
    w.Key("initial_focal_px").Value(cal.initial_focal_px);
    w.Key("frames").Value(cal.frames).Key("frames_used").Value(cal.frames_used);
    w.Key("corners_used").Value(cal.corners_used).Key("corners_rejected").Value(static_cast<int>(cal.rejected.size()));
    w.Key("sigma_px").Value(cal.sigma_px);
    w.Key("reprojection_px").BeginObject().Key("rms").Value(cal.rms_px).Key("rms_u").Value(cal.rms_u_px);
    w.Key("rms_v").Value(cal.rms_v_px).Key("median").Value(cal.median_px).Key("max").Value(cal.max_px);
    w.Key("edge_rms").Value(cal.edge_rms_px).Key("edge_corners").Value(cal.edge_corners);
    w.Key("edge_rejected").Value(cal.edge_rejected);
    w.Key("interior_rms").Value(cal.interior_rms_px).EndObject();
    w.Key("hints").Value(cal.hints);
    if (!cal.alternative_intrinsics.empty())
      w.Key("alternative_intrinsics").Value(cal.alternative_intrinsics)
          .Key("alternative_distortion_coeffs").Value(cal.alternative_distortion);
    if (cal.T_cn_cnm1) {
      WriteTransform(w, "T_cn_cnm1", *cal.T_cn_cnm1, cal.covariance_T_cn_cnm1);
      WriteTransform(w, "T_cn_c0", *cal.T_cn_c0, cal.covariance_T_cn_c0);
      w.Key("baseline_m").Value(cal.T_cn_cnm1->t.norm());
      w.Key("shared_views").Value(cal.shared_views);
    }
    w.Key("rejected_corners").BeginArray();
    for (const auto& r : cal.rejected)
      w.BeginObject().Key("t_ns").Value(static_cast<long long>(r.t_ns)).Key("point_id").Value(r.point_id)
          .Key("u").Value(r.uv.x()).Key("v").Value(r.uv.y()).Key("error_px").Value(r.error_px).Key("error_sigmas").Value(r.error_sigmas)
          .EndObject();
    w.EndArray();
    w.EndObject();
  }
  w.EndObject();
  w.Key("solver").BeginObject().Key("iterations").Value(result.solver.iterations);
  w.Key("final_cost").Value(result.solver.final_cost).Key("converged").Value(result.solver.converged);
  w.Key("termination").Value(result.solver.termination).Key("wall_s").Value(result.wall_s).EndObject();
  w.EndObject();
  w.WriteFile((fs::path(dir) / "cameras.json").string());

  std::string csv = "#camera,timestamp [ns],point_id,u [px],v [px],error [px],error [robust sigmas]\n";
  for (const auto& cal : result.cameras)
    for (const auto& r : cal.rejected)
      csv += cal.name + "," + std::to_string(r.t_ns) + "," + std::to_string(r.point_id) + "," + Fixed(r.uv.x(), 4) + "," +
             Fixed(r.uv.y(), 4) + "," + Fixed(r.error_px, 4) + "," + Fixed(r.error_sigmas, 2) + "\n";
  WriteFileAtomically((fs::path(dir) / "rejected-corners.csv").string(), csv);

  // The summary: what a user reads first.
  std::string t = "camera calibration of " + dataset.source + " (" + std::to_string(result.views) + " views, " +
                  Fixed(result.wall_s, 2) + " s)\n";
  if (!result.covariance_ok) t += "  covariance not available: " + result.covariance_message + "\n";
  for (const auto& cal : result.cameras) {
    t += "\n" + cal.name + " (" + cal.model->name() + ", " + std::to_string(cal.model->width()) + "x" +
         std::to_string(cal.model->height()) + "): " + std::to_string(cal.frames_used) + " of " +
         std::to_string(cal.frames) + " frames, " + std::to_string(cal.corners_used) + " corners, " +
         std::to_string(cal.rejected.size()) + " rejected\n";
    auto list = [&](const char* what, const std::vector<double>& v, const std::vector<double>& s) {
      t += std::string("  ") + what + ":";
      for (size_t i = 0; i < v.size(); ++i) {
        char b[96];
        std::snprintf(b, sizeof b, " %.6g +- %.2g", v[i], s[i]);
        t += b;
      }
      t += "\n";
    };
    list("intrinsics", cal.model->intrinsics(), cal.intrinsics_sigma);
    if (!cal.model->distortion().empty()) list("distortion", cal.model->distortion(), cal.distortion_sigma);
    t += "  reprojection error: rms " + Fixed(cal.rms_px, 3) + " px (u " + Fixed(cal.rms_u_px, 3) + ", v " +
         Fixed(cal.rms_v_px, 3) + "), median " + Fixed(cal.median_px, 3) + " px, max " + Fixed(cal.max_px, 3) +
         " px; corner noise " + Fixed(cal.sigma_px, 3) + " px per axis\n";
    t += "  near the edges: rms " + Fixed(cal.edge_rms_px, 3) + " px over " + std::to_string(cal.edge_corners) +
         " corners, " + std::to_string(cal.edge_rejected) + " rejected (inside: rms " + Fixed(cal.interior_rms_px, 3) +
         " px, " + std::to_string(cal.rejected.size() - cal.edge_rejected) + " rejected)\n";
    for (const auto& h : cal.hints) t += "  hint: " + h + "\n";
    if (cal.T_cn_cnm1) {
      const auto& C = cal.covariance_T_cn_cnm1;
      t += "  T_cn_cnm1 (" + cal.name + " <- previous camera, " + std::to_string(cal.shared_views) +
           " shared views): baseline " + Fixed(1e3 * cal.T_cn_cnm1->t.norm(), 3) + " mm\n";
      const Eigen::Matrix4d M = cal.T_cn_cnm1->Matrix();
      for (int r = 0; r < 3; ++r) {
        char b[160];
        std::snprintf(b, sizeof b, "    [% .9f % .9f % .9f % .6f]\n", M(r, 0), M(r, 1), M(r, 2), M(r, 3));
        t += b;
      }
      char b[200];
      std::snprintf(b, sizeof b, "    sigma: rotation [%.3g %.3g %.3g] deg, translation [%.3g %.3g %.3g] mm\n",
                    std::sqrt(C(0, 0)) * 180 / M_PI, std::sqrt(C(1, 1)) * 180 / M_PI, std::sqrt(C(2, 2)) * 180 / M_PI,
                    1e3 * std::sqrt(C(3, 3)), 1e3 * std::sqrt(C(4, 4)), 1e3 * std::sqrt(C(5, 5)));
      t += b;
    }
  }
  WriteFileAtomically((fs::path(dir) / "summary.txt").string(), t);
  return t;
}

}  // namespace vical
