#include "core/estimator/models.h"

#include "core/estimator/sensor_model.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

namespace {

// Throws vical::Error naming the first of `requested` that is not in `known`, listing `known`.
void CheckEffectNames(const char* what, const std::string& name, const std::vector<std::string>& known,
                      const std::vector<std::string>& requested) {
  for (const auto& e : requested) {
    if (std::find(known.begin(), known.end(), e) != known.end()) continue;
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    VICAL_THROW(what << " '" << name << "' has no effect '" << e << "' (it has: " << (list.empty() ? "none" : list)
                     << ")");
  }
}

}  // namespace

void ImuModel::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  CheckEffectNames("IMU model", name(), effects(), effects_in);
  estimated_ = effects_in;
}

std::vector<std::string> CameraError::effects() const {
  std::vector<std::string> names;
  for (const EffectInfo& e : DescribeEffects()) names.push_back(e.name);
  return names;
}

void CameraError::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  // A rig's further camera's effect carries the camera's name ("cam1.rolling-shutter").
  std::vector<std::string> base;
  for (const auto& e : effects_in) base.push_back(SplitEffectName(e).second);
  CheckEffectNames("camera error", name(), effects(), base);
  estimated_ = effects_in;
}

std::pair<std::string, std::string> SplitEffectName(const std::string& effect) {
  const size_t dot = effect.find('.');
  if (dot == std::string::npos || dot == 0) return {std::string(), effect};
  return {effect.substr(0, dot), effect.substr(dot + 1)};
}

bool CameraError::Estimated(const std::string& effect) const {
  return std::find(estimated_.begin(), estimated_.end(), effect) != estimated_.end();
}

std::vector<std::string> SensorModel::effects() const {
  std::vector<std::string> names;
  for (const EffectInfo& e : DescribeEffects()) names.push_back(e.name);
  return names;
}

void SensorModel::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  CheckEffectNames("sensor", name(), effects(), effects_in);
  estimated_ = effects_in;
}

bool SensorModel::Estimated(const std::string& effect) const {
  return std::find(estimated_.begin(), estimated_.end(), effect) != estimated_.end();
}

std::vector<double> SensorModel::DecodeRosMessage(const std::string& type, RosMessageReader* body) const {
  VICAL_THROW(body->what() << ": sensor '" << name() << "' decodes no ROS message type '" << type << "'");
}

int AddSensorStream(SensorModel* model, const SensorStream& stream, PoseSpline* pose, double* gravity_target,
                    double padding_s, const std::string& effect_prefix, EstimatorGraph* graph) {
  SensorVariables vars;
  vars.effect_prefix = effect_prefix;
  vars.pose = pose;
  vars.gravity_target = gravity_target;
  vars.prefix = stream.name + ".";
  vars.time_offset_center_s = stream.config.NumberOr("time_offset", 0.0);
  vars.time_offset_padding_s = padding_s;
  vars.time_offset = graph->Allocate(1, vars.time_offset_center_s);
  Variable d;
  d.name = vars.prefix + "time_offset";
  d.group = d.name;
  d.data = vars.time_offset;
  d.size = 1;
  d.calibration = true;
  d.unit = "s";
  d.has_bounds = true;
  d.lower = vars.time_offset_center_s - padding_s;
  d.upper = vars.time_offset_center_s + padding_s;
  graph->AddVariable(d);
  const size_t first_variable = graph->variables().size(), first_factor = graph->factors().size();
  const int used = model->AddFactors(stream, vars, graph);
  for (size_t i = first_variable; i < graph->variables().size(); ++i) {
    const std::string& name = graph->variables()[i].name;
    if (name.compare(0, vars.prefix.size(), vars.prefix) != 0)
      VICAL_THROW("sensor '" << model->name() << "' added the variable '" << name << "' to stream '" << stream.name
                             << "': a sensor's variables are named " << vars.prefix << "<leaf>");
  }
  std::set<const double*> blocks;
  for (const Variable& v : graph->variables()) blocks.insert(v.data);
  for (size_t i = first_factor; i < graph->factors().size(); ++i) {
    const Factor& f = graph->factors()[i];
    for (size_t b = 0; b < f.blocks.size(); ++b)
      if (!blocks.count(f.blocks[b]))
        VICAL_THROW("sensor '" << model->name() << "': its factor '" << f.kind << "' of stream '" << stream.name
                               << "' has a parameter block (" << b + 1 << " of " << f.blocks.size()
                               << ") that is no variable of the graph: declare it with EstimatorGraph::AddVariable");
  }
  return used;
}

}  // namespace vical

