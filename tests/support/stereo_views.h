#pragma once
// Camera-only rig recordings for the camera calibration's tests and benchmark: views of an
// AprilGrid by N cameras at random poses, each camera's corners projected by its true model, with
// Gaussian pixel noise and optionally gross detection errors. The views are drawn here, not by
// the simulator (which flies a camera-IMU rig), so that the camera calibration is tested on data
// its own initialisation did not make.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/data/dataset.h"
#include "core/geometry/so3.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/registry.h"

namespace vical::testing {

struct StereoViewsOptions {
  int views = 60;
  double noise_px = 0.3;
  double outlier_fraction = 0;     // corners moved by 5 to 15 px in a random direction
  double distance_min_m = 0.5, distance_max_m = 1.4;
  double max_tilt_rad = 0.7;       // about the target's in-plane axes
  double image_fraction = 0.7;     // the target's centre is placed over this central part of camera 0's image
  double frame_period_s = 0.05;
  unsigned seed = 1;
};

// Frames at identical stamps in every camera (hardware-triggered); `truths` are the true models,
// `T_cn_c0` each camera's transform from camera 0 (identity first). The dataset's camera models are
// `models` (e.g. uncalibrated: the registry's model for an empty camchain entry). The outliers
// placed are returned in `outliers` as (camera, frame, point_id).
inline Dataset StereoViews(const std::vector<CameraModelPtr>& truths, const std::vector<Pose>& T_cn_c0,
                           const std::vector<CameraModelPtr>& models, TargetPtr target, const StereoViewsOptions& o,
                           std::vector<std::array<int64_t, 3>>* outliers = nullptr) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Dataset d;
  d.source = "stereo views (test)";
  d.target = target;
  for (size_t c = 0; c < truths.size(); ++c) {
    CameraStream s;
    s.name = "cam" + std::to_string(c);
    s.model = models[c];
    d.cameras.push_back(s);
  }
  // The target's centre, for placing it.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < target->num_points(); ++i) centre += target->Point(i);
  centre /= target->num_points();
  const CameraModel& cam0 = *truths[0];
  for (int v = 0; v < o.views; ++v) {
    const int64_t t_ns = 1'000'000'000 + static_cast<int64_t>(v * o.frame_period_s * 1e9);
    // The target's centre on a ray through a random pixel of camera 0's central part, at a random
    // distance, tilted at random.
    Eigen::Vector3d ray;
    const double margin = 0.5 * (1 - o.image_fraction);
    const Eigen::Vector2d px(cam0.width() * (margin + o.image_fraction * uni(rng)),
                             cam0.height() * (margin + o.image_fraction * uni(rng)));
    if (!cam0.Unproject(px, &ray)) ray = Eigen::Vector3d::UnitZ();
    ray.normalize();
    const double distance = o.distance_min_m + (o.distance_max_m - o.distance_min_m) * uni(rng);
    const Eigen::Vector3d tilt(o.max_tilt_rad * (2 * uni(rng) - 1), o.max_tilt_rad * (2 * uni(rng) - 1),
                               0.5 * (2 * uni(rng) - 1));
    Pose T_c0_target;
    T_c0_target.R = ExpSO3<double>(tilt);
    T_c0_target.t = distance * ray - T_c0_target.R * centre;
    for (size_t c = 0; c < truths.size(); ++c) {
      const CameraModel& truth = *truths[c];
      const Pose T = T_cn_c0[c] * T_c0_target;
      CameraFrame f;
      f.t_ns = t_ns;
      for (int i = 0; i < target->num_points(); ++i) {
        Eigen::Vector2d uv;
        const Eigen::Vector3d p = T * target->Point(i);
        if (p.z() <= 0.05 || !truth.Project(p, &uv)) continue;
        if (uv.x() < 2 || uv.y() < 2 || uv.x() > truth.width() - 3 || uv.y() > truth.height() - 3) continue;
        uv += o.noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
        if (o.outlier_fraction > 0 && uni(rng) < o.outlier_fraction) {
          const double a = 2 * M_PI * uni(rng), r = 5 + 10 * uni(rng);
          uv += r * Eigen::Vector2d(std::cos(a), std::sin(a));
          if (outliers) outliers->push_back({static_cast<int64_t>(c), t_ns, i});
        }
        f.corners.push_back({i, uv});
      }
      d.cameras[c].frames.push_back(std::move(f));
    }
  }
  return d;
}

}  // namespace vical::testing
