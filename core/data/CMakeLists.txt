vical_add_library(data SOURCES dataset.cc PUBLIC_LINK vical_sensors vical_geometry vical_util)