namespace vical {

int64_t DriftOriginNs(const CameraStream& camera, const CalibrationVariables& vars) {
  if (vars.clock_first_ns != std::numeric_limits<int64_t>::min()) return vars.clock_first_ns;
  int64_t t = camera.frames.empty() ? 0 : camera.frames.front().t_ns;
  for (const CameraFrame& f : camera.frames) t = std::min(t, f.t_ns);
  return t;
}

double* AddTimeDriftVariable(const CameraStream& camera, const CalibrationVariables& vars, EstimatorGraph* graph) {
  const std::string name = vars.clock_prefix + "timeshift_drift";
  if (const Variable* v = graph->Find(name)) return v->data;
  const double zero = 0;
  double* data = graph->AddCalibrationVariable(name, vars.clock_prefix + "time-drift", 1, ManifoldKind::kEuclidean, "s/s",
                                               &zero, true);
  const double span_s = camera.frames.empty() ? 1.0 : NsToSeconds(camera.frames.back().t_ns - DriftOriginNs(camera, vars));
  const double bound = 0.5 * vars.timeshift_padding_s / std::max(span_s, 1.0);
  Variable& v = graph->mutable_variables().back();
  v.has_bounds = true;
  v.lower = -bound;
  v.upper = bound;
  return data;
}

void DirectErrorOptions::Check() const {
  if (psf_size < 1 || psf_size > 15) VICAL_THROW("direct.psf_size " << psf_size << " must be 1 to 15");
  if (!(psf_step_px > 0 && psf_step_px <= 2)) VICAL_THROW("direct.psf_step_px " << psf_step_px << " must be in (0, 2]");
  if (blur_poses < 1 || blur_poses > 32) VICAL_THROW("direct.blur_poses " << blur_poses << " must be 1 to 32");
  if (!(sigma_levels > 0)) VICAL_THROW("direct.sigma_levels must be positive, got " << sigma_levels);
  if (!(huber_sigmas >= 0)) VICAL_THROW("direct.huber_sigmas must be >= 0 (0: no robust loss), got " << huber_sigmas);
  if (!(exposure_max_s > 0 && exposure_max_s <= 0.2))
    VICAL_THROW("direct.exposure_max_s must be in (0, 0.2] s, got " << exposure_max_s);
  if (!(exposure_time_s >= 0 && exposure_time_s <= exposure_max_s))
    VICAL_THROW("direct.exposure_time_s " << exposure_time_s << " must be in [0, direct.exposure_max_s = " << exposure_max_s
                                          << "] s");
  if (!psf.empty()) {
    if (static_cast<int>(psf.size()) != psf_size * psf_size)
      VICAL_THROW("direct.psf has " << psf.size() << " values; psf_size " << psf_size << " needs " << psf_size * psf_size
                                    << " (row-major)");
    double sum = 0, top = 0;
    for (double w : psf) {
      if (!std::isfinite(w)) VICAL_THROW("direct.psf: weights must be finite, got " << w);
      if (!(w >= 0) && !psf_signed)
        VICAL_THROW("direct.psf: weights must be >= 0, got " << w << " (negative ones need direct.psf_signed: true)");
      sum += w, top = std::max(top, w);
    }
    if (!(sum > 0) || !(top > 0)) VICAL_THROW("direct.psf: the weights must have a positive sum and largest weight");
  }
  if (!(response_gamma >= 0.2 && response_gamma <= 5))
    VICAL_THROW("direct.response_gamma must be in [0.2, 5] (1: linear, about 2.2: sRGB), got " << response_gamma);
  if (!(psf_sigma_px >= 0)) VICAL_THROW("direct.psf_sigma_px must be >= 0, got " << psf_sigma_px);
  if (!(clustered_sigma_window_s >= 0 && clustered_sigma_window_s <= 60))
    VICAL_THROW("direct.clustered_sigma_window_s must be in [0, 60] s (0: no clustered sigmas), got " << clustered_sigma_window_s);
  if (!(static_max_speed_px_s > 0)) VICAL_THROW("direct.static_max_speed_px_s must be positive");
  if (max_static_frames < 0) VICAL_THROW("direct.max_static_frames must be >= 0");
  if (!(max_view_angle_deg > 0 && max_view_angle_deg <= 89))
    VICAL_THROW("direct.max_view_angle_deg must be in (0, 89] degrees, got " << max_view_angle_deg);
  PixelCaptureOptions c = capture;
  c.enabled = true;
  c.Check();
}

}  // namespace vical
