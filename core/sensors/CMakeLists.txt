# Interfaces only (camera model, target): a header-only target.
add_library(vical_sensors INTERFACE)
target_include_directories(vical_sensors INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
target_link_libraries(vical_sensors INTERFACE vical_geometry)
set_target_properties(vical_sensors PROPERTIES EXPORT_NAME sensors)
install(TARGETS vical_sensors EXPORT vicalTargets)
