#include "core/pipeline/rig.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "core/diagnostics/pose_statistics.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

std::string KnownCameras(const Dataset& dataset) {
  std::string known;
  for (const auto& c : dataset.cameras) known += (known.empty() ? "" : ", ") + c.name;
  return known;
}

int CameraIndex(const Dataset& dataset, const std::string& name) {
  for (size_t i = 0; i < dataset.cameras.size(); ++i)
    if (dataset.cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

// T_target_cam at IMU time t between two frame poses (slerp and linear interpolation).
Pose Interpolate(const FramePose& a, int64_t ta, const FramePose& b, int64_t tb, int64_t t) {
  const double s = tb == ta ? 0.0 : static_cast<double>(t - ta) / static_cast<double>(tb - ta);
  const Eigen::Quaterniond qa(a.T_target_cam.R), qb(b.T_target_cam.R);
  return Pose(qa.slerp(s, qb).toRotationMatrix(), (1 - s) * a.T_target_cam.t + s * b.T_target_cam.t);
}

}  // namespace

std::vector<int> RigCameraIndices(const Dataset& dataset, const Profile& profile) {
  std::vector<std::string> names = profile.data.cameras;
  if (names.empty()) names = {profile.data.camera};
  if (names.size() == 1 && names[0] == "all") {
    names.clear();
    for (const auto& c : dataset.cameras) names.push_back(c.name);
    if (names.empty()) VICAL_THROW(dataset.source << ": no cameras");
  }
  std::vector<int> rig;
  for (const auto& name : names) {
    const int i = CameraIndex(dataset, name);
    if (i < 0)
      VICAL_THROW(dataset.source << ": no camera '" << name << "' (cameras: " << KnownCameras(dataset) << ")"
                                 << (profile.data.cameras.empty() ? "" : "; check data.cameras"));
    rig.push_back(i);
  }
  return rig;
}

std::vector<int> RigClocks(const Dataset& dataset, const std::vector<int>& rig, const Profile& profile) {
  std::vector<int> clocks(rig.size(), -1);
  const std::string where = profile.model.tie_where.empty() ? std::string("profile") : profile.model.tie_where;
  for (const auto& group : profile.model.tie_time_offsets) {
    std::vector<int> members;  // rig positions
    if (group.size() == 1 && group[0] == "all") {
      for (size_t k = 0; k < rig.size(); ++k) members.push_back(static_cast<int>(k));
    } else {
      for (const auto& name : group) {
        const int i = CameraIndex(dataset, name);
        const auto it = std::find(rig.begin(), rig.end(), i);
        if (i < 0 || it == rig.end()) {
          std::string calibrated;
          for (int r : rig) calibrated += (calibrated.empty() ? "" : ", ") + dataset.cameras[r].name;
          VICAL_THROW(where << ": model.tie_time_offsets: camera '" << name << "' is not one of the calibrated cameras ("
                            << calibrated << ")");
        }
        members.push_back(static_cast<int>(it - rig.begin()));
      }
    }
    std::sort(members.begin(), members.end());
    for (size_t m = 1; m < members.size(); ++m) clocks[members[m]] = members[0];
  }
  return clocks;
}

std::vector<std::string> FurtherCameraEffects(const Dataset& dataset, const std::vector<int>& rig,
                                              const std::vector<int>& clocks, const std::set<std::string>& effects) {
  std::vector<std::string> out;
  for (size_t k = 1; k < rig.size(); ++k)
    for (const std::string& e : effects) {
      if (e == "target-scale") continue;                // the target's
      if (e == "time-drift" && clocks[k] >= 0) continue;  // its clock's first camera's
      out.push_back(dataset.cameras[rig[k]].name + "." + e);
    }
  return out;
}

void CheckRigCameraEffects(const Dataset& dataset, const std::vector<int>& rig, const std::vector<int>& clocks,
                           const Profile& profile) {
  const std::string where = profile.model.effects_where.empty() ? std::string("profile") : profile.model.effects_where;
  for (const std::string& e : profile.model.camera_effects) {
    const auto [camera, base] = SplitEffectName(e);
    if (camera.empty()) continue;
    size_t k = 1;
    while (k < rig.size() && dataset.cameras[rig[k]].name != camera) ++k;
    if (k == rig.size()) {
      std::string further;
      for (size_t j = 1; j < rig.size(); ++j) further += (further.empty() ? "" : ", ") + dataset.cameras[rig[j]].name;
      VICAL_THROW(where << ": model.effects: '" << e << "' names no further camera of the rig ("
                        << (further.empty() ? std::string("there is none") : further)
                        << "; the first camera's effects have no prefix)");
    }
    if (base == "target-scale")
      VICAL_THROW(where << ": model.effects: '" << e << "': the target's scale is no camera's (use 'target-scale')");
    if (base == "time-drift" && clocks[k] >= 0)
      VICAL_THROW(where << ": model.effects: '" << e << "': " << camera << " shares the clock of "
                        << dataset.cameras[rig[clocks[k]]].name << " (model.tie_time_offsets), whose drift it has");
  }
}

std::vector<const ImuStream*> RigFurtherImus(const Dataset& dataset, const Profile& profile) {
  std::vector<const ImuStream*> out;
  const std::vector<std::string>& names = profile.data.imus;
  std::string known = dataset.imu.name;
  for (const ImuStream& m : dataset.more_imus) known += ", " + m.name;
  if (!names.empty() && names.front() != dataset.imu.name)
    VICAL_THROW(dataset.source << ": data.imus starts with '" << names.front() << "', but the reference IMU (the one the "
                               << "cameras' T_cam_imu refer to) is '" << dataset.imu.name << "' (IMUs: " << known << ")");
  for (size_t i = 1; i < names.size(); ++i) {
    const ImuStream* found = nullptr;
    for (const ImuStream& m : dataset.more_imus)
      if (m.name == names[i]) found = &m;
    if (!found) VICAL_THROW(dataset.source << ": no IMU '" << names[i] << "' (IMUs: " << known << "); check data.imus");
    out.push_back(found);
  }
  for (const auto& [name, model] : profile.model.imus)
    if (std::find(names.begin() + (names.empty() ? 0 : 1), names.end(), name) == names.end())
      VICAL_THROW((profile.path.empty() ? std::string("profile") : profile.path)
                  << ": model.imus." << name << ": '" << name << "' is not a further IMU of data.imus");
  return out;
}

std::unique_ptr<ImuModel> CreateFurtherImuModel(const Profile& profile, const std::string& name,
                                                const PluginRegistry& registry) {
  ModelSection::FurtherImuModel m;
  if (const auto it = profile.model.imus.find(name); it != profile.model.imus.end()) m = it->second;
  const std::string where = (profile.path.empty() ? std::string("profile") : profile.path) + ": model.imus." + name;
  std::unique_ptr<ImuModel> model;
  try {
    model = registry.CreateImuModel(m.imu_model);
    model->SetEstimatedEffects(m.effects);
  } catch (const Error& e) {
    VICAL_THROW(where << ": " << e.what());
  }
  return model;
}

bool RelativeCameraPose(const InitialEstimate& k, const InitialEstimate& j, double max_gap_s, int min_pairs, Pose* T_ck_cj,
                        int* pairs) {
  const int64_t shift_k = SecondsToNs(k.timeshift_cam_imu_s), shift_j = SecondsToNs(j.timeshift_cam_imu_s);
  const int64_t max_gap = SecondsToNs(max_gap_s);
  std::vector<Pose> relative;
  const auto& fj = j.frame_poses;  // in time order
  for (const FramePose& f : k.frame_poses) {
    const int64_t t = f.t_ns + shift_k;
    const auto after = std::lower_bound(fj.begin(), fj.end(), t,
                                        [&](const FramePose& p, int64_t tt) { return p.t_ns + shift_j < tt; });
    if (after == fj.end()) continue;
    const int64_t t_after = after->t_ns + shift_j;
    Pose T_target_cj;
    if (t_after == t) {
      T_target_cj = after->T_target_cam;
    } else {
      if (after == fj.begin()) continue;
      const auto before = after - 1;
      const int64_t t_before = before->t_ns + shift_j;
      if (t_after - t_before > max_gap) continue;
      T_target_cj = Interpolate(*before, t_before, *after, t_after, t);
    }
    relative.push_back(f.T_target_cam.Inverse() * T_target_cj);
  }
  *pairs = static_cast<int>(relative.size());
  if (*pairs < min_pairs) return false;
  *T_ck_cj = MedianPose(relative);
  return true;
}

InitialEstimate InitializeRigCamera(const Dataset& dataset, const std::vector<int>& rig, const std::vector<int>& clocks,
                                    size_t k, const std::vector<InitialEstimate>& earlier,
                                    const InitializerOptions& options, const WarningCallback& warn) {
  VICAL_CHECK(k >= 1 && earlier.size() >= k);
  const std::string& name = dataset.cameras.at(rig[k]).name;
  InitializerOptions o = options;
  o.T_cam_imu.reset();  // the profile's guess is the first camera's
  if (clocks[k] >= 0) o.timeshift_cam_imu_s = earlier.at(clocks[k]).timeshift_cam_imu_s;
  InitialEstimate est = Initialize(dataset, rig[k], o, warn);
  // Relative to the earlier camera it saw the target with most often: frames at most 1.5 frame
  // intervals of that camera apart bracket each of its frames.
  int best = -1, best_pairs = 0;
  Pose best_T;
  for (size_t j = 0; j < k; ++j) {
    const auto& fj = earlier[j].frame_poses;
    if (fj.size() < 2) continue;
    std::vector<int64_t> gaps;
    for (size_t i = 1; i < fj.size(); ++i) gaps.push_back(fj[i].t_ns - fj[i - 1].t_ns);
    std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
    Pose T;
    int pairs = 0;
    if (RelativeCameraPose(est, earlier[j], 1.5 * NsToSeconds(gaps[gaps.size() / 2]), 5, &T, &pairs) && pairs > best_pairs)
      best = static_cast<int>(j), best_pairs = pairs, best_T = T;
  }
  if (best >= 0) {
    est.T_cam_imu = best_T * earlier[best].T_cam_imu;
  } else if (warn) {
    warn("camera '" + name +
         "' never saw the target together with an earlier camera of the rig: its T_cam_imu starts from the "
         "gyroscope alignment with zero translation");
  }
  return est;
}

}  // namespace vical
