# Diagnostics of a fitted model: residual analysis and score tests of candidate extensions.
vical_add_library(diagnostics
  SOURCES statistics.cc pose_statistics.cc score_statistics.cc residual_analysis.cc residual_report.cc coverage.cc
  PUBLIC_LINK vical_solver vical_estimator vical_data vical_io vical_util)
