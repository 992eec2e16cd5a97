// The direct camera error's plugin: its variables, its factors and the PSF from static frames.
#include "plugins/camera_errors/direct/direct_camera_error.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include <ceres/dynamic_autodiff_cost_function.h>

#include "core/estimator/spline_factor.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/camera_errors/direct/direct_frame_error.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/camera_errors/direct/psf_gauge.h"
#include "plugins/camera_errors/direct/psf_estimation.h"

namespace vical {

using direct::FormationOptions;
using direct::PixelSample;
using direct::RayTable;
using direct::TargetTexture;

namespace {

// Frames with fewer pixels than this carry too little to be worth a factor.
constexpr size_t kMinPixels = 50;
// More than this fraction of the pixels selected along the edges saturated: a warning.
constexpr double kSaturatedWarnFraction = 0.02;
// Pixels are used up to this far [px] beyond the printed pattern (its blurred edges).
constexpr double kPatternMarginPx = 3;

// T_target_cam at camera time t_ns from the variables (the time offset included, the drift not:
// it is a few microseconds over a recording).
bool FramePose(const CalibrationVariables& v, int64_t t_ns, Pose* T_target_cam) {
  const UniformBSpline& s = v.pose->spline;
  const double t_rel = v.pose->RelativeSeconds(t_ns) + *v.timeshift_cam_imu;
  if (!(t_rel >= 0 && t_rel < NsToSeconds(s.end_ns() - s.t0_ns()))) return false;
  const Eigen::Quaterniond q(v.q_cam_imu[3], v.q_cam_imu[0], v.q_cam_imu[1], v.q_cam_imu[2]);
  const Pose T_cam_imu(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(v.t_cam_imu));
  *T_target_cam = v.pose->T_target_imu(t_rel) * T_cam_imu.Inverse();
  return true;
}

// The angle [deg] between the line of sight to the target's centre and its normal.
double ViewAngleDeg(const Pose& T_target_cam, const direct::IlluminationFrame& centre) {
  const Eigen::Vector3d p_cam = T_target_cam.Inverse() * Eigen::Vector3d(centre.cx, centre.cy, 0);
  const Eigen::Vector3d normal_cam = T_target_cam.R.transpose().col(2);
  return std::acos(std::min(1.0, std::abs(normal_cam.dot(p_cam.normalized())))) * 180 / M_PI;
}

// How fast target points `p_target` move in the image at camera time t_ns [px/s]: the fastest of
// them between -5 and +5 ms on the trajectory. False where the trajectory or the lens cannot say.
bool ImageSpeedPxS(const CalibrationVariables& v, const CameraModel& model, int64_t t_ns,
                   const std::vector<Eigen::Vector3d>& p_target, double* speed) {
  Pose T0, T1;
  if (!FramePose(v, t_ns - 5'000'000, &T0) || !FramePose(v, t_ns + 5'000'000, &T1)) return false;
  bool any = false;
  *speed = 0;
  for (const Eigen::Vector3d& X : p_target) {
    Eigen::Vector2d a, b;
    if (!model.Project(T0.Inverse() * X, &a) || !model.Project(T1.Inverse() * X, &b)) continue;
    *speed = std::max(*speed, (b - a).norm() / 0.01);
    any = true;
  }
  return any;
}

// A frame's kept pixels as the error's samples, each with its footprint at the pose.
// Pixels beyond the pattern are left out (SeesPattern).
std::vector<PixelSample> Samples(const CameraFrame& f, const RayTable& rays, const TargetTexture& texture,
                                 const Pose& T_target_cam, double mu) {
  std::vector<PixelSample> out;
  out.reserve(f.pixels.size());
  for (const FramePixel& p : f.pixels) {
    PixelSample s;
    s.u = p.u, s.v = p.v, s.measured = p.level;
    if (!direct::FootprintHalfWidths(rays, T_target_cam, mu, &s)) continue;
    if (!direct::SeesPattern(rays, texture, s, T_target_cam, mu, kPatternMarginPx)) continue;
    out.push_back(s);
  }
  out.shrink_to_fit();
  return out;
}

// The default kernel's parameters (without static frames): a pixel blurred by a Gaussian of
// psf_sigma_px.
std::vector<double> DefaultKernelParameters(const DirectErrorOptions& d) {
  return direct::KernelParameters(direct::DefocusKernel(d.psf_size, d.psf_step_px, d.psf_sigma_px), d.psf_signed);
}

// Starting photometric values from the levels the frames kept: white and black as high and low
// percentiles, no offset.
void PhotometricStart(const CameraStream& camera, double* white, double* black) {
  std::vector<float> levels;
  for (const CameraFrame& f : camera.frames)
    for (size_t k = 0; k < f.pixels.size(); k += 7) levels.push_back(f.pixels[k].level);
  if (levels.size() < 10) {
    *white = 200, *black = 20;
    return;
  }
  auto at = [&](double q) {
    const size_t k = static_cast<size_t>(q * (levels.size() - 1));
    std::nth_element(levels.begin(), levels.begin() + k, levels.end());
    return static_cast<double>(levels[k]);
  };
  *black = at(0.02);
  *white = std::max(at(0.98), *black + 1);
}

// What the error starts from without a starting fit to learn from (and Prepare before it learns):
// the profile's kernel, else the default one, and photometric values from the kept levels.
DirectCameraError::Prepared Unfitted(const CameraStream& camera, const DirectErrorOptions& d) {
  DirectCameraError::Prepared p;
  if (!d.psf.empty()) {
    p.psf_parameters = direct::KernelParameters(d.psf, d.psf_signed);
    p.psf_source = "profile";
  } else {
    p.psf_parameters = DefaultKernelParameters(d);
    p.psf_source = "default";
  }
  double white = 200, black = 20;
  PhotometricStart(camera, &white, &black);
  p.illumination[0] = white;
  p.reflectance_black = black / white;
  return p;
}

}  // namespace

std::vector<EffectInfo> DirectCameraError::DescribeEffects() const {
  return {
      {"time-drift", "rate error timeshift_drift of the camera clock against the IMU clock [s/s] (1)",
       "timeshift_drift = 0",
       "the time offset seen by the IMU residuals grows linearly over the recording"},
      {"exposure-time", "exposure time exposure_time [s] (1), from the motion blur (2017 paper, eq. 21)",
       "exposure_time = direct.exposure_time_s (0: no motion blur)",
       "grey-level residuals along the target's edges, of opposite signs either side, growing with the image speed"},
      {"vignetting", "radial fall-off vignetting [1] (2): V = 1 + v0 r^2 + v1 r^4", "vignetting = 0",
       "grey-level residuals on the white print that grow towards the image corners, the same in every frame"},
      {"psf", "the point spread function psf [1] (J x J, reported as the kernel normalised to max 1) estimated with "
              "every frame, the moving ones too (their blur's directions tell the kernel from the motion)",
       "psf held at the static frames' estimate (else direct.psf, else the default kernel)",
       "grey-level residuals along the edges in every frame, at rest too, the same across an edge whatever its direction"},
      {"response-offset", "the camera response's offset response_offset [levels] (1, eq. 23)", "response_offset = 0",
       "grey-level residuals proportional to (1 - brightness) where the light varies over the target"},
      {"response-gamma",
       "the camera response's gamma response_gamma [1] (1): I = o + 255 (L / 255)^(1 / gamma), images encoded for "
       "display (phones, webcams: sRGB, about 2.2)",
       "response_gamma = direct.response_gamma (1: linear)",
       "grey-level residuals of one sign on the bright side of every edge and the other on the dark side: the white "
       "print looks dilated"},
  };
}

std::string DirectCameraError::NotScoreTestable(const std::string& effect, const CameraErrorOptions& options) const {
  if (effect != "exposure-time" || options.direct.exposure_time_s > 0) return "";
  return "exposure-time: at its neutral value t_e = 0 the score is zero (the motion blur grows with t_e^2), so no "
         "score test can see it; give the camera's nominal exposure as direct.exposure_time_s (discovery then tests "
         "whether the blur says otherwise), or name the effect in model.imu_effects";
}

const DirectCameraError::Prepared* DirectCameraError::prepared(const std::string& camera) const {
  const auto it = prepared_.find(camera);
  return it == prepared_.end() ? nullptr : &it->second;
}

std::shared_ptr<const RayTable> DirectCameraError::Rays(const CameraStream& camera) const {
  auto& table = rays_[camera.model.get()];
  if (!table) table = std::make_shared<RayTable>(*camera.model);
  return table;
}

void DirectCameraError::Prepare(const CameraStream& camera, const Target& target, const CalibrationVariables& fitted,
                                const CameraErrorOptions& options, const std::function<void(const std::string&)>& warn) {
  const DirectErrorOptions& d = options.direct;
  d.Check();
  Prepared p = Unfitted(camera, d);
  // A rig's camera effects carry the camera's name: the first camera's exposure-time is not this one's.
  const std::string& cam = fitted.camera_prefix;
  if (!cam.empty() && Estimated("exposure-time") && !Estimated(cam + "exposure-time") && !(d.exposure_time_s > 0))
    warn("camera '" + camera.name + "': the effect exposure-time is estimated for the first camera only, so this " +
         "camera's images are modelled without motion blur; add the effect " + cam + "exposure-time (and the " +
         "first camera's other effects as " + cam + "<effect>) or give direct.exposure_time_s");
  // Saturated pixels are not kept (pixel_capture.h): a clipped white says nothing of the light or
  // the blur. Where many are, the board is overexposed and what is left is the edges' dark sides.
  if (camera.detection && camera.detection->pixels_selected > 0) {
    const DetectionStats& s = *camera.detection;
    const double fraction = static_cast<double>(s.pixels_saturated) / static_cast<double>(s.pixels_selected);
    if (fraction > kSaturatedWarnFraction) {
      std::ostringstream w;
      w.precision(3);
      w << "camera '" << camera.name << "': " << 100 * fraction << " % of the pixels along the target's edges ("
        << s.pixels_saturated << " in " << s.frames_saturated << " frames) are saturated (at or above direct.saturation = "
        << d.capture.saturation << " levels) and are not used by the direct error: the print is overexposed; record "
        << "with a shorter exposure or less gain";
      warn(w.str());
    }
  }
  const auto rays = Rays(camera);
  const auto texture = std::make_shared<TargetTexture>(target);
  const direct::IlluminationFrame centre = direct::IlluminationFrame::Of(*texture);
  // Each frame's image speed: the fastest corner over +-5 ms of the fitted trajectory.
  struct Candidate {
    size_t index;
    double speed_px_s;
  };
  std::vector<Candidate> candidates;
  int grazing = 0, with_pixels = 0;
  for (size_t i = 0; i < camera.frames.size(); ++i) {
    const CameraFrame& f = camera.frames[i];
    if (f.pixels.empty() || f.corners.size() < 4) continue;
    ++with_pixels;
    Pose T;
    if (!FramePose(fitted, f.t_ns, &T)) continue;
    if (ViewAngleDeg(T, centre) > d.max_view_angle_deg) {
      ++grazing;
      continue;
    }
    std::vector<Eigen::Vector3d> corners;
    for (const CornerObservation& c : f.corners) corners.push_back(target.Point(c.point_id));
    double fastest = 0;
    if (!ImageSpeedPxS(fitted, *camera.model, f.t_ns, corners, &fastest)) continue;
    candidates.push_back({i, fastest});
  }
  if (grazing > 0) {
    std::ostringstream w;
    w << "camera '" << camera.name << "': " << grazing << " of its " << with_pixels
      << " frames with pixels see the target at more than " << d.max_view_angle_deg
      << " degrees from its normal (direct.max_view_angle_deg) and are not used by the direct error";
    warn(w.str());
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.speed_px_s < b.speed_px_s; });
  std::vector<size_t> chosen;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(chosen.size()) >= d.max_static_frames || c.speed_px_s > d.static_max_speed_px_s) break;
    const int64_t t = camera.frames[c.index].t_ns;
    const bool apart = std::all_of(chosen.begin(), chosen.end(), [&](size_t k) {
      return std::abs(camera.frames[k].t_ns - t) >= 1'000'000'000;  // other moments, other views
    });
    if (apart) chosen.push_back(c.index);
  }
  if (d.psf.empty() && !chosen.empty()) {
    std::vector<direct::StaticFrame> frames;
    for (size_t k : chosen) {
      Pose T;
      FramePose(fitted, camera.frames[k].t_ns, &T);
      direct::StaticFrame s{Samples(camera.frames[k], *rays, *texture, T, d.psf_step_px), T};
      if (s.pixels.size() >= kMinPixels) frames.push_back(std::move(s));
    }
    direct::PsfEstimationOptions po;
    po.formation.psf_size = d.psf_size;
    po.formation.signed_psf = d.psf_signed;
    po.formation.psf_step_px = d.psf_step_px;
    po.sigma = d.sigma_levels;
    direct::FormationParameters start;
    start.illumination[0] = p.illumination[0];
    start.reflectance_black = p.reflectance_black;
    start.response_offset = 0;
    start.response_gamma = d.response_gamma;
    try {
      const direct::PsfEstimate e = direct::EstimatePsf(frames, rays, texture, start, po);
      p.psf_parameters = direct::KernelParameters(e.kernel, d.psf_signed);
      p.psf_source = "static frames";
      p.static_frames = static_cast<int>(frames.size());
      p.psf_rms_levels = e.rms;
      std::copy(e.parameters.illumination, e.parameters.illumination + 6, p.illumination);
      p.reflectance_black = e.parameters.reflectance_black;
      p.response_offset = e.parameters.response_offset;
    } catch (const Error& e) {
      warn("camera '" + camera.name + "': the PSF could not be estimated from its static frames (" + e.what() +
           "); the default kernel is used");
    }
  }
  if (d.psf.empty() && chosen.empty()) {
    std::ostringstream w;
    w.precision(3);
    w << "camera '" << camera.name << "': no static frames to estimate the PSF from (none of its frames' target moves "
      << "slower than direct.static_max_speed_px_s = " << d.static_max_speed_px_s << " px/s in the image";
    if (!candidates.empty()) w << "; the slowest moves at " << candidates.front().speed_px_s << " px/s";
    w << "): the direct error uses the default kernel, a pixel blurred by a Gaussian of direct.psf_sigma_px = "
      << d.psf_sigma_px << " px. Record a few seconds holding the rig still in front of the target, or give the kernel "
      << "as direct.psf";
    warn(w.str());
  }
  prepared_[camera.name] = p;
}

