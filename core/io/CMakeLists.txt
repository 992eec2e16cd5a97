find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
vical_add_library(io SOURCES csv.cc yaml_util.cc kalibr_yaml.cc json_writer.cc asl_writer.cc svg_plot.cc image_codec.cc sensor_io.cc
  PUBLIC_LINK vical_data vical_util yaml-cpp opencv_core
  PRIVATE_LINK PNG::PNG JPEG::JPEG)
