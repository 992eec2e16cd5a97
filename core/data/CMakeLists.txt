vical_add_library(data SOURCES dataset.cc screening.cc clock_runs.cc PUBLIC_LINK vical_sensors vical_geometry vical_util)
