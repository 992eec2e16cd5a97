vical_add_library(simulation SOURCES scenario.cc simulator.cc study.cc render.cc
  PUBLIC_LINK vical_pipeline vical_estimator vical_io vical_data vical_sensors vical_geometry vical_util
  PRIVATE_LINK opencv_core nlohmann_json::nlohmann_json)
target_include_directories(vical_simulation SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
