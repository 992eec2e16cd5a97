# The desktop workbench (VICAL_GUI=ON; scripts/install-deps.sh gui). Three targets, each layer
# linking only what it needs:
#   vical_ui_models   view-models and the worker-thread job: Qt Core/Gui and the core pipeline, no widgets
#   vical_ui_widgets  the panels and plots (Qt Widgets)
#   vical-gui         the executable (and the built-in plugins)
# core/ and the headless `vical` never link Qt.
if(NOT VICAL_GUI)
  return()
endif()
find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets Test)
# Debian's VTK 9.1 is built against Qt 5 (../shared/platform.md); its package config refers to MPI::MPI_C
# (VTK::mpi), which exists only once MPI was looked for (OpenMPI comes with libvtk9-dev).
enable_language(C)  # FindMPI looks for MPI_C with the C compiler
find_package(MPI REQUIRED COMPONENTS C)
find_package(VTK 9.1 REQUIRED COMPONENTS GUISupportQt RenderingOpenGL2 RenderingCore RenderingAnnotation
             RenderingFreeType InteractionStyle FiltersSources FiltersGeneral CommonCore CommonDataModel
             CommonTransforms)
set(CMAKE_AUTOMOC ON)

add_library(vical_ui_models STATIC
  models/comparison_model.cc models/discovery_model.cc models/run_job.cc models/opened_path.cc models/frames_model.cc
  models/scene_model.cc models/profile_editor.cc models/ingest_model.cc models/coverage_model.cc)
target_include_directories(vical_ui_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vical_ui_models PUBLIC Qt5::Core Qt5::Gui vical_pipeline vical_cli Threads::Threads)
target_compile_options(vical_ui_models PRIVATE -Wall -Wextra -Wno-unused-parameter)
# The live-ingest job drives the LCM plugin's session: built where the LCM plugin is.
if(VICAL_HAVE_LCM)
  target_sources(vical_ui_models PRIVATE models/ingest_job.cc)
  target_link_libraries(vical_ui_models PUBLIC vical_lcm)
  target_compile_definitions(vical_ui_models PUBLIC VICAL_UI_HAVE_LCM=1)
endif()

add_library(vical_ui_widgets STATIC
  widgets/plot_widget.cc widgets/comparison_panel.cc widgets/discovery_panel.cc widgets/run_panel.cc
  widgets/main_window.cc widgets/frames_panel.cc widgets/scene_panel.cc
  widgets/profile_panel.cc widgets/ingest_panel.cc widgets/coverage_panel.cc)
target_link_libraries(vical_ui_widgets PUBLIC vical_ui_models Qt5::Widgets ${VTK_LIBRARIES})
# VTK's object factories (OpenGL2 rendering, FreeType text) register where the widgets create them.
vtk_module_autoinit(TARGETS vical_ui_widgets MODULES ${VTK_LIBRARIES})
target_compile_options(vical_ui_widgets PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(vical-gui main.cc)
target_link_libraries(vical-gui PRIVATE vical_ui_widgets vical_all_plugins)
# Out-of-tree plugins resolve vical's symbols from the executable that loads them.
set_target_properties(vical-gui PROPERTIES ENABLE_EXPORTS ON)
install(TARGETS vical-gui RUNTIME DESTINATION bin)

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

if(VICAL_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(vical_bench_gui bench/gui_bench.cc)
  target_link_libraries(vical_bench_gui PRIVATE vical_ui_widgets vical_all_plugins benchmark::benchmark)
  add_dependencies(vical_bench_gui vical)
  target_compile_definitions(vical_bench_gui PRIVATE VICAL_BINARY="$<TARGET_FILE:vical>" VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
endif()
