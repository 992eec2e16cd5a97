# The headless runner. Its built-in commands (vical_app_commands) use the core layers and reach the
# plugins through the registry only: the one plugins header included here is plugins/all_plugins.h.

# The version and git commit, refreshed at every build (only rewritten when they change).
set(VICAL_VERSION_CC ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
add_custom_target(vical_version_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/version.cc.in
          -DOUTPUT=${VICAL_VERSION_CC} -DVICAL_VERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/VersionInfo.cmake
  BYPRODUCTS ${VICAL_VERSION_CC}
  COMMENT "version info")

add_library(vical_app_commands STATIC commands.cc batch_command.cc ${VICAL_VERSION_CC})
add_dependencies(vical_app_commands vical_version_info)
target_include_directories(vical_app_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vical_app_commands PUBLIC vical_all_plugins vical_cli vical_simulation)
if(VICAL_GUI)
  target_compile_definitions(vical_app_commands PRIVATE VICAL_HAVE_GUI=1)
endif()
add_executable(vical main.cc)
target_link_libraries(vical PRIVATE vical_app_commands)
install(TARGETS vical RUNTIME DESTINATION bin)
# Out-of-tree plugins resolve vical's symbols from the executable that loads them.
set_target_properties(vical PROPERTIES ENABLE_EXPORTS ON)
