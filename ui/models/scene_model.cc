#include "ui/models/scene_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/io/kalibr_yaml.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"
#include "core/util/error.h"

namespace vical::ui {

namespace fs = std::filesystem;

void SceneOptions::Check() const {
  if (frame < -1) VICAL_THROW("scene: frame must be a ledger row or -1, got " << frame);
}

namespace {

// target.yaml of the run: the profile's data.target, or the one beside the dataset.
std::string TargetYaml(const FramesData& frames) {
  if (!frames.profile_path.empty()) {
    const Profile p = LoadProfile(frames.profile_path);
    if (!p.data.target.empty()) return p.data.target;
  }
  if (frames.dataset.empty()) return {};
  const fs::path d(frames.dataset);
  return ((fs::is_directory(d) ? d : d.parent_path()) / "target.yaml").string();
}

const ParameterEstimate* Find(const ComparedFit& f, const std::string& name) {
  for (const auto& p : f.parameters)
    if (p.name == name) return &p;
  return nullptr;
}

}  // namespace

Scene BuildScene(const ComparisonData& comparison, const FramesData& frames, const PluginRegistry& registry,
                 const SceneOptions& options) {
  options.Check();
  Scene s;
  // The target.
  const std::string yaml = TargetYaml(frames);
  try {
    if (yaml.empty() || !fs::exists(yaml)) VICAL_THROW((yaml.empty() ? std::string("target.yaml") : yaml) << ": not found");
    const TargetPtr target = registry.CreateTarget(ReadKalibrTarget(yaml));
    for (int id = 0; id < target->point_rows() * target->point_cols(); ++id) s.target_points.push_back(target->Point(id));
    s.target_note = target->Describe();
  } catch (const Error& e) {
    s.target_note = std::string("no target drawn: ") + e.what();
  }
  // The trajectory at the frames.
  const auto& ledger = frames.ledger.frames;
  const double t0 = ledger.empty() ? 0 : static_cast<double>(ledger.front().t_ns);
  s.scalar_label = options.colour == TrajectoryColour::kTime ? "time [s]" : "frame reprojection RMS [px]";
  std::vector<int> with_pose;
  for (size_t i = 0; i < ledger.size(); ++i) {
    if (!ledger[i].has_pose) continue;
    with_pose.push_back(static_cast<int>(i));
    s.trajectory.push_back(ledger[i].T_target_imu.t);
    s.trajectory_scalar.push_back(options.colour == TrajectoryColour::kTime ? (ledger[i].t_ns - t0) * 1e-9
                                                                             : ledger[i].reprojection_px_rms);
  }
  if (comparison.fits.empty() || with_pose.empty()) {
    s.caption = "No fit or no trajectory to show.";
    return s;
  }
  // The frame whose camera and IMU are drawn.
  int row = options.frame;
  if (row < 0 || row >= static_cast<int>(ledger.size()) || !ledger[row].has_pose) {
    std::vector<int> used;
    for (int i : with_pose)
      if (ledger[i].used) used.push_back(i);
    row = used.empty() ? with_pose[with_pose.size() / 2] : used[used.size() / 2];
  }
  const Pose T_target_imu = ledger[row].T_target_imu;
  const ComparisonFit& best = comparison.fits[comparison.best];
  const Pose T_cam_imu_best = Pose::FromMatrix(best.fit.T_cam_imu);
  s.frames.push_back({"imu", T_target_imu, 0.08, 1.0, "#000000"});
  s.frames.push_back({frames.ledger.camera + " (" + best.label + ")", T_target_imu * T_cam_imu_best.Inverse(), 0.1, 1.0,
                      FitColour(comparison.best)});
  for (size_t i = 0; i < comparison.fits.size(); ++i) {
    if (i == comparison.best) continue;
    const ComparisonFit& f = comparison.fits[i];
    s.frames.push_back({f.label + ": " + frames.ledger.camera, T_target_imu * Pose::FromMatrix(f.fit.T_cam_imu).Inverse(),
                        0.1, 0.35, FitColour(i)});
  }
  // The accelerometer axes of the size-effect fit with the lowest BIC (or none): r_x = 0 by
  // definition, r_y and r_z estimated; enlarged so that a centimetre shows at the rig's scale.
  const ComparisonFit* size_fit = nullptr;
  for (size_t i = 0; i < comparison.fits.size(); ++i) {
    const ParameterEstimate* ry = Find(comparison.fits[i].fit, "imu.ry_i");
    if (ry && (!size_fit || comparison.fits[i].fit.bic < size_fit->fit.bic)) size_fit = &comparison.fits[i];
  }
  if (size_fit) {
    const ParameterEstimate* ry = Find(size_fit->fit, "imu.ry_i");
    const ParameterEstimate* rz = Find(size_fit->fit, "imu.rz_i");
    if (ry && rz && ry->value.size() == 3 && rz->value.size() == 3) {
      s.axes_enlargement = 5;
      const Eigen::Vector3d r[3] = {Eigen::Vector3d::Zero(), ry->value, rz->value};
      const Eigen::Vector3d sig[3] = {Eigen::Vector3d::Zero(), ry->sigma, rz->sigma};
      const char* names[3] = {"accel x (origin)", "accel y", "accel z"};
      const char* colours[3] = {"#d62728", "#2ca02c", "#1f77b4"};
      for (int a = 0; a < 3; ++a) {
        // Each axis at lever arm r_a from the IMU origin; its sigmas along the IMU axes.
        const Eigen::Vector3d p_imu = s.axes_enlargement * r[a];
        const Eigen::Vector3d radii = (s.axes_enlargement * 3 * sig[a]).cwiseMax(0.0005);  // the origin: a dot
        s.axes.push_back({std::string(names[a]) + " (" + size_fit->label + ")", T_target_imu * p_imu, T_target_imu.R, radii,
                          colours[a]});
      }
    }
  }
  std::string ghosts;
  for (size_t i = 0; i < comparison.fits.size(); ++i)
    if (i != comparison.best) ghosts += (ghosts.empty() ? "" : ", ") + comparison.fits[i].label;
  char caption[768];
  std::snprintf(caption, sizeof caption,
                "Target points (grey); the IMU trajectory at the frames, coloured by %s; the IMU and the %s fit's "
                "camera at frame %d (axes x red, y green, z blue)%s%s%s.",
                s.scalar_label.c_str(), best.label.c_str(), row, ghosts.empty() ? "" : "; faint: the camera of ",
                ghosts.c_str(),
                s.axes.empty() ? "" : "; spheres: the accelerometer axes' positions enlarged 5 times, 3-sigma ellipsoids");
  s.caption = caption;
  return s;
}

}  // namespace vical::ui
