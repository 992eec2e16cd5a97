# The workbench's tests. The fixture (ui_fixture) runs the headless vical on a simulated device;
# the view-model tests need no display (QT_QPA_PLATFORM=offscreen, no widgets); the interaction
# tests drive the widgets with Qt Test under the offscreen platform; the screenshot test runs
# vical-gui's scripted mode under xvfb-run (the VTK view needs a GL context; see platform.md).
set(VICAL_UI_FIXTURE ${CMAKE_BINARY_DIR}/ui-fixture)
add_test(NAME ui_fixture COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_fixture.sh $<TARGET_FILE:vical> ${PROJECT_SOURCE_DIR}
                                 ${VICAL_UI_FIXTURE})
set_tests_properties(ui_fixture PROPERTIES FIXTURES_SETUP ui_data LABELS ui TIMEOUT 600)


add_executable(vical_ui_model_tests view_models_test.cc)
target_link_libraries(vical_ui_model_tests PRIVATE vical_ui_models vical_all_plugins GTest::gtest yaml-cpp)
target_compile_definitions(vical_ui_model_tests PRIVATE VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VICAL_UI_FIXTURE="${VICAL_UI_FIXTURE}" VICAL_BINARY="$<TARGET_FILE:vical>")
gtest_discover_tests(vical_ui_model_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS ui FIXTURES_REQUIRED ui_data)

add_executable(vical_ui_tests workbench_test.cc)
target_link_libraries(vical_ui_tests PRIVATE vical_ui_widgets vical_all_plugins Qt5::Test)
target_compile_definitions(vical_ui_tests PRIVATE
  VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
  VICAL_GUI_BINARY="$<TARGET_FILE:vical-gui>"
  VICAL_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/ui-screenshots"
  VICAL_UI_FIXTURE="${VICAL_UI_FIXTURE}")
add_test(NAME ui_workbench COMMAND vical_ui_tests)
set_tests_properties(ui_workbench PROPERTIES LABELS ui FIXTURES_REQUIRED ui_data ENVIRONMENT QT_QPA_PLATFORM=offscreen TIMEOUT 900)
