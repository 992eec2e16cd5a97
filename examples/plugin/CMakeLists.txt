# Example out-of-tree plugins. They are not part of vical's libraries or executables: each is a
# MODULE library that only includes vical's headers and is loaded at run time with dlopen.
# An out-of-tree project does the same with find_package(vical) and target vical::plugin_sdk
# (examples/magnetometer is one).
foreach(name example_plugin wrong_version_plugin not_a_plugin)
  add_library(${name} MODULE ${name}.cc)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE Eigen3::Eigen yaml-cpp Ceres::ceres)
  set_target_properties(${name} PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${name}_dir)
endforeach()
# Sensor plugins vical must refuse (bad_sensor_plugin.cc): a clashing stream prefix, a factor on
# an undeclared parameter block, another API version.
foreach(variant 1 2 3)
  set(name bad_sensor_plugin_${variant})
  add_library(${name} MODULE bad_sensor_plugin.cc)
  target_compile_definitions(${name} PRIVATE BAD_SENSOR=${variant})
  target_link_libraries(${name} PRIVATE vical_plugin_sdk)
  set_target_properties(${name} PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${name}_dir)
endforeach()
