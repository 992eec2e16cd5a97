# Built-in plugins. Each plugin's autodiff instantiations are in its own translation unit.
vical_add_library(plugins
  SOURCES register_builtins.cc
          imu_models/basic/basic_imu_model.cc
          imu_models/intrinsic/intrinsic_imu_model.cc
          camera_errors/corner/corner_camera_error.cc
          camera_errors/direct/target_texture.cc camera_errors/direct/formation_render.cc
          camera_errors/direct/direct_frame_error.cc camera_errors/direct/psf_estimation.cc
          camera_errors/direct/direct_camera_error.cc
          camera_models/pinhole/pinhole_camera.cc
          camera_models/central/central_camera.cc
          targets/grid_targets.cc
          detectors/grey_image.cc detectors/aprilgrid_detector.cc detectors/checkerboard_detector.cc
          detectors/image_output.cc detectors/detection_outputs.cc
          data_sources/image_stream.cc data_sources/detection_cache.cc data_sources/kalibr_rig.cc data_sources/sensor_streams.cc data_sources/pixel_capture.cc
          data_sources/asl/asl_data_source.cc data_sources/kalibr_folder/kalibr_folder_data_source.cc
  PUBLIC_LINK vical_cli vical_pipeline vical_estimator vical_io vical_diagnostics
  PRIVATE_LINK yaml-cpp apriltag::apriltag opencv_core opencv_imgproc opencv_calib3d)
target_include_directories(vical_plugins SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# The rosbag source: its ROS include paths apply to its own translation unit only.
if(VICAL_HAVE_ROSBAG)
  target_sources(vical_plugins PRIVATE data_sources/rosbag/rosbag_data_source.cc data_sources/rosbag/convert_command.cc
                                    data_sources/rosbag/bag_structure.cc)
  get_target_property(_rosbag_includes RosbagStorage::RosbagStorage INTERFACE_INCLUDE_DIRECTORIES)
  # ROS1's generated message headers use std::allocator<void>::rebind, which C++20 removed.
  set_source_files_properties(data_sources/rosbag/rosbag_data_source.cc PROPERTIES
                              INCLUDE_DIRECTORIES "${_rosbag_includes}" COMPILE_OPTIONS "-std=c++17")
  target_link_libraries(vical_plugins PRIVATE ${RosbagStorage_LIBRARIES})
  target_compile_definitions(vical_plugins PUBLIC VICAL_HAVE_ROSBAG=1)
endif()

# Every plugin of this build, for the applications (app/, the workbench): the built-ins and, with
# LCM, plugins/lcm (defined after this directory; CMake resolves the name when it generates).
vical_add_library(all_plugins
  SOURCES all_plugins.cc
  PUBLIC_LINK vical_plugins)
if(VICAL_HAVE_LCM)
  target_link_libraries(vical_all_plugins PUBLIC vical_lcm)
endif()
