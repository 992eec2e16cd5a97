#pragma once
// The cameras of a rig calibration (profile data.cameras): which streams, which share a clock
// (model.tie_time_offsets), and the initial estimate of each further camera. The calibration
// controller builds the joint problem from them (CalibrationProblem's RigCamera list).
#include <set>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/estimator/initializer.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"
#include "core/util/progress.h"

namespace vical {

// Dataset camera indices of the profile's cameras, the reference first. Throws naming the
// camera and listing the dataset's for a camera the data do not have.
std::vector<int> RigCameraIndices(const Dataset& dataset, const Profile& profile);

// Per rig camera: the index (into `rig`) of the earlier camera whose time offset it shares, or -1
// for its own (model.tie_time_offsets). Throws naming model.tie_time_offsets for a camera that is
// not in the rig.
std::vector<int> RigClocks(const Dataset& dataset, const std::vector<int>& rig, const Profile& profile);

// The initial estimate of the rig's camera k >= 1 given those of the cameras before it: its own
// (Initialize: PnP, time offset by cross-correlation unless its clock is an earlier camera's,
// R_cam_imu from the gyroscope), then, where it saw the target together with an earlier camera,
// T_cam_imu from the median of its poses relative to that camera's (interpolated to its frame
// times in IMU time) composed with that camera's T_cam_imu: the translation between the cameras
// is then known from the start. Without such frames `warn` says so.
InitialEstimate InitializeRigCamera(const Dataset& dataset, const std::vector<int>& rig, const std::vector<int>& clocks,
                                    size_t k, const std::vector<InitialEstimate>& earlier,
                                    const InitializerOptions& options, const WarningCallback& warn);

// The camera effects of a rig's further cameras ("cam1.rolling-shutter" in model.effects) must name one
// of them; a drift ("time-drift") only for a camera with its own clock; the target's scale has no
// camera. Throws naming model.effects otherwise.
void CheckRigCameraEffects(const Dataset& dataset, const std::vector<int>& rig, const std::vector<int>& clocks,
                           const Profile& profile);

// Every camera effect of the rig's further cameras, named for them, given the camera error's
// `effects`: per camera its own (rolling-shutter, camera-intrinsics), a drift per own clock, none of
// the target's.
std::vector<std::string> FurtherCameraEffects(const Dataset& dataset, const std::vector<int>& rig,
                                              const std::vector<int>& clocks, const std::set<std::string>& effects);

// The dataset's further IMUs the profile lists (data.imus after the reference), in its order. Throws
// naming an IMU the data do not have (listing theirs), a first entry that is not the dataset's own
// IMU, and model.imus entries for IMUs data.imus does not list.
std::vector<const ImuStream*> RigFurtherImus(const Dataset& dataset, const Profile& profile);

// A further IMU's model (model.imus.<name>; basic when not listed) with its effects; throws naming
// model.imus.<name> for an effect the model does not have.
std::unique_ptr<ImuModel> CreateFurtherImuModel(const Profile& profile, const std::string& name,
                                                const PluginRegistry& registry);

// T_ck_cj from the frames of two cameras' initial estimates: the median over camera k's frames of
// T_ck_target(t) T_target_cj(t), T_target_cj interpolated between two frames of camera j at most
// `max_gap_s` apart around t (times in IMU time, with each camera's initial offset). False with
// fewer than `min_pairs` frames.
bool RelativeCameraPose(const InitialEstimate& k, const InitialEstimate& j, double max_gap_s, int min_pairs, Pose* T_ck_cj,
                        int* pairs);

}  // namespace vical
