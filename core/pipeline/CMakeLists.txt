vical_add_library(pipeline
  SOURCES registry.cc command.cc camera_calibration.cc rig.cc batch.cc fleet.cc plugin_abi.cc profile.cc controller.cc report.cc compare.cc discovery.cc discovery_report.cc results_reader.cc run_files.cc frame_ledger.cc imu_residuals.cc detection_run.cc json_reader.cc plots_json.cc fit_plots.cc report_html.cc
          model_space.cc
          extended_model.cc
          effect_checks.cc
  PUBLIC_LINK vical_diagnostics vical_solver vical_estimator vical_io vical_data vical_sensors vical_geometry vical_util
              ${CMAKE_DL_LIBS})
# nlohmann-json is header-only and used inside core/pipeline only (json_reader.h).
target_link_libraries(vical_pipeline PRIVATE nlohmann_json::nlohmann_json)
