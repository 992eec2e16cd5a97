#include "plugins/register_builtins.h"

#include <array>
#include <vector>

#include "plugins/camera_errors/corner/corner_camera_error.h"
#include "plugins/camera_errors/direct/direct_camera_error.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/camera_models/central/central_camera.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "plugins/data_sources/kalibr_folder/kalibr_folder_data_source.h"
#ifdef VICAL_HAVE_ROSBAG
#include "plugins/data_sources/rosbag/convert_command.h"
#include "plugins/data_sources/rosbag/rosbag_data_source.h"
#endif
#include "plugins/imu_models/basic/basic_imu_model.h"
#include "plugins/imu_models/intrinsic/intrinsic_imu_model.h"
#include "core/util/error.h"
#include "plugins/detectors/aprilgrid_detector.h"
#include "plugins/detectors/checkerboard_detector.h"
#include "plugins/detectors/detection_outputs.h"
#include "plugins/targets/grid_targets.h"

namespace vical {

void RegisterBuiltinPlugins(PluginRegistry* r) {
  r->AddImuModel("basic", "perfectly calibrated IMU with spline biases (2013 paper, eqs. 9a-9b)",
                 [] { return std::make_unique<BasicImuModel>(); });
  r->AddImuModel("intrinsic",
                 "scale/misalignment of both triads, gyro-accel rotation, g-sensitivity (2017 paper, eqs. 37, 40)",
                 [] { return std::make_unique<IntrinsicImuModel>(false); });
  r->AddImuModel("size-effect", "intrinsic plus the lever arms of the y and z accelerometers (eqs. 35-36)",
                 [] { return std::make_unique<IntrinsicImuModel>(true); });
  r->AddCameraError("corner", "reprojection of detected target corners (2013 paper, eq. 11a)",
                    [] { return std::make_unique<CornerCameraError>(); });
  r->AddCameraError("direct",
                    "image grey levels rendered along the trajectory with motion blur, PSF and illumination "
                    "(2017 paper, eqs. 10-27); starts from the corner calibration",
                    [] { return std::make_unique<DirectCameraError>(); });
  r->AddImageRenderer("direct",
                      "the direct camera error's image formation: box-filtered print, 7x7 defocus kernel at 0.5 px, "
                      "the exposure's poses, light on the target",
                      [](const CameraModelPtr& camera, const TargetPtr& target) -> std::unique_ptr<ImageRenderer> {
                        direct::FormationOptions o;
                        o.psf_size = 7;
                        o.psf_step_px = 0.5;
                        return std::make_unique<direct::FormationImageRenderer>(*camera, *target, o);
                      });
  for (const std::string dist : {"radtan", "equidistant", "fov", "none"}) {
    r->AddCameraModel("pinhole-" + dist, "pinhole projection, " + dist + " distortion",
                      [dist](const KalibrCamera& c) -> CameraModelPtr {
                        return std::make_shared<PinholeCamera>(c.intrinsics, dist, c.distortion_coeffs,
                                                               c.width, c.height);
                      });
  }
  for (const auto& [projection, dist, what] :
       std::vector<std::array<std::string, 3>>{{"omni", "radtan", "Mei's unified omnidirectional projection, radtan distortion"},
                                              {"omni", "none", "Mei's unified omnidirectional projection"},
                                              {"ds", "none", "double sphere projection (Usenko et al. 2018)"},
                                              {"eucm", "none", "extended unified projection (Khomutenko et al. 2016)"}}) {
    r->AddCameraModel(projection + "-" + dist, what, [projection = projection, dist = dist](const KalibrCamera& c) -> CameraModelPtr {
      return std::make_shared<CentralCamera>(projection, c.intrinsics, dist, c.distortion_coeffs, c.width, c.height);
    });
  }
  r->AddTarget("checkerboard", "planar checkerboard, targetRows x targetCols inner corners",
               [](const KalibrTarget& t) -> TargetPtr {
                 return std::make_shared<CheckerboardTarget>(
                     t.GetCount("targetRows", 2, 1000), t.GetCount("targetCols", 2, 1000),
                     t.Get("rowSpacingMeters"), t.Get("colSpacingMeters"));
               });
  r->AddTarget("aprilgrid", "AprilGrid of tag36h11 tags, Kalibr layout",
               [](const KalibrTarget& t) -> TargetPtr {
                 return std::make_shared<AprilGridTarget>(
                     t.GetCount("tagRows", 1, 1000), t.GetCount("tagCols", 1, 1000),
                     t.Get("tagSize"), t.Get("tagSpacing"));
               });
  r->AddTargetDetector("aprilgrid", "tag36h11 detection (libapriltag) with sub-pixel corners, Kalibr's layout",
                       [](const TargetPtr& t) -> std::unique_ptr<TargetDetector> {
                         auto grid = std::dynamic_pointer_cast<const AprilGridTarget>(t);
                         if (!grid) VICAL_THROW("the aprilgrid detector needs an aprilgrid target, got " << t->Describe());
                         return std::make_unique<AprilGridDetector>(grid);
                       });
  r->AddTargetDetector("checkerboard", "OpenCV sector-based checkerboard detection with sub-pixel corners",
                       [](const TargetPtr& t) -> std::unique_ptr<TargetDetector> {
                         auto board = std::dynamic_pointer_cast<const CheckerboardTarget>(t);
                         if (!board) VICAL_THROW("the checkerboard detector needs a checkerboard target, got " << t->Describe());
                         return std::make_unique<CheckerboardDetector>(board);
                       });
  r->AddDataSource("asl", "ASL/EuRoC dataset folder with Kalibr YAML files, corners.csv or images",
                   [r] { return std::make_unique<AslDataSource>(r); });
  r->AddDataSource("kalibr-folder", "Kalibr's bagcreater folder: imu0.csv and camN/<timestamp ns>.png",
                   [r] { return std::make_unique<KalibrFolderDataSource>(r); });
#ifdef VICAL_HAVE_ROSBAG
  r->AddDataSource("rosbag", "ROS1 bag with sensor_msgs/Imu and Image or CompressedImage topics",
                   [r] { return std::make_unique<RosbagDataSource>(r); });
  RegisterConvertCommand(r);
#endif
  RegisterDetectionOutputs(r);
}

}  // namespace vical
