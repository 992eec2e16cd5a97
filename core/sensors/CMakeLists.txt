add_library(vical_sensors INTERFACE)
target_include_directories(vical_sensors INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vical_sensors INTERFACE vical_geometry)
