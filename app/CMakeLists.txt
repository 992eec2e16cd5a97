# The headless runner. Its built-in commands (vical_app_commands) use the core layers and reach the
# plugins through the registry only: the one plugins header included here is plugins/all_plugins.h.
add_library(vical_app_commands STATIC commands.cc)
target_include_directories(vical_app_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vical_app_commands PUBLIC vical_all_plugins vical_cli vical_simulation)
add_executable(vical main.cc)
target_link_libraries(vical PRIVATE vical_app_commands)
install(TARGETS vical RUNTIME DESTINATION bin)
# Out-of-tree plugins resolve vical's symbols from the executable that loads them.
set_target_properties(vical PROPERTIES ENABLE_EXPORTS ON)
