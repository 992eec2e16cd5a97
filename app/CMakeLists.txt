add_library(vical_app_commands STATIC commands.cc progress_printer.cc)
target_include_directories(vical_app_commands PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vical_app_commands PUBLIC vical_plugins vical_simulation)
add_executable(vical main.cc)
target_link_libraries(vical PRIVATE vical_app_commands)
install(TARGETS vical RUNTIME DESTINATION bin)
# Out-of-tree plugins resolve vical's symbols from the executable that loads them.
set_target_properties(vical PROPERTIES ENABLE_EXPORTS ON)
