vical_add_library(pipeline
  SOURCES registry.cc command.cc plugin_abi.cc profile.cc controller.cc report.cc compare.cc discovery.cc discovery_report.cc
          model_space.cc
          extended_model.cc
          effect_checks.cc
  PUBLIC_LINK vical_diagnostics vical_solver vical_estimator vical_io vical_data vical_sensors vical_geometry vical_util
              ${CMAKE_DL_LIBS})
