vical_add_library(io SOURCES csv.cc yaml_util.cc kalibr_yaml.cc json_writer.cc asl_writer.cc svg_plot.cc
  PUBLIC_LINK vical_data vical_util yaml-cpp)