int DirectCameraError::AddFactors(const CameraStream& camera, const Target& target, const CalibrationVariables& vars,
                                  const CameraErrorOptions& options, EstimatorGraph* graph, int* skipped_frames) {
  const DirectErrorOptions& d = options.direct;
  d.Check();
  *skipped_frames = 0;
  int with_pixels = 0, with_corners = 0;
  for (const CameraFrame& f : camera.frames) {
    with_pixels += !f.pixels.empty();
    with_corners += !f.corners.empty();
  }
  if (with_pixels == 0)
    VICAL_THROW("camera '" << camera.name << "': the direct camera error fits the images' grey levels, and none of its "
                           << camera.frames.size() << " frames kept any pixels ("
                           << (with_corners > 0 ? std::to_string(with_corners) +
                                                      " have detected corners: the data source gave corners without "
                                                      "images (a corners.csv or a detection cache), or the images "
                                                      "showed too little of the target"
                                                : std::string("none shows the target"))
                           << "); give a recording with its images, or use model.camera_error: corner");
  for (const CameraFrame& f : camera.frames)
    for (const FramePixel& p : f.pixels)
      if (p.u >= camera.model->width() || p.v >= camera.model->height())
        VICAL_THROW("camera '" << camera.name << "': the frame at " << f.t_ns << " ns has pixel (" << p.u << ", " << p.v
                               << ") outside the camchain's resolution " << camera.model->width() << "x"
                               << camera.model->height() << ": the images' size differs from the camchain's");
  const auto rays = Rays(camera);
  const auto texture = std::make_shared<TargetTexture>(target);
  const direct::IlluminationFrame centre = direct::IlluminationFrame::Of(*texture);
  // A refit warm-started from a direct fit has copied the kernel and photometric values from it
  // after the build: these starts only make the variables.
  if (!prepared(camera.name)) prepared_[camera.name] = Unfitted(camera, d);
  const Prepared& start = prepared_.at(camera.name);

  const std::string& cam = vars.camera_prefix;
  const bool estimate_exposure = Estimated(cam + "exposure-time");
  FormationOptions fo;
  fo.psf_size = d.psf_size;
  fo.psf_step_px = d.psf_step_px;
  fo.signed_psf = d.psf_signed;
  const double exposure_start = d.exposure_time_s > 0 ? d.exposure_time_s : estimate_exposure ? 1e-3 : 0.0;
  fo.blur_poses = exposure_start > 0 || estimate_exposure ? d.blur_poses : 1;  // no blur: one pose suffices
  auto add = [graph](const std::string& name, const std::string& group, const std::vector<double>& init,
                      const std::string& unit, bool estimated) {
    return graph->FindOrAddCalibrationVariable(name, group, init, unit, estimated);
  };
  double* illumination = add(cam + "illumination", cam + "illumination",
                             std::vector<double>(start.illumination, start.illumination + 6), "levels", true);
  double* rho_b = add("reflectance_black", "reflectance-black", {start.reflectance_black}, "1", true);
  double* offset = add(cam + "response_offset", cam + "response-offset", {start.response_offset}, "levels",
                       Estimated(cam + "response-offset"));
  const bool estimate_psf = Estimated(cam + "psf") && fo.psf_weights() > 1;
  const bool psf_added = graph->Find(cam + "psf") == nullptr;
  double* psf = add(cam + "psf", cam + "psf", start.psf_parameters, "1", estimate_psf);
  if (psf_added) {
    graph->mutable_variables().back().squared = !d.psf_signed;  // W = w^2 (image_formation.h)
    graph->mutable_variables().back().reported_as = [signed_psf = d.psf_signed](Eigen::VectorXd* w, Eigen::VectorXd* sigma) {
      // W / max W and its sigma |dW/dw| sigma_w / max W (the normaliser taken as exact): for
      // W = w^2 that is 2 |w| sigma_w / max w^2, for a signed kernel sigma_w / max w.
      Eigen::VectorXd W(w->size());
      for (int k = 0; k < w->size(); ++k) W[k] = direct::KernelWeight((*w)[k], signed_psf);
      const double top = W.maxCoeff();
      if (!(top > 0)) return;
      for (int k = 0; k < w->size(); ++k) (*sigma)[k] *= std::abs(direct::KernelWeightSlope((*w)[k], signed_psf)) / top;
      *w = W / top;
    };
    if (estimate_psf) {
      // The kernel's scale and centroid, which the images do not tell (psf_gauge.h).
      double start_sum = 0;
      for (double x : start.psf_parameters) start_sum += direct::KernelWeight(x, fo.signed_psf);
      auto* gauge = new ceres::DynamicAutoDiffCostFunction<direct::PsfGauge, 16>(
          new direct::PsfGauge{fo.psf_size, fo.psf_step_px, start_sum, 1e-3, 1e-3, fo.signed_psf});
      gauge->AddParameterBlock(fo.psf_weights());
      gauge->SetNumResiduals(direct::PsfGauge::kResiduals);
      Factor f;
      f.kind = cam + "psf_gauge";
      f.cost.reset(gauge);
      f.blocks = {psf};
      f.num_measurements = 0;
      graph->AddFactor(std::move(f));
    }
  }
  double* vignetting = add(cam + "vignetting", cam + "vignetting", {0.0, 0.0}, "1", Estimated(cam + "vignetting"));
  const bool gamma_added = graph->Find(cam + "response_gamma") == nullptr;
  double* gamma = add(cam + "response_gamma", cam + "response-gamma", {d.response_gamma}, "1", Estimated(cam + "response-gamma"));
  if (gamma_added) {
    Variable& v = graph->mutable_variables().back();
    v.has_bounds = true;
    v.lower = 0.2;
    v.upper = 5;
  }
  double* exposure = nullptr;
  if (fo.blur_poses > 1) {
    const bool added = graph->Find(cam + "exposure_time") == nullptr;
    exposure = add(cam + "exposure_time", cam + "exposure-time", {exposure_start}, "s", estimate_exposure);
    if (added) {
      Variable& v = graph->mutable_variables().back();
      v.has_bounds = true;
      v.lower = 0;
      v.upper = d.exposure_max_s;
    }
  }
  // The clock's drift, as the corner error has it.
  const int64_t t_first_ns = DriftOriginNs(camera, vars);
  double* drift = Estimated(vars.clock_prefix + "time-drift") ? AddTimeDriftVariable(camera, vars, graph) : nullptr;

  int used = 0, grazing = 0, outside = 0, too_few = 0;
  for (const CameraFrame& frame : camera.frames) {
    if (frame.pixels.empty()) continue;
    Pose T_target_cam;
    if (!FramePose(vars, frame.t_ns, &T_target_cam)) {
      ++outside;
      continue;
    }
    if (ViewAngleDeg(T_target_cam, centre) > d.max_view_angle_deg) {
      ++grazing;
      continue;
    }
    std::vector<PixelSample> samples = Samples(frame, *rays, *texture, T_target_cam, d.psf_step_px);
    if (samples.size() < kMinPixels) {
      ++too_few;
      continue;
    }
    const int n = static_cast<int>(samples.size());
    SplineFactorSpec spec;
    for (int k = 0; k < fo.blur_poses; ++k) {
      SplineTerm term{&vars.pose->spline, frame.t_ns, {0}, true, {}};
      term.exposure_fraction = direct::ExposureFraction(k, fo.blur_poses);
      spec.terms.push_back(term);
    }
    spec.static_blocks = {{vars.q_cam_imu, 4}, {vars.t_cam_imu, 3},   {illumination, direct::kIlluminationSize},
                          {rho_b, 1},          {offset, 1},           {psf, fo.psf_weights()},
                          {vignetting, direct::kVignettingSize}, {gamma, 1}};
    spec.time_offset = vars.timeshift_cam_imu;
    spec.offset_center_s = vars.timeshift_center_s;
    spec.offset_padding_s = vars.timeshift_padding_s;
    if (drift) {
      spec.time_drift = drift;
      spec.drift_dt_s = NsToSeconds(frame.t_ns - t_first_ns);
    }
    if (exposure) {
      spec.exposure_time = exposure;
      spec.exposure_max_s = d.exposure_max_s;
    }
    spec.inner = std::make_unique<direct::DirectFrameError>(std::move(samples), rays, fo, texture, vars.pose->R_ref,
                                                            d.sigma_levels, d.huber_sigmas);
    if (!AddSplineFactor(std::move(spec), options.kind, n, 1, d.sigma_levels, graph)) {
      ++*skipped_frames;
      continue;
    }
    ++used;
  }
  *skipped_frames += outside;
  if (used == 0)
    VICAL_THROW("camera '" << camera.name << "': no frame is left for the direct error (" << with_pixels
                           << " frames kept pixels: " << grazing << " see the target at more than direct.max_view_angle_deg = "
                           << d.max_view_angle_deg << " degrees from its normal (a grazing view), " << too_few << " have fewer than "
                           << kMinPixels << " pixels on the target, " << *skipped_frames
                           << " lie outside the trajectory)");
  return used;
}

