# The estimator layer: pose spline, spline factor adapter, cost functors, graph, initialiser.
# Heavy autodiff instantiations live in the plugins' factor files, not here.
vical_add_library(estimator
  SOURCES graph.cc spline_factor.cc chained_cost.cc initializer.cc calibration_problem.cc models.cc imu_mount.cc imu_alignment.cc
          functors/bias_random_walk_error.cc functors/camera_effects_corner_error.cc functors/target_view_corner_error.cc
  PUBLIC_LINK vical_spline vical_geometry vical_sensors vical_data vical_util Ceres::ceres
  PRIVATE_LINK opencv_core opencv_calib3d)
target_include_directories(vical_estimator SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
