# Built-in plugins. Each plugin's autodiff instantiations are in its own translation unit.
vical_add_library(plugins
  SOURCES register_builtins.cc
          imu_models/basic/basic_imu_model.cc
          imu_models/intrinsic/intrinsic_imu_model.cc
          camera_errors/corner/corner_camera_error.cc
          camera_models/pinhole/pinhole_camera.cc
          targets/grid_targets.cc
          detectors/grey_image.cc detectors/aprilgrid_detector.cc detectors/checkerboard_detector.cc
          data_sources/asl/asl_data_source.cc
  PUBLIC_LINK vical_pipeline vical_estimator vical_io
  PRIVATE_LINK apriltag::apriltag opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)
target_include_directories(vical_plugins SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