namespace {

// A whitened residual e from the frame error's least-squares residual psi (the Huber form of
// direct_frame_error.h: psi^2 = 2 k |e| - k^2 beyond k).
double Unpsi(double psi, double k) {
  if (!(k > 0) || std::abs(psi) <= k) return psi;
  return std::copysign((psi * psi + k * k) / (2 * k), psi);
}

// The value of calibration variable `name` (size n), or `fallback` without one.
std::vector<double> ValueOf(const EstimatorGraph& graph, const std::string& name, std::vector<double> fallback) {
  if (const Variable* v = graph.Find(name)) return std::vector<double>(v->data, v->data + v->size);
  return fallback;
}

}  // namespace

CameraErrorFindings DirectCameraError::Findings(const CameraStream& camera, const Target& target,
                                                const CalibrationVariables& vars, const EstimatorGraph& graph,
                                                const CameraErrorOptions& options) const {
  const DirectErrorOptions& d = options.direct;
  CameraErrorFindings out;
  struct FrameResiduals {
    int64_t t_ns;
    const direct::DirectFrameError* error;
    std::vector<double> psi;
  };
  std::vector<FrameResiduals> frames;
  for (const Factor& f : graph.factors()) {
    if (f.kind != options.kind) continue;
    const auto* factor = dynamic_cast<const SplineFactor*>(f.cost.get());
    const auto* error = factor ? dynamic_cast<const direct::DirectFrameError*>(&factor->inner()) : nullptr;
    if (!error) continue;
    FrameResiduals r{f.t_ns, error, std::vector<double>(factor->num_raw_residuals())};
    if (factor->EvaluateRaw(f.blocks.data(), r.psi.data())) frames.push_back(std::move(r));
  }
  if (frames.empty()) return out;

  // Outlying pixels: by position over every frame that uses them.
  const double k = d.huber_sigmas > 0 ? d.huber_sigmas : 3.0;
  std::unordered_map<uint32_t, OutlyingPixel> by_pixel;
  for (const FrameResiduals& f : frames) {
    const auto& pixels = f.error->pixels();
    for (size_t i = 0; i < pixels.size(); ++i) {
      OutlyingPixel& o = by_pixel[(static_cast<uint32_t>(pixels[i].v) << 16) | pixels[i].u];
      o.u = pixels[i].u, o.v = pixels[i].v;
      ++o.frames_used;
      o.frames_outlying += std::abs(f.psi[i]) > k ? 1 : 0;
      o.mean_residual += Unpsi(f.psi[i], d.huber_sigmas) * f.error->sigma();
    }
  }
  for (auto& [key, o] : by_pixel) {
    (void)key;
    if (o.frames_used < kMinUses || o.frames_outlying < 0.8 * o.frames_used) continue;
    o.mean_residual /= o.frames_used;
    out.outlying_pixels.push_back(o);
  }
  std::sort(out.outlying_pixels.begin(), out.outlying_pixels.end(), [](const OutlyingPixel& a, const OutlyingPixel& b) {
    return a.frames_outlying != b.frames_outlying ? a.frames_outlying > b.frames_outlying
                                                  : std::make_pair(a.v, a.u) < std::make_pair(b.v, b.u);
  });
  std::ostringstream rule;
  rule << "pixels used by at least " << kMinUses << " frames whose residual lies beyond " << k
       << " sigmas (the Huber threshold, direct.huber_sigmas) in at least 80 % of them: hot or dead pixels, dirt";
  out.outlying_rule = rule.str();

  // Figures: the frames' image speeds (the target's centre over +-5 ms), slowest, middling, fastest.
  const auto texture = std::make_shared<TargetTexture>(target);
  const direct::IlluminationFrame centre = direct::IlluminationFrame::Of(*texture);
  const std::vector<Eigen::Vector3d> centre_target = {Eigen::Vector3d(centre.cx, centre.cy, 0)};
  std::vector<std::pair<double, size_t>> speeds;
  for (size_t i = 0; i < frames.size(); ++i)
    if (double speed = 0; ImageSpeedPxS(vars, *camera.model, frames[i].t_ns, centre_target, &speed))
      speeds.push_back({speed, i});
  std::sort(speeds.begin(), speeds.end());
  std::vector<std::pair<double, size_t>> chosen;
  for (int q = 0; q < kFigureFrames && !speeds.empty(); ++q) {
    const auto& pick = speeds[static_cast<size_t>(std::llround(q * (speeds.size() - 1.0) / std::max(1, kFigureFrames - 1)))];
    if (chosen.empty() || chosen.back().second != pick.second) chosen.push_back(pick);
  }
  const std::string& cam = vars.camera_prefix;
  direct::FormationParameters parameters;
  const std::vector<double> illumination = ValueOf(graph, cam + "illumination", std::vector<double>(6, 0.0));
  std::copy(illumination.begin(), illumination.end(), parameters.illumination);
  parameters.reflectance_black = ValueOf(graph, "reflectance_black", {0.1})[0];
  parameters.response_offset = ValueOf(graph, cam + "response_offset", {0.0})[0];
  parameters.psf_parameters = ValueOf(graph, cam + "psf", {});
  const std::vector<double> vignetting = ValueOf(graph, cam + "vignetting", {0.0, 0.0});
  std::copy(vignetting.begin(), vignetting.end(), parameters.vignetting);
  parameters.response_gamma = ValueOf(graph, cam + "response_gamma", {1.0})[0];
  const double exposure_s = ValueOf(graph, cam + "exposure_time", {0.0})[0];
  const auto rays = Rays(camera);
  const int W = camera.model->width(), H = camera.model->height();
  for (const auto& [speed, index] : chosen) {
    const FrameResiduals& f = frames[index];
    const FormationOptions& fo = f.error->options();
    std::vector<Pose> poses;
    for (int n = 0; n < fo.blur_poses; ++n) {
      Pose T;
      const int64_t dt = static_cast<int64_t>(std::llround(direct::ExposureFraction(n, fo.blur_poses) * exposure_s * 1e9));
      if (FramePose(vars, f.t_ns + dt, &T)) poses.push_back(T);
    }
    if (static_cast<int>(poses.size()) != fo.blur_poses) continue;
    const std::vector<float> rendering = direct::RenderFormation(*rays, *texture, poses, parameters, fo);
    // The crop: the kept pixels' bounding box and 8 px around it.
    int u0 = W, v0 = H, u1 = 0, v1 = 0;
    for (const PixelSample& p : f.error->pixels())
      u0 = std::min<int>(u0, p.u), v0 = std::min<int>(v0, p.v), u1 = std::max<int>(u1, p.u), v1 = std::max<int>(v1, p.v);
    u0 = std::max(0, u0 - 8), v0 = std::max(0, v0 - 8), u1 = std::min(W - 1, u1 + 8), v1 = std::min(H - 1, v1 + 8);
    const int cw = u1 - u0 + 1, ch = v1 - v0 + 1, gap = 4;
    CameraErrorFigure fig;
    fig.width = 3 * cw + 2 * gap;
    fig.height = ch;
    fig.grey.assign(static_cast<size_t>(fig.width) * fig.height, 255);
    auto put = [&](int panel, int u, int v, double level) {
      fig.grey[static_cast<size_t>(v - v0) * fig.width + panel * (cw + gap) + (u - u0)] =
          static_cast<uint8_t>(std::clamp(std::lround(level), 0L, 255L));
    };
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        put(0, u, v, 128);
        put(1, u, v, rendering[static_cast<size_t>(v) * W + u]);
        put(2, u, v, 128);
      }
    double sq = 0;
    const auto& pixels = f.error->pixels();
    for (size_t i = 0; i < pixels.size(); ++i) {
      const double e = Unpsi(f.psi[i], d.huber_sigmas) * f.error->sigma();  // predicted - measured [levels]
      put(0, pixels[i].u, pixels[i].v, pixels[i].measured);
      put(2, pixels[i].u, pixels[i].v, 128 - 4 * e);
      sq += e * e;
    }
    std::ostringstream name, caption;
    name << "frame-" << f.t_ns;
    caption.precision(3);
    caption << "camera '" << camera.name << "', frame " << f.t_ns << " ns (the target moves at " << speed
            << " px/s in the image): left, the " << pixels.size() << " pixels the direct error uses (mid grey: not kept); "
            << "middle, the model's rendering at the estimate (exposure " << exposure_s * 1e3 << " ms, " << fo.blur_poses
            << " poses); right, image minus rendering x4 at those pixels (mid grey: 0), RMS "
            << std::sqrt(sq / std::max<size_t>(1, pixels.size())) << " levels";
    fig.name = name.str();
    fig.caption = caption.str();
    out.figures.push_back(std::move(fig));
  }
  return out;
}

}  // namespace vical
